// The key table is the one declaration of every scene-file key (core/param.h,
// sceneParams(), runParams()): validation, error messages, --list-keys and
// README.md's table must all follow it.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "granular_drag/core/scene.h"
#include "granular_drag/io/scene_file.h"

using namespace granular_drag;

namespace {

std::string errorOf(SceneFile sf, const std::string& key, const std::string& value) {
  try {
    setKey(sf, key, value);
    validateSceneFile(sf);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

std::string text(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

// README.md's table: from its header line to the first line that is not a table row.
std::string readmeTable() {
  std::ifstream f(std::string(GD_SOURCE_DIR) + "/README.md");
  std::string line, out;
  bool in = false;
  while (std::getline(f, line)) {
    if (!in && line.rfind("| key | type | units | range | default | meaning |", 0) == 0) in = true;
    if (in) {
      if (line.empty() || line[0] != '|') break;
      out += line + "\n";
    }
  }
  return out;
}

const ParamSpec* specOf(const std::string& key) {
  if (const SceneParam* p = findSceneParam(key)) return &p->spec;
  for (const auto& p : runParams())
    if (key == p.spec.key) return &p.spec;
  return nullptr;
}

}  // namespace

TEST(SceneKeys, ReadmeTableIsTheKeyTable) {
  const std::string readme = readmeTable();
  ASSERT_FALSE(readme.empty())
      << "README.md has no '| key | type | units | range | default | meaning |' table";
  EXPECT_EQ(readme, sceneKeysMarkdown())
      << "README.md's scene-key table differs from the key table; replace it with the expected text above "
         "(granular_drag::sceneKeysMarkdown())";
}

TEST(SceneKeys, DeclarationsAreComplete) {
  std::set<std::string> seen;
  for (const auto& k : sceneKeys()) {
    EXPECT_TRUE(seen.insert(k.key).second) << "key declared twice: " << k.key;
    EXPECT_FALSE(k.units.empty()) << k.key;
    EXPECT_FALSE(k.meaning.empty()) << k.key;
    EXPECT_FALSE(k.default_value.empty()) << k.key;
    const ParamSpec* p = specOf(k.key);
    ASSERT_NE(p, nullptr) << k.key;
    for (const char* dep : {p->range.lo.of, p->range.hi.of, p->checked_while_auto}) {
      if (dep) {
        EXPECT_NE(specOf(dep), nullptr) << k.key << " depends on the unknown key " << dep;
      }
    }
    if (p->checked_while_auto) {
      EXPECT_EQ(specOf(p->checked_while_auto)->type, ParamType::AutoDouble) << k.key;
    }
    // the default passes its own range
    EXPECT_EQ(errorOf(SceneFile{}, k.key, k.default_value), "") << k.key;
  }
  // the one enum key lists exactly the modes the parser accepts
  for (const char* c : findSceneParam("drive.mode")->spec.range.choices)
    EXPECT_STREQ(toString(driveModeFromString(c)), c);
}

// Every interval, at and beyond both ends, through setKey + validateSceneFile
// (the tool's and the node's path): accepted exactly where the declaration
// says, and a refusal names the key, the value and the range.
TEST(SceneKeys, ValidationFollowsTheDeclaredRanges) {
  const SceneFile def;
  auto lookup = [&](const char* key) {
    for (const auto& k : sceneKeys())
      if (key == k.key) return std::stod(k.default_value == "auto" ? "-1" : k.default_value);
    return std::nan("");
  };
  int probed = 0;
  for (const auto& k : sceneKeys()) {
    const ParamSpec& p = *specOf(k.key);
    if (p.range.kind != ParamRange::Interval) continue;
    const double lo = p.range.lo.of ? p.range.lo.value * lookup(p.range.lo.of) : p.range.lo.value;
    const double hi = p.range.hi.of ? p.range.hi.value * lookup(p.range.hi.of) : p.range.hi.value;
    const bool integer = p.type == ParamType::Int;
    const double below = integer ? lo - 1 : std::nextafter(lo, -INFINITY);
    const double above = integer ? hi + 1 : std::nextafter(hi, INFINITY);
    struct Probe {
      double v;
      bool ok;
    };
    for (Probe pr : {Probe{lo, !p.range.lo_open}, Probe{hi, !p.range.hi_open}, Probe{below, false},
                     Probe{above, false}}) {
      // AutoDouble keys take no negative numbers at all (a type error, not a range one)
      if (p.type == ParamType::AutoDouble && pr.v < 0) continue;
      const std::string v = text(pr.v), msg = errorOf(def, k.key, v);
      ++probed;
      if (pr.ok) {
        // accepted (a key whose range depends on this one may refuse it: walls.spacing on walls.diameter;
        // a rate above one per step, 1/dt, is refused on its own: RatesAboveOnePerStepAreRefused)
        if (msg.find(" is above one per step: at most 1/dt = ") != std::string::npos) continue;
        EXPECT_NE(msg.rfind(k.key + " = ", 0), 0u) << k.key << " = " << v << " should be accepted: " << msg;
      } else {
        EXPECT_NE(msg.find(k.key), std::string::npos) << k.key << " = " << v << ": " << msg;
        EXPECT_NE(msg.find("valid " + k.range), std::string::npos) << k.key << " = " << v << ": " << msg;
      }
    }
    if (p.type == ParamType::AutoDouble) {
      EXPECT_EQ(errorOf(def, k.key, "auto"), "") << k.key;
    }
  }
  EXPECT_GT(probed, 100);
}

TEST(SceneKeys, MessagesNameKeyValueAndRange) {
  const SceneFile def;
  EXPECT_EQ(errorOf(def, "phi", "0.95"), "phi = 0.95 is out of range: valid (0.05, 0.835]");
  EXPECT_EQ(errorOf(def, "contact.kt", "3"),
            "contact.kt = 3 is out of range: valid [1e-6 contact.kn, 2 contact.kn] = [1e-06, 2]");
  EXPECT_EQ(errorOf(def, "walls.spacing", "0.4"),
            "walls.spacing = 0.4 is out of range: valid [0.5 walls.diameter, walls.diameter] = [0.5, 1]");
  EXPECT_EQ(errorOf(def, "run.transient", "2000"),
            "run.transient = 2000 is out of range: valid auto or [0, run.time) = [0, 2000)");
  EXPECT_EQ(errorOf(def, "grains.n", "2.5"), "grains.n = '2.5' is not an integer: valid [1, 2e7]");
  EXPECT_EQ(errorOf(def, "drive.mode", "fly"),
            "drive.mode = 'fly' is not valid: one of force, velocity, held");
}

// Where issue 10's four hand-written copies disagreed, the choice made.
TEST(SceneKeys, FormerDisagreementsResolved) {
  const SceneFile def;
  // intruder.mass: auto or (0, 1e9] (validate's range; the key text said "> 0")
  EXPECT_NE(errorOf(def, "intruder.mass", "0"), "");
  EXPECT_EQ(errorOf(def, "intruder.mass", "1e9"), "");
  EXPECT_NE(errorOf(def, "intruder.mass", "2e9"), "");
  // contact.kt: (0, 2 contact.kn] whatever kn (validate also capped kt at 1e6)
  SceneFile stiff;
  stiff.scene.contact.kn = 1e6;
  EXPECT_EQ(errorOf(stiff, "contact.kt", "2e6"), "");
  // contact.e_n is checked only while eta_n is derived from it
  SceneFile given;
  given.scene.contact.eta_n = 0.1;
  EXPECT_EQ(errorOf(given, "contact.e_n", "1.5"), "");
  EXPECT_NE(errorOf(def, "contact.e_n", "1.5"), "");
  // compute.mixed_precision is gone (issue 10, item 1)
  EXPECT_NE(errorOf(def, "compute.mixed_precision", "false").find("unknown key"), std::string::npos);
}
