// A team of threads inside one parallel region (internal to the core):
// the contiguous share of each thread, and a barrier that spins.
//
// Why a barrier of our own (step_team.cpp, docs/PERFORMANCE.md, "Multi-core"):
// libgomp's barriers and the fork and join of a region wait in the kernel
// (futex) under OMP_WAIT_POLICY=passive, and after a short spin under its
// default policy; at N = 2e4 a step on two threads is ~0.2 ms, and each
// futex wait and wake-up in this VM costs tens of microseconds, so with
// four regions and a barrier a step two threads gave 1.16x one thread (passive) and 1.5x
// (default).  Inside one region for many steps, the phases are separated
// by this barrier, which spins (a pause per check) and yields the core
// after ~50 us of waiting, so that an oversubscribed machine still makes
// progress.  Between calls of Engine::step the threads wait as libgomp's
// policy says.
#pragma once

#include <atomic>
#include <thread>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace granular_drag {
namespace team {

inline int threadId() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}

inline int teamSize() {
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}

// The calling thread's contiguous share [b0, b1) of n items (as OpenMP's
// schedule(static) without a chunk: the first n % T threads one more).
inline void share(int n, int T, int tid, int& b0, int& b1) {
  const int q = n / T, r = n % T;
  b0 = tid * q + (tid < r ? tid : r);
  b1 = b0 + q + (tid < r ? 1 : 0);
}

inline void cpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// A sense-reversing barrier for a fixed team of n threads: the last to
// arrive resets the count and opens the next generation.  Release and
// acquire order every write before the barrier before every read after it.
class SpinBarrier {
 public:
  // More threads than cores (an oversubscribed test): yield at once, the
  // thread being waited for may need this core.
  explicit SpinBarrier(int n)
      : spins_(static_cast<unsigned>(n) <= std::thread::hardware_concurrency() ? kSpins : 0), n_(n) {}
  void wait() {
    const unsigned g = gen_.load(std::memory_order_acquire);
    if (count_.fetch_add(1, std::memory_order_acq_rel) == n_ - 1) {
      count_.store(0, std::memory_order_relaxed);
      gen_.store(g + 1, std::memory_order_release);
      return;
    }
    for (unsigned spins = 0; gen_.load(std::memory_order_acquire) == g; ++spins) {
      if (spins < spins_)
        cpuRelax();
      else
        std::this_thread::yield();
    }
  }

 private:
  static constexpr unsigned kSpins = 1u << 12;  // ~50 us of pauses before yielding
  const unsigned spins_;
  const int n_;
  alignas(64) std::atomic<int> count_{0};
  alignas(64) std::atomic<unsigned> gen_{0};
};

}  // namespace team
}  // namespace granular_drag
