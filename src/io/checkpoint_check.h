// What a checkpoint's values must be to be a state (internal to
// src/io/checkpoint.cpp): a checksum only says the file is the one written,
// not that what was written (or re-summed by an editor) is a state
// (issue 13).  Check names the first value that is not; validateState
// checks the particle arrays against their scene.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "granular_drag/core/scene.h"
#include "granular_drag/core/state.h"
#include "granular_drag/io/checkpoint.h"

namespace granular_drag {

// The values of a checkpoint whose checksum matched, checked for what the
// engine needs (issue 13): a checksum only says the file is the one written,
// not that what was written (or re-summed by an editor) is a state.
class Check {
 public:
  explicit Check(const std::string& path) : path_(path) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw CheckpointError("checkpoint '" + path_ + "' is not a valid state: " + what);
  }
  void finite(double v, const char* name) const {
    if (!std::isfinite(v)) fail(std::string(name) + " = " + num(v) + " is not finite");
  }
  void finite(const std::vector<double>& v, const char* name) const {
    for (size_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i]))
        fail(std::string(name) + "[" + std::to_string(i) + "] = " + num(v[i]) + " is not finite");
  }
  void range(double v, double lo, double hi, const char* name) const {
    if (!(v >= lo && v <= hi))
      fail(std::string(name) + " = " + num(v) + " is out of range [" + num(lo) + ", " + num(hi) + "]");
  }
  static std::string num(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
  }

 private:
  std::string path_;
};

// The state against its (validated, derived) scene: box, counts, the
// per-particle constants of each species, the walls where the scene puts
// them, every particle inside the box, every dynamic value finite.
void validateState(const Scene& sc, const State& s, const Check& c);

}  // namespace granular_drag
