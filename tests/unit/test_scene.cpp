// Scene validation and scene files: every bad input names its key, value
// and range; overrides reach nested keys; the dump round-trips.
#include <gtest/gtest.h>
#include <sched.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <string>

#include "granular_drag/core/scene.h"
#include "granular_drag/io/scene_file.h"

using namespace granular_drag;

namespace {
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Scene, DefaultsDeriveThePaperScene) {
  Scene sc;
  sc.derive();
  EXPECT_DOUBLE_EQ(sc.derived.intruder_mass, 100.0);
  EXPECT_DOUBLE_EQ(sc.derived.m_large, 1.96);
  EXPECT_EQ(sc.derived.n_small + sc.derived.n_large, 2000);
  EXPECT_NEAR(sc.derived.Lx / sc.derived.Ly, 1.0, 0.02);
  EXPECT_NEAR(sc.derived.dt, sc.derived.t_c_min / 25, 1e-15);
  EXPECT_NEAR(restitution(sc.contact.kn, sc.derived.eta_n, 0.5), 0.8, 1e-10);
  EXPECT_DOUBLE_EQ(sc.derived.eta_t, sc.derived.eta_n);
  EXPECT_EQ(sc.pairTypes().size(), 7u);
}

TEST(Scene, OutOfRangeValuesNameKeyValueAndRange) {
  struct Case {
    std::function<void(Scene&)> set;
    const char* key;
  };
  std::vector<Case> cases = {
      {[](Scene& s) { s.phi = 0.95; }, "phi"},
      {[](Scene& s) { s.phi = std::nan(""); }, "phi"},
      {[](Scene& s) { s.contact.kn = -1; }, "contact.kn"},
      {[](Scene& s) { s.intruder.diameter = 0.5; }, "intruder.diameter"},
      {[](Scene& s) { s.dt_fraction = 0.5; }, "dt_fraction"},
      {[](Scene& s) { s.contact.e_n = 1.5; }, "contact.e_n"},
      {[](Scene& s) { s.grains.n = 0; }, "grains.n"},
      {[](Scene& s) { s.drag_force = std::numeric_limits<double>::infinity(); }, "drag_force"},
      {[](Scene& s) { s.walls.spacing = 3.0; }, "walls.spacing"},
  };
  for (auto& c : cases) {
    Scene s;
    c.set(s);
    std::string msg = errorOf([&] { s.derive(); });
    EXPECT_NE(msg.find(c.key), std::string::npos) << msg;
    EXPECT_NE(msg.find("valid"), std::string::npos) << msg;
  }
  Scene small;
  small.grains.n = 20;  // a box too small for D = 10
  EXPECT_NE(errorOf([&] { small.derive(); }).find("too small"), std::string::npos);
}

TEST(SceneFile, ParsesNestedKeysAndOverrides) {
  SceneFile sf = parseSceneYaml("phi: 0.75\ngrains:\n  n: 500\ncontact:\n  eta_n: 0.1\n");
  EXPECT_DOUBLE_EQ(sf.scene.phi, 0.75);
  EXPECT_EQ(sf.scene.grains.n, 500);
  EXPECT_DOUBLE_EQ(sf.scene.contact.eta_n, 0.1);
  applyOverride(sf, "phi=0.8");
  applyOverride(sf, "grains.size_ratio=1.2");
  applyOverride(sf, "drive.mode=velocity");
  applyOverride(sf, "intruder.mass=auto");
  EXPECT_DOUBLE_EQ(sf.scene.phi, 0.8);
  EXPECT_DOUBLE_EQ(sf.scene.grains.size_ratio, 1.2);
  EXPECT_EQ(sf.scene.drive.mode, DriveMode::Velocity);
  EXPECT_LT(sf.scene.intruder.mass, 0);
}

