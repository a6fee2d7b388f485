// The health guard (engine.h, HealthError): the engine watches itself at
// negligible cost and stops, naming what happened, when and which
// particles, before anything non-finite is handed on.
//   - non-finite velocity: one add per particle in every half kick
//     (integrate.cpp) feeds a checksum; only when it is not finite is the
//     culprit searched for (checkFinite);
//   - overlap: the force kernels keep the largest overlap; only above
//     health.max_overlap is the pair searched for (checkOverlap);
//   - energy from nowhere (ledger on): every health.check_interval steps
//     and on request (checkHealthNow).
#include <cmath>
#include <cstdio>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/pairs.h"

namespace granular_drag {

void Engine::fail(const std::string& what, std::vector<int> particles) {
  char when[96];
  std::snprintf(when, sizeof when, " (step %llu, t = %.6g t0)", static_cast<unsigned long long>(s_.step),
                s_.time);
  failure_ = std::make_shared<HealthError>(what + when, s_.step, s_.time, std::move(particles));
  throw *failure_;
}

void Engine::checkFinite() {
  std::vector<int> bad;
  for (int i = 0; i < s_.mobileEnd(); ++i) {
    if (std::isfinite(s_.vx[i]) && std::isfinite(s_.vy[i]) && std::isfinite(s_.w[i]) &&
        std::isfinite(s_.x[i]) && std::isfinite(s_.y[i]))
      continue;
    if (bad.size() < 16) bad.push_back(i);
  }
  std::string list;
  for (int i : bad) list += (list.empty() ? "" : ", ") + std::to_string(i);
  fail("health: non-finite velocity or position of particle(s) " + list +
           " (0 is the intruder): the integration blew up; lower dt_fraction or the drive",
       bad);
}

void Engine::checkOverlap(double max_ov) {
  // Find the first pair in list order at the bound (rare path: only when
  // the bound is crossed).
  int bi = -1, bj = -1;
  forEachPair(PairView(s_, nl_), [&](const ListPair& p) {
    if (bi < 0 && p.cut - std::sqrt(p.r2) >= max_ov) {
      bi = p.i;
      bj = p.j;
    }
  });
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "health: overlap %.4g d between particles %d and %d exceeds health.max_overlap = %.4g d "
                "(0 is the intruder; indices above N are walls): contacts are too soft for this drive or dt "
                "is too large",
                max_ov, bi, bj, scene_.health.max_overlap);
  fail(buf, {bi, bj});
}

void Engine::checkEnergy() {
  // The residual against the energy put in (work by the drive and the
  // initial energy), not against what was dissipated: energy an unstable
  // integration creates is dissipated too, so a dissipation-relative
  // residual stays below one however bad it gets.  An honest residual is
  // 1e-5 .. 1e-3 of the work (docs/physics.md, "Energy ledger"; it was up to
  // 0.14 in long jammed runs before the bottom booking was fixed, issue 13),
  // so the default bound (1.0) catches only energy from nowhere.  An absolute floor of
  // 1e-6 kn d^2 per particle keeps round-off in a bed with nothing put in
  // (drag_force = 0) from reading as a blow-up.
  const EnergyLedger L = energy();
  const double put_in = std::fabs(L.work_in) + L.initial;
  const double res = std::fabs(L.residual());
  const double floor = 1e-6 * s_.mobileEnd();
  // (a residual that is not finite fails too: NaN compares false)
  if (!std::isfinite(res) || (res > floor && res > scene_.health.max_energy_residual * put_in)) {
    char buf[256];
    std::snprintf(
        buf, sizeof buf,
        "health: energy residual %.4g kn d^2 is %.3g of the energy put in (work %.4g, initial %.4g; bound "
        "health.max_energy_residual = %.3g): energy appears from nowhere; lower dt_fraction",
        L.residual(), put_in > 0 ? res / put_in : INFINITY, L.work_in, L.initial,
        scene_.health.max_energy_residual);
    fail(buf, {});
  }
}

void Engine::checkHealthNow() {
  if (failure_) throw *failure_;
  if (ledger_on_) checkEnergy();
}

}  // namespace granular_drag
