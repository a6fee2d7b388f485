#include "progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace granular_drag {

Progress::Progress(double total, std::string unit, bool quiet)
    : total_(total), unit_(std::move(unit)), quiet_(quiet), tty_(isatty(fileno(stderr)) != 0) {
  start_ = last_ = std::chrono::steady_clock::now();
}

namespace {
std::string hms(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  char b[32];
  int h = static_cast<int>(s / 3600), m = static_cast<int>(s / 60) % 60, sec = static_cast<int>(s) % 60;
  if (h > 0)
    std::snprintf(b, sizeof b, "%d:%02d:%02d", h, m, sec);
  else
    std::snprintf(b, sizeof b, "%02d:%02d", m, sec);
  return b;
}
}  // namespace

void Progress::update(double done, const std::string& extra) {
  if (quiet_) return;
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_).count();
  double f = total_ > 0 ? done / total_ : 1.0;
  if (tty_) {
    if (since < 0.2) return;
  } else if (since < 5.0 && f - last_fraction_ < 0.1) {
    return;
  }
  last_ = now;
  last_fraction_ = f;
  print(done, extra, false);
}

void Progress::finish(double done, const std::string& extra) {
  if (quiet_) return;
  print(done, extra, true);
}

void Progress::print(double done, const std::string& extra, bool final) {
  double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  double f = total_ > 0 ? std::min(1.0, done / total_) : 1.0;
  double rate = el > 0 ? done / el : 0;
  double eta = rate > 0 ? (total_ - done) / rate : NAN;
  if (tty_) {
    const int width = 30;
    int fill = static_cast<int>(f * width);
    std::string bar(fill, '#');
    bar += std::string(width - fill, '.');
    std::fprintf(stderr, "\r[%s] %5.1f%%  %.4g %s/s  ETA %s  %s\033[K", bar.c_str(), 100 * f, rate,
                 unit_.c_str(), hms(eta).c_str(), extra.c_str());
    if (final) std::fprintf(stderr, "\n");
  } else {
    std::fprintf(stderr, "progress %5.1f%%  %.4g %s/s  elapsed %s  ETA %s  %s\n", 100 * f, rate,
                 unit_.c_str(), hms(el).c_str(), hms(eta).c_str(), extra.c_str());
  }
  std::fflush(stderr);
}

}  // namespace granular_drag
