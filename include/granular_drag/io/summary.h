// Run summaries (JSON) and steady-state statistics of a time series.
// No ROS include.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace granular_drag {

// Steady-state mean of a series sampled at times t, after a transient.
// transient < 0: detected by MSER-5 (White 1997: the truncation point that
// minimises the standard error of the remaining batch means, searched over
// the first half).  The standard error uses 20 batch means, so correlated
// samples are not counted as independent.
struct SteadyStats {
  double mean = 0, stderr_ = 0, transient = 0;
  size_t samples = 0;
};
SteadyStats steadyState(const std::vector<double>& t, const std::vector<double>& v, double transient);

// A flat JSON object of numbers, booleans and strings, in insertion order.
class JsonObject {
 public:
  void num(const std::string& k, double v);
  void boolean(const std::string& k, bool v);
  void str(const std::string& k, const std::string& v);
  void raw(const std::string& k, const std::string& json);  // nested JSON text
  std::string text() const;
  // Write to path.tmp then rename: a reader never sees half a file.
  void writeAtomically(const std::string& path) const;

 private:
  std::vector<std::pair<std::string, std::string>> items_;
};

std::string jsonEscape(const std::string& s);

}  // namespace granular_drag