TEST(SceneFile, RejectsUnknownKeysWrongTypesAndBadYaml) {
  EXPECT_NE(errorOf([] { parseSceneYaml("phii: 0.8"); }).find("unknown key 'phii'"), std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("grains:\n  nn: 3"); }).find("grains.nn"), std::string::npos);
  // a group given a value, and a key given a mapping, say which (both read "unknown key")
  for (const char* doc : {"grains: 5", "grains: ~", "grains: []"})
    EXPECT_NE(errorOf([&] {
                parseSceneYaml(doc);
              }).find("'grains' is a group of keys (grains.n, grains.size_ratio, grains.small_fraction)"),
              std::string::npos)
        << doc;
  EXPECT_NE(errorOf([] { parseSceneYaml("phi: {a: 1}"); }).find("phi must be a scalar, not a mapping"),
            std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("phi: abc"); }).find("phi = 'abc' is not a number"),
            std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("grains:\n  n: 2.5"); }).find("integer"), std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("phi: [1, 2]"); }).find("scalar"), std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("phi: 0.8\n  bad: : :"); }).find("YAML"), std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("- 1\n- 2"); }).find("mapping"), std::string::npos);
  // yaml-cpp's "illegal map value" for a tab in an indentation, with the line named
  EXPECT_NE(errorOf([] {
              parseSceneYaml("phi: 0.8\ngrains:\n\tn: 300\n");
            }).find("line 3 is indented with a tab: YAML indents with spaces only"),
            std::string::npos)
      << errorOf([] { parseSceneYaml("phi: 0.8\ngrains:\n\tn: 300\n"); });
  EXPECT_EQ(errorOf([] { parseSceneYaml("phi: 0.8\n  bad: : :"); }).find("tab"), std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("drive:\n  mode: fly"); }).find("drive.mode"), std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("seed: -3"); }).find("seed"), std::string::npos);
  SceneFile sf;
  EXPECT_NE(errorOf([&] { applyOverride(sf, "phi"); }).find("key=value"), std::string::npos);
  EXPECT_NE(errorOf([&] { applyOverride(sf, "nope=1"); }).find("unknown key"), std::string::npos);
  // decimal only (stod read 0x10 as 16, while the integer keys refuse hex), and a number out of a
  // double's range is said to be that, not "not a number"
  EXPECT_NE(errorOf([&] { applyOverride(sf, "run.time=0x10"); }).find("is not a decimal number"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { applyOverride(sf, "run.time=1e400"); }).find("is not a number a double holds"),
            std::string::npos);
  // a long bad value is shown cut, with its length (a 10 MB line was echoed whole)
  const std::string e = errorOf([] { parseSceneYaml("phi: " + std::string(100000, '1') + "x"); });
  EXPECT_LT(e.size(), 400u) << e.size();
  EXPECT_NE(e.find("... (100001 characters)"), std::string::npos) << e;
  EXPECT_NE(errorOf([] { loadSceneFile("/nonexistent/x.yaml"); }).find("cannot be read"), std::string::npos);
  sf.run.time = -1;
  EXPECT_NE(errorOf([&] { validateSceneFile(sf); }).find("run.time"), std::string::npos);
}

// A rate above one per step cannot be delivered (one stop per step at most):
// refused by validation, naming the key, its value and the limit 1/dt.
// More threads than the cores the process may run on is valid (the same
// bits) but slow: a warning names the key, both counts and the bound.
// An unknown key names the key it is near (case, blanks, or at most two
// edits), and a key of a megabyte is not echoed whole.
TEST(SceneFile, UnknownKeysGetASuggestionAndAreShownShort) {
  auto set = [](const std::string& k) {
    return errorOf([&] {
      SceneFile sf;
      setKey(sf, k, "5");
    });
  };
  EXPECT_NE(set("grain.n").find("unknown key 'grain.n': did you mean grains.n?"), std::string::npos);
  EXPECT_NE(set("grains.N").find("did you mean grains.n?"), std::string::npos);
  EXPECT_NE(set(" phi").find("did you mean phi?"), std::string::npos);
  EXPECT_EQ(set("frobnicate").find("did you mean"), std::string::npos);
  EXPECT_NE(errorOf([] { parseSceneYaml("grains:\n  nn: 3"); }).find("did you mean grains.n?"),
            std::string::npos);
  const std::string huge = set(std::string(1000000, 'k'));
  EXPECT_NE(huge.find("(1000000 characters)"), std::string::npos);
  EXPECT_LT(huge.size(), 4000u);
  EXPECT_LT(errorOf([] { parseSceneYaml("? " + std::string(100000, 'k') + "\n: 1\n"); }).size(), 4000u);
}

// A health bound at or below the packing's own tolerance stopped the run
// at its first check, blaming the contacts (exit 4): now refused up front.
TEST(Scene, AHealthOverlapBoundBelowThePackingsIsRefused) {
  Scene sc;
  sc.health.max_overlap = 5e-5;
  const std::string why = errorOf([&] { sc.validate(); });
  EXPECT_NE(why.find("health.max_overlap"), std::string::npos) << why;
  EXPECT_NE(why.find("packing.max_overlap"), std::string::npos) << why;
  sc.health.max_overlap = 2e-4;
  EXPECT_NO_THROW(sc.validate());
}

TEST(SceneFile, MoreThreadsThanCoresIsAWarning) {
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof set, &set), 0);
  const int cores = CPU_COUNT(&set);
  SceneFile sf;
  EXPECT_EQ(sceneWarnings(sf), "");  // one thread
  sf.scene.compute.threads = cores;
  EXPECT_EQ(sceneWarnings(sf), "");
  sf.scene.compute.threads = cores + 1;
  const std::string w = sceneWarnings(sf);
  EXPECT_NE(
      w.find("compute.threads = " + std::to_string(cores + 1) + " is more than the " + std::to_string(cores)),
      std::string::npos)
      << w;
  EXPECT_NE(w.find("set compute.threads <= " + std::to_string(cores)), std::string::npos) << w;
}

TEST(SceneFile, AVelocityOutsideVelocityModeIsAWarning) {
  SceneFile sf;
  sf.scene.drive.velocity = 0.05;  // force mode, the default: never read
  EXPECT_EQ(sceneWarnings(sf),
            "drive.velocity = 0.05 has no effect with drive.mode = force: set drive.mode = velocity to "
            "prescribe it");
  sf.scene.drive.mode = DriveMode::Held;
  EXPECT_NE(sceneWarnings(sf).find("drive.mode = held"), std::string::npos);
  sf.scene.drive.mode = DriveMode::Velocity;  // read
  EXPECT_EQ(sceneWarnings(sf), "");
  sf.scene.drive.mode = DriveMode::Force;
  sf.scene.drive.velocity = 0;  // the default
  EXPECT_EQ(sceneWarnings(sf), "");
}

