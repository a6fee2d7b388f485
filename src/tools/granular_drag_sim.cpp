// granular_drag_sim: the headless run tool.  No ROS master: prepares the
// packing, runs for the given sim time, records a bag with the node's topics
// and writes a JSON summary.  Ctrl-C (SIGINT) or SIGTERM stops cleanly: the
// bag is closed (indexed) and the summary says "interrupted": true.
#include <ros/time.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "granular_drag/io/checkpoint.h"
#include "granular_drag/core/collision.h"
#include "granular_drag/core/engine.h"
#include "granular_drag/ros/bag_recorder.h"
#include "granular_drag/io/output_rates.h"
#include "granular_drag/io/scene_file.h"
#include "granular_drag/io/summary.h"
#include "granular_drag/core/scheduler.h"
#include "granular_drag/ros/ros_conversions.h"
#include "progress.h"

using namespace granular_drag;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void onSignal(int) { g_stop = true; }

const char* kUsage =
    "usage: granular_drag_sim --scene FILE [options]\n"
    "  --scene FILE        scene YAML (config/paper_phi080.yaml, config/paper_phi075.yaml)\n"
    "  --set KEY=VALUE     override a scene key (repeatable), e.g. --set grains.n=500\n"
    "  --drag-force F      same as --set drag_force=F   [kn d]\n"
    "  --time T            same as --set run.time=T     [t0]\n"
    "  --seed S            same as --set seed=S\n"
    "  --bag PATH          record the rig's topics into a rosbag\n"
    "  --compress          LZ4-compress the bag\n"
    "  --summary PATH      write the JSON summary\n"
    "  --quiet             no progress output\n"
    "  --checkpoint PATH   save the full state at the end (also when interrupted)\n"
    "  --checkpoint-every T  and every T of sim time during the run [t0]\n"
    "  --resume PATH       continue from a checkpoint (its scene; --set may change\n"
    "                      run.* and output.* keys only); run.time more is simulated\n"
    "  --print-scene       print the resolved scene YAML and exit\n"
    "  --write-packing P   write the prepared packing (before the run) as text: one line\n"
    "                      per particle: index species diameter mass x y (species 0 small,\n"
    "                      1 large, 2 intruder, 3 wall), with the box in a header\n"
    "  --list-keys         print every scene key with type, units and range, and exit\n"
    "exit status: 0 done, 2 bad input, 3 cannot write output, 4 the engine's health\n"
    "guard stopped the run (NaN, overlap or energy bound), 130 interrupted\n";

struct Args {
  std::string scene, bag, summary, packing, checkpoint, resume;
  double checkpoint_every = 0;
  std::vector<std::string> sets;
  bool quiet = false, print_scene = false, list_keys = false, compress = false;
};

Args parse(int argc, char** argv) {
  Args a;
  auto need = [&](int& i) -> std::string {
    if (i + 1 >= argc) throw SceneError(std::string(argv[i]) + " needs a value\n" + kUsage);
    return argv[++i];
  };
  for (int i = 1; i < argc; ++i) {
    std::string s = argv[i];
    if (s == "--scene") a.scene = need(i);
    else if (s == "--set") a.sets.push_back(need(i));
    else if (s == "--drag-force") a.sets.push_back("drag_force=" + need(i));
    else if (s == "--time") a.sets.push_back("run.time=" + need(i));
    else if (s == "--seed") a.sets.push_back("seed=" + need(i));
    else if (s == "--bag") a.bag = need(i);
    else if (s == "--summary") a.summary = need(i);
    else if (s == "--write-packing") a.packing = need(i);
    else if (s == "--checkpoint") a.checkpoint = need(i);
    else if (s == "--resume") a.resume = need(i);
    else if (s == "--checkpoint-every") {
      const std::string v = need(i);
      char* end = nullptr;
      a.checkpoint_every = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(a.checkpoint_every > 0))
        throw SceneError("--checkpoint-every = '" + v + "' is not valid: a sim time > 0 [t0]");
    }
    else if (s == "--quiet") a.quiet = true;
    else if (s == "--compress") a.compress = true;
    else if (s == "--print-scene") a.print_scene = true;
    else if (s == "--list-keys") a.list_keys = true;
    else if (s == "-h" || s == "--help") {
      std::cout << kUsage;
      std::exit(0);
    } else {
      throw SceneError("unknown option '" + s + "'\n" + kUsage);
    }
  }
  return a;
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

}  // namespace

