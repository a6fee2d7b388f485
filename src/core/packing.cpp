// Packing preparation by staged growth and FIRE relaxation (see packing.h).
#include "granular_drag/core/packing.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>

#include "granular_drag/core/neighbors.h"
#include "granular_drag/core/pairs.h"

namespace granular_drag {

namespace {

// Grains visited between two polls of the cancel hook in the chunked loops
// below (a fraction of a millisecond of their work).
constexpr int kChunk = 16384;

// f(i) for i in [begin, end), with poll(visits) after every kChunk of them.
template <class F>
void chunked(int begin, int end, const std::function<void(long)>& poll, F f) {
  for (int b = begin; b < end; b += kChunk) {
    const int e = std::min(end, b + kChunk);
    for (int i = b; i < e; ++i) f(i);
    if (poll) poll(e - b);
  }
}

}  // namespace

void layoutParticles(const Scene& sc, State& s, const std::function<void(long)>& poll) {
  const auto& g = sc.derived;
  const int n_grains = sc.grains.n;
  const int n_walls = 2 * g.n_wall_per_side;
  const int n = 1 + n_grains + n_walls;
  s.resize(n, poll ? std::function<void()>([&] { poll(n); }) : std::function<void()>());  // per array
  s.n_grains = n_grains;
  s.n_walls = n_walls;
  s.Lx = g.Lx;
  s.Ly = g.Ly;
  s.time = 0;
  s.step = 0;
  s.intruder_image = 0;

  auto setParticle = [&](int i, double diameter, double mass, uint8_t species) {
    s.radius[i] = 0.5 * diameter;
    s.mass[i] = mass;
    s.species[i] = species;
    if (species == kWall) {
      s.inv_mass[i] = 0;
      s.inv_inertia[i] = 0;
    } else {
      s.inv_mass[i] = 1.0 / mass;
      s.inv_inertia[i] = 1.0 / (0.5 * mass * s.radius[i] * s.radius[i]);  // disk: I = m a^2 / 2
    }
  };
  setParticle(0, sc.intruder.diameter, g.intruder_mass, kIntruder);
  chunked(0, n_grains, poll, [&](int k) {
    bool small = k < g.n_small;
    setParticle(1 + k, small ? g.d_small : g.d_large, small ? g.m_small : g.m_large, small ? kSmall : kLarge);
  });
  for (int k = 0; k < g.n_wall_per_side; ++k) {
    double xw = -0.5 * g.Lx + (k + 0.5) * g.wall_spacing;
    int lo = 1 + n_grains + k, hi = lo + g.n_wall_per_side;
    setParticle(lo, sc.walls.diameter, 0.0, kWall);
    setParticle(hi, sc.walls.diameter, 0.0, kWall);
    s.x[lo] = xw;
    s.y[lo] = -0.5 * g.Ly;
    s.x[hi] = xw;
    s.y[hi] = 0.5 * g.Ly;
  }
  s.x[0] = 0;
  s.y[0] = 0;
}

namespace {

constexpr int kStages = 6;  // growth stages after the first relaxation

// The packing's one cancel point: Scene::packing.progress.  Loops count
// their particle visits with work(), which calls the hook about every
// kPollWork of them (~1 ms of relaxation work at any N); now() calls it at
// once, between the steps that cost time without visiting particles in a
// loop of ours: allocating and zeroing arrays of a large bed (~0.15 s per
// 16 MB array on a loaded 2-core machine), and inside a neighbour build
// (every NeighborList::kPollRows rows and between its phases, ~1 ms apart at
// 2e6 grains).  It only reads: the packing does not depend on it.
class Poller {
 public:
  explicit Poller(const Scene::Packing& opt) : hook_(opt.progress) {}
  void work(long visits) {
    if (!hook_) return;
    done_ += visits;
    if (done_ >= next_) now();
  }
  void now() {
    if (!hook_) return;
    next_ = done_ + kPollWork;
    if (!hook_(report)) throw PackingCancelled("packing cancelled");
  }
  // work() for the chunked loops; empty without a hook
  std::function<void(long)> counter() {
    if (!hook_) return {};
    return [this](long visits) { work(visits); };
  }
  // now() for NeighborList::setPoll; empty without a hook
  std::function<void()> atOnce() {
    if (!hook_) return {};
    return [this] { now(); };
  }
  PackingProgress report;

