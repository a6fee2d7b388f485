// YAML scene files.  See scene_file.h.
#include "granular_drag/io/scene_file.h"

#include <sched.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "granular_drag/io/file_checks.h"
#include "yaml_limits.h"

namespace granular_drag {

namespace {

using T = ParamType;

// One key of a scene file: its declaration (core's sceneParams() for the
// scene, runParams() below for the run) and where its value lives.
struct Entry {
  const ParamSpec* spec;
  std::function<void*(SceneFile&)> ref;
  const char* key() const { return spec->key; }
  T type() const { return spec->type; }
};

const std::vector<Entry>& table() {
  static const std::vector<Entry> t = [] {
    std::vector<Entry> out;
    for (const auto& p : sceneParams()) {
      auto field = p.field;
      out.push_back({&p.spec, [field](SceneFile& f) { return field(f.scene); }});
    }
    for (const auto& p : runParams()) {
      auto field = p.field;
      out.push_back({&p.spec, [field](SceneFile& f) { return field(f.run); }});
    }
    return out;
  }();
  return t;
}

const Entry* find(const std::string& key) {
  for (const auto& e : table())
    if (key == e.key()) return &e;
  return nullptr;
}

std::string validKeys() {
  std::string s;
  for (const auto& e : table()) {
    if (!s.empty()) s += ", ";
    s += e.key();
  }
  return s;
}

// "unknown key 'K': [did you mean X? ]valid keys are ...": X is the key K
// names but for case and blanks (grains.N, ' phi'), or one at most 2 edits
// away and fewer than half its letters (grain.n).
std::string unknownKey(const std::string& key, const char* what = "") {
  std::string folded;
  for (char c : key)
    if (!std::isspace(static_cast<unsigned char>(c))) folded += static_cast<char>(std::tolower(c));
  const Entry* best = nullptr;
  size_t best_d = 3;
  if (key.size() <= 64)
    for (const auto& e : table()) {
      const size_t d = folded == e.key() ? 0 : editDistance(key, e.key());
      if (d < best_d && 2 * d < std::strlen(e.key())) best = &e, best_d = d;
    }
  return "unknown key '" + shown(key) + "'" + what + ": " +
         (best ? "did you mean " + std::string(best->key()) + "? " : std::string()) + "valid keys are " +
         validKeys();
}

[[noreturn]] void typeError(const Entry& e, const std::string& v, const char* what) {
  throw SceneError(std::string(e.key()) + " = '" + shown(v) + "' is not " + what + ": valid " +
                   rangeText(*e.spec));
}

// A string key (drive.schedule) holds a short list, not a document.
constexpr size_t kMaxStringValue = 4096;

void assign(SceneFile& sf, const Entry& e, const std::string& v) {
  void* p = e.ref(sf);
  auto toDouble = [&](const std::string& s) {
    // YAML spellings of special values are refused as numbers here; NaN and
    // inf are caught by the range check anyway.
    // Decimal only: stod would read 0x10 as 16 (and the integer keys refuse
    // hex), so an x is refused; 1e400 and 1e-400 are numbers a double does
    // not hold, and said so.
    if (s.find_first_of("xX") != std::string::npos) typeError(e, s, "a decimal number");
    size_t pos = 0;
    double d;
    try {
      d = std::stod(s, &pos);
    } catch (const std::out_of_range&) {
      typeError(e, s, "a number a double holds (its magnitude is above 1.8e308 or below 2.2e-308)");
    } catch (...) {
      typeError(e, s, "a number");
    }
    while (pos < s.size() && std::isspace(static_cast<unsigned char>(s[pos]))) ++pos;
    if (pos != s.size()) typeError(e, s, "a number");
    return d;
  };
  switch (e.type()) {
    case T::Double:
      *static_cast<double*>(p) = toDouble(v);
      break;
    case T::AutoDouble:
      if (v == "auto" || v == "~" || v == "null" || v.empty())
        *static_cast<double*>(p) = -1.0;
      else {
        double d = toDouble(v);
        if (!(d >= 0) || !std::isfinite(d)) typeError(e, v, "auto or a finite number >= 0");
        *static_cast<double*>(p) = d;
      }
      break;
    case T::Int: {
      double d = toDouble(v);
      if (d != std::floor(d) || std::fabs(d) > 2e9) typeError(e, v, "an integer");
      *static_cast<int*>(p) = static_cast<int>(d);
      break;
    }
    case T::UInt64: {
      if (v.empty() || v.find_first_not_of("0123456789") != std::string::npos || v.size() > 20)
        typeError(e, v, "an unsigned integer");
      try {
        *static_cast<uint64_t*>(p) = std::stoull(v);
      } catch (...) {
        typeError(e, v, "an unsigned integer");
      }
      break;
    }
    case T::Bool:
      if (v == "true" || v == "True" || v == "1")
        *static_cast<bool*>(p) = true;
      else if (v == "false" || v == "False" || v == "0")
        *static_cast<bool*>(p) = false;
      else
        typeError(e, v, "a boolean");
      break;
    case T::Enum: {
      const int i = choiceIndex(*e.spec, v);
      if (i < 0)
        throw SceneError(std::string(e.key()) + " = '" + shown(v) + "' is not valid: one of " +
                         rangeText(*e.spec));
      setEnumValue(p, i);
      break;
    }
    case T::String:
      if (v.size() > kMaxStringValue)
        throw SceneError(std::string(e.key()) + ": a value of " + std::to_string(v.size()) +
                         " characters: at most " + std::to_string(kMaxStringValue));
      *static_cast<std::string*>(p) = v == "\"\"" ? std::string() : v;  // "" as written in a table
      break;
  }
}

// Shortest decimal that reads back to the same double.
std::string shortest(double v) {
  for (int prec = 6; prec <= 17; ++prec) {
    std::ostringstream o;
    o.precision(prec);
    o << v;
    if (std::stod(o.str()) == v) return o.str();
  }
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

std::string valueText(SceneFile& sf, const Entry& e) {
  void* p = e.ref(sf);
  std::ostringstream o;
  switch (e.type()) {
    case T::Double:
      o << shortest(*static_cast<double*>(p));
      break;
    case T::AutoDouble: {
      double d = *static_cast<double*>(p);
      if (d < 0)
        o << "auto";
      else
        o << shortest(d);
      break;
    }
    case T::Int:
      o << *static_cast<int*>(p);
      break;
    case T::UInt64:
      o << *static_cast<uint64_t*>(p);
      break;
    case T::Bool:
      o << (*static_cast<bool*>(p) ? "true" : "false");
      break;
    case T::Enum:
      o << e.spec->range.choices.at(static_cast<size_t>(enumValue(p)));
      break;
    case T::String:
      o << *static_cast<std::string*>(p);
      break;
  }
  return o.str();
}

// True if some key of the table lies under the group `prefix` ("grains" for grains.n).
bool isGroup(const std::string& prefix) {
  for (const auto& e : table()) {
    const std::string k = e.key();
    if (k.size() > prefix.size() && k.compare(0, prefix.size(), prefix) == 0 && k[prefix.size()] == '.')
      return true;
  }
  return false;
}

// Nesting is bounded by the key table (a map is only descended into when it is
// a group of known keys), so a recursive alias (`a: &x {b: *x}`, a cycle in
// yaml-cpp's node graph) or a deep document ends as an unknown key, never as
// unbounded recursion.  kMaxDepth is a second guard.
constexpr int kMaxDepth = 16;

void walk(const YAML::Node& node, const std::string& prefix, SceneFile& sf, const std::string& origin,
          int depth = 0) {
  if (depth > kMaxDepth) throw SceneError(origin + ": " + prefix + ": nesting is too deep");
  if (!node.IsMap()) {
    throw SceneError(origin + ": " + (prefix.empty() ? std::string("the document") : prefix) +
                     " must be a mapping of keys");
  }
  std::set<std::string> seen;  // yaml-cpp keeps both of a duplicated key: the last would win silently
  for (const auto& kv : node) {
    std::string k;
    try {
      k = kv.first.as<std::string>();
    } catch (const YAML::Exception&) {
      throw SceneError(origin + ": a key is not a string");
    }
    const std::string full = prefix.empty() ? k : prefix + "." + k;
    if (!seen.insert(k).second) throw SceneError(origin + ": duplicate key '" + shown(full) + "'");
    const YAML::Node& v = kv.second;
    if (v.IsMap()) {
      if (const Entry* e = find(full))  // phi: {a: 1}
        throw SceneError(origin + ": " + full + " must be a scalar, not a mapping: valid " +
                         rangeText(*e->spec));
      if (!isGroup(full)) throw SceneError(origin + ": " + unknownKey(full, " (a mapping)"));
      walk(v, full, sf, origin, depth + 1);
      continue;
    }
    const Entry* e = find(full);
    if (!e && isGroup(full)) {  // grains: 5, grains: ~, grains: []
      std::string keys;
      for (const auto& k : sceneKeys())
        if (k.key.rfind(full + ".", 0) == 0) keys += (keys.empty() ? "" : ", ") + k.key;
      throw SceneError(origin + ": '" + full + "' is a group of keys (" + keys +
                       "): give them as a mapping under it, not a value");
    }
    if (!e) throw SceneError(origin + ": " + unknownKey(full));
    if (v.IsSequence())
      throw SceneError(origin + ": " + full + " must be a scalar, not a list: valid " + rangeText(*e->spec));
    std::string text = v.IsNull() ? std::string(e->type() == T::String ? "" : "auto") : v.Scalar();
    if (v.IsNull() && e->type() != T::AutoDouble && e->type() != T::String)
      throw SceneError(origin + ": " + full + " has no value: valid " + rangeText(*e->spec));
    try {
      assign(sf, *e, text);
    } catch (const SceneError& err) {
      throw SceneError(origin + ": " + err.what());
    }
    ++sf.keys_in_file;
  }
}

}  // namespace

const std::vector<RunParam>& runParams() {
  using P = ParamType;
#define FIELD(member) [](RunConfig& r) -> void* { return &r.member; }
  static const std::vector<RunParam> t = {
      {{"run.time", P::Double, "t0", openClosed(0, 1e9), "simulated time of a run"}, FIELD(time)},
      {{"run.transient", P::AutoDouble, "t0", between({0}, false, {1, "run.time"}, true),
        "start of the steady state, from the run's start (on --resume, from the checkpoint's time); auto: "
        "detected by MSER-5 (docs/VALIDATION_METHODS.md)"},
       FIELD(transient)},
      {{"output.velocity_rate", P::Double, "1/t0", openClosed(0, 1e3), "rate of the intruder topics"},
       FIELD(velocity_rate)},
      {{"output.stress_rate", P::Double, "1/t0", closed(0, 10),
        "rate of stress messages (each the average since the last); 0: off"},
       FIELD(stress_rate)},
      {{"output.stress_sample_rate", P::Double, "1/t0", openClosed(0, 100),
        "snapshots per t0 in a stress average"},
       FIELD(stress_sample_rate)},
      {{"output.stress_cell", P::Double, "d", closed(0.1, 10), "stress grid cell"}, FIELD(stress_cell)},
      {{"output.kernel_width", P::Double, "d", closed(0.1, 20), "coarse-graining width w"},
       FIELD(kernel_width)},
      {{"output.surface_bins", P::Int, "-", closed(4, 720), "bins of sigma_rr(theta)"}, FIELD(surface_bins)},
      {{"output.ledger", P::Bool, "-", oneOf({"true", "false"}), "keep the energy ledger"}, FIELD(ledger)},
  };
#undef FIELD
  return t;
}

static const char* typeName(ParamType t) {
  switch (t) {
    case T::Double:
      return "double";
    case T::AutoDouble:
      return "double or auto";
    case T::Int:
      return "int";
    case T::UInt64:
      return "uint64";
    case T::Bool:
      return "bool";
    case T::Enum:
      return "string";
    case T::String:
      return "string";
  }
  return "?";
}

const std::vector<KeyInfo>& sceneKeys() {
  static const std::vector<KeyInfo> keys = [] {
    std::vector<KeyInfo> out;
    SceneFile def;
    for (const auto& e : table()) {
      std::string dflt = valueText(def, e);
      if (e.type() == T::String && dflt.empty()) dflt = "\"\"";  // shown as the empty string
      out.push_back({e.key(), typeName(e.type()), e.spec->units, rangeText(*e.spec),
                     std::string(e.spec->help) + " (default " + dflt + ")", dflt, e.spec->help});
    }
    return out;
  }();
  return keys;
}

std::string sceneKeysMarkdown() {
  auto cell = [](const std::string& s) {
    std::string o;
    for (char c : s) {
      if (c == '|') o += '\\';
      o += c;
    }
    return o;
  };
  std::string md = "| key | type | units | range | default | meaning |\n|---|---|---|---|---|---|\n";
  for (const auto& k : sceneKeys()) {
    md += "| " + cell(k.key) + " | " + cell(k.type) + " | " + cell(k.units) + " | " + cell(k.range) + " | " +
          cell(k.default_value) + " | " + cell(k.meaning) + " |\n";
  }
  return md;
}

std::string sceneWarnings(const SceneFile& sf) {
  std::string w;
  // a prescribed speed (default 0) that the drive mode never reads: the
  // user meant a velocity-driven run and got a force-driven one
  if (sf.scene.drive.velocity != 0 && sf.scene.drive.mode != DriveMode::Velocity) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "drive.velocity = %g has no effect with drive.mode = %s: set drive.mode = velocity to "
                  "prescribe it",
                  sf.scene.drive.velocity, toString(sf.scene.drive.mode));
    w = buf;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return w;
  const int cores = CPU_COUNT(&set);
  if (sf.scene.compute.threads <= cores) return w;
  return (w.empty() ? "" : w + "; ") + "compute.threads = " + std::to_string(sf.scene.compute.threads) +
         " is more than the " + std::to_string(cores) + (cores == 1 ? " core" : " cores") +
         " this process may run on: the extra threads only wait on each other, so the run is slower "
         "(its results are the same bits); set compute.threads <= " +
         std::to_string(cores);
}

void validateSceneFile(const SceneFile& sf) {
  sf.scene.validate();
  SceneFile& f = const_cast<SceneFile&>(sf);  // the fields are only read
  auto lookup = [&](const char* key) {
    const Entry* e = find(key);
    if (!e) throw std::logic_error(std::string("runParams: a bound names the unknown key ") + key);
    return paramValue(e->type(), e->ref(f));
  };
  for (const auto& p : runParams()) checkParam(p.spec, paramValue(p.spec.type, p.field(f.run)), lookup);
  // A rate in sim time above one per step cannot be delivered (the
  // scheduler stops at most once per step): refused, naming the limit.
  Scene sc = sf.scene;
  sc.derive();
  const double dt = sc.derived.dt;
  if (sf.run.time < dt) {  // it ran no step and reported the run complete
    char buf[200];
    std::snprintf(buf, sizeof buf, "run.time = %g is below one step: at least dt = %.6g t0 with this scene",
                  sf.run.time, dt);
    throw SceneError(buf);
  }
  for (const auto& [key, rate] :
       {std::pair<const char*, double>{"output.velocity_rate", sf.run.velocity_rate},
        {"output.stress_rate", sf.run.stress_rate},
        {"output.stress_sample_rate", sf.run.stress_sample_rate}}) {
    if (rate * dt > 1.0 + 1e-12) {
      char buf[320];
      std::snprintf(buf, sizeof buf,
                    "%s = %g is above one per step: at most 1/dt = %.6g /t0 with this scene (dt = %.6g t0)",
                    key, rate, 1.0 / dt, dt);
      throw SceneError(buf);
    }
  }
}

SceneFile parseSceneYaml(const std::string& text, const std::string& origin) {
  SceneFile sf;
  sf.keys_in_file = 0;
  scanYaml(text, origin);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw SceneError(origin + ": not valid YAML: " + e.what() + yamlTabHint(text, e.mark.line));
  }
  if (root.IsNull()) return sf;  // empty file: all defaults
  try {
    walk(root, "", sf, origin);
  } catch (const YAML::Exception& e) {
    throw SceneError(origin + ": not a valid scene: " + e.what());
  }
  return sf;
}

