// How a message shows what it names (message_text.h).
#include "granular_drag/io/message_text.h"

#include <algorithm>
#include <vector>

namespace granular_drag {

std::string shown(const std::string& v) {
  constexpr size_t kMax = 80;
  if (v.size() <= kMax) return v;
  return v.substr(0, kMax) + "... (" + std::to_string(v.size()) + " characters)";
}

size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace granular_drag
