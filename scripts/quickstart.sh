#!/bin/bash
# granular_drag quick start.  Run as root (or with sudo) on Debian 12:
#   bash scripts/quickstart.sh run    install what is missing, build, run the rig (the ROS node,
#                                     roslaunch, headless rviz) on the paper's default scene for
#                                     2000 t0: bag, rviz screenshot, speed/force plot and summary
#                                     in results/default ("run pi": the PI controller drives it)
#   bash scripts/quickstart.sh test   install what is missing, build, run every test;
#                                     exits non-zero on any failure
# Environment: BUILD_DIR (default build), JOBS (default nproc).
set -eo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
cd "$here"
mode=${1:-run}
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH   # Debian's python3 (ROS modules), not pyenv's
export DEBIAN_FRONTEND=noninteractive
BUILD_DIR=${BUILD_DIR:-build}
JOBS=${JOBS:-$(nproc)}

install_missing() {
  mapfile -t pkgs < <(grep -v '^\s*#' scripts/packages.txt | grep -v '^\s*$')
  missing=()
  for p in "${pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "== installing ${#missing[@]} Debian packages: ${missing[*]}"
    if [[ $(id -u) != 0 ]]; then SUDO=sudo; else SUDO=; fi
    $SUDO apt-get update -q
    $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
  fi
  # roslaunch needs localhost and the host name to resolve
  grep -q "localhost" /etc/hosts 2>/dev/null || echo "127.0.0.1 localhost" >>/etc/hosts
}

ros_env() {
  export ROS_HOME=${ROS_HOME:-$here/$BUILD_DIR/ros_home}
  export ROS_LOG_DIR=$ROS_HOME/log
  export ROS_HOSTNAME=${ROS_HOSTNAME:-localhost}
  mkdir -p "$ROS_LOG_DIR"
}

build() {
  mkdir -p "$BUILD_DIR/devel/lib/python3/dist-packages"
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release \
    -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=ON -DGD_WERROR=ON >/dev/null
  cmake --build "$BUILD_DIR" -j"$JOBS"
}

# The unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer
# (engine, scene parser, observables; the bag writer), in their own build folder.
sanitized_unit_tests() {
  local b=${BUILD_DIR}-asan
  mkdir -p "$b/devel/lib/python3/dist-packages"
  cmake -S . -B "$b" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGD_SANITIZE=ON \
    -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=ON -DGD_WERROR=ON >/dev/null
  cmake --build "$b" --target granular_drag_unit_tests granular_drag_ros_unit_tests -j"$JOBS"
  echo "== unit tests under ASan + UBSan"
  local t
  for t in granular_drag_unit_tests granular_drag_ros_unit_tests; do
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      "$b/devel/lib/granular_drag/$t" --gtest_brief=1
  done
}

source_devel() {
  set +u
  # shellcheck disable=SC1091
  source "$BUILD_DIR/devel/setup.bash"
}

case "$mode" in
  run)
    install_missing; ros_env; build; source_devel
    # the rig (the ROS node) through roslaunch, driven through its interface,
    # recorded by rosbag, watched by headless rviz (scripts/rig_run.py);
    # "run pi" drives it with the example PI speed controller instead
    ctl=()
    [ "${2:-}" = "pi" ] && ctl=(--controller pi)
    /usr/bin/python3 scripts/rig_run.py --out results/default --scene config/paper_phi080.yaml \
      --time 2000 "${ctl[@]}"
    echo "== rosbag info results/default/run.bag"
    rosbag info results/default/run.bag | head -30
    ;;
  test)
    install_missing; ros_env; build; source_devel
    sanitized_unit_tests
    rm -rf "$BUILD_DIR/test_results"
    cmake --build "$BUILD_DIR" --target tests -j"$JOBS"
    ctest --test-dir "$BUILD_DIR" --output-on-failure -j"${CTEST_JOBS:-1}"
    catkin_test_results "$BUILD_DIR/test_results"
    ;;
  *) echo "usage: $0 run|test" >&2; exit 2 ;;
esac
