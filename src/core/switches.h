// Two run-time switches to one of four template instantiations (internal
// to the core: the force phase, forces.cpp, and the team step,
// step_team.cpp, dispatch friction x ledger with it).
#pragma once

#include <type_traits>

namespace granular_drag {

// Calls f(std::integral_constant<bool, a>, std::integral_constant<bool, b>).
template <typename F>
inline void withSwitches(bool a, bool b, F&& f) {
  using T = std::true_type;
  using N = std::false_type;
  if (a && b)
    f(T{}, T{});
  else if (a)
    f(T{}, N{});
  else if (b)
    f(N{}, T{});
  else
    f(N{}, N{});
}

}  // namespace granular_drag
