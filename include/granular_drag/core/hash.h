// FNV-1a, 64 bit: the project's one hash of bytes (Engine::stateHash, the
// checkpoint's checksum, the tests' pinned fields).  Chained: pass the
// previous result as `h` to hash several buffers as one.
#pragma once

#include <cstddef>
#include <cstdint>

namespace granular_drag {

constexpr uint64_t kFnvOffset = 1469598103934665603ull;

inline uint64_t fnv1a(const void* p, size_t n, uint64_t h = kFnvOffset) {
  const unsigned char* c = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) {
    h ^= c[i];
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace granular_drag