int main(int argc, char** argv) {
  Args args;
  SceneFile sf;
  std::unique_ptr<Engine> resumed;  // --resume: the checkpoint's engine
  try {
    args = parse(argc, argv);
    if (args.list_keys) {
      for (const auto& k : sceneKeys())
        std::cout << k.key << "\t" << k.type << "\t" << k.units << "\t" << k.range << "\t" << k.help << "\n";
      return 0;
    }
    if (!args.resume.empty() && !args.scene.empty())
      throw SceneError("--resume takes the scene from the checkpoint: drop --scene");
    if (!args.resume.empty()) {
      // the one resume policy (io/checkpoint.h): physics from the checkpoint,
      // --set may change run.* and output.* keys
      Resumed r = resumeRun(args.resume, args.sets);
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
  }
  if (args.print_scene) {
    std::cout << dumpSceneYaml(sf);
    return 0;
  }

  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::signal(SIGXFSZ, SIG_IGN);  // a file-size limit: writes fail (EFBIG) and are reported, not fatal
  ros::Time::init();

  const auto wall0 = std::chrono::steady_clock::now();
  std::unique_ptr<Engine> engine;
  if (resumed) {
    engine = std::move(resumed);
    if (!args.quiet)
      std::cerr << "resumed from " << args.resume << " at t = " << engine->time() << " t0, step " << engine->stepCount()
                << "\n";
  } else {
    try {
      if (!args.quiet) std::cerr << "preparing packing: N = " << sf.scene.grains.n << ", phi = " << sf.scene.phi
                                 << ", seed = " << sf.scene.seed << "\n";
      engine = std::make_unique<Engine>(sf.scene);
    } catch (const SceneError& e) {
      std::cerr << "granular_drag_sim: " << e.what() << "\n";
      return 2;
    }
  }
  const std::string scene_yaml = dumpSceneYaml(sf);
  Engine& e = *engine;
  const Scene& sc = e.scene();
  if (!args.quiet) {
    std::fprintf(stderr, "box %.3f x %.3f d, phi %.6f, dt %.6g t0 (t_c/%.0f), %d wall particles\n", sc.derived.Lx,
                 sc.derived.Ly, e.achievedPhi(), e.dt(), 1.0 / sc.dt_fraction, e.state().n_walls);
    for (const auto& p : sc.pairTypes())
      std::fprintf(stderr, "  e_n %-15s %.4f  (contact %.3f t0)\n", p.name.c_str(), p.e_n, p.t_contact);
  }
  e.enableLedger(sf.run.ledger);
  if (!args.packing.empty()) {
    std::FILE* f = std::fopen(args.packing.c_str(), "w");
    if (!f) {
      std::cerr << "granular_drag_sim: cannot write packing '" << args.packing << "'\n";
      return 3;
    }
    const State& s = e.state();
    std::fprintf(f, "# granular_drag packing: Lx %.17g Ly %.17g n_grains %d n_walls %d dt %.17g\n", s.Lx, s.Ly,
                 s.n_grains, s.n_walls, e.dt());
    std::fprintf(f, "# index species diameter mass x y\n");
    for (int i = 0; i < s.size(); ++i)
      std::fprintf(f, "%d %d %.17g %.17g %.17g %.17g\n", i, s.species[i], 2 * s.radius[i], s.mass[i], s.x[i], s.y[i]);
    std::fclose(f);
  }

  std::unique_ptr<BagRecorder> bag;
  try {
    if (!args.bag.empty()) bag = std::make_unique<BagRecorder>(args.bag, scene_yaml, args.compress);
  } catch (const std::exception& ex) {
    std::cerr << "granular_drag_sim: " << ex.what() << "\n";
    return 3;
  }

  // The run loop (core/scheduler.h): stress only when a bag records it.
  ExtraStops stops;
  if (args.checkpoint_every > 0)
    stops.checkpoint_every = std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(args.checkpoint_every / e.dt())));
  Scheduler sched(e, outputRates(sf.run), stops);
  const Wants wants{/*stress=*/bag != nullptr, /*markers=*/false, /*marker_contacts=*/false};
  std::vector<double> ts, vs;  // the intruder's v_x series, for the summary's steady-state speed
  const uint64_t total_steps = static_cast<uint64_t>(std::llround(sf.run.time / e.dt()));
  const uint64_t step0 = e.stepCount();
  Progress progress(static_cast<double>(total_steps), "steps", args.quiet);
  const auto run0 = std::chrono::steady_clock::now();
  std::string error;
  bool health_failure = false, output_failure = false;
  try {
    while (!g_stop && e.stepCount() - step0 < total_steps) {
      const StopEvents ev = sched.advance(e, wants, total_steps - (e.stepCount() - step0));
      if (ev.intruder) {
        const IntruderSample& is = sched.intruderSample();
        if (bag) bag->intruder(is);
        ts.push_back(simTime(is.time).toSec());  // the bag's stamp, as the analysis reads it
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
    output_failure = true;
  }
  const double run_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - run0).count();
  const uint64_t steps = e.stepCount() - step0;
  progress.finish(static_cast<double>(steps), g_stop ? "interrupted" : "");
  const size_t bag_messages = bag ? bag->messages() : 0;
  SteadyStats st = steadyState(ts, vs, sf.run.transient);
  if (bag) {
    try {
      bag->close();
    } catch (const std::exception& ex) {
      if (error.empty()) error = ex.what();
    }
  }

  if (!args.checkpoint.empty() && !health_failure) {
    try {
      saveCheckpoint(e, scene_yaml, args.checkpoint);
    } catch (const std::exception& ex) {
      if (error.empty()) error = ex.what();
    }
  }
  const EnergyLedger L = e.energy();
  JsonObject j;
  j.num("mean_speed", st.mean);
  j.num("speed_stderr", st.stderr_);
  j.num("transient", st.transient);
  j.num("speed_samples", static_cast<double>(st.samples));
  j.num("phi", e.achievedPhi());
  j.num("drag_force", e.dragForce());
  j.str("drive_mode", toString(e.driveMode()));
  j.num("seed", static_cast<double>(sc.seed));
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
  j.num("particle_steps_per_second", run_seconds > 0 ? steps * static_cast<double>(sc.grains.n + 1) / run_seconds : 0);
  j.num("bag_messages", static_cast<double>(bag_messages));
  j.raw("pair_types", pairTypesJson(sc));
  // e_t of a small grain on the intruder, averaged over impact parameters
  // (two-grain simulations with this scene's law and dt): Eq. 3 needs it.
  j.num("e_t", meanTangentialRestitution(sc, 1.0, sc.intruder.diameter));
  j.boolean("interrupted", g_stop.load());
  j.boolean("complete", !g_stop && error.empty() && steps == total_steps);
  if (!error.empty()) j.str("error", error);
  if (!args.summary.empty()) {
    try {
      j.writeAtomically(args.summary);
    } catch (const std::exception& ex) {
      std::cerr << "granular_drag_sim: " << ex.what() << "\n";
      return 3;
    }
  }
  if (!args.quiet) std::cerr << j.text();
  if (!error.empty()) {
    std::cerr << "granular_drag_sim: " << error << "\n";
    return health_failure ? 4 : output_failure ? 3 : 1;
  }
  return g_stop ? 130 : 0;
}
