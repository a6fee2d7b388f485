// YAML scene files.  See scene_file.h.
#include "granular_drag/io/scene_file.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <sstream>

namespace granular_drag {

namespace {

enum class T { Double, Int, UInt64, Bool, Mode, AutoDouble };

struct Entry {
  const char* key;
  T type;
  const char* units;
  const char* range;
  const char* help;
  std::function<void*(SceneFile&)> ref;
};

#define REF(expr) [](SceneFile& f) -> void* { return &(f.expr); }

const std::vector<Entry>& table() {
  static const std::vector<Entry> t = {
      {"phi", T::Double, "-", "(0.05, 0.84]", "area fraction of grains + intruder in the free area", REF(scene.phi)},
      {"drag_force", T::Double, "kn d", "[-10, 10]", "F_drag on the intruder along +x (force mode)", REF(scene.drag_force)},
      {"seed", T::UInt64, "-", "any unsigned 64-bit", "packing seed", REF(scene.seed)},
      {"dt_fraction", T::Double, "-", "(0, 0.1]", "dt as a fraction of the smallest collision time", REF(scene.dt_fraction)},
      {"grains.n", T::Int, "-", "[1, 2e7]", "number of mobile grains N", REF(scene.grains.n)},
      {"grains.size_ratio", T::Double, "-", "[1, 3]", "large/small diameter", REF(scene.grains.size_ratio)},
      {"grains.small_fraction", T::Double, "-", "[0, 1]", "number fraction of small grains", REF(scene.grains.small_fraction)},
      {"intruder.diameter", T::Double, "d", "[1, 100]", "intruder diameter D", REF(scene.intruder.diameter)},
      {"intruder.mass", T::AutoDouble, "m", "auto or > 0", "intruder mass M; auto: (D/d)^2 m", REF(scene.intruder.mass)},
      {"contact.kn", T::Double, "kn", "(0, 1e6]", "normal spring", REF(scene.contact.kn)},
      {"contact.kt", T::Double, "kn", "(0, 2 contact.kn]", "tangential spring", REF(scene.contact.kt)},
      {"contact.e_n", T::Double, "-", "(0, 1]", "restitution of a small-small pair (eta_n derived)", REF(scene.contact.e_n)},
      {"contact.eta_n", T::AutoDouble, "sqrt(m kn)", "auto or [0, 1e6]", "normal dashpot; auto: from e_n", REF(scene.contact.eta_n)},
      {"contact.eta_t", T::AutoDouble, "sqrt(m kn)", "auto or [0, 1e6]", "tangential dashpot; auto: eta_n", REF(scene.contact.eta_t)},
      {"contact.mu", T::Double, "-", "[0, 10]", "Coulomb coefficient between particles", REF(scene.contact.mu)},
      {"bottom.mu_b", T::Double, "-", "[0, 10]", "Coulomb coefficient grain-bottom", REF(scene.bottom.mu_b)},
      {"bottom.mass_weighted", T::Bool, "-", "true, false", "friction mu_b m_i g (true) or mu_b g per grain as Eq. 1 is printed (false)", REF(scene.bottom.mass_weighted)},
      {"bottom.g", T::Double, "kn d/m", "[0, 1]", "gravitational acceleration", REF(scene.bottom.g)},
      {"box.aspect", T::Double, "-", "[0.1, 20]", "Lx/Ly", REF(scene.box.aspect)},
      {"walls.diameter", T::Double, "d", "[0.2, 5]", "wall particle diameter", REF(scene.walls.diameter)},
      {"walls.spacing", T::Double, "d", "[walls.diameter/2, walls.diameter]", "wall particle centre spacing (adjusted to tile Lx)", REF(scene.walls.spacing)},
      {"neighbor.skin", T::Double, "d", "(0, 2]", "Verlet skin", REF(scene.neighbor.skin)},
      {"compute.threads", T::Int, "-", "[1, 1024]", "OpenMP threads of the step (results bitwise independent of it)", REF(scene.compute.threads)},
      {"sleep.enabled", T::Bool, "-", "true, false", "put resting grains to sleep (skipped until pushed)", REF(scene.sleep.enabled)},
      {"sleep.velocity", T::Double, "d/t0", "[0, 1]", "speed (and a|w|) below which a grain may fall asleep", REF(scene.sleep.velocity)},
      {"sleep.time", T::Double, "t0", "[0, 1e6]", "time a grain must stay calm before it sleeps", REF(scene.sleep.time)},
      {"drive.mode", T::Mode, "-", "force, velocity, held", "how the intruder is driven", REF(scene.drive.mode)},
      {"drive.velocity", T::Double, "d/t0", "[-10, 10]", "prescribed v_x in velocity mode", REF(scene.drive.velocity)},
      {"health.max_overlap", T::Double, "d", "(0, 2]", "largest overlap before the run stops with an error", REF(scene.health.max_overlap)},
      {"health.max_energy_residual", T::Double, "-", "(0, 10]", "energy residual / (work + initial energy) before the run stops (ledger on)", REF(scene.health.max_energy_residual)},
      {"health.check_interval", T::Int, "steps", "[1, 1e9]", "steps between energy-balance checks", REF(scene.health.check_interval)},
      {"packing.max_overlap", T::Double, "d", "(0, 0.01]", "largest overlap accepted after preparation", REF(scene.packing.max_overlap)},
      {"packing.max_iterations", T::Int, "-", "[100, 1e8]", "relaxation budget", REF(scene.packing.max_iterations)},
      {"run.time", T::Double, "t0", "(0, 1e9]", "simulated time of a run", REF(run.time)},
      {"run.transient", T::AutoDouble, "t0", "auto or [0, run.time)", "start of the steady state; auto: detected", REF(run.transient)},
      {"output.velocity_rate", T::Double, "1/t0", "(0, 1e3]", "rate of the intruder topics", REF(run.velocity_rate)},
      {"output.stress_rate", T::Double, "1/t0", "[0, 10]", "rate of stress messages (each the average since the last); 0: off", REF(run.stress_rate)},
      {"output.stress_sample_rate", T::Double, "1/t0", "(0, 100]", "snapshots per unit time in the stress average", REF(run.stress_sample_rate)},
      {"output.stress_cell", T::Double, "d", "[0.1, 10]", "stress grid cell", REF(run.stress_cell)},
      {"output.kernel_width", T::Double, "d", "[0.1, 20]", "coarse-graining width w", REF(run.kernel_width)},
      {"output.surface_bins", T::Int, "-", "[4, 720]", "bins of sigma_rr(theta)", REF(run.surface_bins)},
      {"output.ledger", T::Bool, "-", "true, false", "keep the energy ledger", REF(run.ledger)},
  };
  return t;
}
#undef REF

const Entry* find(const std::string& key) {
  for (const auto& e : table())
    if (key == e.key) return &e;
  return nullptr;
}

std::string validKeys() {
  std::string s;
  for (const auto& e : table()) {
    if (!s.empty()) s += ", ";
    s += e.key;
  }
  return s;
}

[[noreturn]] void typeError(const Entry& e, const std::string& v, const char* what) {
  throw SceneError(std::string(e.key) + " = '" + v + "' is not " + what + ": valid " + e.range);
}

void assign(SceneFile& sf, const Entry& e, const std::string& v) {
  void* p = e.ref(sf);
  auto toDouble = [&](const std::string& s) {
    // YAML spellings of special values are refused as numbers here; NaN and
    // inf are caught by the range check anyway.
    size_t pos = 0;
    double d;
    try {
      d = std::stod(s, &pos);
    } catch (...) {
      typeError(e, s, "a number");
    }
    while (pos < s.size() && std::isspace(static_cast<unsigned char>(s[pos]))) ++pos;
    if (pos != s.size()) typeError(e, s, "a number");
    return d;
  };
  switch (e.type) {
    case T::Double: *static_cast<double*>(p) = toDouble(v); break;
    case T::AutoDouble:
      if (v == "auto" || v == "~" || v == "null" || v.empty()) *static_cast<double*>(p) = -1.0;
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
      if (v == "true" || v == "True" || v == "1") *static_cast<bool*>(p) = true;
      else if (v == "false" || v == "False" || v == "0") *static_cast<bool*>(p) = false;
      else typeError(e, v, "a boolean");
      break;
    case T::Mode: *static_cast<DriveMode*>(p) = driveModeFromString(v); break;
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
  switch (e.type) {
    case T::Double: o << shortest(*static_cast<double*>(p)); break;
    case T::AutoDouble: {
      double d = *static_cast<double*>(p);
      if (d < 0) o << "auto";
      else o << shortest(d);
      break;
    }
    case T::Int: o << *static_cast<int*>(p); break;
    case T::UInt64: o << *static_cast<uint64_t*>(p); break;
    case T::Bool: o << (*static_cast<bool*>(p) ? "true" : "false"); break;
    case T::Mode: o << toString(*static_cast<DriveMode*>(p)); break;
  }
  return o.str();
}

// True if some key of the table lies under the group `prefix` ("grains" for grains.n).
bool isGroup(const std::string& prefix) {
  for (const auto& e : table()) {
    const std::string k = e.key;
    if (k.size() > prefix.size() && k.compare(0, prefix.size(), prefix) == 0 && k[prefix.size()] == '.') return true;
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
  for (const auto& kv : node) {
    std::string k;
    try {
      k = kv.first.as<std::string>();
    } catch (const YAML::Exception&) {
      throw SceneError(origin + ": a key is not a string");
    }
    const std::string full = prefix.empty() ? k : prefix + "." + k;
    const YAML::Node& v = kv.second;
    if (v.IsMap()) {
      if (!isGroup(full))
        throw SceneError(origin + ": unknown key '" + full + "' (a mapping): valid keys are " + validKeys());
      walk(v, full, sf, origin, depth + 1);
      continue;
    }
    const Entry* e = find(full);
    if (!e) throw SceneError(origin + ": unknown key '" + full + "': valid keys are " + validKeys());
    if (v.IsSequence()) throw SceneError(origin + ": " + full + " must be a scalar, not a list: valid " + e->range);
    std::string text = v.IsNull() ? std::string("auto") : v.Scalar();
    if (v.IsNull() && e->type != T::AutoDouble)
      throw SceneError(origin + ": " + full + " has no value: valid " + e->range);
    try {
      assign(sf, *e, text);
    } catch (const SceneError& err) {
      throw SceneError(origin + ": " + err.what());
    }
  }
}

}  // namespace

const std::vector<KeyInfo>& sceneKeys() {
  static const std::vector<KeyInfo> keys = [] {
    std::vector<KeyInfo> out;
    SceneFile def;
    for (const auto& e : table()) {
      const char* tn = "";
      switch (e.type) {
        case T::Double: tn = "double"; break;
        case T::AutoDouble: tn = "double|auto"; break;
        case T::Int: tn = "int"; break;
        case T::UInt64: tn = "uint64"; break;
        case T::Bool: tn = "bool"; break;
        case T::Mode: tn = "string"; break;
      }
      out.push_back({e.key, tn, e.units, e.range, std::string(e.help) + " (default " + valueText(def, e) + ")"});
    }
    return out;
  }();
  return keys;
}

void validateSceneFile(const SceneFile& sf) {
  sf.scene.validate();
  const RunConfig& r = sf.run;
  auto check = [](const char* key, double v, double lo, double hi, bool lo_open) {
    if (!std::isfinite(v) || (lo_open ? !(v > lo) : !(v >= lo)) || !(v <= hi)) {
      std::ostringstream o;
      o.precision(10);
      o << key << " = " << v << " is out of range: valid " << (lo_open ? "(" : "[") << lo << ", " << hi << "]";
      throw SceneError(o.str());
    }
  };
  check("run.time", r.time, 0, 1e9, true);
  if (r.transient >= 0 && !(r.transient < r.time)) {
    std::ostringstream o;
    o << "run.transient = " << r.transient << " is out of range: valid auto or [0, run.time = " << r.time << ")";
    throw SceneError(o.str());
  }
  check("output.velocity_rate", r.velocity_rate, 0, 1e3, true);
  check("output.stress_rate", r.stress_rate, 0, 10, false);
  check("output.stress_sample_rate", r.stress_sample_rate, 0, 100, true);
  check("output.stress_cell", r.stress_cell, 0.1, 10, false);
  check("output.kernel_width", r.kernel_width, 0.1, 20, false);
  check("output.surface_bins", r.surface_bins, 4, 720, false);
}

SceneFile parseSceneYaml(const std::string& text, const std::string& origin) {
  SceneFile sf;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw SceneError(origin + ": not valid YAML: " + e.what());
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
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw SceneError("scene file '" + path + "' cannot be read");
  } catch (const YAML::Exception& e) {
    throw SceneError(path + ": not valid YAML: " + e.what());
  }
  SceneFile sf;
  try {
    if (!root.IsNull()) walk(root, "", sf, path);
  } catch (const YAML::Exception& e) {
    throw SceneError(path + ": not a valid scene: " + e.what());
  }
  return sf;
}

void setKey(SceneFile& sf, const std::string& key, const std::string& value) {
  const Entry* e = find(key);
  if (!e) throw SceneError("unknown key '" + key + "': valid keys are " + validKeys());
  assign(sf, *e, value);
}

void applyOverride(SceneFile& sf, const std::string& a) {
  auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0)
    throw SceneError("--set '" + a + "' is not of the form key=value");
  std::string v = a.substr(eq + 1);
  setKey(sf, a.substr(0, eq), v);
}

std::string dumpSceneYaml(const SceneFile& sf_in) {
  SceneFile sf = sf_in;
  YAML::Emitter out;
  out << YAML::BeginMap;
  std::string open_group;
  for (const auto& e : table()) {
    std::string k = e.key;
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
