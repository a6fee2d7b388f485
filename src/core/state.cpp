#include "granular_drag/core/state.h"

namespace granular_drag {

void State::resize(int n, const std::function<void()>& between) {
  for (auto* v :
       {&x, &y, &vx, &vy, &w, &fx, &fy, &tq, &vpx, &vpy, &wp, &radius, &inv_mass, &inv_inertia, &mass}) {
    v->assign(n, 0.0);
    if (between) between();
  }
  species.assign(n, kSmall);
}

}  // namespace granular_drag
