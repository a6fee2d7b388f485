#include "granular_drag/ros/bag_recorder.h"

#include <sys/resource.h>
#include <sys/statvfs.h>

#include <cstdio>
#include <stdexcept>

#include "granular_drag/ros/ros_conversions.h"

namespace granular_drag {

namespace {
std::string dirOf(const std::string& path) {
  auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}
std::string mib(uint64_t b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f MiB", b / 1048576.0);
  return buf;
}
}  // namespace

BagRecorder::BagRecorder(const std::string& path, const std::string& scene_yaml, bool compress)
    : path_(path), active_(path + ".active") {
  bag_ = std::make_unique<BagWriter>(active_,
                                     compress ? BagWriter::Compression::kLz4 : BagWriter::Compression::kNone,
                                     kChunkBytes);  // throws BagWriteError, a runtime_error naming the file
  last_chunk_ = std::chrono::steady_clock::now();
  open_ = true;
  write(topics::kScene, simTime(0), toSceneMsg(scene_yaml));
}

BagRecorder::~BagRecorder() {
  try {
    close();
  } catch (...) {
  }
}

uint64_t BagRecorder::headroom() const {
  // one chunk (written when it closes) + the index: one 12-byte entry per
  // message, connection and chunk records; generous factors; + what may be
  // written before the next check
  return 2ull * bag_->chunkThreshold() + 32ull * bag_->messages() + (256u << 10) + kRoomCheckBytes;
}

// Throws (after closing the bag) when the room left is below the headroom;
// checks only when the next write takes the bag kRoomCheckBytes past the
// size at the last check.
void BagRecorder::checkRoom(uint64_t next_bytes) {
  const uint64_t size = bag_->size();
  if (bag_->messages() > 0 && size + next_bytes <= room_checked_at_ + kRoomCheckBytes)
    return;  // the first always checks
  room_checked_at_ = size;
  uint64_t room = UINT64_MAX;
  struct statvfs fs;
  if (statvfs(dirOf(path_).c_str(), &fs) == 0) room = static_cast<uint64_t>(fs.f_bavail) * fs.f_frsize;
  struct rlimit rl;
  if (getrlimit(RLIMIT_FSIZE, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
    const uint64_t lim = static_cast<uint64_t>(rl.rlim_cur);
    room = std::min(room, lim > size ? lim - size : 0);
  }
  if (room < headroom()) {
    close();
    const size_t n = bag_->messages();
    throw std::runtime_error(
        "bag '" + active_ + "': disk full (" + mib(room) + " left for it, " + mib(headroom()) +
        " needed to go on and still close it): recording stopped after " + std::to_string(n) +
        " messages; the bag is closed and readable as '" + path_ + "'");
  }
}

void BagRecorder::failWrite(const std::string& why) {
  const size_t n = bag_->messages();  // the failed chunk's messages are dropped
  std::string state;
  try {
    close();
    state =
        "the bag is closed and readable as '" + path_ + "' with the first " + std::to_string(n) + " messages";
  } catch (const std::exception& e) {
    state = std::string("closing it failed too (") + e.what() + "): run `rosbag reindex " + active_ + "`";
  }
  throw std::runtime_error("writing bag '" + active_ + "' failed (disk full?): " + why + "; " + state);
}

template <class M>
void BagRecorder::write(const char* topic, const ros::Time& stamp, const M& m) {
  if (!open_) return;
  checkRoom(ros::serialization::serializationLength(m));
  // A chunk is written when it passes the threshold, and closed after this
  // message when the last one closed kChunkSeconds ago.
  const auto now = std::chrono::steady_clock::now();
  try {
    bag_->write(topic, stamp, m);
    if (std::chrono::duration<double>(now - last_chunk_).count() >= kChunkSeconds) {
      bag_->closeChunk();
      last_chunk_ = now;
    }
  } catch (const BagWriteError& e) {
    failWrite(e.what());
  }
}

void BagRecorder::intruder(const IntruderSample& s) {
  const auto v = toTwist(s);
  write(topics::kVelocity, v.header.stamp, v);
  const auto p = toPose(s);
  write(topics::kPose, p.header.stamp, p);
  const auto w = toWrench(s);
  write(topics::kWrench, w.header.stamp, w);
}

void BagRecorder::stress(const StressWindow& w) {
  const StressGrid g = toStressGrid(w);
  write(topics::kStressGrid, g.header.stamp, g);
  const SurfaceStress s = toSurfaceStress(w);
  write(topics::kSurfaceStress, s.header.stamp, s);
}

void BagRecorder::close() {
  if (!open_) return;
  open_ = false;
  bag_->close();  // throws BagWriteError; the file then stays PATH.active, whole chunks, reindexable
  if (std::rename(active_.c_str(), path_.c_str()) != 0)
    throw std::runtime_error("bag closed as '" + active_ + "' but renaming it to '" + path_ + "' failed");
}

}  // namespace granular_drag
