// Parameter declarations as data: range text and range checks.  See param.h.
#include "granular_drag/core/param.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "granular_drag/core/scene.h"

namespace granular_drag {

ParamRange closed(double lo, double hi) { return between({lo}, false, {hi}, false); }
ParamRange openClosed(double lo, double hi) { return between({lo}, true, {hi}, false); }
ParamRange between(ParamBound lo, bool lo_open, ParamBound hi, bool hi_open) {
  ParamRange r;
  r.kind = ParamRange::Interval;
  r.lo = lo;
  r.hi = hi;
  r.lo_open = lo_open;
  r.hi_open = hi_open;
  return r;
}
ParamRange anyValue() { return ParamRange{}; }
ParamRange oneOf(std::vector<const char*> choices) {
  ParamRange r;
  r.kind = ParamRange::Choice;
  r.choices = std::move(choices);
  return r;
}

std::string formatParamNumber(double v) {
  // integers below 1e5 as integers; else the shortest %g that reads back to
  // v, below 1e-3 in exponent form, the exponent without '+' and leading
  // zeros (2e7, 1e-4)
  if (std::isnan(v)) return "nan";  // (printf's "-nan" for a negative one)
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  if (v == std::floor(v) && std::fabs(v) < 1e5) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    return buf;
  }
  int prec = 1;
  for (; prec < 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  if (v != 0 && std::fabs(v) < 1e-3) std::snprintf(buf, sizeof buf, "%.*e", prec - 1, v);
  std::string s = buf;
  const auto e = s.find('e');
  if (e == std::string::npos) return s;
  std::string mant = s.substr(0, e), ex = s.substr(e + 1);
  const bool neg = !ex.empty() && ex[0] == '-';
  if (!ex.empty() && (ex[0] == '+' || ex[0] == '-')) ex.erase(0, 1);
  while (ex.size() > 1 && ex[0] == '0') ex.erase(0, 1);
  return mant + "e" + (neg ? "-" : "") + ex;
}

namespace {

std::string boundText(const ParamBound& b) {
  if (!b.of) return formatParamNumber(b.value);
  if (b.value == 1) return b.of;
  return formatParamNumber(b.value) + " " + b.of;
}

std::string intervalText(const ParamRange& r, const ParamBound& lo, const ParamBound& hi) {
  return std::string(r.lo_open ? "(" : "[") + boundText(lo) + ", " + boundText(hi) + (r.hi_open ? ")" : "]");
}

double evaluate(const ParamBound& b, const ParamLookup& lookup) {
  return b.of ? b.value * lookup(b.of) : b.value;
}

}  // namespace

std::string rangeText(const ParamSpec& p) {
  const ParamRange& r = p.range;
  std::string s;
  switch (r.kind) {
    case ParamRange::Any:  // an unsigned key's "any" is its type's whole range
      s = p.type == ParamType::UInt64 ? "[0, 2^64 - 1]" : "any";
      break;
    case ParamRange::Interval:
      s = intervalText(r, r.lo, r.hi);
      break;
    case ParamRange::Choice:
      for (const char* c : r.choices) s += (s.empty() ? "" : ", ") + std::string(c);
      break;
  }
  return p.type == ParamType::AutoDouble ? "auto or " + s : s;
}

void checkParam(const ParamSpec& p, double v, const ParamLookup& lookup) {
  const ParamRange& r = p.range;
  if (r.kind != ParamRange::Interval) return;
  // auto (stored as a negative value); NaN and -inf are not auto
  if (p.type == ParamType::AutoDouble && v < 0 && std::isfinite(v)) return;
  if (p.checked_while_auto && lookup(p.checked_while_auto) >= 0) return;
  const double lo = evaluate(r.lo, lookup), hi = evaluate(r.hi, lookup);
  const bool ok = std::isfinite(v) && (r.lo_open ? v > lo : v >= lo) && (r.hi_open ? v < hi : v <= hi);
  if (ok) return;
  std::ostringstream o;
  o.precision(10);
  o << p.key << " = " << v << " is out of range: valid " << rangeText(p);
  if (r.lo.of || r.hi.of) {
    o << " = " << (r.lo_open ? "(" : "[") << lo << ", " << hi << (r.hi_open ? ")" : "]");
  }
  throw SceneError(o.str());
}

double paramValue(ParamType t, const void* f) {
  switch (t) {
    case ParamType::Double:
    case ParamType::AutoDouble:
      return *static_cast<const double*>(f);
    case ParamType::Int:
      return *static_cast<const int*>(f);
    case ParamType::UInt64:
      return static_cast<double>(*static_cast<const uint64_t*>(f));
    case ParamType::Bool:
      return *static_cast<const bool*>(f) ? 1.0 : 0.0;
    case ParamType::Enum:
      return enumValue(f);
    case ParamType::String:
      return 0;  // checked by Scene::validate (its syntax), never compared
  }
  return 0;
}

int choiceIndex(const ParamSpec& p, const std::string& text) {
  for (size_t i = 0; i < p.range.choices.size(); ++i)
    if (text == p.range.choices[i]) return static_cast<int>(i);
  return -1;
}

int enumValue(const void* field) {
  int v;
  std::memcpy(&v, field, sizeof v);
  return v;
}

void setEnumValue(void* field, int index) { std::memcpy(field, &index, sizeof index); }

}  // namespace granular_drag
