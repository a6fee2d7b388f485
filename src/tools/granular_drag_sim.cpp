// granular_drag_sim: the headless run tool.  No ROS master: prepares the
// packing, runs for the given sim time, records a bag with the node's topics
// and writes a JSON summary.  Ctrl-C (SIGINT) or SIGTERM stops cleanly: the
// bag is closed (indexed) and the summary says "interrupted": true, in every
// phase (packing, stepping, writing) within ~0.1 s; a second signal exits at
// once.  Inputs are checked (regular file, size) before they are parsed,
// outputs before packing starts (docs/STABILITY.md).
#include <ros/time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "granular_drag/core/collision.h"
#include "granular_drag/core/engine.h"
#include "granular_drag/core/packing.h"
#include "granular_drag/core/scheduler.h"
#include "granular_drag/io/checkpoint.h"
#include "granular_drag/io/file_checks.h"
#include "granular_drag/io/output_rates.h"
#include "granular_drag/io/packing_file.h"
#include "granular_drag/io/scene_file.h"
#include "granular_drag/io/summary.h"
#include "granular_drag/ros/bag_recorder.h"
#include "granular_drag/ros/ros_conversions.h"
#include "progress.h"
#include "sim_checks.h"
#include "sim_options.h"

using namespace granular_drag;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void onSignal(int) {
  if (g_stop.exchange(true)) {  // the second signal: now, saying what is left (write(2): signal-safe)
    static const char msg[] =
        "\ngranular_drag_sim: a second signal: stopped at once; a bag being written is left as PATH.active "
        "(rosbag reindex reads it), a checkpoint or summary being written as PATH.tmp (incomplete: remove "
        "it)\n";
    if (::write(2, msg, sizeof msg - 1) < 0) {
    }
    _exit(130);
  }
}

std::string pairTypesJson(const Scene& sc) {
  std::string o = "{";
  bool first = true;
  for (const auto& p : sc.pairTypes()) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s\"%s\": {\"e_n\": %.6f, \"t_contact\": %.6f, \"m_eff\": %.6f}",
                  first ? "" : ", ", p.name.c_str(), p.e_n, p.t_contact, p.m_eff);
    o += buf;
    first = false;
  }
  return o + "}";
}

// --resume's hook (io/checkpoint.h): honours a stop request and, for a file
// that takes more than a moment, talks like the packing's hook below.
LoadProgress loadHook(bool quiet) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool tty = isatty(fileno(stderr)) != 0;
  return [t0, last = t0, quiet, tty](const char* pass, uint64_t done, uint64_t total) mutable {
    if (g_stop) return false;
    const auto now = std::chrono::steady_clock::now();
    if (!quiet && std::chrono::duration<double>(now - last).count() >= (tty ? 0.5 : 3.0)) {
      last = now;
      std::fprintf(stderr, "%sloading checkpoint: %s %.2f of %.2f GiB, elapsed %.0f s%s", tty ? "\r" : "",
                   pass, done / 1073741824.0, total / 1073741824.0,
                   std::chrono::duration<double>(now - t0).count(), tty ? "\033[K" : "\n");
      std::fflush(stderr);
    }
    return true;
  };
}

// 0 if what went to stdout is all there (a full disk, a closed stdout or
// /dev/full would lose it without a word), else 3 after saying so.
int stdoutWritten(const char* what) {
  std::cout.flush();
  if (std::cout) return 0;
  std::cerr << "granular_drag_sim: writing " << what
            << " to stdout failed (closed, a full disk or a file-size "
            << "limit?)\n";
  return 3;
}

}  // namespace

