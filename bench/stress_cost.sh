#!/bin/bash
# What the stress grid costs a user: the default bag run with stress on
# against the same run with output.stress_rate=0, alternating, user CPU time
# of each (bash's time, TIMEFORMAT=%3U: to the millisecond; /usr/bin/time's
# %U gave 10 ms, 1 % of a run), and the ratio on / off per round and its
# median.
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
cd "$(dirname "$0")/.."
SIM=build/devel/lib/granular_drag/granular_drag_sim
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
    --sim) SIM="$2"; shift 2 ;;
    --versus) VS="$2"; shift 2 ;;
    --reps) REPS="$2"; shift 2 ;;
    --time) TIME="$2"; shift 2 ;;
    --callgrind) CG="$2"; shift 2 ;;
    -h|--help) sed -n '2,28p' "$0"; exit 0 ;;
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

run() {  # $1 = on|off, $2 = time, $3 = the binary (default $SIM); prints user CPU seconds
  local extra=()
  [ "$1" = off ] && extra=(--set output.stress_rate=0)
  local TIMEFORMAT=%3U
  { time "${TASKSET[@]}" "${3:-$SIM}" "${ARGS[@]}" --time "$2" --bag "$TMP/b.bag" "${extra[@]}" >/dev/null 2>&3; } 3>&2 2>"$TMP/t"
  rm -f "$TMP/b.bag"
  cat "$TMP/t"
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
  on=$(run on "$TIME")
  off=$(run off "$TIME")
  ratio=$(python3 -c "print(f'{$on / $off:.3f}')")
  ratios+=("$ratio")
  echo "round $r: stress on $on s, off $off s, on/off $ratio"
  if [ -n "$VS" ]; then
    von=$(run on "$TIME" "$VS")
    voff=$(run off "$TIME" "$VS")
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
    valgrind --tool=callgrind --callgrind-out-file="$TMP/cg.$m" "$SIM" "${ARGS[@]}" --time "$CG" \
      --bag "$TMP/b.bag" "${extra[@]}" >/dev/null 2>"$TMP/vg.$m"
    rm -f "$TMP/b.bag"
    grep -o 'Collected : [0-9]*' "$TMP/vg.$m" | awk '{print $3}' >"$TMP/ir.$m"
  done
  on=$(cat "$TMP/ir.on")
  off=$(cat "$TMP/ir.off")
  python3 -c "print(f'callgrind --time $CG: stress on {$on:.4g} Ir, off {$off:.4g} Ir, on/off {$on / $off:.3f}')"
fi
