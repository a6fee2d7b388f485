// Fuzz / property test of scene input (issue 6, "Bad input, rejected
// cleanly"): malformed YAML, wrong types, extreme values and random key
// combinations go through parseSceneYaml / applyOverride / setKey /
// validateSceneFile / Scene::derive.  Each case must either validate or throw
// SceneError: never crash, hang, or throw another exception type.  A scene
// that validates and derives must have a finite, positive box and time step
// and must dump to YAML that parses back to the same dump.
//
// Deterministic (fixed seeds), bounded (a few thousand cases, well under a
// second in Release; also runs under the ASan + UBSan build).  No Engine is
// constructed: derive() is pure arithmetic, the packing would allocate.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "granular_drag/core/scene.h"
#include "granular_drag/io/scene_file.h"

using namespace granular_drag;

namespace {

enum class Outcome { Valid, Refused };

// Runs f; a SceneError is a refusal; anything else fails the test with the input.
Outcome expectValidOrSceneError(const std::string& input, const std::function<void()>& f) {
  try {
    f();
    return Outcome::Valid;
  } catch (const SceneError& e) {
    EXPECT_GT(std::string(e.what()).size(), 0u) << "empty SceneError message for input:\n" << input;
    return Outcome::Refused;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "non-SceneError exception (" << typeid(e).name() << "): " << e.what() << "\ninput:\n"
                  << input;
  } catch (...) {
    ADD_FAILURE() << "non-std exception for input:\n" << input;
  }
  return Outcome::Refused;
}

// What a scene that passed validation must satisfy.
void checkDerived(const SceneFile& sf, const std::string& input) {
  const Scene::Derived& g = sf.scene.derived;
  EXPECT_TRUE(std::isfinite(g.Lx) && g.Lx > 0) << "Lx = " << g.Lx << " for\n" << input;
  EXPECT_TRUE(std::isfinite(g.Ly) && g.Ly > 0) << "Ly = " << g.Ly << " for\n" << input;
  EXPECT_TRUE(std::isfinite(g.dt) && g.dt > 0) << "dt = " << g.dt << " for\n" << input;
  EXPECT_GE(g.n_wall_per_side, 3) << input;
}

// validate + derive + dump round trip, the path the tool and the node take.
Outcome fullPipeline(const std::string& input, const std::function<SceneFile()>& make) {
  SceneFile sf;
  Outcome o = expectValidOrSceneError(input, [&] {
    sf = make();
    validateSceneFile(sf);
    sf.scene.derive();
  });
  if (o == Outcome::Valid) {
    checkDerived(sf, input);
    std::string dump = dumpSceneYaml(sf);
    expectValidOrSceneError(dump, [&] {
      SceneFile back = parseSceneYaml(dump, "<dump>");
      EXPECT_EQ(dumpSceneYaml(back), dump) << "dump does not round-trip for\n" << input;
    });
  }
  return o;
}

std::vector<std::string> keys() {
  std::vector<std::string> k;
  for (const auto& e : sceneKeys()) k.push_back(e.key);
  return k;
}

// Values a fuzzer should try for any key: numbers near and far from every
// range, special spellings, wrong types.
const std::vector<std::string>& valuePool() {
  static const std::vector<std::string> v = {
      "0",
      "1",
      "-1",
      "0.5",
      "0.8",
      "0.84",
      "0.840000001",
      "0.05",
      "0.25",
      "0.2500001",
      "2",
      "3",
      "10",
      "10.5",
      "100",
      "1e6",
      "1e6.0",
      "1000001",
      "2e7",
      "2e9",
      "3e9",
      "-2e9",
      "1e308",
      "1e309",
      "-1e309",
      "1e-308",
      "4.9e-324",
      "1e-400",
      "-0",
      "-0.0",
      "+1",
      "0x10",
      "0x1p-3",
      "1_000",
      "1,5",
      "1.5.5",
      ".5",
      "5.",
      "1e",
      "e5",
      "--1",
      "nan",
      "NaN",
      ".nan",
      ".NaN",
      "-nan",
      "inf",
      "-inf",
      "+inf",
      ".inf",
      "-.inf",
      "Infinity",
      "INF",
      "infinity",
      "1e1000",
      "auto",
      "Auto",
      "AUTO",
      "~",
      "null",
      "Null",
      "",
      " ",
      "\t",
      "true",
      "false",
      "True",
      "yes",
      "no",
      "on",
      "force",
      "velocity",
      "held",
      "Force",
      "hold",
      "18446744073709551615",
      "18446744073709551616",
      "99999999999999999999999",
      "-18446744073709551615",
      "007",
      "1 2",
      "[1, 2]",
      "{a: 1}",
      "'0.5'",
      "\"0.5\"",
      "0.5 # c",
      "0.5\n",
      "\x01",
      "\xff\xfe",
      "\xc3\xa9",
      std::string(4096, '9'),
      std::string(10000, 'a'),
      "1" + std::string(400, '0'),
      "0." + std::string(400, '0') + "1",
      "1e" + std::string(50, '9'),
      "2147483647",
      "2147483648",
      "-2147483649",
      "1.0000000000000002",
      "0.1e1",
  };
  return v;
}

std::string randomBytes(std::mt19937_64& rng, size_t n) {
  std::string s(n, '\0');
  for (auto& c : s) c = static_cast<char>(rng() & 0xff);
  return s;
}

// YAML-ish noise: the parser's special characters, more often than chance.
std::string yamlNoise(std::mt19937_64& rng, size_t n) {
  static const std::string alphabet = "{}[]:,-?&*!|>'\"%@`#\n\n  \t.~0123456789abcdeinfphtu\\";
  std::string s;
  for (size_t i = 0; i < n; ++i) s += alphabet[rng() % alphabet.size()];
  return s;
}

// A random YAML document of scene keys (nested groups), some misspelled.
std::string randomDoc(std::mt19937_64& rng, const std::vector<std::string>& ks) {
  const auto& pool = valuePool();
  std::string doc;
  int n = 1 + static_cast<int>(rng() % 8);
  for (int i = 0; i < n; ++i) {
    std::string k = ks[rng() % ks.size()];
    if (rng() % 10 == 0) k += "x";  // unknown key
    std::string v = pool[rng() % pool.size()];
    if (v.size() > 64 || v.find_first_of("\n\x01\xff") != std::string::npos || rng() % 4 == 0) {
      // quoted, so that the scalar reaches the key's parser as written
      std::string q = "\"";
      for (char c : v.substr(0, 200)) {
        if (c == '"' || c == '\\') q += '\\';
        if (c == '\n') {
          q += "\\n";
          continue;
        }
        q += c;
      }
      v = q + "\"";
    }
    auto dot = k.find('.');
    if (dot != std::string::npos && rng() % 2) {
      doc += k.substr(0, dot) + ":\n  " + k.substr(dot + 1) + ": " + v + "\n";
    } else if (dot != std::string::npos) {
      doc += k.substr(0, dot) + ": {" + k.substr(dot + 1) + ": " + v + "}\n";
    } else {
      doc += k + ": " + v + "\n";
    }
  }
  return doc;
}

}  // namespace

