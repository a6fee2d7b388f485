#!/bin/bash
# What the stress grid costs a user: the default bag run with stress on
# against the same run with output.stress_rate=0, alternating, user CPU time
# of each (bash's `times` for the run's process, to the millisecond;
# /usr/bin/time's %U gave 10 ms, 1 % of a run), and the ratio on / off per
# round and its median.  A run the tool refuses or that fails stops the
# script with the tool's message and exit status 1 (no ratio is printed);
# Ctrl-C (SIGINT) or SIGTERM stops the running tool, removes the temporary
# folder and exits 130 (143 for SIGTERM).
#
#   bench/stress_cost.sh [--sim PATH] [--versus PATH] [--reps 3] [--time 1000] [--callgrind T] [--no-pin]
#
#   --sim PATH     the tool (default build/devel/lib/granular_drag/granular_drag_sim)
#   --versus PATH  a second binary (the previous one, a candidate change) run
#                  in the same rounds (its on, its off after the first's): both
#                  on/off medians, and per round its on-run over the first's
#                  (the change's own cost, which the off-runs' drift leaves out)
#   --reps N       rounds (each: on, off; default 3)
#   --time T       simulated time [t0] (default 1000, the issue's run)
#   --callgrind T  also count instructions (valgrind --tool=callgrind, load
#                  independent) of both runs at T t0 and print their ratio
#   --no-pin       leave the runs to the scheduler; by default, on a machine
#                  with more than one CPU, every run is pinned to the last
#                  one (taskset), so that both variants run on the same core
#                  with the same caches (unpinned rounds scatter more: at
#                  18:19 on 2026-12-18, 1.129 unpinned against 1.119 pinned)
#
# The run: granular_drag_sim --scene config/paper_phi080.yaml --drag-force 0.05
# --time T --bag B (stress windows every 50 t0, 1 snapshot per t0, cell 1 d,
# w = 2 d), against the same with --set output.stress_rate=0.
# Results: docs/PERFORMANCE.md, "Stress grid".
set -euo pipefail
# Ctrl-C / SIGTERM: the traps come first, before any command runs: a
# SIGINT that reaches bash (not its group) while it waits for a foreground
# command with no trap set is dropped once that command exits normally
# (bash's "wait and cooperative exit"), and the script went on.  bash runs a
# trap only once the foreground command has ended, so every run goes in
# the background and the script polls for it; the run is stopped here, not
# left running.
CHILD=""
TMP=""
interrupted() {  # $1 = exit status
  trap - INT TERM
  if [ -n "$CHILD" ]; then
    kill -TERM "$CHILD" 2>/dev/null || true
    wait "$CHILD" 2>/dev/null || true
  fi
  [ -z "$TMP" ] || rm -rf "$TMP"
  echo "stress_cost: interrupted (nothing kept: the ratios are printed at the end of each round)" >&2
  exit "$1"
}
trap 'interrupted 130' INT
trap 'interrupted 143' TERM
caller=$(pwd)
cd "$(dirname "$0")/.."
SIM=build/devel/lib/granular_drag/granular_drag_sim
# a relative --sim or --versus is the caller's (this runs from the checkout's root)
from_caller() { case "$1" in /*) echo "$1" ;; *) echo "$caller/$1" ;; esac; }
REPS=3
TIME=1000
CG=""
VS=""
PIN=1
while [ $# -gt 0 ]; do
  case "$1" in
    --sim | --versus | --reps | --time | --callgrind)
      [ $# -ge 2 ] || { echo "$1 needs a value" >&2; exit 2; } ;;
  esac
  case "$1" in
    --no-pin) PIN=0; shift ;;
    --sim) SIM=$(from_caller "$2"); shift 2 ;;
    --versus) VS=$(from_caller "$2"); shift 2 ;;
    --reps) REPS="$2"; shift 2 ;;
    --time) TIME="$2"; shift 2 ;;
    --callgrind) CG="$2"; shift 2 ;;
    -h|--help) sed -n '2,31p' "$0"; exit 0 ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -x "$SIM" ] || { echo "no tool at $SIM (build first, or --sim)" >&2; exit 2; }
[ -z "$VS" ] || [ -x "$VS" ] || { echo "--versus $VS is not an executable" >&2; exit 2; }
[[ "$REPS" =~ ^[1-9][0-9]*$ ]] || { echo "--reps $REPS: a whole number >= 1" >&2; exit 2; }
for t in "$TIME" ${CG:+"$CG"}; do
  python3 -c "import math, sys; v = float(sys.argv[1]); sys.exit(0 if v > 0 and math.isfinite(v) else 1)" "$t" 2>/dev/null ||
    { echo "--time / --callgrind $t: a number > 0 [t0]" >&2; exit 2; }
done
TASKSET=()
NCPU=$(nproc 2>/dev/null || echo 1)
if [ "$PIN" = 1 ] && [ "$NCPU" -gt 1 ] && command -v taskset >/dev/null; then
  TASKSET=(taskset -c "$((NCPU - 1))")
fi
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
ARGS=(--scene config/paper_phi080.yaml --drag-force 0.05 --quiet)

# User CPU milliseconds of the waited-for children so far (bash's `times`,
# its second line: "XmY.YYYs ..."), into the variable named $1.  Builtins
# only: `times` in a $(...) subshell would count that subshell's children
# alone, and a sed or awk here would add its own CPU time to the next run's.
children_user() {
  local _ u
  times >"$TMP/times"
  { read -r _; read -r u _; } <"$TMP/times"
  [[ "$u" =~ ^([0-9]+)m([0-9]+)\.([0-9]{3})s$ ]] || { echo "stress_cost: cannot read times' '$u'" >&2; exit 1; }
  printf -v "$1" '%d' $((10#${BASH_REMATCH[1]} * 60000 + 10#${BASH_REMATCH[2]} * 1000 + 10#${BASH_REMATCH[3]}))
}

# Runs "$@" in the background and waits for it; its stderr in $TMP/err.
# Returns its exit status.  Not one blocking `wait`: in a loaded test run a
# SIGINT stayed pending through it until the run ended (hours at --time
# 1e6); a poll with the read builtin on a FIFO nobody writes (no fork: the
# children's CPU time stays the run's) runs a pending trap within 0.1 s.
mkfifo "$TMP/pause"
exec {PAUSE_FD}<>"$TMP/pause"
wait_for() {
  "$@" >/dev/null 2>"$TMP/err" &
  CHILD=$!
  local st=0
  while kill -0 "$CHILD" 2>/dev/null; do
    read -r -t 0.1 -u "$PAUSE_FD" || true
  done
  wait "$CHILD" || st=$?
  CHILD=""
  return "$st"
}

RUN_S=""
run() {  # $1 = on|off, $2 = time, $3 = the binary (default $SIM); sets RUN_S, the user CPU seconds
  local extra=() st=0 u0 u1
  [ "$1" = off ] && extra=(--set output.stress_rate=0)
  children_user u0
  wait_for "${TASKSET[@]}" "${3:-$SIM}" "${ARGS[@]}" --time "$2" --bag "$TMP/b.bag" "${extra[@]}" || st=$?
  children_user u1
  rm -f "$TMP/b.bag"
  if [ "$st" != 0 ]; then
    echo "stress_cost: the $1-run failed (exit status $st): ${3:-$SIM} ${ARGS[*]} --time $2 --bag B ${extra[*]}" >&2
    cat "$TMP/err" >&2
    exit 1
  fi
  printf -v RUN_S '%d.%03d' $(((u1 - u0) / 1000)) $(((u1 - u0) % 1000))
}

echo "# $SIM, --time $TIME, $REPS rounds (on, off alternating), user CPU [s]${TASKSET[*]:+, pinned: ${TASKSET[*]}}"
[ -z "$VS" ] || echo "# versus $VS in the same rounds"
median() {  # $1 = label, then the values
  python3 -c "import statistics, sys; r = [float(x) for x in sys.argv[2:]]; print(f'{sys.argv[1]} {statistics.median(r):.3f} (range {min(r):.3f}-{max(r):.3f})')" "$@"
}
ratios=()
vs_ratios=()
vs_on=()
for r in $(seq 1 "$REPS"); do
  run on "$TIME"
  on=$RUN_S
  run off "$TIME"
  off=$RUN_S
  ratio=$(python3 -c "print(f'{$on / $off:.3f}')")
  ratios+=("$ratio")
  echo "round $r: stress on $on s, off $off s, on/off $ratio"
  if [ -n "$VS" ]; then
    run on "$TIME" "$VS"
    von=$RUN_S
    run off "$TIME" "$VS"
    voff=$RUN_S
    vs_ratios+=("$(python3 -c "print(f'{$von / $voff:.3f}')")")
    vs_on+=("$(python3 -c "print(f'{$von / $on:.4f}')")")
    echo "         versus: on $von s, off $voff s, on/off ${vs_ratios[-1]}; its on-run / the first's ${vs_on[-1]}"
  fi
done
median "median on/off" "${ratios[@]}"
if [ -n "$VS" ]; then
  median "versus: median on/off" "${vs_ratios[@]}"
  median "versus: median on-run / the first's" "${vs_on[@]}"
fi

if [ -n "$CG" ]; then
  for m in on off; do
    extra=()
    [ "$m" = off ] && extra=(--set output.stress_rate=0)
    command -v valgrind >/dev/null || { echo "stress_cost: --callgrind needs valgrind (not found)" >&2; exit 1; }
    st=0
    wait_for valgrind --tool=callgrind --callgrind-out-file="$TMP/cg.$m" "$SIM" "${ARGS[@]}" --time "$CG" \
      --bag "$TMP/b.bag" "${extra[@]}" || st=$?
    rm -f "$TMP/b.bag"
    mv "$TMP/err" "$TMP/vg.$m"
    ir=$(grep -o 'Collected : [0-9]*' "$TMP/vg.$m" | awk '{print $3}' || true)
    if [ "$st" != 0 ] || [ -z "$ir" ]; then
      echo "stress_cost: callgrind of the $m-run failed (exit status $st); valgrind's log:" >&2
      tail -n 40 "$TMP/vg.$m" >&2
      exit 1
    fi
    echo "$ir" >"$TMP/ir.$m"
  done
  on=$(cat "$TMP/ir.on")
  off=$(cat "$TMP/ir.off")
  python3 -c "print(f'callgrind --time $CG: stress on {$on:.4g} Ir, off {$off:.4g} Ir, on/off {$on / $off:.3f}')"
fi
