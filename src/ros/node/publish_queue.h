// PublishQueue: the node's publish thread.  The sim thread never calls ROS:
// it collects publish jobs in a batch of its own (no lock) and hands them
// over in one go (flush): after at most 2 ms of wall time, before it sleeps
// to hold the real-time factor, and at the end of every stretch of steps or
// request.  One wake-up of the publish thread per batch instead of one per
// message: at real_time_factor 0 the default scene makes ~4000 /clock and
// intruder messages a wall second, and a wake-up (two context switches when
// the node shares a core) cost more than the message.  Stamps and order are
// unchanged; delivery is at most 2 ms later.
//
// The FIFO is bounded (the oldest job is dropped when full, counted).  The
// marker job has its own slot (never dropped, at most one pending: a slow
// rviz makes the sim skip snapshots, not queue them), run after the FIFO.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace granular_drag {

class PublishQueue {
 public:
  explicit PublishQueue(int capacity) : capacity_(capacity) {}
  ~PublishQueue() { stop(); }
  void start();
  void stop();  // joins; jobs not yet run are dropped
  // sim thread
  void push(std::function<void()> job) { batch_.push_back(std::move(job)); }
  void setMarkerJob(std::function<void()> job);  // sent with the next flush
  void flush(double wall_now, bool force);       // force, or 2 ms after the last flush
  uint64_t dropped() const { return dropped_; }

 private:
  void loop();
  const int capacity_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  std::function<void()> marker_job_;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<bool> stop_{false};
  std::vector<std::function<void()>> batch_;  // sim thread only
  double last_flush_wall_ = 0;                // sim thread only
  std::thread thread_;
};

}  // namespace granular_drag
