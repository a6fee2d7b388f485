#!/bin/bash
# drag.launch's recorder: the launch-prefix of its `rosbag record` node.
#
#   GD_BAG=NAME GD_NODE=NODE scripts/record_bag.sh RECORD ARGS...
#
# Runs RECORD (rosbag record) as `RECORD -O BAG ARGS...` after two things
# roslaunch cannot do itself:
#  * An empty NAME is one bag per rig, named like the default checkpoint
#    (README, "Many rigs on one master"): NODE.bag in the root namespace
#    (granular_drag.bag), rig1.NODE.bag in namespace /rig1, a.b.NODE.bag in
#    /a/b.  roslaunch gives every node its namespace in ROS_NAMESPACE, a
#    <group ns> or an include's ns as well as the caller's ROS_NAMESPACE.
#  * One bag file, one recorder.  Two recorders of one file (two rigs whose
#    launches name the same bag, in one ROS_HOME) interleaved their chunks
#    into a bag neither could read.  This holds a lock on BAG.active, the
#    file rosbag writes until it closes, for as long as RECORD runs (this
#    script waits for it, holding the descriptor); a second recorder of the same
#    file finds the lock, says whose bag it is and exits 1, and drag.launch's
#    recorder is required, so that launch ends instead of running
#    unrecorded.  Opening for append changes nothing of the first one's bag.
# A relative BAG is relative to the node's working folder, ROS_HOME, as
# rosbag's own -O is.  RECORD runs as a child: SIGINT and SIGTERM (what
# roslaunch sends) are passed on to it, it closes the bag, and an empty
# BAG.active that only this lock made (a launch stopped before rosbag
# wrote anything: Ctrl-C while packing) is removed, not left as an
# unreadable bag.  A NAME that is a folder or a device is refused.
set -u
given="${GD_BAG:-}"
bag="$given"
if [ -z "$bag" ]; then
  ns="${ROS_NAMESPACE:-}"
  ns="${ns#/}"
  ns="${ns%/}"
  bag="${ns:+${ns//\//.}.}${GD_NODE:-granular_drag}.bag"
fi
case "$bag" in *.bag) ;; *) bag="$bag.bag" ;; esac  # rosbag adds .bag itself: lock the file it writes
for p in "$given" "$bag"; do
  if [ -n "$p" ] && [ -e "$p" ] && [ ! -f "$p" ]; then
    if [ -d "$p" ]; then
      echo "record_bag: bag:=$given names $p, a folder: give a file's name, e.g. bag:=${p%/}/run.bag" >&2
    else
      echo "record_bag: bag:=$given names $p, which is not a regular file (a device or FIFO): give a file's name" >&2
    fi
    exit 1
  fi
done
dir=$(dirname -- "$bag")
case "$(cd "$dir" 2>/dev/null && pwd -P)" in
  /dev | /dev/* | /proc | /proc/* | /sys | /sys/*)
    echo "record_bag: the bag $bag would be written in $dir, a folder of devices or kernel files: give a file elsewhere" >&2
    exit 1 ;;
esac
made=0
[ -e "$bag.active" ] || made=1
if ! exec 9>>"$bag.active"; then
  echo "record_bag: cannot write the bag $bag.active in $(pwd) (a missing folder or no permission)" >&2
  exit 1
fi
if ! flock -n 9; then
  echo "record_bag: $bag is being recorded by another rig's launch right now (its $bag.active is locked," \
       "in $(pwd)); give this launch its own bag:=NAME, or let each rig's namespace name it (bag empty)" >&2
  exit 1
fi
cmd="$1"
shift
"$cmd" -O "$bag" "$@" &
child=$!
trap 'kill -INT $child 2>/dev/null' INT
trap 'kill -TERM $child 2>/dev/null' TERM
while :; do
  wait $child
  rc=$?
  kill -0 $child 2>/dev/null || break  # a signal ended the wait, not the child: wait again
done
if [ "$made" = 1 ] && [ -f "$bag.active" ] && [ ! -s "$bag.active" ]; then
  rm -f -- "$bag.active"
fi
exit $rc
