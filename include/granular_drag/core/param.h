// A parameter's declaration as plain data: key, type, units, valid range and
// help.  The scene's keys are declared once, in sceneParams() (scene.cpp);
// the run's keys next to RunConfig (io/scene_file.cpp).  Everything else is
// generated from these declarations: Scene::validate and the run-settings
// check (checkParam), the error messages, `granular_drag_sim --list-keys`
// and README's table (io/scene_file.h, sceneKeysMarkdown; a unit test fails
// when README.md and the declarations disagree).  Defaults are not repeated
// here: they are the struct's initializers, read from a default object.
//
// Plain C++ (no io, no ROS): Scene::validate in the core uses it.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace granular_drag {

enum class ParamType {
  Double,
  AutoDouble,  // a double or "auto" (stored as a negative value)
  Int,
  UInt64,
  Bool,
  Enum,    // one of `choices`, stored as an enum class over int whose values are the choices' indices
  String,  // free text, stored as std::string (its syntax checked by Scene::validate)
};

// One end of an interval: `value`, or `value` times the key `of` (a bound
// that depends on another parameter, e.g. contact.kt <= 2 contact.kn).
struct ParamBound {
  double value = 0;
  const char* of = nullptr;
};

struct ParamRange {
  enum Kind { Any, Interval, Choice } kind = Any;
  ParamBound lo, hi;
  bool lo_open = false, hi_open = false;
  std::vector<const char*> choices;  // Choice: the accepted spellings, in order
};

struct ParamSpec {
  const char* key;
  ParamType type;
  const char* units;
  ParamRange range;
  const char* help;
  // When set: the range is checked only while this (AutoDouble) key is
  // auto (contact.e_n matters only when contact.eta_n is derived from it).
  const char* checked_while_auto = nullptr;
};

// Shorthands for the tables.
ParamRange closed(double lo, double hi);      // [lo, hi]
ParamRange openClosed(double lo, double hi);  // (lo, hi]
ParamRange between(ParamBound lo, bool lo_open, ParamBound hi, bool hi_open);
ParamRange anyValue();
ParamRange oneOf(std::vector<const char*> choices);

// Numbers as the tables print them: 0.05, 1000, 2e7, 1e-4 (the shortest
// that reads back to the same double, so 0.1000001 is not shown as 0.1;
// nan, inf, -inf).
std::string formatParamNumber(double v);
// "(0.05, 0.84]", "auto or [0, 1e6]", "(0, 2 contact.kn]", "force, velocity, held", "any".
std::string rangeText(const ParamSpec& p);

// Value of another key (a dependent bound, checked_while_auto), as a double.
using ParamLookup = std::function<double(const char* key)>;

// Throws SceneError unless `value` lies in p's range; the message names the
// key, the value and the range (with dependent bounds evaluated):
//   "phi = 0.95 is out of range: valid (0.05, 0.84]"
//   "contact.kt = 3 is out of range: valid (0, 2 contact.kn] = (0, 2]"
// An AutoDouble below zero (auto) passes; Any and Choice ranges always pass
// (a parsed Choice is valid by construction).
void checkParam(const ParamSpec& p, double value, const ParamLookup& lookup);

// The stored value of a parameter of type t at `field` as a double (Bool:
// 0/1, UInt64: rounded, Enum: its index, String: 0), for checkParam and lookups.
double paramValue(ParamType t, const void* field);

// Enum keys: the choice's index, or -1 when `text` is none of the choices.
int choiceIndex(const ParamSpec& p, const std::string& text);
// Enum keys are enum classes over int; their storage read and written as that int.
int enumValue(const void* field);
void setEnumValue(void* field, int index);

}  // namespace granular_drag
