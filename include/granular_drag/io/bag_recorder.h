// Bag recording for the headless tool: an ObservationSink that writes every
// observation into a rosbag, stamped in sim time, with the same topics and
// types the node publishes.  close() (also from the destructor) writes the
// index, so a run stopped by Ctrl-C leaves a bag `rosbag info` reads as is.
#pragma once

#include <rosbag/bag.h>

#include <string>
#include <vector>

#include "granular_drag/io/observer.h"

namespace granular_drag {

class BagRecorder : public ObservationSink {
 public:
  // Opens `path` for writing (throws std::runtime_error naming the path).
  BagRecorder(const std::string& path, const std::string& scene_yaml, bool compress = false);
  ~BagRecorder() override;
  void intruder(const geometry_msgs::TwistStamped& v, const geometry_msgs::PoseStamped& p,
                const geometry_msgs::WrenchStamped& w) override;
  void stress(const StressGrid& g, const SurfaceStress& s) override;
  void close();
  size_t messages() const { return messages_; }

  // The intruder's v_x series, kept for the summary's steady-state speed.
  std::vector<double> t, vx;

 private:
  template <class M>
  void write(const char* topic, const ros::Time& stamp, const M& m);
  rosbag::Bag bag_;
  std::string path_;
  bool open_ = false;
  size_t messages_ = 0;
};

}  // namespace granular_drag
