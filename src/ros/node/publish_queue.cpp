// The node's publish thread (see publish_queue.h).
#include "publish_queue.h"

namespace granular_drag {

namespace {
constexpr double kFlushPeriod = 0.002;  // wall s between hand-overs to the publish thread
}

void PublishQueue::start() {
  stop_ = false;
  thread_ = std::thread(&PublishQueue::loop, this);
}

void PublishQueue::stop() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void PublishQueue::setMarkerJob(std::function<void()> job) {
  std::lock_guard<std::mutex> lk(mu_);
  marker_job_ = std::move(job);
}

void PublishQueue::flush(double now, bool force) {
  if (!force && now - last_flush_wall_ < kFlushPeriod) return;
  last_flush_wall_ = now;
  bool wake = false;
  {
    std::lock_guard<std::mutex> lk(mu_);
    for (auto& job : batch_) {
      if (static_cast<int>(jobs_.size()) >= capacity_) {
        jobs_.pop_front();
        ++dropped_;
      }
      jobs_.push_back(std::move(job));
    }
    wake = !jobs_.empty() || static_cast<bool>(marker_job_);
  }
  batch_.clear();
  if (wake) cv_.notify_one();
}

void PublishQueue::loop() {
  std::deque<std::function<void()>> todo;
  std::function<void()> marker;
  std::unique_lock<std::mutex> lk(mu_);
  while (!stop_) {
    cv_.wait(lk, [this] { return stop_ || !jobs_.empty() || marker_job_; });
    while ((!jobs_.empty() || marker_job_) && !stop_) {
      // everything queued so far, FIFO first, then the marker slot
      todo.swap(jobs_);
      marker = std::move(marker_job_);
      marker_job_ = nullptr;
      lk.unlock();
      for (auto& job : todo) {
        if (stop_) break;
        job();
      }
      todo.clear();
      if (marker && !stop_) marker();
      marker = nullptr;
      lk.lock();
    }
  }
}

}  // namespace granular_drag