// Hand-written malformed documents: each one is refused or validates.
TEST(FuzzScene, MalformedDocuments) {
  std::vector<std::string> docs = {
      "",
      "\n",
      "#",
      "---",
      "...",
      "--- \n...",
      "phi",
      "0.8",
      "[1, 2, 3]",
      "- phi: 0.8",
      "phi: [0.8]",
      "phi: {a: 1}",
      "phi:",
      "phi: ~",
      "phi: 0.8\nphi: 0.7",
      "phi: 0.8\nphi: nope",
      "grains: 5",
      "grains: [1]",
      "grains:\n  n: 10\ngrains:\n  n: 20",
      "grains: {n: 10, n: 20}",
      "{phi: 0.8",
      "phi: 'abc",
      "phi: \"abc",
      "phi: 0.8\n  bad indent: 1",
      "\tphi: 0.8",
      ": 0.8",
      "? phi\n: 0.8",
      "? [a, b]\n: 1",
      "[a]: 1",
      "{a: 1}: 2",
      "~: 1",
      "1: 2",
      "phi: &a 0.8\ndrag_force: *a",
      "phi: *undefined",
      "a: &x\n  b: *x",
      "grains: &g\n  n: 10\nintruder: *g",
      "grains: &g {n: *g}",
      "phi: !!str 0.8",
      "phi: !!float 0.8",
      "phi: !!binary aGVsbG8=",
      "phi: !custom 0.8",
      "%YAML 1.2\n---\nphi: 0.8",
      "%TAG ! tag:x,2000:\n---\nphi: !a 0.8",
      "phi: |\n  0.8\n",
      "phi: >\n  0.8\n",
      "phi: 0.8\n---\nphi: 0.9",
      "phi: 0.8\n...\ngarbage: [",
      "phi: .nan",
      "phi: .inf",
      "phi: -.inf",
      "drag_force: 1e400",
      "seed: -1",
      "seed: 1.5",
      "seed: 18446744073709551616",
      "grains.n: 10",
      "grains:\n  n: 1e99",
      "grains:\n  n: 2147483648",
      "drive:\n  mode: sideways",
      "drive:\n  mode: [force]",
      "output:\n  ledger: maybe",
      "intruder:\n  mass: -3",
      "intruder:\n  mass: auto",
      "intruder:\n  mass: ~",
      "contact:\n  eta_n: nan",
      "run:\n  time: 10\n  transient: 10",
      "run:\n  transient: auto",
      std::string("phi: 0.8\0drag_force: 1", 22),
      "\xef\xbb\xbfphi: 0.8",
      "\xff\xfe\x00p\x00h\x00i",
      "phi: \"\\u0000\"",
      "phi: \"\\x41\"",
  };
  // deep nesting of flow and block collections, and of scene groups
  for (int depth : {10, 100, 1000, 3000, 20000}) {
    docs.push_back(std::string(depth, '[') + std::string(depth, ']'));
    docs.push_back(std::string(depth, '{') + std::string(depth, '}'));
    std::string m;
    for (int i = 0; i < depth; ++i) m += "{a: ";
    m += "1" + std::string(depth, '}');
    docs.push_back(m);
    docs.push_back(std::string(depth, '['));  // unterminated
  }
  {
    std::string block;
    for (int i = 0; i < 300; ++i) block += std::string(i, ' ') + "g" + std::to_string(i) + ":\n";
    docs.push_back(block + std::string(300, ' ') + "x: 1\n");
  }
  // very long keys, values, documents
  docs.push_back(std::string(100000, 'k') + ": 1");
  docs.push_back("phi: " + std::string(100000, '1'));
  docs.push_back("phi: \"" + std::string(100000, 'x') + "\"");
  {
    std::string many;
    for (int i = 0; i < 5000; ++i) many += "phi: 0." + std::to_string(i % 9 + 1) + "\n";
    docs.push_back(many);
  }
  // truncations of a valid, complete scene dump at every 7th byte
  const std::string full = dumpSceneYaml(SceneFile{});
  for (size_t cut = 0; cut < full.size(); cut += 7) docs.push_back(full.substr(0, cut));

  int valid = 0;
  for (const auto& d : docs)
    if (fullPipeline(d, [&] { return parseSceneYaml(d, "<fuzz>"); }) == Outcome::Valid) ++valid;
  EXPECT_GT(valid, 0);
  EXPECT_LT(valid, static_cast<int>(docs.size()));
}

