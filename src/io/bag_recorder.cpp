#include "granular_drag/io/bag_recorder.h"

#include <rosbag/exceptions.h>

#include <stdexcept>

namespace granular_drag {

BagRecorder::BagRecorder(const std::string& path, const std::string& scene_yaml, bool compress)
    : path_(path) {
  try {
    bag_.open(path, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error("cannot open bag '" + path + "' for writing: " + e.what());
  }
  if (compress) bag_.setCompression(rosbag::compression::LZ4);
  open_ = true;
  write(topics::kScene, simTime(0), toSceneMsg(scene_yaml));
}

BagRecorder::~BagRecorder() {
  try {
    close();
  } catch (...) {
  }
}

template <class M>
void BagRecorder::write(const char* topic, const ros::Time& stamp, const M& m) {
  if (!open_) return;
  try {
    bag_.write(topic, stamp, m);
  } catch (const rosbag::BagException& e) {
    // e.g. the disk is full: close what was written so it stays readable
    close();
    throw std::runtime_error("writing bag '" + path_ + "' failed: " + e.what());
  }
  ++messages_;
}

void BagRecorder::intruder(const geometry_msgs::TwistStamped& v, const geometry_msgs::PoseStamped& p,
                           const geometry_msgs::WrenchStamped& w) {
  write(topics::kVelocity, v.header.stamp, v);
  write(topics::kPose, p.header.stamp, p);
  write(topics::kWrench, w.header.stamp, w);
  t.push_back(v.header.stamp.toSec());
  vx.push_back(v.twist.linear.x);
}

void BagRecorder::stress(const StressGrid& g, const SurfaceStress& s) {
  write(topics::kStressGrid, g.header.stamp, g);
  write(topics::kSurfaceStress, s.header.stamp, s);
}

void BagRecorder::close() {
  if (!open_) return;
  open_ = false;
  bag_.close();
}

}  // namespace granular_drag
