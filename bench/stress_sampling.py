#!/usr/bin/python3
"""The error of output.stress_sample_rate: how far a stress window's
average over snapshots taken r times per t0 lies from the same window
averaged over denser snapshots.

    bench/stress_sampling.py [--build build] [--dense 4] [--time 400] [--transient 100]
                             [--window 50] [--keep BAG]

One run of the default bag scene (`granular_drag_sim --scene
config/paper_phi080.yaml --drag-force 0.05`) publishes every snapshot as
its own message (output.stress_rate = output.stress_sample_rate = dense);
after the transient, the messages are cut into windows of the default
stress window (50 t0) and each window is averaged twice: over all its
snapshots (the reference) and over every k-th (rate dense/k, each of the
k phases in turn).  Printed per rate and field (the contact trace
xx + yy, the contact shear xy, the kinetic trace): the rms of the
difference over the rms of the reference, and the largest difference over
the largest |reference|, both over every cell, window and phase.  The
reference shares 1/k of each subsample's snapshots, so the figures are a
lower bound, tight for large k; the k/(k-1) correction for independent
phases is applied to the rms.  Nothing is asserted; the figures go to
docs/PERFORMANCE.md ("Stress grid": the sampling rate) and README.
--window x --dense must round to at least 2 snapshots a window (one gives
no subsample to compare), and --time - --transient must hold one window:
both are checked before the run.
"""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
sys.path.insert(0, os.path.join(ROOT, "bench"))
from analysis import checks  # noqa: E402
import children  # noqa: E402


def read_fields(bag_path, transient):
    import rosbag  # python3-rosbag; the message class comes from the bag's own definition

    times, fields = [], []
    with rosbag.Bag(bag_path) as bag:
        for _, m, _ in bag.read_messages(topics=["stress_grid", "/stress_grid"]):
            t = m.header.stamp.to_sec()
            if t <= transient:
                continue
            if m.samples != 1:
                sys.exit(f"stress_sampling: a message averages {m.samples} snapshots, expected 1")
            cxx, cxy, cyy = (np.asarray(a) for a in (m.contact_xx, m.contact_xy, m.contact_yy))
            kxx, kyy = np.asarray(m.kinetic_xx), np.asarray(m.kinetic_yy)
            fields.append(np.stack([cxx + cyy, cxy, kxx + kyy]))
            times.append(t)
    return np.array(times), np.array(fields)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--dense", type=float, default=4.0, help="snapshots per t0 of the reference (<= 10)")
    ap.add_argument("--time", type=float, default=400.0, help="simulated time [t0]")
    ap.add_argument("--transient", type=float, default=100.0, help="time left out first [t0]")
    ap.add_argument("--window", type=float, default=50.0, help="window [t0] (the default stress_rate's)")
    ap.add_argument("--keep", help="write the bag here (default: a temporary file)")
    a = ap.parse_args()
    sim = checks.executable(ap, os.path.join(checks.folder_in(ap, a.build, "--build"),
                                             "devel/lib/granular_drag/granular_drag_sim"), "the tool")
    for opt, v in (("--dense", a.dense), ("--time", a.time), ("--window", a.window)):
        checks.positive(ap, v, opt)
    if a.dense > 10:
        ap.error("--dense = %s is out of range: valid (0, 10]" % a.dense)
    if not 0 <= a.transient < a.time:
        ap.error("--transient = %s must lie in [0, --time = %s)" % (a.transient, a.time))
    per_window = int(round(a.window * a.dense))
    if per_window < 2:
        ap.error("--window = %g x --dense = %g is %d snapshot(s) a window: valid at least 2 (round(window x "
                 "dense) >= 2: raise --window or --dense)" % (a.window, a.dense, per_window))
    if a.time - a.transient < a.window:
        ap.error("--time = %g - --transient = %g leaves less than one --window = %g: raise --time" % (
            a.time, a.transient, a.window))
    if a.keep:
        checks.file_out(ap, a.keep, "--keep")
    with tempfile.TemporaryDirectory() as tmp:
        bag = a.keep or os.path.join(tmp, "dense.bag")
        cmd = [sim, "--scene", os.path.join(ROOT, "config/paper_phi080.yaml"), "--drag-force", "0.05",
               "--time", str(a.time), "--set", f"output.stress_rate={a.dense}",
               "--set", f"output.stress_sample_rate={a.dense}", "--bag", bag]
        p = children.run(cmd, grace=10.0, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.returncode != 0:
            sys.exit(f"stress_sampling: {' '.join(cmd)} failed:\n{p.stderr[-2000:]}")
        t, f = read_fields(bag, a.transient)
    nw = len(t) // per_window
    if nw < 1:
        sys.exit("stress_sampling: not one whole window after the transient: raise --time")
    f = f[: nw * per_window].reshape(nw, per_window, *f.shape[1:])  # window, snapshot, field, cell
    ref = f.mean(axis=1)
    print(f"# {' '.join(cmd[1:])}")
    print(f"# {nw} windows of {a.window:g} t0 after {a.transient:g} t0, {per_window} snapshots each")
    print("| snapshots per t0 | contact trace: rms / rms, max / max | contact xy | kinetic trace |")
    print("|---|---|---|---|")
    names = ("contact trace", "contact xy", "kinetic trace")
    for k in (2, 4, 8, 16):
        if k > per_window:
            break
        cells = []
        for q in range(len(names)):
            diffs = np.stack([f[:, o::k, q].mean(axis=1) - ref[:, q] for o in range(k)])
            rms = np.sqrt((diffs**2).mean() * k / (k - 1)) / np.sqrt((ref[:, q] ** 2).mean())
            worst = np.abs(diffs).max() / np.abs(ref[:, q]).max()
            cells.append(f"{rms:.1e}, {worst:.1e}")
        print(f"| {a.dense / k:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "stress_sampling", "nothing kept but --keep's bag, if the run ended"))
