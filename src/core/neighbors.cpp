// Verlet list from a cell list, with history carried across rebuilds.
// See neighbors.h for the design.
#include "granular_drag/core/neighbors.h"

#include <algorithm>
#include <cmath>

namespace granular_drag {

namespace {

// Has any particle in [i0, i1) moved more than sqrt(lim) since the build?
// Branch-free over the block (the minimum image as a select, an OR of the
// comparisons in 64-bit lanes), so it vectorises: compiled for AVX2 and
// baseline x86-64, chosen at load time.  The serial test calls it per block
// of 512 and stops at the first block that says yes: the same answer as a
// particle-by-particle scan.
__attribute__((target_clones("avx2", "default"))) bool movedBeyond(const double* __restrict x,
                                                                   const double* __restrict y,
                                                                   const double* __restrict x0,
                                                                   const double* __restrict y0, int i0,
                                                                   int i1, double Lx, double lim) {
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

void NeighborList::build(const State& s) {
  const int n = s.size();
  // keep the old list for the history merge
  old_start_.swap(start);
  old_nbr_.swap(nbr);
  old_history_.swap(history);
  const bool had_old = built_ && static_cast<int>(old_start_.size()) == n + 1;
  built_ = false;  // until the end: a poll that throws leaves the list to be rebuilt
  auto poll = [this] {
    if (poll_) poll_();
  };

  binParticles(s);
  poll();
  start.assign(n + 1, 0);
  nbr.clear();

  const int mobile_end = s.mobileEnd();
  auto isWall = [&](int i) { return i >= mobile_end; };
  const double Lx = s.Lx;

  // Row of the intruder: scan the block of cells its cut-off covers.
  {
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
    const size_t row_begin = nbr.size();
    for (int cy = cy0; cy <= cy1; ++cy) {
      for (int cxr = cx0; cxr <= cx1; ++cxr) {
        int cx = ((cxr % ncx_) + ncx_) % ncx_;
        int c = cy * ncx_ + cx;
        for (int k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
          int j = cell_items_[k];
          double dx = wrapDx(s.x[0] - s.x[j], Lx), dy = s.y[0] - s.y[j];
          double cut = s.radius[0] + s.radius[j] + skin_;
          if (dx * dx + dy * dy < cut * cut) nbr.push_back(j);
        }
      }
    }
    std::sort(nbr.begin() + row_begin, nbr.end());
    start[1] = static_cast<int32_t>(nbr.size());
  }

  // Rows of grains and walls: the 3x3 block of cells, keeping j > i.
  auto appendRow = [&](int i, std::vector<int32_t>& out) {
    const size_t row_begin = out.size();
    const int c = particle_cell_[i];
    const int cx = c % ncx_, cy = c / ncx_;
    const bool wi = isWall(i);
    for (int oy = -1; oy <= 1; ++oy) {
      int y = cy + oy;
      if (y < 0 || y >= ncy_) continue;
      for (int ox = -1; ox <= 1; ++ox) {
        if (ncx_ == 1 && ox != 0) continue;
        int xx = (cx + ox + ncx_) % ncx_;
        int cc = y * ncx_ + xx;
        for (int k = cell_start_[cc]; k < cell_start_[cc + 1]; ++k) {
          int j = cell_items_[k];
          if (j <= i) continue;
          if (wi && isWall(j)) continue;
          double dx = wrapDx(s.x[i] - s.x[j], Lx), dy = s.y[i] - s.y[j];
          double cut = s.radius[i] + s.radius[j] + skin_;
          if (dx * dx + dy * dy < cut * cut) out.push_back(j);
        }
      }
    }
    std::sort(out.begin() + row_begin, out.end());
  };
  // Carry the tangential history: merge row i of the new list with the old one.
  auto mergeRow = [&](int i) {
    int a = old_start_[i], ae = old_start_[i + 1];
    int b = start[i], be = start[i + 1];
    while (a < ae && b < be) {
      if (old_nbr_[a] < nbr[b])
        ++a;
      else if (old_nbr_[a] > nbr[b])
        ++b;
      else {
        history[b] = old_history_[a];
        ++a;
        ++b;
      }
    }
  };

  const int T = (threads_ > 1 && !poll_) ? threads_ : 1;  // a poll may throw: never inside a parallel region
  if (T == 1) {
    for (int i = 1; i < n; ++i) {
      if (i % kPollRows == 0) poll();
      appendRow(i, nbr);
      start[i + 1] = static_cast<int32_t>(nbr.size());
    }
    poll();
    history.assign(nbr.size(), 0.0);
    poll();
    if (had_old) {
      for (int i = 0; i < n; ++i) {
        if (i % kPollRows == kPollRows - 1) poll();
        mergeRow(i);
      }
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
          appendRow(i, out);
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
      }
#pragma omp for schedule(static, 1)
      for (int t = 0; t < T; ++t) {
        const int32_t base = chunk_base_[t];
        std::copy(scratch_[t].begin(), scratch_[t].end(), nbr.begin() + base);
        for (int i = chunkBegin(t), ie = chunkBegin(t + 1); i < ie; ++i) start[i + 1] += base;
      }
#pragma omp for schedule(static)
      for (int i = 0; i < n; ++i) {
        std::fill(history.begin() + start[i], history.begin() + start[i + 1], 0.0);
        if (had_old) mergeRow(i);
      }
    }
  }

  poll();
  x_at_build_.assign(s.x.begin(), s.x.end());
  poll();
  y_at_build_.assign(s.y.begin(), s.y.end());
  built_ = true;
  ++rebuilds_;
}

}  // namespace granular_drag
