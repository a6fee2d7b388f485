// How an error or warning message shows what it names: a value, key or
// option cut to a readable length, and the distance behind "did you mean"
// (the scene keys' and the node's parameters' suggestions).
#pragma once

#include <cstddef>
#include <string>

namespace granular_drag {

// A value, key or option as a message shows it: at most 80 characters (a
// 10 MB line in a scene file, or a 1 MB key, was echoed whole).
std::string shown(const std::string& v);
// Levenshtein distance, for "did you mean" (names are short).
size_t editDistance(const std::string& a, const std::string& b);

}  // namespace granular_drag
