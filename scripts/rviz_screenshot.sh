#!/bin/bash
# rviz without a screen, and a screenshot of it.
#
#   scripts/rviz_screenshot.sh [OUT.png] [--scene FILE] [--delay S]
#       Regenerates the docs screenshot (default OUT: docs/rviz.png): starts
#       drag.launch rviz:=true headless:=true on a free port (its own master),
#       lets rviz render the shipped rviz/drag.rviz for S wall seconds
#       (default 12; the rig runs at 10x real time, so a stress grid has
#       arrived), writes the PNG, stops the launch with SIGINT.
#       Needs the package built and devel/setup.bash sourced.
#
#   scripts/rviz_screenshot.sh --headless-exec CMD ARGS...
#       The launch-prefix of drag.launch headless:=true: runs CMD (rviz) on a
#       private virtual display (xvfb-run -a).  If GD_RVIZ_SHOT is set, writes
#       a screenshot of the display there (import -window root) after
#       GD_RVIZ_SHOT_DELAY seconds.  SIGINT/SIGTERM stop CMD and the display.
#
# Needs xvfb (xvfb-run), xauth and imagemagick (import).
set -eu
SIZE=1280x720

if [ "${1:-}" = "--headless-exec" ]; then
  shift
  for tool in xvfb-run Xvfb xauth; do
    command -v "$tool" >/dev/null || {
      echo "rviz_screenshot: $tool is not installed (apt-get install -y xvfb xauth): headless rviz needs a virtual X display" >&2
      exit 1
    }
  done
  # rviz's pid, so that a stop reaches rviz before its X server: a SIGINT to
  # the whole group stopped Xvfb first, and rviz, its X connection broken,
  # died without leaving the master ("/rviz" stayed registered, and the next
  # record:=true launch on that master waited 30 s for its subscriptions)
  pidfile=$(mktemp "${TMPDIR:-/tmp}/gd_rviz.XXXXXX")
  # setsid: rviz, xvfb-run and Xvfb form one process group of ours, stopped together.
  GD_RVIZ_PIDFILE=$pidfile setsid xvfb-run -a -s "-screen 0 ${SIZE}x24" bash -c '
    "$@" &
    rv=$!
    echo $rv > "$GD_RVIZ_PIDFILE"
    shot=
    if [ -n "${GD_RVIZ_SHOT:-}" ]; then
      (
        sleep "${GD_RVIZ_SHOT_DELAY:-10}"
        part="${GD_RVIZ_SHOT%.png}.part.png"
        import -window root "$part" && mv -f "$part" "$GD_RVIZ_SHOT"
      ) &
      shot=$!
    fi
    wait $rv
    rc=$?
    # a screenshot still waiting would outlive rviz and grab whatever X server takes the display next
    [ -n "$shot" ] && kill $shot 2>/dev/null
    exit $rc' rviz_headless "$@" &
  child=$!
  stop_all() {
    rv=$(cat "$pidfile" 2>/dev/null)
    if [ -n "$rv" ] && kill -INT "$rv" 2>/dev/null; then
      for _ in $(seq 50); do kill -0 "$rv" 2>/dev/null || break; sleep 0.1; done  # rviz leaves the master
    fi
    kill -INT -- -$child 2>/dev/null
    sleep 1
    kill -TERM -- -$child 2>/dev/null
    rm -f "$pidfile"
    exit 0
  }
  trap stop_all INT TERM
  wait $child
  rc=$?
  rm -f "$pidfile"
  exit $rc
fi

PKG="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="$PKG/docs/rviz.png"
SCENE="$PKG/config/paper_phi080.yaml"
DELAY=12
while [ $# -gt 0 ]; do
  case "$1" in
    --scene) SCENE="$2"; shift 2 ;;
    --delay) DELAY="$2"; shift 2 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) OUT="$1"; shift ;;
  esac
done
case "$OUT" in /*) ;; *) OUT="$PWD/$OUT" ;; esac
mkdir -p "$(dirname "$OUT")"
rm -f "$OUT"
export ROS_HOSTNAME="${ROS_HOSTNAME:-localhost}"
export ROS_HOME="${ROS_HOME:-/tmp/granular_drag_ros_home}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$ROS_HOME/log}"
mkdir -p "$ROS_LOG_DIR"
PORT=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("",0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://localhost:$PORT"
roslaunch -p "$PORT" granular_drag drag.launch scene:="$SCENE" rviz:=true headless:=true \
  real_time_factor:=10 screenshot:="$OUT" screenshot_delay:="$DELAY" >"$ROS_LOG_DIR/rviz_screenshot.log" 2>&1 &
launch_pid=$!
trap 'kill -INT $launch_pid 2>/dev/null || true' EXIT
# packing (a few seconds for the paper scene) + rviz start + DELAY
for _ in $(seq 1 $((2 * DELAY + 240))); do
  [ -f "$OUT" ] && break
  kill -0 $launch_pid 2>/dev/null || { echo "roslaunch ended early: see $ROS_LOG_DIR/rviz_screenshot.log" >&2; exit 1; }
  sleep 0.5
done
[ -f "$OUT" ] || { echo "no screenshot after waiting: see $ROS_LOG_DIR/rviz_screenshot.log" >&2; exit 1; }
kill -INT $launch_pid
wait $launch_pid || true
trap - EXIT
echo "wrote $OUT ($(convert "$OUT" -format '%wx%h, %k colours' info:))"