SceneFile loadSceneFile(const std::string& path) {
  std::string text;
  try {
    text = readInputFile(path, "scene file", kMaxYamlBytes);
  } catch (const FileError& e) {
    throw SceneError(e.what());
  }
  return parseSceneYaml(text, path);
}

void setKey(SceneFile& sf, const std::string& key, const std::string& value) {
  const Entry* e = find(key);
  if (!e) throw SceneError(unknownKey(key));
  assign(sf, *e, value);
}

void applyOverride(SceneFile& sf, const std::string& a) {
  auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0)
    throw SceneError("--set '" + shown(a) + "' is not of the form key=value");
  std::string v = a.substr(eq + 1);
  setKey(sf, a.substr(0, eq), v);
}

std::string dumpSceneYaml(const SceneFile& sf_in) {
  SceneFile sf = sf_in;
  YAML::Emitter out;
  out << YAML::BeginMap;
  std::string open_group;
  for (const auto& e : table()) {
    std::string k = e.key();
    auto dot = k.find('.');
    std::string group = dot == std::string::npos ? "" : k.substr(0, dot);
    std::string leaf = dot == std::string::npos ? k : k.substr(dot + 1);
    if (group != open_group) {
      if (!open_group.empty()) out << YAML::EndMap;
      if (!group.empty()) out << YAML::Key << group << YAML::Value << YAML::BeginMap;
      open_group = group;
    }
    out << YAML::Key << leaf << YAML::Value << valueText(sf, e);
  }
  if (!open_group.empty()) out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace granular_drag
