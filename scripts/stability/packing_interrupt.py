#!/usr/bin/python3
"""Interrupt latency while packing a large bed (docs/STABILITY.md, attack 5).

Starts granular_drag_sim on the paper scene with --set grains.n=N --force,
sends SIGINT (or SIGTERM) DELAY wall seconds after the first "packing:
stage" progress line (--from progress: the signal lands in the relaxation)
or after the start (--from start: also the sizing and random placement of
a large bed), and times from the signal to the exit.  One line per trial:
delay, latency [s], exit status, the last progress line seen.

    scripts/stability/packing_interrupt.py --n 2000000 --delays 1 2 3 5 8
    scripts/stability/packing_interrupt.py --from start --delays 0.5 1 1.5 2 3
"""
import argparse
import os
import signal
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def trial(sim, scene, n, delay, sig, from_start):
    p = subprocess.Popen([sim, "--scene", scene, "--set", "grains.n=%d" % n, "--force", "--time", "1"],
                         stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, bufsize=1)
    lines = []
    first = threading.Event()

    def read():
        for line in p.stderr:
            lines.append(line.rstrip("\n"))
            if "packing: stage" in line:
                first.set()
    t = threading.Thread(target=read, daemon=True)
    t.start()
    if not from_start and not first.wait(600):
        p.kill()
        raise SystemExit("no packing progress line within 600 s")
    time.sleep(delay)
    t0 = time.monotonic()
    p.send_signal(sig)
    rc = p.wait(timeout=600)
    lat = time.monotonic() - t0
    t.join(5)
    progress = [x for x in lines if x.lstrip("\r").startswith("packing: ")]
    return lat, rc, progress[-1] if progress else ""


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", default=os.path.join(ROOT, "build/devel/lib/granular_drag/granular_drag_sim"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "config/paper_phi080.yaml"))
    ap.add_argument("--n", type=int, default=2000000, help="grains (default 2e6)")
    ap.add_argument("--delays", type=float, nargs="+", default=[1, 2, 3, 5, 8],
                    help="wall s after the first progress line (default 1 2 3 5 8)")
    ap.add_argument("--signal", choices=["INT", "TERM"], default="INT")
    ap.add_argument("--from", dest="origin", choices=["progress", "start"], default="progress",
                    help="count the delay from the first relaxation progress line (default) or the start")
    a = ap.parse_args()
    sig = signal.SIGINT if a.signal == "INT" else signal.SIGTERM
    worst = 0.0
    for d in a.delays:
        lat, rc, last = trial(a.sim, a.scene, a.n, d, sig, a.origin == "start")
        worst = max(worst, lat)
        print("N=%d delay=%.1f s latency=%.3f s exit=%d  [%s]" % (a.n, d, lat, rc, last.strip()), flush=True)
    print("worst latency %.3f s over %d trials" % (worst, len(a.delays)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
