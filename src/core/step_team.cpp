// Engine::step on a team of threads (compute.threads > 1, no sleeping: the
// slab kernel): the same phases as engine.cpp's step loop, in one parallel
// region for all the steps of a call, apart by a spinning barrier
// (team.h says why: libgomp's fork, join and barriers wait in the kernel,
// tens of microseconds each in this VM, against a 0.2 ms step at N = 2e4).
//
// A step, per thread (tid 0, the master, also does the serial parts):
//   1. kick + drift of its share of the grain blocks, then the rebuild test
//      of the same grains (in cache); the master first kicks and drifts the
//      intruder, and tests it too                                 | barrier
//   2. master: the kick's ledger sum and finiteness check, the drive's
//      work, the rebuild decision, the force schedule             | barrier
//      (a rebuild: every thread leaves the region, the master rebuilds the
//      list with its own parallel build and the team resumes at 3)
//   3. the slab kernel's boundary rows, in chunks of 4 dealt round-robin
//                                                                | barrier
//   4. slab tid's rows                                            | barrier
//   5. master: finishForces and the ledger's partials (a recording step
//      instead runs the serial recording kernel on the master)    | barrier
//   6. second half kick of its share; the master the intruder's first
//                                                                | barrier
//   7. master: the kick's ledger sum and check, time and step count, the
//      energy check                                               | barrier
// Every write of a phase is read after a barrier, every sum is the one of
// the other paths in the same order: the state and the ledger are bitwise
// those of the serial step (Threads.* tests).  A HealthError thrown in a
// master part is kept and rethrown after the region.
#include <algorithm>
#include <exception>

#include "granular_drag/core/engine.h"
#include "step_clock.h"
#include "switches.h"
#include "team.h"

namespace granular_drag {

void Engine::stepTeam(int n, bool record_last) {
  withSwitches(friction_on_, ledger_on_, [&](auto friction, auto ledger) {
    stepTeamAs<decltype(friction)::value, decltype(ledger)::value>(n, record_last);
  });
}

template <bool Friction, bool Ledger>
void Engine::stepTeamAs(int n, bool record_last) {
  const int T = nt_;
  int k = 0;            // steps done (the master's; read by all after a barrier)
  bool resume = false;  // the next region starts a step at its force phase
  StepClock::time_point t0{}, t1{}, t2{};
  while (k < n) {
    const int nbrow = slabsPrepare();
    const int nb = kickBlocks();
    team_flag_.resize(2 * static_cast<size_t>(T));  // per thread: finiteness, moved beyond the skin
    team_ov_.resize(T);                             // and its rows' largest overlap
    int* const flag = team_flag_.data();
    double* const ov = team_ov_.data();
    bool rebuild = false, stop = false, short_team = false;
    std::exception_ptr err;
    team::SpinBarrier bar(T);
#pragma omp parallel num_threads(T)
    {
      const int tid = team::threadId();
      if (team::teamSize() != T) {
        // fewer threads than asked (an exhausted thread limit): the
        // ordinary step instead, with the same bits
#pragma omp single
        short_team = true;
      } else {
        int b0, b1;
        team::share(nb, T, tid, b0, b1);
        const int n1 = s_.mobileEnd();
        const int g0 = tid == 0 ? 0 : std::min(n1, 1 + b0 * kBlock), g1 = std::min(n1, 1 + b1 * kBlock);
        auto master = [&](auto&& f) {  // a serial part, its exception kept
          if (tid != 0 || stop) return;
          try {
            f();
          } catch (...) {
            err = std::current_exception();
            stop = true;
          }
        };
        bool at_forces = resume;
        while (k < n) {
          if (!at_forces) {
            // 1. kick and drift, and the rebuild test of the same grains
            // (the master: the intruder first, and it is tested too)
            master([&] {
              t0 = StepClock::now();
              kickDriftIntruder();
            });
            flag[2 * tid] = kickGrainRange(true, b0, b1);
            flag[2 * tid + 1] = nl_.movedBeyondSkin(s_, g0, g1);
            bar.wait();
            // 2. the kick's sums and check, the drive's work, the rebuild
            // decision and the force schedule
            master([&] {
              int bad = 0;
              for (int t = 0; t < T; ++t) bad |= flag[2 * t];
              kickGrainsEnd(nb, bad);
              driveWork();
              t1 = StepClock::now();
              for (int t = 0; t < T; ++t) rebuild = rebuild || flag[2 * t + 1] != 0;
              profile_.kick_drift += seconds(t0, t1);
              if (!rebuild) {
                scheduleForce();
                t2 = StepClock::now();
                profile_.neighbors += seconds(t1, t2);
              }
            });
            bar.wait();
            if (stop || rebuild) break;
          }
          at_forces = false;
          const bool record = record_last && k == n - 1;
          // 3-5. the forces
          if (record) {
            master([&] { computeForces(true); });  // the serial recording kernel: the same bits
          } else {
            double m = 0;
            for (int r0 = 4 * tid; r0 < nbrow; r0 += 4 * T)
              for (int r = r0; r < std::min(nbrow, r0 + 4); ++r)
                m = std::max(m, slabBoundaryRow<Friction, Ledger>(r));
            bar.wait();
            ov[tid] = std::max(m, slabRows<Friction, Ledger>(tid));
            bar.wait();
            master([&] {
              double max_ov = 0;
              for (int t = 0; t < T; ++t) max_ov = std::max(max_ov, ov[t]);
              slabsFinish<Ledger>(max_ov);
            });
          }
          bar.wait();
          if (stop) break;
          // 6. the second half kick
          StepClock::time_point t3{};
          master([&] {
            t3 = StepClock::now();
            profile_.forces += seconds(t2, t3);
            secondKickIntruder();
          });
          flag[2 * tid] = kickGrainRange(false, b0, b1);
          bar.wait();
          // 7. the step's end
          master([&] {
            int bad = 0;
            for (int t = 0; t < T; ++t) bad |= flag[2 * t];
            kickGrainsEnd(nb, bad);
            profile_.kick += seconds(t3, StepClock::now());
            ++k;
            endStep();
          });
          bar.wait();
          if (stop) break;
        }
      }
    }
    if (err) std::rethrow_exception(err);
    if (short_team) {
      // the ordinary loop for the rest (resuming mid-step where needed)
      if (resume) {
        stepFromForces(record_last && k == n - 1);
        ++k;
      }
      for (; k < n; ++k) stepOne(record_last && k == n - 1);
      return;
    }
    if (rebuild) {
      // the list rebuilt by its own parallel build, outside the region;
      // the step goes on at its forces
      nl_.update(s_, true);
      ++profile_.rebuilds;
      scheduleForce();
      t2 = StepClock::now();
      profile_.neighbors += seconds(t1, t2);
      resume = true;
    } else {
      resume = false;
    }
  }
}

}  // namespace granular_drag