 private:
  static constexpr long kPollWork = 200000;
  std::function<bool(const PackingProgress&)> hook_;
  long done_ = 0, next_ = 0;
};

// Harmonic repulsion over the list; returns the largest overlap.  Intruder
// and walls are fixed (their forces are computed and ignored).
double overlapForces(State& s, const NeighborList& nl, const std::vector<double>& rad) {
  std::fill(s.fx.begin(), s.fx.end(), 0.0);
  std::fill(s.fy.begin(), s.fy.end(), 0.0);
  double max_ov = 0;
  forEachContact(PairView(s, nl, rad.data()), [&](const ListPair& p) {
    const double r = std::sqrt(p.r2);
    const double delta = p.cut - r;
    max_ov = std::max(max_ov, delta);
    const double f = delta / std::max(r, 1e-12);  // kn = 1
    s.fx[p.i] += f * p.dx;
    s.fy[p.i] += f * p.dy;
    s.fx[p.j] -= f * p.dx;
    s.fy[p.j] -= f * p.dy;
  });
  return max_ov;
}

// FIRE on the mobile grains (1..N) until max overlap < tol or budget spent.
double relaxFire(State& s, NeighborList& nl, std::vector<double>& rad, double tol, int budget, Poller& poll) {
  // The neighbour list works on s.radius: temporarily install the scaled
  // radii (the real ones come back also when the hook cancels)
  struct Restore {
    State& s;
    std::vector<double> saved;
    ~Restore() { s.radius = std::move(saved); }
  } restore{s, s.radius};
  PackingProgress& report = poll.report;
  report.iteration = 0;
  report.budget = budget;
  report.tol = tol;
  poll.now();  // after a copy of the radii (an allocation)
  s.radius = rad;
  nl.update(s, true);
  const int n0 = 1, n1 = s.mobileEnd();
  std::fill(s.vx.begin(), s.vx.end(), 0.0);
  std::fill(s.vy.begin(), s.vy.end(), 0.0);
  const double dt_max = 0.5, f_inc = 1.1, f_dec = 0.5, alpha0 = 0.1, f_alpha = 0.99;
  double dt = 0.1, alpha = alpha0;
  int since_neg = 0;
  double max_ov = overlapForces(s, nl, rad);
  int it = 0;
  for (; it < budget && max_ov >= tol; ++it) {
    // the hook about every 2e5 particle-iterations (~1 ms of work); inside
    // a neighbour build also every NeighborList::kPollRows rows
    report.iteration = it;
    report.max_overlap = max_ov;
    poll.work(n1);
    // P = F.v over mobile grains
    double P = 0, vn = 0, fn = 0;
    for (int i = n0; i < n1; ++i) {
      P += s.fx[i] * s.vx[i] + s.fy[i] * s.vy[i];
      vn += s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i];
      fn += s.fx[i] * s.fx[i] + s.fy[i] * s.fy[i];
    }
    if (P > 0) {
      double mix = fn > 0 ? alpha * std::sqrt(vn / fn) : 0;
      for (int i = n0; i < n1; ++i) {
        s.vx[i] = (1 - alpha) * s.vx[i] + mix * s.fx[i];
        s.vy[i] = (1 - alpha) * s.vy[i] + mix * s.fy[i];
      }
      if (++since_neg > 5) {
        dt = std::min(dt * f_inc, dt_max);
        alpha *= f_alpha;
      }
    } else {
      since_neg = 0;
      dt *= f_dec;
      alpha = alpha0;
      for (int i = n0; i < n1; ++i) s.vx[i] = s.vy[i] = 0;
    }
    // semi-implicit Euler with unit masses
    for (int i = n0; i < n1; ++i) {
      s.vx[i] += dt * s.fx[i];
      s.vy[i] += dt * s.fy[i];
      double sx = dt * s.vx[i], sy = dt * s.vy[i];
      // cap a step at 0.1 d so a large force never throws a grain through a wall
      double st = std::sqrt(sx * sx + sy * sy);
      if (st > 0.1) {
        sx *= 0.1 / st;
        sy *= 0.1 / st;
      }
      s.x[i] += sx;
      s.y[i] += sy;
      if (s.x[i] >= 0.5 * s.Lx) s.x[i] -= s.Lx;
      if (s.x[i] < -0.5 * s.Lx) s.x[i] += s.Lx;
    }
    nl.update(s);
    max_ov = overlapForces(s, nl, rad);
  }
  std::fill(s.vx.begin(), s.vx.end(), 0.0);
  std::fill(s.vy.begin(), s.vy.end(), 0.0);
  std::fill(s.fx.begin(), s.fx.end(), 0.0);
  std::fill(s.fy.begin(), s.fy.end(), 0.0);
  return max_ov;
}

// Memory locality: grains numbered in the order of the cells they sit in.
//
// The contact loop reads particle j's data for every pair (i, j); with
// grains numbered at random those reads are scattered over the whole arrays,
// and once the arrays outgrow the caches (N ~ 1e5: 48 B read per j) every
// pair costs a cache miss.  Renumbering the grains row by row over cells of
// one large diameter puts a grain's neighbours at index distance ~1 (same
// row) or ~Lx/d (next row), so the rows of the list walk the arrays almost
// sequentially.  Done once, on the random placement (velocities are still
// zero, so only the placement and the per-grain constants move); grains
// rearrange little in a dense bed, so the order stays good for the run.  It
// also speeds up the packing's own relaxation.  The intruder (0) and the
// walls keep their places in the index layout (state.h).
//
// The order is a stable sort by cell: a counting sort over the cells (grains
// of one cell keep their index order), O(N) and in chunks that poll the
// cancel hook.
void sortGrainsByCell(State& s, double cell, const std::function<void(long)>& poll) {
  const int n1 = s.mobileEnd();
  const int ng = n1 - 1;
  if (ng < 2) return;
  const double x0 = -0.5 * s.Lx, y0 = -0.5 * s.Ly;
  const int64_t ncx = std::max<int64_t>(1, static_cast<int64_t>(s.Lx / cell));
  std::vector<int64_t> key(ng);
  int64_t max_key = 0;
  chunked(0, ng, poll, [&](int k) {
    const int i = 1 + k;
    const int64_t cx =
        std::min<int64_t>(ncx - 1, std::max<int64_t>(0, static_cast<int64_t>((s.x[i] - x0) / cell)));
    const int64_t cy = std::max<int64_t>(0, static_cast<int64_t>((s.y[i] - y0) / cell));
    key[k] = cy * ncx + cx;
    max_key = std::max(max_key, key[k]);
  });
  std::vector<int> first(static_cast<size_t>(max_key) + 2, 0);  // first[c]: where cell c starts in `order`
  chunked(0, ng, poll, [&](int k) { ++first[key[k] + 1]; });
  for (size_t c = 1; c < first.size(); ++c) first[c] += first[c - 1];
  std::vector<int> order(ng);
  chunked(0, ng, poll, [&](int k) { order[first[key[k]]++] = 1 + k; });
  auto permute = [&](auto& v) {
    auto old = v;
    chunked(0, ng, poll, [&](int k) { v[1 + k] = old[order[k]]; });
  };
  permute(s.x);
  permute(s.y);
  permute(s.radius);
  permute(s.mass);
  permute(s.inv_mass);
  permute(s.inv_inertia);
  permute(s.species);
}

}  // namespace

