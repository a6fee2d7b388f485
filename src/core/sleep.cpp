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
// force, which stands (through list rebuilds too: forces.cpp carries the
// pair buffers with the list) until one of its grains wakes.
//
// sleep.start_asleep (default on): a packed bed is at rest, so each grain
// starts as if calm for sleep.time already, and the calm ones sleep after
// the first step instead of after sleep.time (Box2D's bodyDef.isAwake).  At
// N = 2e5 the all-awake first 10 t0 were half of a 200 t0 sleeping run.
//
// The active set.  With most of the bed asleep, the step must not visit
// every grain.  Two ascending (so deterministic, cell-ordered) index lists:
//   awake_   the awake grains: kicks, drift, the rebuild test, sleepPass;
//   active_  every particle awake or with an awake list neighbour
//            (awake_nbrs_ > 0): the rows and the gather of the force phase,
//            and the sleepers wakePass tests -- a sleeper with no awake
//            neighbour keeps its stored force, which cannot change.
// Each carries its offsets per fixed block (kBlock), so the parallel loops
// and the ledger's per-block partial sums are those of the full loops over
// every grain (a skipped grain added nothing there): results are bitwise
// those of visiting everything, for every thread count.  setAsleep records
// the indices whose flag or count it changes; the lists are patched from
// them (O(list + touched)) when next used, and rescanned (O(N)) only after
// initSleep or a list rebuild (awake_nbrs_ recounted).
#include <algorithm>
#include <iterator>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/pairs.h"

