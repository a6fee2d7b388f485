// Visualiser: what the rig looks like in rviz, built from plain data.
//   particles        MarkerArray: grains (coloured by speed or contact
//                    pressure), walls, the intruder and its velocity arrow
//   stress_markers   a heat map (CUBE_LIST) of one stress component, drawn
//                    see-through above the grains, and stress_legend: its
//                    colour bar with -max / +max [kn] and a title
//   tf               bed -> intruder, wrapped into the periodic bed
// The particle markers are built in two halves: snapshot() copies what is
// drawn out of the engine (sim thread), buildMarkers() fills the reused
// MarkerArray from the copy (publish thread); the rig takes no new snapshot
// until the last one is published (RigController::markerDelivered), so one
// buffer suffices and a steady stream allocates nothing.
#include "visualiser.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "granular_drag/ros/ros_conversions.h"

namespace granular_drag {

namespace {

std_msgs::ColorRGBA rgba(double r, double g, double b, double a = 1.0) {
  std_msgs::ColorRGBA c;
  c.r = static_cast<float>(r);
  c.g = static_cast<float>(g);
  c.b = static_cast<float>(b);
  c.a = static_cast<float>(a);
  return c;
}

// Sequential map for magnitudes, s in [0, 1]: dark blue -> cyan -> yellow -> red.
std_msgs::ColorRGBA sequential(double s) {
  s = std::clamp(s, 0.0, 1.0);
  if (s < 1.0 / 3) {
    double u = 3 * s;
    return rgba(0.1, 0.15 + 0.65 * u, 0.5 + 0.4 * u);
  }
  if (s < 2.0 / 3) {
    double u = 3 * s - 1;
    return rgba(0.1 + 0.85 * u, 0.8 + 0.15 * u, 0.9 - 0.8 * u);
  }
  double u = 3 * s - 2;
  return rgba(0.95, 0.95 - 0.8 * u, 0.1);
}

// Diverging map for signed values, s in [-1, 1]: blue -> white -> red.
std_msgs::ColorRGBA diverging(double s) {
  s = std::clamp(s, -1.0, 1.0);
  if (s >= 0) return rgba(1.0, 1.0 - s, 1.0 - s, 0.85);
  return rgba(1.0 + s, 1.0 + s, 1.0, 0.85);
}

// z order seen from the top: grains and walls (z 0, 0.3 d thick), the
// see-through heat map and its legend (kHeatZ), the intruder and its arrow.
constexpr double kHeatZ = 1.0;
constexpr double kHeatAlpha = 0.5;  // see-through: the grains show under it

geometry_msgs::Point point(double x, double y, double z = 0) {
  geometry_msgs::Point p;
  p.x = x;
  p.y = y;
  p.z = z;
  return p;
}

}  // namespace

const std::vector<std::string>& stressComponents() {
  static const std::vector<std::string> k = {"contact_xx", "contact_xy", "contact_yx",
                                             "contact_yy", "kinetic_xx", "kinetic_xy",
                                             "kinetic_yx", "kinetic_yy", "pressure"};
  return k;
}

// The chosen component of a grid, cell by cell.  pressure = (sxx + syy)/2 of
// the total (contact + kinetic) stress, compression positive.
std::vector<double> stressComponent(const StressGrid& g, const std::string& c) {
  if (c == "contact_xx") return g.contact_xx;
  if (c == "contact_xy") return g.contact_xy;
  if (c == "contact_yx") return g.contact_yx;
  if (c == "contact_yy") return g.contact_yy;
  if (c == "kinetic_xx") return g.kinetic_xx;
  if (c == "kinetic_xy") return g.kinetic_xy;
  if (c == "kinetic_yx") return g.kinetic_yx;
  if (c == "kinetic_yy") return g.kinetic_yy;
  std::vector<double> p(g.contact_xx.size(), 0.0);
  for (size_t k = 0; k < p.size(); ++k) {
    p[k] = 0.5 * (g.contact_xx[k] + g.contact_yy[k] + g.kinetic_xx[k] + g.kinetic_yy[k]);
  }
  return p;
}

namespace {
// The heat map's colour scale: +-vmax, the largest |value| of the message.
double heatScale(const std::vector<double>& v) {
  double vmax = 0;
  for (double x : v) vmax = std::max(vmax, std::fabs(x));
  return vmax > 0 ? vmax : 1;
}
}  // namespace

visualization_msgs::Marker stressHeatMap(const StressGrid& g, const std::string& component) {
  visualization_msgs::Marker m;
  m.header = g.header;
  m.ns = "stress_" + component;
  m.id = 0;
  m.type = visualization_msgs::Marker::CUBE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = g.cell_size;
  m.scale.y = g.cell_size;
  m.scale.z = 0.05;
  const std::vector<double> v = stressComponent(g, component);
  const double vmax = heatScale(v);
  m.points.reserve(v.size());
  m.colors.reserve(v.size());
  for (uint32_t iy = 0; iy < g.ny; ++iy) {
    for (uint32_t ix = 0; ix < g.nx; ++ix) {
      const size_t k = static_cast<size_t>(iy) * g.nx + ix;
      if (k >= v.size()) break;
      m.points.push_back(
          point(g.origin_x + (ix + 0.5) * g.cell_size, g.origin_y + (iy + 0.5) * g.cell_size, kHeatZ));
      std_msgs::ColorRGBA c = diverging(v[k] / vmax);
      c.a = static_cast<float>(kHeatAlpha);
      m.colors.push_back(c);
    }
  }
  return m;
}

visualization_msgs::MarkerArray stressLegend(const StressGrid& g, const std::string& component) {
  const double vmax = heatScale(stressComponent(g, component));
  const double width = g.nx * g.cell_size, top = g.origin_y + g.ny * g.cell_size;
  const double x0 = g.origin_x, bar_y = top + 2.0;
  visualization_msgs::MarkerArray arr;
  // a colour bar, -vmax (left, blue) .. +vmax (right, red), along the top of the bed
  visualization_msgs::Marker bar;
  bar.header = g.header;
  bar.ns = "stress_legend";
  bar.id = 1;
  bar.type = visualization_msgs::Marker::CUBE_LIST;
  bar.action = visualization_msgs::Marker::ADD;
  bar.pose.orientation.w = 1.0;
  const int n = 21;
  const double cell = 0.5 * width / n;
  bar.scale.x = cell;
  bar.scale.y = 1.5;
  bar.scale.z = 0.05;
  for (int k = 0; k < n; ++k) {
    const double s = -1.0 + 2.0 * k / (n - 1);
    bar.points.push_back(point(x0 + 0.25 * width + (k + 0.5) * cell, bar_y, kHeatZ));
    bar.colors.push_back(diverging(s));
  }
  arr.markers.push_back(bar);
  auto label = [&](int id, double x, double y, const std::string& text) {
    visualization_msgs::Marker t;
    t.header = g.header;
    t.ns = "stress_legend";
    t.id = id;
    t.type = visualization_msgs::Marker::TEXT_VIEW_FACING;
    t.action = visualization_msgs::Marker::ADD;
    t.pose.position = point(x, y, kHeatZ + 0.5);
    t.pose.orientation.w = 1.0;
    t.scale.z = 1.6;  // text height [d]
    t.color = rgba(1, 1, 1);
    t.text = text;
    arr.markers.push_back(t);
  };
  char lo[64], hi[64], title[160];
  std::snprintf(lo, sizeof lo, "%.3g", -vmax);
  std::snprintf(hi, sizeof hi, "%+.3g", vmax);
  std::snprintf(title, sizeof title, "stress %s [kn], window %.3g t0, %u samples", component.c_str(),
                g.averaging_window, g.samples);
  label(2, x0 + 0.25 * width - 3.0, bar_y, lo);
  label(3, x0 + 0.75 * width + 3.0, bar_y, hi);
  label(4, x0 + 0.5 * width, bar_y + 2.0, title);
  return arr;
}

geometry_msgs::TransformStamped intruderTransform(const geometry_msgs::PoseStamped& p, double Lx) {
  geometry_msgs::TransformStamped t;
  t.header = p.header;
  t.child_frame_id = topics::kIntruderFrame;
  // The pose is unwrapped (distance travelled); the frame sits on the
  // intruder as drawn in the periodic bed.
  t.transform.translation.x = p.pose.position.x - Lx * std::floor(p.pose.position.x / Lx + 0.5);
  t.transform.translation.y = p.pose.position.y;
  t.transform.rotation = p.pose.orientation;  // the intruder frame turns with the intruder
  return t;
}

// Sim thread: copies what is drawn ('assign' into the kept vectors: no
// allocation after the first snapshot).
void Visualiser::snapshot(const Engine& e, bool have_contacts) {
  const State& s = e.state();
  MarkerSnapshot* snap = &snap_;
  snap->time = e.time();
  snap->Lx = s.Lx;
  snap->Ly = s.Ly;
  const int n = s.size();
  // assign() into the kept vectors: no allocation after the first snapshot
  snap->x.assign(s.x.begin(), s.x.end());
  snap->y.assign(s.y.begin(), s.y.end());
  snap->vx.assign(s.vx.begin(), s.vx.end());
  snap->vy.assign(s.vy.begin(), s.vy.end());
  snap->radius.assign(s.radius.begin(), s.radius.end());
  snap->species.assign(s.species.begin(), s.species.end());
  snap->by_pressure = have_contacts;
  if (have_contacts) {
    // Contact pressure of a grain: sum of its contact force magnitudes per
    // unit perimeter [kn].
    snap->pressure.assign(n, 0.0f);
    for (const ContactRecord& c : e.contacts()) {
      const float f = static_cast<float>(std::hypot(c.fx, c.fy));
      if (c.i >= 0 && c.i < n) snap->pressure[c.i] += f;
      if (c.j >= 0 && c.j < n) snap->pressure[c.j] += f;
    }
    for (int i = 0; i < n; ++i) {
      snap->pressure[i] /= static_cast<float>(2.0 * M_PI * std::max(1e-9f, snap->radius[i]));
    }
  }
}

// Publish thread: fills the kept MarkerArray in place from the snapshot.
const visualization_msgs::MarkerArray& Visualiser::buildMarkers() {
  const MarkerSnapshot& snap = snap_;
  visualization_msgs::MarkerArray& arr = arr_;
  const double arrow_scale = 20.0;  // d per (d/t0)
  const ros::Time stamp = simTime(snap.time);
  const int n = static_cast<int>(snap.x.size());
  const size_t count = n > 0 ? 5 : 3;
  arr.markers.resize(count);
  auto base = [&](size_t slot, const char* ns, int type) -> visualization_msgs::Marker& {
    visualization_msgs::Marker& m = arr.markers[slot];
    m.header.stamp = stamp;
    m.header.frame_id = frame_;
    m.ns = ns;
    m.id = static_cast<int>(slot);
    m.type = type;
    m.action = visualization_msgs::Marker::ADD;
    m.pose = geometry_msgs::Pose();
    m.pose.orientation.w = 1.0;
    m.scale = geometry_msgs::Vector3();
    m.color = std_msgs::ColorRGBA();
    m.points.clear();
    m.colors.clear();
    return m;
  };
  // colour scale over the grains of this snapshot
  val_.assign(n, 0.0f);
  float vmax = 0;
  for (int i = 0; i < n; ++i) {
    if (snap.species[i] > kLarge) continue;
    val_[i] = snap.by_pressure ? snap.pressure[i] : std::hypot(snap.vx[i], snap.vy[i]);
    vmax = std::max(vmax, val_[i]);
  }
  if (vmax <= 0) vmax = 1;
  visualization_msgs::Marker* cls[2] = {&base(0, "grains_small", visualization_msgs::Marker::SPHERE_LIST),
                                        &base(1, "grains_large", visualization_msgs::Marker::SPHERE_LIST)};
  visualization_msgs::Marker& walls = base(2, "walls", visualization_msgs::Marker::SPHERE_LIST);
  walls.color = rgba(0.45, 0.45, 0.5);
  for (int i = 0; i < n; ++i) {
    const uint8_t sp = snap.species[i];
    const double d = 2.0 * snap.radius[i];
    if (sp <= kLarge) {
      auto& m = *cls[sp];
      m.scale.x = m.scale.y = d;
      m.scale.z = 0.3 * d;
      m.points.push_back(point(snap.x[i], snap.y[i]));
      m.colors.push_back(sequential(val_[i] / vmax));
    } else if (sp == kWall) {
      walls.scale.x = walls.scale.y = d;
      walls.scale.z = 0.3 * d;
      walls.points.push_back(point(snap.x[i], snap.y[i]));
    }
  }
  for (auto* m : cls) {
    if (m->points.empty()) m->action = visualization_msgs::Marker::DELETE;
  }
  if (n > 0) {
    visualization_msgs::Marker& in = base(3, "intruder", visualization_msgs::Marker::CYLINDER);
    in.pose.position = point(snap.x[0], snap.y[0], kHeatZ + 0.5);  // above the see-through heat map
    in.scale.x = in.scale.y = 2.0 * snap.radius[0];
    in.scale.z = 0.4;
    in.color = rgba(0.95, 0.55, 0.1);
    visualization_msgs::Marker& v = base(4, "intruder_velocity", visualization_msgs::Marker::ARROW);
    v.points.push_back(point(snap.x[0], snap.y[0], kHeatZ + 1.0));
    v.points.push_back(
        point(snap.x[0] + arrow_scale * snap.vx[0], snap.y[0] + arrow_scale * snap.vy[0], kHeatZ + 1.0));
    v.scale.x = 0.3;  // shaft diameter
    v.scale.y = 0.6;  // head diameter
    v.scale.z = 0.8;  // head length
    v.color = rgba(0.9, 0.1, 0.9);
  }
  return arr;
}

}  // namespace granular_drag
