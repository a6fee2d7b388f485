// Sleeping grains (scene.sleep, default off; docs/PERFORMANCE.md measures
// what it saves and what it costs in accuracy).
//
// Box2D puts whole islands (connected contact graphs) to sleep.  Here the
// bed is one island (every grain touches its neighbours), so sleeping is per
// grain, with the wake rule taken from the bottom friction itself: in this
// engine a grain at rest whose in-plane force stays at or below mu_b m g
// stays exactly at rest (bottom.h), so freezing it changes nothing in its
// translation.  A grain falls asleep after its speed and a|w| stayed below
// sleep.velocity and its force |F| and torque |tau|/a below mu_b m g for
// sleep.time; then v = w = 0 (that kinetic energy is booked to
// ledger.dissipated_sleep), it is not integrated, and its pairs with other
// sleepers are not evaluated (forces.cpp, "The buffered kernel").  It
// wakes, on the same step, as soon as its force (which is always complete:
// awake pairs are evaluated, frozen pairs stored) exceeds mu_b m g or its
// torque exceeds a mu_b m g.  What sleeping leaves out is the slow spin of
// resting grains under torques below a mu_b m g, the sub-threshold velocity
// zeroed on falling asleep, and the dashpot part of a frozen pair's stored
// force.
#include <algorithm>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/pairs.h"

namespace granular_drag {

void Engine::initSleep() {
  if (!sleep_on_) return;
  const int n = s_.size();
  asleep_.assign(n, 0);
  for (int i = s_.mobileEnd(); i < n; ++i) asleep_[i] = 1;  // walls never move
  calm_time_.assign(n, 0.0);
  pairs_for_rebuild_ = -1;  // recount awake neighbours
}

int Engine::sleepingCount() const {
  int c = 0;
  for (int i = 1; i < s_.mobileEnd() && i < static_cast<int>(asleep_.size()); ++i) c += asleep_[i];
  return c;
}

// Keeps awake_nbrs_ (awake list neighbours of each particle) current: i's
// row partners, and the owners of the rows i appears in (reverse index).
void Engine::setAsleep(int i, bool on) {
  if ((asleep_[i] != 0) == on) return;
  asleep_[i] = on ? 1 : 0;
  const int d = on ? -1 : 1;
  forEachPairInRow(PairView(s_, nl_), i, [&](const ListPair& p) { awake_nbrs_[p.j] += d; });
  for (int r = rstart_[i]; r < rstart_[i + 1]; ++r) {
    const int k = rpair_[r];
    const int owner =
        static_cast<int>(std::upper_bound(nl_.start.begin(), nl_.start.end(), k) - nl_.start.begin()) - 1;
    awake_nbrs_[owner] += d;
  }
  if (!on) calm_time_[i] = 0.0;
}

// After the forces: a sleeper whose force or torque exceeds what the bottom
// can hold wakes; so does one pushed by an external force.
void Engine::wakePass() {
  const State& s = s_;
  const int n1 = s.mobileEnd();
  auto pushedOff = [&](int i) {
    const double fs = bottomFrictionLimit(i), a = s.radius[i];
    return s.fx[i] * s.fx[i] + s.fy[i] * s.fy[i] > fs * fs || s.tq[i] * s.tq[i] > a * a * fs * fs;
  };
  int wake = 0;
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static) reduction(+ : wake)
  for (int i = 1; i < n1; ++i) {
    if (asleep_[i] && pushedOff(i)) ++wake;
  }
  if (wake > 0) {
    for (int i = 1; i < n1; ++i)
      if (asleep_[i] && pushedOff(i)) setAsleep(i, false);
  }
  for (const External& ex : external_)
    if (ex.i > 0 && ex.i < n1) setAsleep(ex.i, false);
}

// After the second kick: count how long each awake grain has been calm, and
// freeze those calm for sleep.time (not those an external force pushes).
void Engine::sleepPass() {
  State& s = s_;
  const int n1 = s.mobileEnd();
  const double vs2 = scene_.sleep.velocity * scene_.sleep.velocity;
  const double T = scene_.sleep.time, dt = dt_;
  int fall = 0;
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static) reduction(+ : fall)
  for (int i = 1; i < n1; ++i) {
    if (asleep_[i]) continue;
    const double fs = bottomFrictionLimit(i), a = s.radius[i];
    const bool calm = s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] < vs2 && a * a * s.w[i] * s.w[i] < vs2 &&
                      s.fx[i] * s.fx[i] + s.fy[i] * s.fy[i] < fs * fs && s.tq[i] * s.tq[i] < a * a * fs * fs;
    calm_time_[i] = calm ? calm_time_[i] + dt : 0.0;
    if (calm_time_[i] >= T) ++fall;
  }
  if (fall == 0) return;
  double ke = 0;
  for (int i = 1; i < n1; ++i) {
    if (asleep_[i] || calm_time_[i] < T) continue;
    bool pushed = false;
    for (const External& ex : external_) pushed |= ex.i == i;
    if (pushed) continue;
    ke +=
        0.5 * s.mass[i] * (s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]) + 0.5 * s.w[i] * s.w[i] / s.inv_inertia[i];
    s.vx[i] = s.vy[i] = s.w[i] = 0.0;
    s.vpx[i] = s.vpy[i] = s.wp[i] = 0.0;
    calm_time_[i] = 0.0;
    setAsleep(i, true);
  }
  if (ledger_on_) ledger_.dissipated_sleep += ke;
}

}  // namespace granular_drag
