// Bag recording for the headless tool: writes every result the scheduler
// hands out (core/scheduler.h) into a rosbag (through ros/bag_writer.h, the
// file rosbag::Bag writes at a fraction of its cost), stamped in sim time,
// with the same topics and types the node publishes.  close() (also from the destructor) writes the
// index, so a run stopped by Ctrl-C leaves a bag `rosbag info` reads as is.
//
// Full disk: the recorder checks the room left for the bag (free space of
// its file system, and RLIMIT_FSIZE) before the first write and before any
// write that would take the bag kRoomCheckBytes past the size at the last
// check (a statvfs per message was ~1 % of a bag run's CPU: 6000 messages
// in the default 1000 t0 run).  When less than the headroom for one chunk,
// the index and one check interval is left, it stops: the bag is closed
// (indexed, readable as is) and write() throws std::runtime_error saying so.
// A write that fails anyway (the disk filled between two checks) is reported
// the same way, with the bag closed if the index still fits (the failed
// chunk's messages dropped: the bag holds whole chunks).
//
// SIGKILL (or a power cut): the bag is written as `PATH.active` and renamed
// to PATH only once closed and indexed (as `rosbag record` does), so a bag
// under its final name is always complete.  Chunks are small (kChunkBytes),
// each goes to the file whole, and one is closed at least every
// kChunkSeconds of wall time while messages come, so `rosbag reindex
// PATH.active` recovers all but the last few seconds of a killed run
// (README, "Recovering a killed run").
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "granular_drag/core/scheduler.h"
#include "granular_drag/ros/bag_writer.h"

namespace granular_drag {

class BagRecorder {
 public:
  static constexpr uint32_t kChunkBytes = 64u << 10;  // rosbag's default is 768 KiB
  static constexpr double kChunkSeconds = 2.0;
  static constexpr uint64_t kRoomCheckBytes = 64u << 10;  // bytes written between two room checks, at most

  // Opens `path` for writing (throws std::runtime_error naming the path).
  BagRecorder(const std::string& path, const std::string& scene_yaml, bool compress = false);
  ~BagRecorder();
  // Both throw std::runtime_error (disk full: see above).
  void intruder(const IntruderSample& s);
  void stress(const StressWindow& w);
  void close();
  size_t messages() const { return bag_->messages(); }
  const std::string& activePath() const { return active_; }
  // Bytes the recorder keeps free for closing the bag (index, last chunk).
  uint64_t headroom() const;

 private:
  template <class M>
  void write(const char* topic, const ros::Time& stamp, const M& m);
  void checkRoom(uint64_t next_bytes);
  [[noreturn]] void failWrite(const std::string& why);
  std::unique_ptr<BagWriter> bag_;
  std::string path_, active_;  // the final name, and PATH.active while recording
  bool open_ = false;
  std::chrono::steady_clock::time_point last_chunk_;
  uint64_t room_checked_at_ = 0;  // the bag's size at the last room check
};

}  // namespace granular_drag
