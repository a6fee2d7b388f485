// The clock of the step's phase profile (StepProfile, engine.h): internal
// to the core, shared by the ordinary step loop (engine.cpp) and the team
// step (step_team.cpp).
#pragma once

#include <chrono>

namespace granular_drag {

using StepClock = std::chrono::steady_clock;

inline double seconds(StepClock::time_point a, StepClock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace granular_drag