// Every key with every pool value, through --set and through a YAML document.
TEST(FuzzScene, EveryKeyEveryValue) {
  const auto ks = keys();
  for (const auto& k : ks) {
    for (const auto& v : valuePool()) {
      const std::string set = k + "=" + v;
      fullPipeline(set, [&] {
        SceneFile sf;
        applyOverride(sf, set);
        return sf;
      });
      // the same value through setKey (the node's path): what validates has a finite box and dt
      // (any exception other than SceneError fails the test, as on the --set path)
      {
        SceneFile sf;
        if (expectValidOrSceneError(set, [&] {
              setKey(sf, k, v);
              validateSceneFile(sf);
              sf.scene.derive();
            }) == Outcome::Valid)
          checkDerived(sf, set);
      }
    }
  }
  // malformed assignments
  for (const std::string a : {"", "=", "=1", "phi", "phi==1", "phi =1", " phi=1", "phi= 1", "phi=1=2",
                              "grains=1", "grains.=1", ".n=1", "grains..n=1", "PHI=0.8", "phi\n=0.8"}) {
    fullPipeline(a, [&] {
      SceneFile sf;
      applyOverride(sf, a);
      return sf;
    });
  }
}

// Random bytes, YAML-ish noise and random scene documents; bounded.
TEST(FuzzScene, RandomDocuments) {
  std::mt19937_64 rng(20240606);
  const auto ks = keys();
  int valid = 0, refused = 0;
  for (int i = 0; i < 800; ++i) {
    const std::string d = randomBytes(rng, rng() % 200);
    (fullPipeline(d, [&] { return parseSceneYaml(d, "<bytes>"); }) == Outcome::Valid ? valid : refused)++;
  }
  for (int i = 0; i < 800; ++i) {
    const std::string d = yamlNoise(rng, rng() % 120);
    (fullPipeline(d, [&] { return parseSceneYaml(d, "<noise>"); }) == Outcome::Valid ? valid : refused)++;
  }
  for (int i = 0; i < 1500; ++i) {
    std::string d = randomDoc(rng, ks);
    if (rng() % 5 == 0) d = d.substr(0, rng() % (d.size() + 1));  // truncated
    if (!d.empty() && rng() % 7 == 0)
      d[rng() % d.size()] = static_cast<char>(rng() & 0xff);  // one byte flipped
    (fullPipeline(d, [&] { return parseSceneYaml(d, "<doc>"); }) == Outcome::Valid ? valid : refused)++;
  }
  EXPECT_GT(valid, 0);
  EXPECT_GT(refused, 0);
}

