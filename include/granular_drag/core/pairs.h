// The one loop over the pairs of the neighbour list.
//
// Every pass over the pairs (the serial, buffered and slab force kernels,
// the contact records, the overlap guard, the elastic energy, the largest
// overlap, the state hash, the packing's relaxation) goes through
// forEachPairInRow, so the minimum-image preamble is written once.  The one
// exception is the vectorised kernel's law pass (forces_vector.cpp), which
// walks the list's flat pair arrays in a loop GCC vectorises; it computes
// the same preamble with the same functions:
//   dx = wrap_x(x_i - x_j)  (periodic in x, neighbors.h wrapDx)
//   dy = y_i - y_j          (walls bound y)
//   cut = a_i + a_j,  r2 = dx^2 + dy^2,  in contact iff r2 < cut^2
// The callable is a template parameter, so the body is inlined into the
// loop: no virtual call, no std::function, nothing allocated.  Rows are
// visited in list order and pairs in row order, which fixes the order of
// the floating-point sums (the state hash depends on it).
//
// Three entry points:
//   forEachPairInRow(view, i, f)        one row; the kernels wrap it with
//                                       their per-row sums
//   forEachPairInRow(view, i, pre, f)   pre(j, k) -> true consumes the pair
//                                       before any geometry is computed
//                                       (sleeping pairs whose force is stored)
//   forEachPair(view, f), forEachContact(view, f)   every row; every touching pair
#pragma once

#include <cstdint>

#include "granular_drag/core/neighbors.h"
#include "granular_drag/core/state.h"

namespace granular_drag {

// One listed pair k = (i, j), j > i, with its geometry.
struct ListPair {
  int i, j, k;
  double dx, dy;  // r_i - r_j, minimum image [d]
  double r2;      // dx^2 + dy^2 [d^2]
  double cut;     // a_i + a_j [d]
  bool touching() const { return r2 < cut * cut; }
};

// What the loop reads: positions, radii, the list's CSR rows.  The radii
// may be other than the state's (the packing grows them).
struct PairView {
  const double* x;
  const double* y;
  const double* radius;
  const int32_t* start;
  const int32_t* nbr;
  double Lx;
  int rows;
  PairView(const State& s, const NeighborList& nl, const double* radii = nullptr)
      : x(s.x.data()),
        y(s.y.data()),
        radius(radii ? radii : s.radius.data()),
        start(nl.start.data()),
        nbr(nl.nbr.data()),
        Lx(s.Lx),
        rows(static_cast<int>(nl.start.size()) - 1) {}
};

template <typename Pre, typename F>
inline void forEachPairInRow(const PairView& v, int i, Pre&& pre, F&& f) {
  const double* __restrict x = v.x;
  const double* __restrict y = v.y;
  const double* __restrict rad = v.radius;
  const int32_t* __restrict nbr = v.nbr;
  const double Lx = v.Lx;
  const double xi = x[i], yi = y[i], ai = rad[i];
  for (int k = v.start[i], ke = v.start[i + 1]; k < ke; ++k) {
    const int j = nbr[k];
    if (pre(j, k)) continue;
    ListPair p;
    p.i = i;
    p.j = j;
    p.k = k;
    p.dx = wrapDx(xi - x[j], Lx);
    p.dy = yi - y[j];
    p.cut = ai + rad[j];
    p.r2 = p.dx * p.dx + p.dy * p.dy;
    f(p);
  }
}

template <typename F>
inline void forEachPairInRow(const PairView& v, int i, F&& f) {
  forEachPairInRow(
      v, i, [](int, int) { return false; }, f);
}

template <typename F>
inline void forEachPair(const PairView& v, F&& f) {
  for (int i = 0; i < v.rows; ++i) forEachPairInRow(v, i, f);
}

template <typename F>
inline void forEachContact(const PairView& v, F&& f) {
  forEachPair(v, [&](const ListPair& p) {
    if (p.touching()) f(p);
  });
}

}  // namespace granular_drag