int run(int argc, char** argv) {
  // first of all, so that loading and packing are interruptible too
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::signal(SIGHUP, onSignal);  // a closed terminal: stop as on Ctrl-C, closing the outputs
  std::signal(SIGPIPE, SIG_IGN);  // a closed progress pipe (| head): writes fail, the run goes on
  std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit: writes fail (EFBIG) and are reported, not fatal
  Args args;
  SceneFile sf;
  std::unique_ptr<Engine> resumed;  // --resume: the checkpoint's engine
  try {
    args = parse(argc, argv);
    if (args.list_keys) {
      for (const auto& k : sceneKeys())
        std::cout << k.key << "\t" << k.type << "\t" << k.units << "\t" << k.range << "\t" << k.help << "\n";
      return stdoutWritten("the key list");
    }
    if (!args.resume.empty() && !args.scene.empty())
      throw SceneError("--resume takes the scene from the checkpoint: drop --scene");
    if (!args.print_scene) {
      const int rc = checkOutputs(args);  // before any work, the checkpoint's load included
      if (rc) return rc;
    }
    if (!args.resume.empty()) {
      // the one resume policy (io/checkpoint.h): physics from the checkpoint,
      // --set may change run.*, output.* and compute.* keys
      if (!args.quiet) std::cerr << "loading checkpoint " << args.resume << "\n";
      Resumed r = resumeRun(args.resume, args.sets, loadHook(args.quiet));
      sf = std::move(r.scene);
      resumed = std::move(r.engine);
    } else {
      if (!args.scene.empty()) sf = loadSceneFile(args.scene);
      for (const auto& s : args.sets) applyOverride(sf, s);
      validateSceneFile(sf);
      sf.scene.derive();
    }
  } catch (const SceneError& e) {
    std::cerr << "granular_drag_sim: " << e.what() << "\n";
    return 2;
  } catch (const CheckpointError& e) {
    std::cerr << "granular_drag_sim: " << e.what() << "\n";
    return 2;
  } catch (const CheckpointCancelled&) {
    std::cerr << "\ngranular_drag_sim: interrupted while loading the checkpoint: nothing was simulated or "
                 "written\n";
    return 130;
  }
  if (args.print_scene) {
    std::cout << dumpSceneYaml(sf);
    return stdoutWritten("the scene");
  }

  if (const std::string w = sceneWarnings(sf); !w.empty())
    std::cerr << "granular_drag_sim: warning: " << w << "\n";
  if (!args.drag_force.empty() && sf.scene.drive.mode != DriveMode::Force)
    std::cerr << "granular_drag_sim: warning: --drag-force " << args.drag_force
              << " has no effect with drive.mode = " << toString(sf.scene.drive.mode)
              << (sf.scene.drive.mode == DriveMode::Velocity ? " (the intruder moves at drive.velocity)"
                                                             : " (the intruder is held in place)")
              << "; the summary's drag_force is that unused value\n";
  if (sf.keys_in_file == 0)
    std::cerr << "granular_drag_sim: warning: scene file " << args.scene
              << " sets no key (it is empty, only comments or {}): every key takes its default\n";

  // absurd work or memory: refused with the estimate unless --force
  if (const int rc = checkBudget(sf, args)) return rc;

  ros::Time::init();

  const auto wall0 = std::chrono::steady_clock::now();
  std::unique_ptr<Engine> engine;
  if (resumed) {
    engine = std::move(resumed);
    if (!args.quiet)
      std::cerr << "resumed from " << args.resume << " at t = " << engine->time() << " t0, step "
                << engine->stepCount() << "\n";
  } else {
    try {
      if (!args.quiet)
        std::cerr << "preparing packing: N = " << sf.scene.grains.n << ", phi = " << sf.scene.phi
                  << ", seed = " << sf.scene.seed << "\n";
      // the packing's hook: honours a stop request and talks every few
      // seconds.  It owns what it reads: the engine keeps a copy in its scene.
      Scene scene = sf.scene;
      const auto pack0 = std::chrono::steady_clock::now();
      const bool quiet = args.quiet, tty = isatty(fileno(stderr)) != 0;
      scene.packing.progress = [pack0, last = pack0, quiet, tty](const PackingProgress& p) mutable {
        if (g_stop) return false;
        const auto now = std::chrono::steady_clock::now();
        if (!quiet && std::chrono::duration<double>(now - last).count() >= (tty ? 0.5 : 3.0)) {
          last = now;
          std::fprintf(stderr, "%spacking: %s, elapsed %.0f s%s", tty ? "\r" : "",
                       packingProgressText(p).c_str(), std::chrono::duration<double>(now - pack0).count(),
                       tty ? "\033[K" : "\n");
          std::fflush(stderr);
        }
        return true;
      };
      engine = std::make_unique<Engine>(scene);
      if (!quiet && tty) std::fprintf(stderr, "\n");
    } catch (const SceneError& e) {
      std::cerr << "granular_drag_sim: " << e.what() << "\n";
      return 2;
    } catch (const PackingCancelled&) {
      std::cerr << "\ngranular_drag_sim: interrupted while packing: nothing was simulated or written\n";
      return 130;
    }
  }
  const std::string scene_yaml = dumpSceneYaml(sf);
  Engine& e = *engine;
  const Scene& sc = e.scene();
  if (!args.quiet) {
    std::fprintf(stderr, "box %.3f x %.3f d, phi %.6f, dt %.6g t0 (t_c/%.0f), %d wall particles\n",
                 sc.derived.Lx, sc.derived.Ly, e.achievedPhi(), e.dt(), 1.0 / sc.dt_fraction,
                 e.state().n_walls);
    for (const auto& p : sc.pairTypes())
      std::fprintf(stderr, "  e_n %-15s %.4f  (contact %.3f t0)\n", p.name.c_str(), p.e_n, p.t_contact);
  }
  e.enableLedger(sf.run.ledger);
  if (!args.packing.empty()) {
    try {
      writePackingFile(e.state(), e.dt(), args.packing, [] { return g_stop.load(); });
    } catch (const FileError& ex) {
      std::cerr << "granular_drag_sim: " << ex.what() << "\n";
      return 3;
    } catch (const PackingFileCancelled&) {
      std::cerr << "granular_drag_sim: interrupted while writing the packing file: nothing was simulated or "
                   "written\n";
      return 130;
    }
  }

  std::unique_ptr<BagRecorder> bag;
  try {
    if (!args.bag.empty()) bag = std::make_unique<BagRecorder>(args.bag, scene_yaml, args.compress);
  } catch (const std::exception& ex) {
    std::cerr << "granular_drag_sim: " << ex.what() << "; nothing was simulated, no summary written\n";
    return 3;
  }

  // The run loop (core/scheduler.h): stress only when a bag records it.
  ExtraStops stops;
  if (args.checkpoint_every > 0)
    stops.checkpoint_every =
        std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(args.checkpoint_every / e.dt())));
  Scheduler sched(e, outputRates(sf.run), stops);
  const Wants wants{/*stress=*/bag != nullptr, /*markers=*/false, /*marker_contacts=*/false};
  // the intruder's series (x unwrapped, v_x), for the summary's steady-state
  // speed, last-half speed and drive.schedule segments
  std::vector<double> ts, xs, vs;
  const uint64_t total_steps = static_cast<uint64_t>(std::llround(sf.run.time / e.dt()));
  const uint64_t step0 = e.stepCount();
  const double t_run0 = e.time();  // a resumed run starts where its checkpoint was
  Progress progress(static_cast<double>(total_steps), "steps", args.quiet);
  const auto run0 = std::chrono::steady_clock::now();
  std::string error;
  bool health_failure = false;  // else an error is writing an output (exit 3)
  // every failure is reported, not only the first (a bag that failed does
  // not hide what became of the checkpoint)
  const auto addError = [&error](const std::string& what) { error += (error.empty() ? "" : "; ") + what; };
  // Steps per advance() capped so that one takes ~kSliceSeconds of wall time
  // whatever the output rates: a stop request is seen within ~0.1 s.
  constexpr double kSliceSeconds = 0.05;
  uint64_t slice = 16;
  try {
    while (!g_stop && e.stepCount() - step0 < total_steps) {
      const auto a0 = std::chrono::steady_clock::now();
      const StopEvents ev = sched.advance(e, wants, std::min(slice, total_steps - (e.stepCount() - step0)));
      const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - a0).count();
      if (ev.steps > 0) {
        const double per_step = std::max(took, 1e-7) / static_cast<double>(ev.steps);
        slice = static_cast<uint64_t>(std::clamp(kSliceSeconds / per_step, 1.0, 1e6));
      }
      if (ev.intruder) {
        const IntruderSample& is = sched.intruderSample();
        if (bag) bag->intruder(is);
        ts.push_back(simTime(is.time).toSec());  // the bag's stamp, as the analysis reads it
        xs.push_back(is.state.x);
        vs.push_back(is.state.vx);
      }
      if (ev.stress && bag) bag->stress(sched.stressWindow());
      if (ev.checkpoint && !args.checkpoint.empty()) saveCheckpoint(e, scene_yaml, args.checkpoint);
      char extra[96];
      std::snprintf(extra, sizeof extra, "t=%.0f v=%.4f", e.time(), e.intruder().vx);
      progress.update(static_cast<double>(e.stepCount() - step0), extra);
    }
    e.checkHealthNow();  // the energy check also for runs shorter than health.check_interval
  } catch (const HealthError& ex) {
    // the engine stopped itself; nothing of the failing step was recorded
    error = ex.what();
    health_failure = true;
  } catch (const std::exception& ex) {
    error = ex.what();  // writing the bag or a checkpoint failed (e.g. disk full)
  }
  const double run_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - run0).count();
  const uint64_t steps = e.stepCount() - step0;
  const bool stopped_stepping = g_stop;
  progress.finish(static_cast<double>(steps), g_stop ? "interrupted" : "");
  const size_t bag_messages = bag ? bag->messages() : 0;
  // run.transient counts from the run's start, as run.time does (on
  // --resume, from the checkpoint's time, not from 0)
  SteadyStats st = steadyState(ts, vs, sf.run.transient >= 0 ? t_run0 + sf.run.transient : sf.run.transient);
  if (bag) {
    try {
      bag->close();
    } catch (const std::exception& ex) {
      if (error.find(ex.what()) == std::string::npos) addError(ex.what());
    }
  }

  if (!args.checkpoint.empty()) {
    if (health_failure) {
      addError("no final checkpoint written to '" + args.checkpoint + "': the state failed its health check");
    } else {
      // a large bed's checkpoint takes a second or more (2e6 grains: ~360 MB,
      // 1-1.7 s here), after Ctrl-C too: say what the wait is
      const double bytes = kCheckpointBytesPerParticle * e.state().size();
      if (!args.quiet && bytes > 64e6)
        std::fprintf(stderr, "granular_drag_sim: writing the final checkpoint %s (~%.0f MB)\n",
                     args.checkpoint.c_str(), bytes / 1e6);
      try {
        saveCheckpoint(e, scene_yaml, args.checkpoint);
      } catch (const std::exception& ex) {
        if (error.find(ex.what()) == std::string::npos) addError(ex.what());  // a periodic save's, once
      }
    }
  }
  const EnergyLedger L = e.energy();
  JsonObject j;
  j.num("mean_speed", st.mean);
  j.num("speed_stderr", st.stderr_);
  j.num("transient", st.transient);
  j.num("speed_samples", static_cast<double>(st.samples));
  j.num("last_half_speed", lastHalfSpeed(ts, xs));
  j.num("phi", e.achievedPhi());
  j.num("drag_force", e.dragForce());
  j.str("drive_mode", toString(e.driveMode()));
  j.raw("seed", std::to_string(sc.seed));  // an integer: a double would round seeds above 2^53
  j.num("n_grains", sc.grains.n);
  j.num("intruder_diameter", sc.intruder.diameter);
  j.num("dt", e.dt());
  j.num("sim_time", e.time());
  j.num("max_overlap", e.maxOverlapSeen());
  j.num("energy_residual", sf.run.ledger ? L.relativeResidual() : NAN);
  j.num("work_in", L.work_in);
  j.num("intruder_x", e.intruder().x);
  j.num("steps", static_cast<double>(steps));
  j.num("step_count", static_cast<double>(e.stepCount()));
  {
    char hash[32];
    std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(e.stateHash()));
    j.str("state_hash", hash);
  }
  j.num("wall_seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
  j.num("run_seconds", run_seconds);
  j.num("particle_steps_per_second",
        run_seconds > 0 ? steps * static_cast<double>(sc.grains.n + 1) / run_seconds : 0);
  j.num("bag_messages", static_cast<double>(bag_messages));
  j.raw("pair_types", pairTypesJson(sc));
  {
    const DriveSchedule sched = sc.driveSchedule();
    if (!sched.empty()) {
      // moved = 1 d: far above the elastic give of a jammed bed (~1e-2 d)
      constexpr double kMoveDistance = 1.0;
      j.num("schedule_move_distance", kMoveDistance);
      j.raw("schedule", scheduleSegmentsJson(scheduleSegments(sched, e.time(), ts, xs, vs, kMoveDistance)));
    }
  }
  // e_t of a small grain on the intruder, averaged over impact parameters
  // (two-grain simulations with this scene's law and dt): Eq. 3 needs it.
  {
    // its two-grain runs are guarded by the scene's health bounds too: a
    // tight health.max_overlap may stop them (then e_t is unknown, not a crash)
    // (and a stop request: then e_t is NaN, and "interrupted" says why)
    double e_t = NAN;
    try {
      if (!g_stop)
        e_t = meanTangentialRestitution(sc, 1.0, sc.intruder.diameter, 16, [] { return g_stop.load(); });
    } catch (const std::exception&) {
    }
    j.num("e_t", e_t);
  }
  // interrupted: a stop request cut something (the stepping, or e_t after
  // it); complete: every step ran and every output was written
  j.boolean("interrupted", g_stop.load());
  j.boolean("complete", !stopped_stepping && error.empty() && steps == total_steps);
  if (!error.empty()) j.str("error", error);
  if (!args.summary.empty()) {
    try {
      j.writeAtomically(args.summary);
    } catch (const std::exception& ex) {
      // the results are not lost: the summary goes to stdout (if that
      // fails too, the summary still goes to stderr below, unless --quiet)
      std::cout << j.text() << std::flush;
      std::cerr << "granular_drag_sim: " << ex.what()
                << (std::cout ? ": the summary is on stdout instead\n"
                              : ", and writing it to stdout failed too: it follows here\n");
      if (!std::cout) std::cerr << j.text();
      if (!error.empty()) std::cerr << "granular_drag_sim: " << error << "\n";
      return 3;
    }
  }
  if (!args.quiet) std::cerr << j.text();
  if (!error.empty()) {
    std::cerr << "granular_drag_sim: " << error << "\n";
    return health_failure ? 4 : 3;  // every other failure of the run is writing an output
  }
  return g_stop ? 130 : 0;
}

int main(int argc, char** argv) {
  // Whatever escapes run() is reported, never an abort: input problems
  // (also memory for an input) are exit 2.
  try {
    return run(argc, argv);
  } catch (const std::bad_alloc&) {
    std::cerr << "granular_drag_sim: out of memory (an input too large for this machine?)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "granular_drag_sim: " << e.what() << "\n";
    return 2;
  }
}
