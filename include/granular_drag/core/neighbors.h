// Neighbour search: a half Verlet list (pairs i < j) in CSR form, built from
// a cell list, with the Cundall-Strack tangential history stored alongside it.
//
// Design:
// - Cells are sized by the largest *grain/wall* diameter plus the skin, not by
//   the intruder: the intruder (index 0, possibly 40 d across) finds its
//   neighbours by scanning the block of cells its cut-off covers, so one big
//   particle does not make every cell huge.
// - x is periodic (minimum image); y is bounded by the walls.  The cell grid
//   wraps in x only.
// - The list is rebuilt when some particle has moved more than skin/2 since
//   the last build (the classic sufficient criterion).
// - History (one scalar per pair: the tangential spring stretch along the
//   contact's tangent, which in 2D rotates with the normal for free) is
//   carried across rebuilds by a merge of the old and new sorted rows: O(N),
//   no hashing.  All buffers are reused; a rebuild allocates only when the
//   list outgrows its capacity.
// - Incremental rebuilds (setIncremental, the engine's sleeping beds): a
//   pair of two particles that have not moved since the last build is in
//   the new list iff it was in the old one (membership depends on the two
//   positions only).  When few particles moved, the build re-bins the bed,
//   searches the cells around the movers only, and keeps the old rows'
//   entries between two particles that stayed put: the same list, bit for
//   bit, as a full build (test NeighborList.IncrementalIsTheFullBuild).
#pragma once

#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "granular_drag/core/state.h"

namespace granular_drag {

// Minimum-image separation in a box periodic in x, given half the box
// width too.  Written as a select, so a loop that calls it stays
// branch-free and vectorises (the vectorised law pass, the list build's
// rows); every minimum image of the engine is this function.
inline double wrapDx(double dx, double Lx, double halfLx) {
  return dx > halfLx ? dx - Lx : dx < -halfLx ? dx + Lx : dx;
}

// The same with half the width taken here (0.5 Lx is exact).
inline double wrapDx(double dx, double Lx) { return wrapDx(dx, Lx, 0.5 * Lx); }

class NeighborList {
 public:
  friend struct CheckpointIO;  // restores the list exactly (checkpoint.h)

  void configure(double skin, double max_small_diameter, const State& s);
  // Rebuild if needed (or always if force); returns true if rebuilt.
  bool update(const State& s, bool force = false);
  // The same test over the intruder (0) and `movers` only: when the others
  // have not moved since the last test (sleepers), the answer is the same.
  bool update(const State& s, const std::vector<int32_t>& movers);

  // CSR rows: the neighbours j > i of i are nbr[start[i] .. start[i+1]).
  std::vector<int32_t> start;
  std::vector<int32_t> nbr;
  std::vector<double> history;  // tangential stretch of pair k [d]; 0 when not in contact

  // The rebuild test over particles [i0, i1) only, of a built list: has
  // any moved more than half the skin since the build?  A team of threads
  // (step_team.cpp) tests its shares and rebuilds with update(s, true).
  bool movedBeyondSkin(const State& s, int i0, int i1) const;
  bool built() const { return built_; }

  int rebuilds() const { return rebuilds_; }
  // A hook called between the phases of a build and every kPollRows rows
  // of it (and of its history merge): the packing's cancel point
  // (packing.h), so a stop request is seen within milliseconds while the
  // list of a large bed is built (0.4 .. 0.7 s at 2e6 grains).  It may
  // throw; the list is then unbuilt (the next update rebuilds it) and its
  // tangential history is lost.  Empty (the default, and the engine's while
  // stepping): never called.
  static constexpr int kPollRows = 4096;
  void setPoll(std::function<void()> poll) { poll_ = std::move(poll); }
  // Threads for the per-step displacement check and the build (cells,
  // rows and history merge in parallel, the list bitwise the serial one;
  // serial while a poll hook is set, since a poll may throw).
  void setThreads(int n) { threads_ = n; }
  double skin() const { return skin_; }
  // Rebuilds may search around the particles that moved since the last
  // build only (see the design note): valid while radii and walls do not
  // change between builds (the engine; not the packing, whose grains grow).
  void setIncremental(bool on) { incremental_ = on; }
  // With tracking on, every build also says where each new pair was in the
  // old list (carriedFrom()[k]: its old index, or -1 for a new pair), so
  // that a caller's per-pair buffers can follow the list as the history
  // does.  Empty after a build without an old list.
  void setTrackCarry(bool on) { track_carry_ = on; }
  const std::vector<int32_t>& carriedFrom() const { return from_old_; }
  // With tracking on: the pairs of the last build that are new to the list
  // (carriedFrom()[k] == -1), as (row << 32 | k), in list order.
  const std::vector<uint64_t>& newPairs() const { return new_pairs_; }
  // The last build's kind and how many particles it searched around (all
  // for a full build): for the benchmarks and tests.
  bool lastBuildIncremental() const { return last_incremental_; }

 private:
  void build(const State& s);
  void buildFull(const State& s, bool had_old);
  void buildIncremental(const State& s);
  void binParticles(const State& s);
  void appendIntruderRow(const State& s, std::vector<int32_t>& out) const;
  void appendRow(const State& s, int i, std::vector<int32_t>& out) const;
  void carryRow(int i);                           // history (and from_old_) of row i from the old list
  int neighbourCells(int i, int cells[9]) const;  // the 3x3 cells around i's (wrapped in x), in order
  template <typename F>
  void forNeighbourCells(int i, F&& f) const;  // f(j) for every j in those cells
  // An incremental build when at most 1 / kIncrementalShare of the
  // particles moved (its fixed costs, binning and copying the rows, are
  // those of a full build's cheap parts).
  static constexpr int kIncrementalShare = 4;
  bool withinCut(const State& s, int i, int j) const {
    const double dx = wrapDx(s.x[i] - s.x[j], s.Lx), dy = s.y[i] - s.y[j];
    const double cut = s.radius[i] + s.radius[j] + skin_;
    return dx * dx + dy * dy < cut * cut;
  }

  double skin_ = 0.3;
  double cell_ = 1.0;
  int ncx_ = 1, ncy_ = 1;
  double y0_ = 0;
  std::vector<int32_t> cell_start_, cell_items_, particle_cell_;
  std::vector<double> x_at_build_, y_at_build_;
  std::vector<int32_t> old_start_, old_nbr_;
  std::vector<double> old_history_;
  std::vector<std::vector<int32_t>> scratch_;  // per-thread rows of a parallel build
  std::vector<int32_t> chunk_base_;            // where each thread's rows go in nbr
  std::vector<int32_t> from_old_;              // carriedFrom()
  std::vector<uint64_t> new_pairs_;            // newPairs()
  std::vector<int32_t> moved_;                 // incremental build: the particles that moved
  std::vector<uint8_t> is_moved_;
  std::vector<uint64_t> extra_;  // incremental build: pairs (p << 32 | m), m moved, p < m stayed
  int rebuilds_ = 0;
  bool incremental_ = false, track_carry_ = false, last_incremental_ = false;
  bool own_build_ = false;  // the old list was built here (not restored): an incremental build may trust it
  int threads_ = 1;
  bool built_ = false;
  std::function<void()> poll_;
};

}  // namespace granular_drag