TEST(SceneFile, RatesAboveOnePerStepAreRefused) {
  SceneFile sf;
  Scene sc = sf.scene;
  sc.derive();
  const double per_step = 1.0 / sc.derived.dt;
  sf.run.velocity_rate = 0.99 * per_step;
  validateSceneFile(sf);  // below one per step: fine
  sf.run.velocity_rate = 2.0 * per_step;
  const std::string err = errorOf([&] { validateSceneFile(sf); });
  EXPECT_NE(err.find("output.velocity_rate"), std::string::npos) << err;
  EXPECT_NE(err.find("above one per step"), std::string::npos) << err;
  char limit[64];
  std::snprintf(limit, sizeof limit, "at most 1/dt = %.6g /t0", per_step);
  EXPECT_NE(err.find(limit), std::string::npos) << err;
  sf.run.velocity_rate = 2.0;
  sf.run.stress_sample_rate = 2.0 * per_step;
  EXPECT_NE(errorOf([&] { validateSceneFile(sf); }).find("output.stress_sample_rate"), std::string::npos);
  // the message rate too, which a coarse step brings inside the key's range [0, 10] (the scheduler
  // would deliver one window a step, quietly fewer than asked)
  sf.run.stress_sample_rate = 1.0;
  sf.scene.dt_fraction = 0.08;
  sc = sf.scene;
  sc.derive();
  ASSERT_LT(1.0 / sc.derived.dt, 10.0);
  sf.run.stress_rate = 0.99 / sc.derived.dt;
  validateSceneFile(sf);
  sf.run.stress_rate = 10.0;
  const std::string err2 = errorOf([&] { validateSceneFile(sf); });
  EXPECT_NE(err2.find("output.stress_rate = 10 is above one per step"), std::string::npos) << err2;
}

TEST(SceneFile, DumpRoundTrips) {
  SceneFile sf;
  applyOverride(sf, "phi=0.77");
  applyOverride(sf, "contact.mu=0.25");
  applyOverride(sf, "seed=18446744073709551615");
  SceneFile back = parseSceneYaml(dumpSceneYaml(sf));
  EXPECT_DOUBLE_EQ(back.scene.phi, 0.77);
  EXPECT_DOUBLE_EQ(back.scene.contact.mu, 0.25);
  EXPECT_EQ(back.scene.seed, 18446744073709551615ull);
  EXPECT_EQ(dumpSceneYaml(back), dumpSceneYaml(sf));
}

TEST(SceneFile, ShippedScenesLoadAndValidate) {
  for (const char* f : {"paper_phi075.yaml", "paper_phi080.yaml"}) {
    SceneFile sf = loadSceneFile(std::string(GD_SOURCE_DIR) + "/config/" + f);
    validateSceneFile(sf);
    Scene s = sf.scene;
    s.derive();
    EXPECT_EQ(s.grains.n, 2000);
    EXPECT_DOUBLE_EQ(s.contact.mu, 0.3);
    EXPECT_DOUBLE_EQ(s.bottom.g, 1e-4);
  }
}

// Pair types (docs/physics.md, "Linear spring-dashpot facts"): m_eff =
// m_i m_j / (m_i + m_j), m_i against a fixed wall disk; each t_c is
// pi/omega at that m_eff, and the lightest pair (small-small, m/2) sets
// t_c_min, hence dt.
TEST(Scene, PairTypesUseTheReducedMassAndTheLightestSetsTheStep) {
  Scene sc;
  sc.derive();
  const double ms = 1.0, ml = 1.96, M = 100.0;
  auto red = [](double a, double b) { return a * b / (a + b); };
  const std::map<std::string, double> want = {{"small-small", red(ms, ms)},
                                              {"small-large", red(ms, ml)},
                                              {"large-large", red(ml, ml)},
                                              {"small-intruder", red(ms, M)},
                                              {"large-intruder", red(ml, M)},
                                              {"small-wall", ms},
                                              {"large-wall", ml}};
  const auto types = sc.pairTypes();
  ASSERT_EQ(types.size(), want.size());
  for (const auto& p : types) {
    ASSERT_EQ(want.count(p.name), 1u) << p.name;
    EXPECT_NEAR(p.m_eff, want.at(p.name), 1e-15) << p.name;
    EXPECT_DOUBLE_EQ(p.t_c, collisionTime(sc.contact.kn, sc.derived.eta_n, want.at(p.name))) << p.name;
  }
  EXPECT_DOUBLE_EQ(sc.derived.t_c_min, collisionTime(sc.contact.kn, sc.derived.eta_n, 0.5));
  EXPECT_DOUBLE_EQ(sc.derived.dt, sc.dt_fraction * sc.derived.t_c_min);
}
