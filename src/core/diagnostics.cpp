// Diagnostics evaluated on request, never inside the step: the energy
// ledger's kinetic and elastic terms (docs/physics.md, "Energy ledger"),
// the largest overlap now, the achieved area fraction and the state hash
// the golden test pins.
#include <algorithm>
#include <cmath>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/hash.h"
#include "granular_drag/core/pairs.h"

namespace granular_drag {

// Balance: kinetic + elastic - initial = work_in - dissipated_*  (+ residual)
double EnergyLedger::residual() const {
  return (kinetic + elastic - initial) - work_in +
         (dissipated_normal + dissipated_tangential + dissipated_sliding + dissipated_bottom +
          dissipated_sleep);
}

double EnergyLedger::relativeResidual() const {
  double scale = std::max(
      {std::fabs(work_in),
       dissipated_normal + dissipated_tangential + dissipated_sliding + dissipated_bottom + dissipated_sleep,
       initial, 1e-300});
  return residual() / scale;
}

double Engine::kineticEnergy() const {
  double e = 0;
  for (int i = 0; i < s_.mobileEnd(); ++i) {
    e += 0.5 * s_.mass[i] * (s_.vx[i] * s_.vx[i] + s_.vy[i] * s_.vy[i]);
    if (s_.inv_inertia[i] > 0) e += 0.5 * s_.w[i] * s_.w[i] / s_.inv_inertia[i];
  }
  return e;
}

double Engine::elasticEnergy() const {
  double e = 0;
  forEachContact(PairView(s_, nl_), [&](const ListPair& p) {
    addPairElasticEnergy(cp_, friction_on_, p.cut - std::sqrt(p.r2), nl_.history[p.k], e);
  });
  return e;
}

EnergyLedger Engine::energy() const {
  EnergyLedger l = ledger_;
  l.kinetic = kineticEnergy();
  l.elastic = elasticEnergy();
  return l;
}

double Engine::currentMaxOverlap() const {
  double m = 0;
  forEachContact(PairView(s_, nl_), [&](const ListPair& p) { m = std::max(m, p.cut - std::sqrt(p.r2)); });
  return m;
}

double Engine::achievedPhi() const {
  double a = 0;
  for (int i = 0; i < s_.mobileEnd(); ++i) a += M_PI * s_.radius[i] * s_.radius[i];
  return a / scene_.derived.free_area;
}

// FNV-1a over positions, velocities, spins, the history of the pairs in
// contact (with their indices), the time and the intruder's image.
uint64_t Engine::stateHash() const {
  uint64_t h = kFnvOffset;
  auto mix = [&](const void* p, size_t bytes) { h = fnv1a(p, bytes, h); };
  for (const auto* v : {&s_.x, &s_.y, &s_.vx, &s_.vy, &s_.w}) mix(v->data(), v->size() * sizeof(double));
  // the tangential history of the pairs in contact, with their indices: the
  // list's other (zero) entries depend on when it was last rebuilt, which
  // does not change the dynamics (a restarted run rebuilds at another step)
  forEachPair(PairView(s_, nl_), [&](const ListPair& p) {
    if (nl_.history[p.k] == 0.0) return;
    const int32_t ij[2] = {p.i, p.j};
    mix(ij, sizeof ij);
    mix(&nl_.history[p.k], sizeof(double));
  });
  mix(&s_.time, sizeof(s_.time));
  mix(&s_.intruder_image, sizeof(s_.intruder_image));
  return h;
}

}  // namespace granular_drag