void preparePacking(const Scene& sc, uint64_t seed, State& s) {
  Poller poll(sc.packing);
  poll.report.phase = "placement";
  poll.report.stages = kStages;
  const std::function<void(long)> visits = poll.counter();
  layoutParticles(sc, s, visits);
  const auto& g = sc.derived;
  SplitMix64 rng(seed ^ 0x6772616e756c6172ull);  // "granular"
  const int n1 = s.mobileEnd();

  // Random placement inside the walls, outside the intruder, radii scaled by s0.
  const double s0 = std::min(1.0, std::sqrt(0.2 / sc.phi));
  const double ylim = 0.5 * g.Ly - 0.5 * sc.walls.diameter;
  chunked(1, n1, visits, [&](int i) {
    const double a = s.radius[i] * s0;
    for (int attempt = 0; attempt < 1000; ++attempt) {
      double x = (rng.uniform() - 0.5) * g.Lx;
      double y = (rng.uniform() * 2 - 1) * (ylim - a);
      double rr = s.radius[0] + a;
      if (x * x + y * y < rr * rr) continue;
      s.x[i] = x;
      s.y[i] = y;
      break;
    }
  });
  const double cell = std::max({g.d_small, g.d_large, sc.walls.diameter});
  sortGrainsByCell(s, cell, visits);

  NeighborList nl;
  nl.configure(0.3, cell, s);
  nl.setPoll(poll.atOnce());
  std::vector<double> rad = s.radius;
  poll.now();
  const int stages = kStages;
  double max_ov = 0;
  poll.report.phase = "relaxation";
  for (int k = 0; k <= stages; ++k) {
    double f = s0 + (1.0 - s0) * k / stages;
    for (int i = 1; i < n1; ++i) rad[i] = s.radius[i] * f;
    bool last = k == stages;
    double tol = last ? sc.packing.max_overlap : 0.02;
    int budget = last ? sc.packing.max_iterations : std::max(2000, sc.packing.max_iterations / 10);
    poll.report.stage = k;
    max_ov = relaxFire(s, nl, rad, tol, budget, poll);
  }
  if (max_ov >= sc.packing.max_overlap) {
    std::ostringstream o;
    o << "packing: relaxation did not reach packing.max_overlap = " << sc.packing.max_overlap
      << " d within packing.max_iterations = " << sc.packing.max_iterations << " (largest overlap " << max_ov
      << " d at phi = " << sc.phi
      << "): lower phi (jamming is near 0.84; 0.835 packs with the defaults) or raise packing.max_iterations";
    throw SceneError(o.str());
  }
}

std::string packingProgressText(const PackingProgress& p) {
  if (std::strcmp(p.phase, "relaxation") != 0) return p.phase;
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "stage %d/%d, iteration %ld of at most %ld, largest overlap %.3g d (target %.3g)",
                p.stage + 1, p.stages + 1, p.iteration, p.budget, p.max_overlap, p.tol);
  return buf;
}

std::function<void()> packingSetupPoll(const Scene& sc) {
  if (!sc.packing.progress) return {};
  auto poll = std::make_shared<Poller>(sc.packing);
  poll->report.phase = "setup";
  poll->report.stage = poll->report.stages = kStages;
  return [poll] { poll->now(); };
}

}  // namespace granular_drag
