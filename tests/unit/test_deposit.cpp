// The shape of one stress deposit (observables.cpp, Depositor): its
// centroid and second moment against the Gaussian's, at the corners of the
// accepted output.stress_cell x output.kernel_width ranges (and the issue's
// example, cell 0.1 / width 5).  The integral is exact by normalisation
// whatever the shape, so it cannot see a misplaced window; these can.
//
// Kernel exp(-|x|^2/w^2)/(pi w^2): per axis mean = the point, second moment
// about the point = w^2/2.  Tolerances, stated:
//   resolved kernel (w >= cell h): centroid within 1e-3 w, second moment
//     within 0.5 % of w^2/2 (aliasing of a Gaussian sampled at spacing h,
//     ~exp(-pi^2 w^2/h^2) = 5e-5 at w = h, and the tails beyond 3w);
//   unresolved kernel (w < h, e.g. cell 10 / width 0.1): no grid can carry
//     it; the deposit must fall on the node nearest the point (centroid
//     within h/2, exactly that node), finite, with the exact integral.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/observables.h"
#include "granular_drag/io/scene_file.h"
#include "test_util.h"

using namespace granular_drag;

namespace {

struct Moments {
  double integral;  // grid sum x cell^2 / deposited value
  double centroid;  // centroid minus the point [d]
  double second;    // second moment about the point [d^2]
  bool finite;
};

// One kinetic deposit (grain 1 moving along x, nothing else moving, no
// contacts recorded) on a one-row (axis 0) or one-column (axis 1) grid
// reaching 4 nodes beyond the window; `off` places the point off its
// nearest node centre, in cells (that node sits at point - off h).
Moments deposit(double h, double w, int axis, double off) {
  Engine e(test::tinyScene(2));
  State& s = e.mutableState();
  const double px = 0.3 * s.Lx - 0.123, py = 0.1 * s.Ly + 0.071, v = 0.02;
  s.x[1] = px;
  s.y[1] = py;
  s.vx[1] = v;
  const int rc = static_cast<int>(std::ceil(3.0 * w / h));
  const int m = 2 * rc + 10;  // nodes along the axis; the point at node rc + 5
  StressGridSpec g;
  g.cell = h;
  g.kernel_width = w;
  g.nx = axis == 0 ? m : 1;
  g.ny = axis == 1 ? m : 1;
  const double lead = (rc + 5 + 0.5 + off) * h;
  g.origin_x = axis == 0 ? px - lead : px - 0.5 * h;
  g.origin_y = axis == 1 ? py - lead : py - 0.5 * h;
  StressField f;
  f.reset(g);
  f.accumulate(e);
  Moments r{0, 0, 0, true};
  double W = 0;
  const double p = axis == 0 ? px : py, o = axis == 0 ? g.origin_x : g.origin_y;
  for (int q = 0; q < m; ++q) {
    const double k = f.k_xx[q];
    r.finite = r.finite && std::isfinite(k);
    const double u = o + (q + 0.5) * h - p;
    W += k;
    r.centroid += k * u;
    r.second += k * u * u;
  }
  r.integral = W * h * h / (s.mass[1] * v * v);  // the deposit is m vx^2
  r.centroid /= W;
  r.second /= W;
  return r;
}

struct Corner {
  double cell, width;
};
const Corner kCorners[] = {{0.1, 0.1}, {0.1, 20.0}, {10.0, 0.1}, {10.0, 20.0}, {0.1, 5.0}};

}  // namespace

TEST(Deposit, CornersAreTheAcceptedRanges) {
  // the corners above are the key table's ranges: accepted, and a step
  // beyond each is refused (so a widened range fails here first)
  for (const Corner& c : kCorners) {
    SceneFile sf;
    sf.run.stress_cell = c.cell;
    sf.run.kernel_width = c.width;
    EXPECT_NO_THROW(validateSceneFile(sf)) << c.cell << " " << c.width;
  }
  for (const Corner& c : {Corner{0.099, 2.0}, Corner{10.01, 2.0}, Corner{1.0, 0.099}, Corner{1.0, 20.01}}) {
    SceneFile sf;
    sf.run.stress_cell = c.cell;
    sf.run.kernel_width = c.width;
    EXPECT_THROW(validateSceneFile(sf), SceneError) << c.cell << " " << c.width;
  }
}

TEST(Deposit, CentroidAndSecondMomentAreTheGaussians) {
  for (const Corner& c : kCorners) {
    const double h = c.cell, w = c.width;
    for (int axis = 0; axis < 2; ++axis) {
      for (double off : {0.0, 0.25, 0.49, -0.37}) {
        const Moments r = deposit(h, w, axis, off);
        const std::string at = "cell " + std::to_string(h) + ", width " + std::to_string(w) + ", axis " +
                               std::to_string(axis) + ", offset " + std::to_string(off);
        if (!r.finite) {
          ADD_FAILURE() << at << ": non-finite deposit";
          continue;
        }
        EXPECT_NEAR(r.integral, 1.0, 1e-12) << at;
        if (w >= h) {
          EXPECT_LT(std::fabs(r.centroid), 1e-3 * w) << at << ": centroid off by " << r.centroid << " d";
          EXPECT_LT(std::fabs(r.second - 0.5 * w * w), 5e-3 * 0.5 * w * w) << at << ": " << r.second;
        } else {
          // all on the nearest node, at -off h: centroid there, second
          // moment its squared distance
          EXPECT_NEAR(r.centroid, -off * h, 1e-9 * h) << at;
          EXPECT_LE(std::fabs(r.centroid), 0.5 * h) << at;
          EXPECT_NEAR(r.second, off * off * h * h, 1e-9 * h * h) << at;
        }
      }
    }
  }
}
