// granular_drag_sim's checks before any work (sim_checks.h).
#include "sim_checks.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <iterator>
#include <string>

#include "granular_drag/core/collision.h"
#include "granular_drag/core/observables.h"
#include "granular_drag/io/checkpoint.h"
#include "granular_drag/io/file_checks.h"

namespace granular_drag {
namespace {

// The work a run may take without --force (docs/STABILITY.md).
constexpr double kMaxParticleSteps = 1e12;  // ~1 day at 1e7 particle-steps/s
constexpr double kBytesPerParticle =
    400;  // state, list, history, packing copies (measured ~200 while packing)
// a stress grid cell: 8 components in the field, the window handed out and
// the message written (3 x 64 B), and the fast method's smoothing scratch
constexpr double kBytesPerStressCell = 256;
// an intruder sample kept for the summary: time, x, v_x (3 doubles), and as
// much again while the vectors grow
constexpr double kBytesPerIntruderSample = 48;
// the stress grid's multiply-adds (core::stressCost) per particle-step of
// the limit: a particle-step is ~100 ns on one core (1e7/s), a deposit's
// or smoothing's multiply-add ~1 ns
constexpr double kStressOpsPerParticleStep = 100;
// terms a stress snapshot deposits per grain: its contacts (~1.25 a grain
// in the paper scene, each counted once) and the grain itself
constexpr double kStressTermsPerGrain = 2.3;

}  // namespace

// Every output before any work: a run never ends unable to save itself,
// and no output overwrites an input or another output, or the file another
// output is written to first (its staging name: a bag's PATH.active, the
// others' PATH.tmp): the second writer would silently destroy the first's
// file.  An output named through a symbolic link is written at its target.
// 0, or the exit status.
int checkOutputs(Args& args) {
  struct Named {
    const char* option;
    std::string& path;
    const char* staging;
  };
  const Named outs[] = {{"--bag", args.bag, ".active"},
                        {"--summary", args.summary, ".tmp"},
                        {"--checkpoint", args.checkpoint, ".tmp"},
                        {"--write-packing", args.packing, ".tmp"}};
  try {
    for (const Named& o : outs) o.path = resolveOutputLink(o.path, o.option);
  } catch (const FileError& e) {
    std::cerr << "granular_drag_sim: " << e.what() << "\n";
    return 3;
  }
  const Named ins[] = {{"--scene", args.scene, ""}, {"--resume", args.resume, ""}};
  for (size_t i = 0; i < std::size(outs); ++i) {
    if (outs[i].path.empty()) continue;
    for (const Named& in : ins)
      if (!in.path.empty() && sameFile(outs[i].path, in.path)) {
        std::cerr << "granular_drag_sim: " << outs[i].option << " '" << outs[i].path << "' is the file "
                  << in.option << " reads: it would be overwritten; name another output\n";
        return 2;
      }
    for (size_t j = 0; j < std::size(outs); ++j) {
      if (j == i || outs[j].path.empty()) continue;
      if (j < i && sameFile(outs[i].path, outs[j].path)) {
        std::cerr << "granular_drag_sim: " << outs[j].option << " and " << outs[i].option
                  << " name one file ('" << outs[i].path << "'): each output needs its own\n";
        return 2;
      }
      const std::string staged = outs[j].path + outs[j].staging;
      if (sameFile(outs[i].path, staged)) {
        std::cerr << "granular_drag_sim: " << outs[i].option << " '" << outs[i].path << "' is the file "
                  << outs[j].option << " is written to first ('" << staged
                  << "'): it would be overwritten; name another output\n";
        return 2;
      }
    }
  }
  try {
    if (!args.bag.empty()) checkOutputPath(args.bag, "bag", ".active");
    // a bag an interrupted run left (SIGKILL, power loss) is a recoverable
    // record: not overwritten by the next run
    if (struct stat st; !args.bag.empty() && ::stat((args.bag + ".active").c_str(), &st) == 0)
      throw FileError("bag '" + args.bag + "': '" + args.bag +
                      ".active' exists, a bag an interrupted run left (rosbag reindex recovers it): move or "
                      "remove it first");
    if (!args.summary.empty()) checkOutputPath(args.summary, "summary");
    if (!args.checkpoint.empty()) checkOutputPath(args.checkpoint, "checkpoint");
    if (!args.packing.empty()) checkOutputPath(args.packing, "packing file");
  } catch (const FileError& e) {
    std::cerr << "granular_drag_sim: " << e.what() << "\n";
    return 3;
  }
  return 0;
}

int checkBudget(const SceneFile& sf, const Args& args) {
  const bool force = args.force;
  Scene derived = sf.scene;  // a resumed scene is not derived yet
  derived.derive();
  if (args.checkpoint_every > 0 && args.checkpoint_every < derived.derived.dt) {
    std::cerr << "granular_drag_sim: --checkpoint-every " << args.checkpoint_every
              << " t0 is shorter than one step (dt = " << derived.derived.dt
              << " t0): give a sim time of at least one step\n";
    return 2;
  }
  const double n = sf.scene.grains.n + 1.0;
  const double steps = sf.run.time / derived.derived.dt;
  // and the summary's e_t: 16 two-grain collisions at the scene's dt
  const double et_work = 2.0 * meanTangentialRestitutionSteps(derived, 1.0, derived.intruder.diameter);
  // and the stress grid, computed where a bag records it (the scheduler's
  // default method, on the whole box)
  double stress_work = 0;
  if (!args.bag.empty() && sf.run.stress_rate > 0) {
    StressGridSpec g;
    g.cell = sf.run.stress_cell;
    g.kernel_width = sf.run.kernel_width;
    g.nx = static_cast<int>(std::min(2e9, std::ceil(derived.derived.Lx / g.cell)));
    g.ny = static_cast<int>(std::min(2e9, std::ceil(derived.derived.Ly / g.cell)));
    const StressCost c = stressCost(g, StressMethod::kFast, kStressTermsPerGrain * n);
    stress_work = (sf.run.time * sf.run.stress_sample_rate * c.per_snapshot +
                   sf.run.time * sf.run.stress_rate * c.per_window) /
                  kStressOpsPerParticleStep;
  }
  const double work = n * steps + et_work + stress_work;
  const double cells = sf.run.stress_rate > 0 ? std::ceil(derived.derived.Lx / sf.run.stress_cell) *
                                                    std::ceil(derived.derived.Ly / sf.run.stress_cell)
                                              : 0.0;
  // room for the checkpoint (a full disk is found now, not after the run)
  if (!args.checkpoint.empty()) {
    try {
      checkOutputPath(args.checkpoint, "checkpoint", ".tmp", checkpointBytes(static_cast<size_t>(n), 0));
    } catch (const FileError& e) {
      std::cerr << "granular_drag_sim: " << e.what() << "\n";
      return 3;
    }
  }
  const double samples = sf.run.time * sf.run.velocity_rate;
  const double mem = n * kBytesPerParticle + cells * kBytesPerStressCell + samples * kBytesPerIntruderSample,
               avail = memAvailableBytes();
  char msg[768];
  if (!(work <= kMaxParticleSteps)) {
    std::snprintf(
        msg, sizeof msg,
        "the run needs %.3g steps of %.0f particles, %.3g for e_t's two-grain collisions and %.3g for the "
        "stress grid = %.3g particle-steps (dt = %.3g t0, run.time = %.6g t0), more than the limit of %.0e "
        "(about %.3g days at 1e7 particle-steps/s): check dt_fraction, masses and run.time (and "
        "output.stress_cell, output.kernel_width and the stress rates), or give --force",
        steps, n, et_work, stress_work, work, derived.derived.dt, sf.run.time, kMaxParticleSteps,
        work / 1e7 / 86400);
    if (!force) {
      std::cerr << "granular_drag_sim: " << msg << "\n";
      return 2;
    }
  }
  if (std::isfinite(avail) && mem > avail) {
    std::snprintf(
        msg, sizeof msg,
        "the scene's %.0f particles, %.3g stress grid cells and %.3g intruder samples need about %.2f GiB "
        "(%.0f B a particle, %.0f B a cell, %.0f B a sample), more than the %.2f GiB available "
        "(/proc/meminfo MemAvailable): lower grains.n, raise output.stress_cell (or output.stress_rate = 0), "
        "lower output.velocity_rate or run.time, or give --force",
        n, cells, samples, mem / 1073741824.0, kBytesPerParticle, kBytesPerStressCell,
        kBytesPerIntruderSample, avail / 1073741824.0);
    if (!force) {
      std::cerr << "granular_drag_sim: " << msg << "\n";
      return 2;
    }
  }
  return 0;
}

}  // namespace granular_drag
