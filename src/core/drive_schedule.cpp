// drive.schedule: parsing and evaluation.  See drive_schedule.h.
#include "granular_drag/core/drive_schedule.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "granular_drag/core/scene.h"

namespace granular_drag {

int DriveSchedule::segmentAt(double t) const {
  // first knot with t_k > t, minus one
  auto it = std::upper_bound(knots.begin(), knots.end(), t,
                             [](double v, const ScheduleKnot& k) { return v < k.t; });
  return static_cast<int>(it - knots.begin()) - 1;
}

double DriveSchedule::forceAt(double t) const {
  if (knots.empty()) return initial;
  const int k = segmentAt(t);
  const int last = static_cast<int>(knots.size()) - 1;
  if (k >= last) return knots.back().force;
  if (!linear) return k < 0 ? initial : knots[k].force;
  const ScheduleKnot a = k < 0 ? ScheduleKnot{0.0, initial} : knots[k];
  const ScheduleKnot& b = knots[k + 1];
  if (b.t <= a.t) return b.force;  // t_1 = 0: no ramp from drag_force
  return a.force + (b.force - a.force) * (t - a.t) / (b.t - a.t);
}

namespace {

[[noreturn]] void bad(const std::string& text, const std::string& why) {
  throw SceneError("drive.schedule = '" + text + "' is not valid: " + why +
                   " (expected \"t1:F1, t2:F2, ...\" with times in t0, increasing, and forces in kn d)");
}

double number(const std::string& text, const std::string& tok, const char* what) {
  const char* b = tok.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(b, &end);
  while (end && *end == ' ') ++end;
  if (tok.empty() || end == b || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    bad(text, std::string(what) + " '" + tok + "' is not a finite number");
  return v;
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r\n");  // a YAML block scalar ends in a newline
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

}  // namespace

DriveSchedule parseDriveSchedule(const std::string& text, bool linear, double initial) {
  DriveSchedule s;
  s.linear = linear;
  s.initial = initial;
  if (trim(text).empty()) return s;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t comma = text.find(',', pos);
    if (comma == std::string::npos) comma = text.size();
    const std::string item = trim(text.substr(pos, comma - pos));
    pos = comma + 1;
    if (item.empty()) bad(text, "an empty entry");
    const size_t colon = item.find(':');
    if (colon == std::string::npos) bad(text, "the entry '" + item + "' has no ':'");
    ScheduleKnot k;
    k.t = number(text, trim(item.substr(0, colon)), "the time");
    k.force = number(text, trim(item.substr(colon + 1)), "the force");
    if (k.t < 0) bad(text, "a negative time");
    if (!s.knots.empty() && !(k.t > s.knots.back().t)) bad(text, "the times do not increase");
    if (static_cast<int>(s.knots.size()) >= kMaxScheduleKnots)
      bad(text, "more than " + std::to_string(kMaxScheduleKnots) + " knots");
    s.knots.push_back(k);
    if (comma == text.size()) break;
  }
  return s;
}

}  // namespace granular_drag