namespace granular_drag {

namespace {

// Patches the ascending `list` at the indices in `touched`: an index not
// touched keeps its place (its flags did not change), a touched one is in
// the new list iff keep(i).  `scratch` becomes the old list's storage.
template <typename Keep>
void patchList(std::vector<int32_t>& list, std::vector<int32_t>& touched, std::vector<int32_t>& scratch,
               Keep keep) {
  std::sort(touched.begin(), touched.end());
  touched.erase(std::unique(touched.begin(), touched.end()), touched.end());
  scratch.clear();
  size_t a = 0, b = 0;
  const size_t na = list.size(), nt = touched.size();
  while (b < nt) {
    const int32_t c = touched[b++];
    while (a < na && list[a] < c) scratch.push_back(list[a++]);
    if (a < na && list[a] == c) ++a;
    if (keep(c)) scratch.push_back(c);
  }
  while (a < na) scratch.push_back(list[a++]);
  list.swap(scratch);
  touched.clear();
}

// blk[b] = the first position in `list` whose index is in block b or
// later, blocks of `block` indices from `first`; blk[nb] = list.size().
void blockOffsets(const std::vector<int32_t>& list, int first, int block, int nb, std::vector<int32_t>& blk) {
  blk.resize(nb + 1);
  size_t pos = 0;
  for (int b = 0; b <= nb; ++b) {
    const int64_t lo = first + static_cast<int64_t>(b) * block;
    while (pos < list.size() && list[pos] < lo) ++pos;
    blk[b] = static_cast<int32_t>(pos);
  }
}

}  // namespace

void Engine::initSleep() {
  if (!sleep_on_) return;
  const int n = s_.size();
  asleep_.assign(n, 0);
  for (int i = s_.mobileEnd(); i < n; ++i) asleep_[i] = 1;  // walls never move
  // sleep.start_asleep (header note): a grain the packing left under a
  // force above mu_b m g is not calm and stays awake
  calm_time_.assign(n, scene_.sleep.start_asleep ? scene_.sleep.time : 0.0);
  pairs_for_rebuild_ = -1;  // recount awake neighbours
  awake_full_ = active_full_ = true;
  touched_awake_.clear();
  touched_active_.clear();
}

const std::vector<int32_t>& Engine::awakeGrains() {
  const int n1 = s_.mobileEnd();
  if (awake_full_) {
    awake_.clear();
    awake_.reserve(n1);
    for (int i = 1; i < n1; ++i)
      if (!asleep_[i]) awake_.push_back(i);
    awake_full_ = false;
    touched_awake_.clear();
  } else if (!touched_awake_.empty()) {
    patchList(awake_, touched_awake_, list_scratch_, [&](int i) { return asleep_[i] == 0; });
  } else {
    return awake_;
  }
  blockOffsets(awake_, 1, kBlock, (n1 - 1 + kBlock - 1) / kBlock, awake_blk_);  // kickGrains' blocks
  return awake_;
}

void Engine::refreshActive() {
  const int n = s_.size();
  auto keep = [&](int i) { return asleep_[i] == 0 || awake_nbrs_[i] > 0; };
  if (active_full_) {
    active_.clear();
    active_.reserve(n);
    for (int i = 0; i < n; ++i)
      if (keep(i)) active_.push_back(i);
    active_full_ = false;
    touched_active_.clear();
  } else if (!touched_active_.empty()) {
    patchList(active_, touched_active_, list_scratch_, keep);
  } else {
    return;
  }
  blockOffsets(active_, 0, kBlock, (n + kBlock - 1) / kBlock, active_blk_);  // the force kernel's blocks
}

// After a rebuild that carried the pair forces (forces.cpp): a pair new to
// the list whose two ends sleep has no stored force, so both ends join the
// active set for this one force phase (and wakePass tests them); the next
// refresh rescans.
void Engine::activateNewFrozenPairs() {
  const int n = s_.size();
  const int32_t* nbr = nl_.nbr.data();
  touched_active_.clear();
  for (const uint64_t ik : nl_.newPairs()) {
    const int i = static_cast<int>(ik >> 32), j = nbr[ik & 0xffffffffu];
    if (asleep_[i] && asleep_[j]) {
      touched_active_.push_back(i);
      touched_active_.push_back(j);
    }
  }
  if (touched_active_.empty()) return;
  std::sort(touched_active_.begin(), touched_active_.end());
  touched_active_.erase(std::unique(touched_active_.begin(), touched_active_.end()), touched_active_.end());
  list_scratch_.clear();
  std::set_union(active_.begin(), active_.end(), touched_active_.begin(), touched_active_.end(),
                 std::back_inserter(list_scratch_));
  active_.swap(list_scratch_);
  touched_active_.clear();
  active_full_ = true;  // the extra ends stay only for this step
  blockOffsets(active_, 0, kBlock, (n + kBlock - 1) / kBlock, active_blk_);
}

int Engine::sleepingCount() const {
  int c = 0;
  for (int i = 1; i < s_.mobileEnd() && i < static_cast<int>(asleep_.size()); ++i) c += asleep_[i];
  return c;
}

// Keeps awake_nbrs_ (awake list neighbours of each particle) current: i's
// row partners, and the owners of the rows i appears in (reverse index);
// records what it touched for the active set's patch.
void Engine::setAsleep(int i, bool on) {
  if ((asleep_[i] != 0) == on) return;
  asleep_[i] = on ? 1 : 0;
  const int d = on ? -1 : 1;
  // a patch longer than a rescan is not worth keeping
  if (!active_full_ && touched_active_.size() > asleep_.size()) {
    active_full_ = true;
    touched_active_.clear();
  }
  if (!awake_full_) touched_awake_.push_back(i);
  const bool track = !active_full_;
  if (track) touched_active_.push_back(i);
  forEachPairInRow(PairView(s_, nl_), i, [&](const ListPair& p) {
    awake_nbrs_[p.j] += d;
    if (track) touched_active_.push_back(p.j);
  });
  for (int r = rstart_[i]; r < rstart_[i + 1]; ++r) {
    const int k = rpair_[r];
    const int owner =
        static_cast<int>(std::upper_bound(nl_.start.begin(), nl_.start.end(), k) - nl_.start.begin()) - 1;
    awake_nbrs_[owner] += d;
    if (track) touched_active_.push_back(owner);
  }
  if (!on) calm_time_[i] = 0.0;
}

// After the forces: a sleeper whose force or torque exceeds what the bottom
// can hold wakes; so does one pushed by an external force.  Only the
// sleepers whose force the force phase changed are tested: the active ones,
// or all after a phase that evaluated every row (a list rebuild).  The
// others' force is the one already tested when last evaluated.
void Engine::wakePass() {
  const State& s = s_;
  const int n1 = s.mobileEnd();
  auto pushedOff = [&](int i) {
    const double fs = bottomFrictionLimit(i), a = s.radius[i];
    return s.fx[i] * s.fx[i] + s.fy[i] * s.fy[i] > fs * fs || s.tq[i] * s.tq[i] > a * a * fs * fs;
  };
  auto wakes = [&](int i) { return i > 0 && i < n1 && asleep_[i] && pushedOff(i); };
  const bool all = forces_fresh_;
  const int m = all ? n1 : static_cast<int>(active_.size());
  const int32_t* act = active_.data();
  int wake = 0;
  if (nt_run_ > 1) {  // (one thread: no OpenMP region at all, integrate.cpp's kick says why)
#pragma omp parallel for num_threads(nt_run_) schedule(static) reduction(+ : wake)
    for (int r = 0; r < m; ++r) wake += wakes(all ? r : act[r]);
  } else {
    for (int r = 0; r < m; ++r) wake += wakes(all ? r : act[r]);
  }
  if (wake > 0) {
    for (int r = 0; r < m; ++r) {
      const int i = all ? r : act[r];
      if (wakes(i)) setAsleep(i, false);
    }
  }
  for (const External& ex : external_)
    if (ex.i > 0 && ex.i < n1) setAsleep(ex.i, false);
}

// After the second kick: count how long each awake grain has been calm, and
// freeze those calm for sleep.time (not those an external force pushes).
void Engine::sleepPass() {
  State& s = s_;
  const std::vector<int32_t>& aw = awakeGrains();
  const int m = static_cast<int>(aw.size());
  const double vs2 = scene_.sleep.velocity * scene_.sleep.velocity;
  const double T = scene_.sleep.time, dt = dt_;
  // 1 where grain aw[r] has been calm for sleep.time
  auto falls = [&](int r) {
    const int i = aw[r];
    const double fs = bottomFrictionLimit(i), a = s.radius[i];
    const bool calm = s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] < vs2 && a * a * s.w[i] * s.w[i] < vs2 &&
                      s.fx[i] * s.fx[i] + s.fy[i] * s.fy[i] < fs * fs && s.tq[i] * s.tq[i] < a * a * fs * fs;
    calm_time_[i] = calm ? calm_time_[i] + dt : 0.0;
    return calm_time_[i] >= T ? 1 : 0;
  };
  int fall = 0;
  if (nt_run_ > 1) {
#pragma omp parallel for num_threads(nt_run_) schedule(static) reduction(+ : fall)
    for (int r = 0; r < m; ++r) fall += falls(r);
  } else {
    for (int r = 0; r < m; ++r) fall += falls(r);
  }
  if (fall == 0) return;
  double ke = 0;
  for (int r = 0; r < m; ++r) {  // aw is not changed by setAsleep (it is patched when next used)
    const int i = aw[r];
    if (calm_time_[i] < T) continue;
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