// Random combinations of in-range-ish numeric values for every key at once
// (log-uniform over the key's decades, both signs, the range edges): the
// cross-key checks in derive() (box too small, dashpot limit) must refuse
// with SceneError and what validates must be finite.
TEST(FuzzScene, RandomKeyCombinations) {
  std::mt19937_64 rng(7);
  const auto ks = keys();
  std::uniform_real_distribution<double> u(0, 1);
  auto randomValue = [&](const std::string& k) -> std::string {
    if (k == "drive.mode") {
      const char* m[] = {"force", "velocity", "held"};
      return m[rng() % 3];
    }
    if (k == "output.ledger") return rng() % 2 ? "true" : "false";
    if ((k == "intruder.mass" || k == "contact.eta_n" || k == "contact.eta_t" || k == "run.transient") &&
        rng() % 3 == 0)
      return "auto";
    double v;
    switch (rng() % 6) {
      case 0:
        v = std::pow(10.0, -12 + 20 * u(rng));
        break;  // any decade
      case 1:
        v = u(rng);
        break;
      case 2:
        v = std::floor(u(rng) * 100);
        break;
      case 3:
        v = -std::pow(10.0, -3 + 6 * u(rng));
        break;
      case 4:
        v = std::pow(10.0, -3 + 6 * u(rng));
        break;
      default:
        v = (rng() % 2 ? 1 : -1) * std::ldexp(1.0, static_cast<int>(rng() % 64));
        break;
    }
    if (k == "grains.n" || k == "seed" || k == "health.check_interval" || k == "packing.max_iterations" ||
        k == "output.surface_bins")
      v = std::floor(std::fabs(v));
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
  };
  int valid = 0;
  for (int i = 0; i < 3000; ++i) {
    std::vector<std::string> sets;
    int n = 1 + static_cast<int>(rng() % 6);
    for (int j = 0; j < n; ++j) {
      const std::string& k = ks[rng() % ks.size()];
      sets.push_back(k + "=" + randomValue(k));
    }
    std::string input;
    for (const auto& s : sets) input += s + "\n";
    if (fullPipeline(input, [&] {
          SceneFile sf;
          for (const auto& s : sets) applyOverride(sf, s);
          return sf;
        }) == Outcome::Valid)
      ++valid;
  }
  EXPECT_GT(valid, 100);
}
