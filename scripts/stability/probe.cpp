// stability probe: a small loop over the engine that prints a time series
// (step, sim time, relative energy residual, largest overlap now and seen,
// intruder velocity) every --every steps, for the long-run residual track
// and for time steps beyond the scene's dt_fraction <= 0.25.
//
// Not part of the package build: scripts/stability/build_probe.sh compiles
// it against a build folder's libgranular_drag_core.a and libgranular_drag_io.a.
//
//   probe --set KEY=VALUE ... --steps N --every K [--dt-fraction-unchecked F]
//
// --dt-fraction-unchecked F sets the engine's dt to F * t_c_min AFTER the
// scene has been validated with its own dt_fraction, i.e. it deliberately
// bypasses the scene's (0, 0.25] range so the integrator can be driven past
// its stability limit.  It reaches the private dt_ by the "#define private
// public" trick below: a diagnostic only, never do this in the package.
//
// Output: one JSON object per line ("row" records), then a final "end"
// record with the outcome: completed, health (HealthError message, step,
// particles) or refused (SceneError message).  Exit 0, 4 (health) or 2.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#define private public
#include "granular_drag/core/engine.h"
#undef private
#include "granular_drag/io/scene_file.h"

using namespace granular_drag;

namespace {
std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (c == '\n') {
      o += "\\n";
      continue;
    }
    o += c;
  }
  return o;
}
double num(double v) { return std::isfinite(v) ? v : 1e308; }
}  // namespace

int main(int argc, char** argv) {
  std::string scene_path;
  std::vector<std::string> sets;
  long long steps = 10000, every = 1000;
  double dt_unchecked = -1;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto need = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "probe: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--scene")
      scene_path = need();
    else if (a == "--set")
      sets.push_back(need());
    else if (a == "--steps")
      steps = std::atoll(need().c_str());
    else if (a == "--every")
      every = std::atoll(need().c_str());
    else if (a == "--dt-fraction-unchecked")
      dt_unchecked = std::atof(need().c_str());
    else {
      std::fprintf(stderr, "probe: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (every < 1) every = 1;
  SceneFile sf;
  try {
    if (!scene_path.empty()) sf = loadSceneFile(scene_path);
    for (const auto& s : sets) applyOverride(sf, s);
    validateSceneFile(sf);
    sf.scene.derive();
  } catch (const SceneError& e) {
    std::printf("{\"end\": \"refused\", \"error\": \"%s\"}\n", esc(e.what()).c_str());
    return 2;
  }
  Engine eng(sf.scene);
  if (dt_unchecked > 0) eng.dt_ = dt_unchecked * eng.scene().derived.t_c_min;
  eng.enableLedger(sf.run.ledger);
  std::printf("{\"start\": true, \"dt\": %.17g, \"t_c_min\": %.17g, \"n\": %d}\n", eng.dt(),
              eng.scene().derived.t_c_min, eng.state().size());
  std::fflush(stdout);
  long long done = 0;
  try {
    while (done < steps) {
      long long k = std::min(every, steps - done);
      eng.step(static_cast<int>(k));
      done += k;
      const EnergyLedger L = eng.energy();
      const IntruderState in = eng.intruder();
      std::printf(
          "{\"step\": %lld, \"t\": %.10g, \"residual\": %.6g, \"relative_residual\": %.6g, \"work_in\": "
          "%.6g, "
          "\"kinetic\": %.6g, \"overlap_now\": %.6g, \"overlap_seen\": %.6g, \"vx\": %.6g, \"x\": %.6g}\n",
          done, eng.time(), num(L.residual()), num(L.relativeResidual()), num(L.work_in), num(L.kinetic),
          num(eng.currentMaxOverlap()), num(eng.maxOverlapSeen()), num(in.vx), num(in.x));
      std::fflush(stdout);
    }
  } catch (const HealthError& e) {
    std::printf(
        "{\"end\": \"health\", \"error\": \"%s\", \"step\": %llu, \"t\": %.10g, \"overlap_seen\": %.6g}\n",
        esc(e.what()).c_str(), static_cast<unsigned long long>(e.step), e.time, num(eng.maxOverlapSeen()));
    return 4;
  }
  const EnergyLedger L = eng.energy();
  std::printf(
      "{\"end\": \"completed\", \"steps\": %lld, \"relative_residual\": %.6g, \"overlap_seen\": %.6g}\n",
      done, num(L.relativeResidual()), num(eng.maxOverlapSeen()));
  return 0;
}
