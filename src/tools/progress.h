// Terminal progress: a bar with rate and ETA on a terminal; plain periodic
// lines (every 10% or 5 s) when stderr is not one (logs, CI).
#pragma once

#include <chrono>
#include <string>

namespace granular_drag {

class Progress {
 public:
  Progress(double total, std::string unit, bool quiet);
  void update(double done, const std::string& extra = "");
  void finish(double done, const std::string& extra = "");

 private:
  void print(double done, const std::string& extra, bool final);
  double total_;
  std::string unit_;
  bool quiet_, tty_;
  std::chrono::steady_clock::time_point start_, last_;
  double last_fraction_ = -1;
};

}  // namespace granular_drag
