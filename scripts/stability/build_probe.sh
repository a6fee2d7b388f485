#!/usr/bin/env bash
# Compile the stability probe (probe.cpp) against a build folder's engine
# library.  usage: scripts/stability/build_probe.sh [BUILD_DIR] [OUT]
#   BUILD_DIR  default build (needs libgranular_drag_core.a and libgranular_drag_io.a from a Release build)
#   OUT        default BUILD_DIR/stability_probe
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}
out=${2:-$build/stability_probe}
core=$(find "$build" -name libgranular_drag_core.a -print -quit)
io=$(find "$build" -name libgranular_drag_io.a -print -quit)
[ -n "$core" ] && [ -n "$io" ] || { echo "no libgranular_drag_core.a / libgranular_drag_io.a under $build: build the package first" >&2; exit 1; }
g++ -std=c++17 -O2 -DNDEBUG -I"$root/include" "$here/probe.cpp" "$io" "$core" -lyaml-cpp -fopenmp -o "$out"
echo "$out"
