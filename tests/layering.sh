#!/bin/bash
# Fails when an include crosses the layering the wrong way (docs/ARCHITECTURE.md):
#   core  (include/granular_drag/core, src/core): no io/, ros/, ROS or yaml-cpp header
#   io    (include/granular_drag/io, src/io):     no ros/ or ROS header
# And fails when a source file is missing from ARCHITECTURE.md's map of the
# tree (named by its whole file name, or by a "dir/*" row), so the map stays true.
# Prints every offending line.
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$root" || exit 2
ros='(ros|rosbag|std_msgs|geometry_msgs|visualization_msgs|diagnostic_msgs|diagnostic_updater|rosgraph_msgs|tf2_ros|xmlrpcpp|actionlib|dynamic_reconfigure)/'
bad=0
check() {  # label, regex, dirs...
  local label=$1 re=$2; shift 2
  local hits
  hits=$(grep -nE "^[[:space:]]*#[[:space:]]*include[[:space:]]*[<\"]($re)" -r "$@" 2>/dev/null)
  if [[ -n $hits ]]; then
    echo "layering: $label"; echo "$hits"; bad=1
  fi
}
check "core includes io/ or ros/" 'granular_drag/(io|ros)/' include/granular_drag/core src/core
check "core includes a ROS header" "$ros" include/granular_drag/core src/core
check "core includes yaml-cpp" 'yaml-cpp/' include/granular_drag/core src/core
check "io includes ros/" 'granular_drag/ros/' include/granular_drag/io src/io
check "io includes a ROS header" "$ros" include/granular_drag/io src/io
check "core or io includes a generated message" 'granular_drag/(StressGrid|SurfaceStress)' include/granular_drag/core src/core include/granular_drag/io src/io
# the checker must see the files it guards
for d in include/granular_drag/core src/core include/granular_drag/io src/io; do
  ls "$d"/*.* >/dev/null 2>&1 || { echo "layering: $d is empty or missing"; bad=1; }
done
# every source file on ARCHITECTURE.md's map
arch=docs/ARCHITECTURE.md
[[ -f $arch ]] || { echo "layering: $arch is missing"; bad=1; }
nfiles=0
while IFS= read -r f; do
  nfiles=$((nfiles + 1))
  d=$(dirname "$f"); d=${d#include/granular_drag/}; d=${d#src/}
  if ! grep -qwF "$(basename "$f")" "$arch" && ! grep -qF "$d/*" "$arch"; then
    echo "layering: $f is not on $arch's map (name it in the table of files)"; bad=1
  fi
done < <(find src include -type f \( -name '*.cpp' -o -name '*.h' \) | sort)
((nfiles > 0)) || { echo "layering: no source files found under src/ and include/"; bad=1; }
if ((bad)); then echo "1 failed"; exit 1; fi
echo "layering: core and io are free of ros/ and ROS headers; $nfiles source files, each on $arch's map"
