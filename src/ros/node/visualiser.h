// Visualiser: markers, heat map, colour maps and the intruder's tf frame for
// rviz (see visualiser.cpp).  No state of the rig: plain data in, messages out.
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TransformStamped.h>
#include <visualization_msgs/Marker.h>
#include <visualization_msgs/MarkerArray.h>

#include <cstdint>
#include <string>
#include <vector>

#include "granular_drag/StressGrid.h"
#include "granular_drag/core/engine.h"

namespace granular_drag {

// The stress components a heat map can show: contact_xx .. kinetic_yy, pressure.
const std::vector<std::string>& stressComponents();
// pressure = (sxx + syy)/2 of the total (contact + kinetic) stress, compression positive.
std::vector<double> stressComponent(const StressGrid& g, const std::string& component);
visualization_msgs::Marker stressHeatMap(const StressGrid& g, const std::string& component);
// The heat map's colour scale (markers in ns stress_legend): a bar from -max
// (blue) to +max (red) above the bed, its end values [kn] and a title.
visualization_msgs::MarkerArray stressLegend(const StressGrid& g, const std::string& component);

// bed -> intruder at the pose, x wrapped into the bed of length Lx.
geometry_msgs::TransformStamped intruderTransform(const geometry_msgs::PoseStamped& p, double Lx);

// What one particles MarkerArray is drawn from.
struct MarkerSnapshot {
  double time = 0, Lx = 0, Ly = 0;
  std::vector<float> x, y, vx, vy, radius, pressure;
  std::vector<uint8_t> species;
  bool by_pressure = false;
};

class Visualiser {
 public:
  // Sim thread: copy the engine's particles (and, with contacts, each
  // grain's contact pressure) into the one snapshot buffer.
  void snapshot(const Engine& e, bool have_contacts);
  // Publish thread: the MarkerArray of the last snapshot (reused storage).
  const visualization_msgs::MarkerArray& buildMarkers();
  void setFrame(const std::string& bed_frame) { frame_ = bed_frame; }  // before the first snapshot

 private:
  std::string frame_ = "bed";
  MarkerSnapshot snap_;
  visualization_msgs::MarkerArray arr_;
  std::vector<float> val_;
};

}  // namespace granular_drag
