// Bag recording for the headless tool: writes every result the scheduler
// hands out (core/scheduler.h) into a rosbag, stamped in sim time, with the same topics and
// types the node publishes.  close() (also from the destructor) writes the
// index, so a run stopped by Ctrl-C leaves a bag `rosbag info` reads as is.
//
// Full disk: before each write the recorder checks the room left for the bag
// (free space of its file system, and RLIMIT_FSIZE).  When less than the
// headroom for one chunk and the index is left, it stops: the bag is closed
// (indexed, readable as is) and write() throws std::runtime_error saying so.
// A write that fails anyway (the disk filled between two checks) is reported
// the same way, with the bag closed if the index still fits.
#pragma once

#include <rosbag/bag.h>

#include <cstdint>
#include <memory>
#include <string>

#include "granular_drag/core/scheduler.h"

namespace granular_drag {

class BagRecorder {
 public:
  // Opens `path` for writing (throws std::runtime_error naming the path).
  BagRecorder(const std::string& path, const std::string& scene_yaml, bool compress = false);
  ~BagRecorder();
  // Both throw std::runtime_error (disk full: see above).
  void intruder(const IntruderSample& s);
  void stress(const StressWindow& w);
  void close();
  size_t messages() const { return messages_; }
  // Bytes the recorder keeps free for closing the bag (index, last chunk).
  uint64_t headroom() const;


 private:
  template <class M>
  void write(const char* topic, const ros::Time& stamp, const M& m);
  void checkRoom();
  [[noreturn]] void failWrite(const std::string& why);
  // unique_ptr: after a close that failed (no room for the index) the Bag is
  // released, not destroyed, because its destructor would retry and throw.
  std::unique_ptr<rosbag::Bag> bag_;
  std::string path_;
  bool open_ = false;
  size_t messages_ = 0;
};

}  // namespace granular_drag
