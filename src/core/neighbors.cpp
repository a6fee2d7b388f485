// Verlet list from a cell list, with history carried across rebuilds.
// See neighbors.h for the design.
#include "granular_drag/core/neighbors.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "simd_clones.h"

namespace granular_drag {

namespace {

// Has any particle in [i0, i1) moved more than sqrt(lim) since the build?
// Branch-free over the block (the minimum image as a select, an OR of the
// comparisons in 64-bit lanes), so it vectorises: compiled for AVX-512, AVX2
// and baseline x86-64 (simd_clones.h), chosen at load time.  The serial
// test calls it per block of 512 and stops at the first block that says
// yes: the same answer as a particle-by-particle scan.
GD_SIMD_CLONES bool movedBeyond(const double* __restrict x, const double* __restrict y,
                                const double* __restrict x0, const double* __restrict y0, int i0, int i1,
                                double Lx, double lim) {
  const double half = 0.5 * Lx;
  long long over = 0;
  for (int i = i0; i < i1; ++i) {
    const double d = x[i] - x0[i];
    const double dx = d > half ? d - Lx : d < -half ? d + Lx : d;
    const double dy = y[i] - y0[i];
    over |= static_cast<long long>(dx * dx + dy * dy > lim);
  }
  return over != 0;
}

}  // namespace

void NeighborList::configure(double skin, double max_small_diameter, const State& s) {
  skin_ = skin;
  // Cell edge: the largest grain/wall contact distance plus the skin, so
  // every pair that can come within reach before the next rebuild sits in
  // neighbouring cells.
  cell_ = max_small_diameter + skin;
  ncx_ = std::max(1, static_cast<int>(std::floor(s.Lx / cell_)));
  if (ncx_ < 3) ncx_ = 1;  // tiny box: one column, every pair checked by minimum image
  // y covers the walls' disks too.
  double ymin = -0.5 * s.Ly - max_small_diameter, ymax = 0.5 * s.Ly + max_small_diameter;
  y0_ = ymin;
  ncy_ = std::max(1, static_cast<int>(std::floor((ymax - ymin) / cell_)));
  built_ = false;
  own_build_ = false;
}

bool NeighborList::update(const State& s, bool force) {
  if (!force && built_) {
    // Rebuild when 2 * max displacement > skin (only mobile particles move).
    const double lim = 0.25 * skin_ * skin_;
    const int n = s.mobileEnd();
    bool need = false;
    if (threads_ > 1) {
      // no early exit, but every core scans a share; the answer is the same
      int over = 0;
#pragma omp parallel for num_threads(threads_) schedule(static) reduction(+ : over)
      for (int i = 0; i < n; ++i) {
        double dx = wrapDx(s.x[i] - x_at_build_[i], s.Lx);
        double dy = s.y[i] - y_at_build_[i];
        over += dx * dx + dy * dy > lim;
      }
      need = over > 0;
    } else {
      constexpr int kScan = 512;
      for (int i0 = 0; i0 < n && !need; i0 += kScan)
        need = movedBeyond(s.x.data(), s.y.data(), x_at_build_.data(), y_at_build_.data(), i0,
                           std::min(n, i0 + kScan), s.Lx, lim);
    }
    if (!need) return false;
  }
  build(s);
  return true;
}

bool NeighborList::movedBeyondSkin(const State& s, int i0, int i1) const {
  constexpr int kScan = 512;  // as update()'s serial test: stop at the first block that says yes
  for (; i0 < i1; i0 += kScan)
    if (movedBeyond(s.x.data(), s.y.data(), x_at_build_.data(), y_at_build_.data(), i0,
                    std::min(i1, i0 + kScan), s.Lx, 0.25 * skin_ * skin_))
      return true;
  return false;
}

// A particle that has not moved since the last test cannot trigger it: it
// passed then (or a rebuild reset its displacement), and its displacement
// is unchanged.  So the sleepers are left out.
bool NeighborList::update(const State& s, const std::vector<int32_t>& movers) {
  if (!built_) return update(s, true);
  const double lim = 0.25 * skin_ * skin_;
  auto moved = [&](int i) {
    const double dx = wrapDx(s.x[i] - x_at_build_[i], s.Lx);
    const double dy = s.y[i] - y_at_build_[i];
    return dx * dx + dy * dy > lim;
  };
  bool need = moved(0);
  const int m = static_cast<int>(movers.size());
  const int32_t* mv = movers.data();
  if (!need && threads_ > 1) {
    int over = 0;
#pragma omp parallel for num_threads(threads_) schedule(static) reduction(+ : over)
    for (int r = 0; r < m; ++r) over += moved(mv[r]);
    need = over > 0;
  } else {
    for (int r = 0; r < m && !need; ++r) need = moved(mv[r]);
  }
  if (!need) return false;
  build(s);
  return true;
}

void NeighborList::binParticles(const State& s) {
  const int n = s.size();
  const int ncell = ncx_ * ncy_;
  // a large bed's first binning allocates ~25 MB at 2e6 grains: the poll between
  cell_start_.assign(ncell + 1, 0);
  if (poll_) poll_();
  particle_cell_.resize(n);
  if (poll_) poll_();
  const double wx = ncx_ / s.Lx;
  auto cellOf = [&](int i) {
    int cx = static_cast<int>((s.x[i] + 0.5 * s.Lx) * wx);
    cx = std::min(std::max(cx, 0), ncx_ - 1);
    int cy = static_cast<int>((s.y[i] - y0_) / cell_);
    cy = std::min(std::max(cy, 0), ncy_ - 1);
    return cy * ncx_ + cx;
  };
  if (threads_ > 1 && !poll_) {
    // the cells in parallel, the counts (a scatter) serial
    int32_t* pc = particle_cell_.data();
#pragma omp parallel for num_threads(threads_) schedule(static)
    for (int i = 1; i < n; ++i) pc[i] = cellOf(i);
    for (int i = 1; i < n; ++i) ++cell_start_[pc[i] + 1];
  } else {
    for (int i = 1; i < n; ++i) {  // the intruder (0) is handled separately
      int c = cellOf(i);
      particle_cell_[i] = c;
      ++cell_start_[c + 1];
    }
  }
  for (int c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  if (poll_) poll_();
  cell_items_.resize(std::max(0, n - 1));
  if (poll_) poll_();
  // counting sort, stable in particle index: cell_start_[c] is used as the
  // fill cursor, then shifted back by one cell.
  for (int i = 1; i < n; ++i) {
    int c = particle_cell_[i];
    cell_items_[cell_start_[c]++] = i;
  }
  for (int c = ncell; c > 0; --c) cell_start_[c] = cell_start_[c - 1];
  cell_start_[0] = 0;
}

// Row of the intruder: scan the block of cells its cut-off covers.
void NeighborList::appendIntruderRow(const State& s, std::vector<int32_t>& out) const {
  const double Lx = s.Lx;
  const double reach = s.radius[0] + 0.5 * (cell_ - skin_) + skin_;
  const double wx = ncx_ / Lx;
  int cx0 = static_cast<int>(std::floor((s.x[0] - reach + 0.5 * Lx) * wx));
  int cx1 = static_cast<int>(std::floor((s.x[0] + reach + 0.5 * Lx) * wx));
  int cy0 = std::max(0, static_cast<int>(std::floor((s.y[0] - reach - y0_) / cell_)));
  int cy1 = std::min(ncy_ - 1, static_cast<int>(std::floor((s.y[0] + reach - y0_) / cell_)));
  if (cx1 - cx0 + 1 >= ncx_) {
    cx0 = 0;
    cx1 = ncx_ - 1;
  }
  const size_t row_begin = out.size();
  for (int cy = cy0; cy <= cy1; ++cy) {
    for (int cxr = cx0; cxr <= cx1; ++cxr) {
      int cx = ((cxr % ncx_) + ncx_) % ncx_;
      int c = cy * ncx_ + cx;
      for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
        int j = cell_items_[k];
        if (withinCut(s, 0, j)) out.push_back(j);
      }
    }
  }
  std::sort(out.begin() + row_begin, out.end());
}

// The 3x3 block of cells around particle i's, row by row (periodic in x,
// cut at the walls in y): their count, at most 9.
int NeighborList::neighbourCells(int i, int cells[9]) const {
  const int c = particle_cell_[i];
  const int cx = c % ncx_, cy = c / ncx_;
  int nc = 0;
  for (int oy = -1; oy <= 1; ++oy) {
    const int y = cy + oy;
    if (y < 0 || y >= ncy_) continue;
    for (int ox = -1; ox <= 1; ++ox) {
      if (ncx_ == 1 && ox != 0) continue;
      cells[nc++] = y * ncx_ + (cx + ox + ncx_) % ncx_;
    }
  }
  return nc;
}

// Every particle in those cells.
template <typename F>
void NeighborList::forNeighbourCells(int i, F&& f) const {
  int cells[9];
  const int nc = neighbourCells(i, cells);
  for (int q = 0; q < nc; ++q)
    for (int k = cell_start_[cells[q]]; k < cell_start_[cells[q] + 1]; ++k) f(cell_items_[k]);
}

// Row of a grain or wall: the 3x3 block of cells, keeping j > i (and no
// wall-wall pair).
// (The cells of neighbourCells and the test of withinCut, written for the
// hot loop: the candidates' count sized
// first and the row written through a pointer, the arrays and i's own
// values in locals. Through the lambda and push_back, GCC reloaded every
// array pointer per candidate: this was 11 % of the default bag run.)
void NeighborList::appendRow(const State& s, int i, std::vector<int32_t>& out) const {
  const size_t row_begin = out.size();
  const int mobile_end = s.mobileEnd();
  const int j_end = i >= mobile_end ? mobile_end : s.size();  // a wall's row: grains only
  int cells[9];
  const int nc = neighbourCells(i, cells);
  size_t cand = 0;
  for (int q = 0; q < nc; ++q) cand += cell_start_[cells[q] + 1] - cell_start_[cells[q]];
  out.resize(row_begin + cand);
  int32_t* __restrict row = out.data() + row_begin;
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict rad = s.radius.data();
  const int32_t* __restrict items = cell_items_.data();
  const double xi = x[i], yi = y[i], ai = rad[i], skin = skin_, Lx = s.Lx, halfLx = 0.5 * Lx;
  int m = 0;
  for (int q = 0; q < nc; ++q) {
    for (int k = cell_start_[cells[q]], ke = cell_start_[cells[q] + 1]; k < ke; ++k) {
      // no branch on the candidate (j > i is a coin toss in i's own cell)
      const int j = items[k];
      const double dx = wrapDx(xi - x[j], Lx, halfLx);
      const double dy = yi - y[j];
      const double cut = ai + rad[j] + skin;
      row[m] = j;
      m += (j > i) & (j < j_end) & (dx * dx + dy * dy < cut * cut);
    }
  }
  out.resize(row_begin + m);
  std::sort(out.begin() + row_begin, out.end());
}

// Carry the tangential history (and, tracking, the old index) into row i
// of the new list: a merge of the new and old sorted rows.
void NeighborList::carryRow(int i) {
  const int b0 = start[i], be = start[i + 1];
  std::fill(history.begin() + b0, history.begin() + be, 0.0);
  if (track_carry_) std::fill(from_old_.begin() + b0, from_old_.begin() + be, -1);
  if (static_cast<int>(old_start_.size()) <= i + 1) return;
  int a = old_start_[i], ae = old_start_[i + 1];
  int b = b0;
  while (a < ae && b < be) {
    if (old_nbr_[a] < nbr[b])
      ++a;
    else if (old_nbr_[a] > nbr[b])
      ++b;
    else {
      history[b] = old_history_[a];
      if (track_carry_) from_old_[b] = a;
      ++a;
      ++b;
    }
  }
}

void NeighborList::build(const State& s) {
  const int n = s.size();
  // keep the old list for the history merge
  old_start_.swap(start);
  old_nbr_.swap(nbr);
  old_history_.swap(history);
  const bool had_old = built_ && static_cast<int>(old_start_.size()) == n + 1;
  const bool trusted = had_old && own_build_ && incremental_ && !poll_ &&
                       static_cast<int>(x_at_build_.size()) == n && static_cast<int>(y_at_build_.size()) == n;
  built_ = false;  // until the end: a poll that throws leaves the list to be rebuilt
  last_incremental_ = false;
  if (!had_old) old_start_.clear();
  if (trusted) {
    // Who moved since the last build: an exact comparison (a sleeper's
    // position is bitwise unchanged).  The intruder counts as moved always:
    // it is not in the cells, so its row is searched from its side only.
    moved_.clear();
    moved_.push_back(0);
    for (int i = 1, me = s.mobileEnd(); i < me; ++i)
      if (s.x[i] != x_at_build_[i] || s.y[i] != y_at_build_[i]) moved_.push_back(i);
    last_incremental_ = static_cast<int64_t>(moved_.size()) * kIncrementalShare <= n;
  }
  new_pairs_.clear();
  if (last_incremental_) {
    buildIncremental(s);
  } else {
    buildFull(s, had_old);
    if (track_carry_ && !from_old_.empty())
      for (int i = 0; i < n; ++i)
        for (int k = start[i]; k < start[i + 1]; ++k)
          if (from_old_[k] < 0)
            new_pairs_.push_back(static_cast<uint64_t>(i) << 32 | static_cast<uint32_t>(k));
  }
  if (poll_) poll_();
  x_at_build_.assign(s.x.begin(), s.x.end());
  if (poll_) poll_();
  y_at_build_.assign(s.y.begin(), s.y.end());
  built_ = true;
  own_build_ = true;
  ++rebuilds_;
}

// The incremental build (design note in neighbors.h).  Three parts: the
// pairs (p, m) of a mover m with a particle p < m that stayed put, found
// from m's cells; the rows of the movers, searched in full; the rows of
// the others, their old entries that stayed put merged with their new
// pairs from the first part, in ascending j as a full build writes them.
void NeighborList::buildIncremental(const State& s) {
  const int n = s.size();
  binParticles(s);
  is_moved_.assign(n, 0);
  for (int32_t m : moved_) is_moved_[m] = 1;
  extra_.clear();
  for (int32_t m : moved_) {
    if (m == 0) continue;
    forNeighbourCells(m, [&](int p) {
      if (p < m && !is_moved_[p] && withinCut(s, p, m))
        extra_.push_back(static_cast<uint64_t>(p) << 32 | static_cast<uint32_t>(m));
    });
  }
  std::sort(extra_.begin(), extra_.end());

  start.assign(n + 1, 0);
  nbr.clear();
  history.clear();
  from_old_.clear();
  auto newPair = [&](int i, size_t k) {
    if (track_carry_) new_pairs_.push_back(static_cast<uint64_t>(i) << 32 | static_cast<uint32_t>(k));
  };
  auto finishMovedRow = [&](int i) {
    start[i + 1] = static_cast<int32_t>(nbr.size());
    history.resize(nbr.size());
    if (track_carry_) from_old_.resize(nbr.size());
    carryRow(i);
    if (track_carry_)
      for (int k = start[i]; k < start[i + 1]; ++k)
        if (from_old_[k] < 0) newPair(i, k);
  };
  appendIntruderRow(s, nbr);
  finishMovedRow(0);
  size_t e = 0;
  const size_t ne = extra_.size();
  for (int i = 1; i < n; ++i) {
    if (is_moved_[i]) {
      appendRow(s, i, nbr);
      finishMovedRow(i);
      continue;
    }
    int a = old_start_[i];
    const int ae = old_start_[i + 1];
    auto keep = [&](int32_t j, double h, int32_t from) {
      nbr.push_back(j);
      history.push_back(h);
      if (track_carry_) from_old_.push_back(from);
    };
    while (true) {
      const bool more_old = a < ae;
      const bool more_new = e < ne && static_cast<int>(extra_[e] >> 32) == i;
      if (!more_old && !more_new) break;
      const int32_t jo = more_old ? old_nbr_[a] : INT32_MAX;
      const int32_t jn = more_new ? static_cast<int32_t>(extra_[e] & 0xffffffffu) : INT32_MAX;
      if (jo == jn) {  // a mover still in reach: its history carries
        keep(jo, old_history_[a], a);
        ++a;
        ++e;
      } else if (jo < jn) {  // an old pair: kept if j stayed put, gone if j moved out of reach
        if (!is_moved_[jo]) keep(jo, old_history_[a], a);
        ++a;
      } else {  // a mover come into reach
        newPair(i, nbr.size());
        keep(jn, 0.0, -1);
        ++e;
      }
    }
    start[i + 1] = static_cast<int32_t>(nbr.size());
  }
}

// The full build: every row searched, serial or in parallel chunks.
void NeighborList::buildFull(const State& s, bool had_old) {
  const int n = s.size();
  auto poll = [this] {
    if (poll_) poll_();
  };

  binParticles(s);
  poll();
  start.assign(n + 1, 0);
  nbr.clear();
  appendIntruderRow(s, nbr);
  start[1] = static_cast<int32_t>(nbr.size());

  const int T = (threads_ > 1 && !poll_) ? threads_ : 1;  // a poll may throw: never inside a parallel region
  if (T == 1) {
    for (int i = 1; i < n; ++i) {
      if (i % kPollRows == 0) poll();
      appendRow(s, i, nbr);
      start[i + 1] = static_cast<int32_t>(nbr.size());
    }
    poll();
    history.resize(nbr.size());
    if (track_carry_) from_old_.resize(had_old ? nbr.size() : 0);
    poll();
    if (had_old) {
      for (int i = 0; i < n; ++i) {
        if (i % kPollRows == kPollRows - 1) poll();
        carryRow(i);
      }
    } else {
      std::fill(history.begin(), history.end(), 0.0);
    }
  } else {
    // T contiguous chunks of rows, each into its own scratch row store
    // (start[i + 1] first holds the chunk-local end), then concatenated in
    // chunk order: the same rows in the same order, so bitwise the serial
    // list; the history merge is per row, rows in parallel.
    if (static_cast<int>(scratch_.size()) < T) scratch_.resize(T);
    if (static_cast<int>(chunk_base_.size()) < T + 1) chunk_base_.resize(T + 1);
    const int rows = n - 1;
    auto chunkBegin = [&](int t) { return 1 + static_cast<int>(static_cast<long long>(rows) * t / T); };
#pragma omp parallel num_threads(T)
    {
#pragma omp for schedule(static, 1)
      for (int t = 0; t < T; ++t) {
        std::vector<int32_t>& out = scratch_[t];
        out.clear();
        for (int i = chunkBegin(t), ie = chunkBegin(t + 1); i < ie; ++i) {
          appendRow(s, i, out);
          start[i + 1] = static_cast<int32_t>(out.size());
        }
      }
#pragma omp single
      {
        chunk_base_[0] = static_cast<int32_t>(nbr.size());  // after the intruder's row
        for (int t = 0; t < T; ++t)
          chunk_base_[t + 1] = chunk_base_[t] + static_cast<int32_t>(scratch_[t].size());
        nbr.resize(chunk_base_[T]);
        history.resize(chunk_base_[T]);
        if (track_carry_) from_old_.resize(had_old ? chunk_base_[T] : 0);
      }
#pragma omp for schedule(static, 1)
      for (int t = 0; t < T; ++t) {
        const int32_t base = chunk_base_[t];
        std::copy(scratch_[t].begin(), scratch_[t].end(), nbr.begin() + base);
        for (int i = chunkBegin(t), ie = chunkBegin(t + 1); i < ie; ++i) start[i + 1] += base;
      }
#pragma omp for schedule(static)
      for (int i = 0; i < n; ++i) {
        if (had_old)
          carryRow(i);
        else
          std::fill(history.begin() + start[i], history.begin() + start[i + 1], 0.0);
      }
    }
  }
}

}  // namespace granular_drag
