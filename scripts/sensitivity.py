#!/usr/bin/python3
"""Sensitivity of the paper's numbers to the choices it leaves open
(issue 14; docs/VALIDATION.md, "Sensitivity to the unstated choices").

For every variant (one choice changed from the reference reading, or the
paper reading itself) it runs, with scripts/sweep.py, into
results/<name>/<variant>/:
  rest/   constant F from rest, grid --forces-075 / --forces-080
  stop/   drive.schedule "0:0.06, 500:F": set moving, then stepped down to F
  ramp/   drive.schedule "0:0, T:0.06" linear (quasi-static ramp)
  stress/ F = --stress-force below yield, with bags (theta0, C of Eq. 5/7)
then evaluates F_Y by the three protocols (analysis/yield_protocols.py) and
theta0 by the report's surface-stress fit (analysis/report.py), and writes
results/<name>/sensitivity.json: a list of {choice, value, set, F_Y_075,
F_Y_080, F_Y_stopping_075, ..., theta0, ...}.  report.py copies it into
results.json ("sensitivity") when given --sensitivity.

    scripts/sensitivity.py --name sens            # every variant below: 784 runs, ~22 min on 2 cores
    scripts/sensitivity.py --name sens --only reference pergrain   # the reference and the paper reading
Resumable: complete runs are skipped (sweep.py).
"""
import argparse
import json
import math
import os
import signal
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from analysis import bagio, checks, yield_protocols  # noqa: E402
import sweep as sweep_names  # noqa: E402

# (variant id, choice, value, scene overrides), each changed from the
# reference reading (config/reference_phi080.yaml: mass-weighted, static
# bottom friction, phi over the free area, equal numbers, e_n = 0.8, aspect 1).
VARIANTS = [
    ("reference", "reference reading (config/reference_phi0*.yaml)", "-", []),
    ("pergrain", "bottom friction per grain (Eq. 1 as printed): the paper reading", "mu_b g",
     ["bottom.mass_weighted=false"]),
    ("reg1e-3", "plate on a resting grain", "regularised, v_reg = 1e-3",
     ["bottom.law=regularised", "bottom.v_reg=1e-3"]),
    ("reg1e-4", "plate on a resting grain", "regularised, v_reg = 1e-4",
     ["bottom.law=regularised", "bottom.v_reg=1e-4"]),
    ("kinetic", "plate on a resting grain", "kinetic only (u(0) = 0)", ["bottom.law=kinetic"]),
    ("phi_box", "area of phi", "Lx Ly (walls not subtracted)", ["box.phi_area=box"]),
    ("phi_inner", "area of phi", "Lx (Ly - d_w) (inner tangents)", ["box.phi_area=inner"]),
    ("equal_area", "small-grain fraction", "equal areas (0.662)", ["grains.small_fraction=0.662"]),
    ("en09", "restitution e_n", "0.9", ["contact.e_n=0.9"]),
    ("aspect2", "box aspect Lx/Ly", "2", ["box.aspect=2"]),
    ("aspect05", "box aspect Lx/Ly", "0.5", ["box.aspect=0.5"]),
    ("pergrain_reg1e-3", "per grain + regularised plate", "v_reg = 1e-3",
     ["bottom.mass_weighted=false", "bottom.law=regularised", "bottom.v_reg=1e-3"]),
    ("pergrain_reg3e-4", "per grain + regularised plate", "v_reg = 3e-4",
     ["bottom.mass_weighted=false", "bottom.law=regularised", "bottom.v_reg=3e-4"]),
    ("pergrain_reg3e-3", "per grain + regularised plate", "v_reg = 3e-3",
     ["bottom.mass_weighted=false", "bottom.law=regularised", "bottom.v_reg=3e-3"]),
]


def sweeps(a, base, extra):
    """The sweeps of one variant: (folder, phi, forces, seeds, time, sweep.py options)."""
    out = []
    for phi, forces in ((0.75, a.forces_075), (0.80, a.forces_080)):
        quiet = extra + ["--set", "output.stress_rate=0"]  # their bags need the intruder only
        out.append((os.path.join(base, "rest"), phi, forces, a.seeds, a.time, quiet))
        out.append((os.path.join(base, "stop"), phi, forces, a.seeds, a.time + 500,
                    quiet + ["--schedule", "0:0.06, 500:{F}"]))
        out.append((os.path.join(base, "ramp"), phi, [0.06], a.ramp_seeds, a.ramp_time,
                    quiet + ["--schedule", "0:0, %g:{F}" % a.ramp_time, "--schedule-shape", "linear"]))
        # the stress runs are 2000 t0 whatever --time says
        out.append((os.path.join(base, "stress"), phi, [a.stress_force], a.seeds, 2000,
                    extra + ["--set", "output.stress_rate=0.01"]))
    return out


def scene_commands(a, phi, forces, time, opts):
    """The tool's --print-scene command for each force of one sweep: the
    scene and overrides sweep.py gives its runs (seed and outputs aside)."""
    sets = [opts[i + 1] for i, o in enumerate(opts) if o == "--set"]
    sched = opts[opts.index("--schedule") + 1] if "--schedule" in opts else None
    shape = opts[opts.index("--schedule-shape") + 1] if "--schedule-shape" in opts else "steps"
    for F in forces:
        cmd = [a.sim, "--scene", a.scene, "--set", "phi=%.2f" % phi, "--set", "intruder.diameter=10",
               "--drag-force", "%g" % F, "--time", "%g" % time]
        for x in sets:
            cmd += ["--set", x]
        if sched:
            cmd += ["--set", "drive.schedule=" + sched.replace("{F}", "%g" % F),
                    "--set", "drive.schedule_shape=" + shape]
        yield cmd + ["--print-scene"]


def preflight(ap, a, variants):
    """Every scene of every sweep checked by the tool (--print-scene: resolved
    and validated, nothing run) before the first run: a force out of range or
    a variant's refused override stops here, not after hours of runs.
    --jobs at a time; the first refusal in the variants' order is said."""
    todo = {}  # command -> what it checks
    for vid, _, _, sets in variants:
        extra = sum((["--set", s] for s in sets), [])
        for out, phi, forces, _, time, opts in sweeps(a, vid, extra):
            for cmd in scene_commands(a, phi, forces, time, opts):
                todo.setdefault(tuple(cmd), "variant %s, %s at phi %.2f" % (vid, out, phi))

    def check(cmd):
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except subprocess.TimeoutExpired:
            return "the tool did not answer --print-scene within 120 s"
        if res.returncode != 0:
            return "refused by the tool: %s" % (res.stderr.strip() or "exit status %d" % res.returncode)
        return None

    with ThreadPoolExecutor(max_workers=a.jobs) as pool:
        answers = list(pool.map(check, list(todo)))
    for what, why in zip(todo.values(), answers):
        if why:
            ap.error("%s is %s" % (what, why) if why.startswith("refused") else "%s: %s" % (what, why))


def failed_logs(out, phi, forces, seeds):
    """run.log of each run of one sweep that ran (has a log) without a complete summary."""
    dirs = [os.path.join(out, sweep_names.run_name(phi, float("%g" % F), 10.0, seed))
            for F in forces for seed in range(1, seeds + 1)]
    return [os.path.join(d, "run.log") for d in dirs
            if os.path.exists(os.path.join(d, "run.log")) and not bagio.summary_complete(os.path.join(d, "summary.json"))]


def sweep(args, out, phi, forces, seeds, time, extra):
    """sweep.py's exit status for one sweep."""
    cmd = [sys.executable, os.path.join(HERE, "sweep.py"), "--name", os.path.basename(out),
           "--results", os.path.dirname(out), "--phi", "%.2f" % phi, "--force"] + ["%g" % f for f in forces] + [
        "--D", "10", "--seeds", str(seeds), "--time", "%g" % time, "--sim", args.sim, "--jobs", str(args.jobs),
        "--scene", args.scene]
    cmd += extra
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    try:
        rc = proc.wait()
    except KeyboardInterrupt:
        # the sweep got the same Ctrl-C and ends its runs itself (each tool
        # writes its interrupted summary); it is waited for, not killed as
        # subprocess.run would kill it after 0.25 s.  A SIGTERM reached this
        # process alone: the sweep is told (once: a second SIGINT would end
        # its tools at once)
        if checks.was_terminated():
            proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=120)
        except subprocess.TimeoutExpired:
            proc.kill()
        raise
    return rc


def theta0_of(stress_dir, v_min):
    """theta0 and C/C_Eq7 from the stress runs (the report's own fit), or Nones."""
    import numpy as np
    from analysis import report
    runs = report.load_runs([stress_dir], lambda *a: False, log=lambda s: None)
    if not runs:
        return None, None, None, None
    rng = np.random.default_rng(12345)
    pts = [p for p in report.analyse_surface(runs, {}, v_min, 200, rng)
           if "error" not in p and math.isfinite(p["theta0"])]
    if not pts:
        return None, None, None, None
    t0, t0e = report.mean_over_points([p["theta0"] for p in pts], [p["theta0_err"] for p in pts])
    c, ce = report.mean_over_points([p["C_over_eq7"] for p in pts], [p["C_over_eq7_err"] for p in pts])
    return t0, t0e, c, ce


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--name", default="sens")
    ap.add_argument("--results", default=os.path.join(ROOT, "results"))
    ap.add_argument("--only", nargs="+", help="variant ids (default: all)")
    ap.add_argument("--sim", default=os.environ.get(
        "GD_SIM", os.path.join(ROOT, "build", "devel", "lib", "granular_drag", "granular_drag_sim")))
    ap.add_argument("--scene", default=os.path.join(ROOT, "config", "reference_phi080.yaml"))
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--seeds", type=int, default=2, help="seeds of the rest and stop grids")
    ap.add_argument("--ramp-seeds", type=int, default=2)
    ap.add_argument("--time", type=float, default=3000.0, help="run.time of rest and of stop's second part [t0]")
    ap.add_argument("--ramp-time", type=float, default=3000.0, help="0 -> 0.06 over this [t0]")
    ap.add_argument("--forces-075", type=float, nargs="+", default=[0.004, 0.007, 0.01, 0.014, 0.02, 0.03])
    ap.add_argument("--forces-080", type=float, nargs="+", default=[0.01, 0.016, 0.022, 0.03, 0.04, 0.05])
    ap.add_argument("--stress-force", type=float, default=0.003)
    ap.add_argument("--v-min", type=float, default=1e-3)
    a = ap.parse_args(argv)
    by_id = {v[0]: v for v in VARIANTS}
    unknown = [v for v in (a.only or []) if v not in by_id]
    if unknown:
        ap.error("unknown variant(s) %s: valid %s" % (", ".join(unknown), ", ".join(by_id)))
    # before any work (analysis/checks.py; each sweep checks its runs too)
    checks.plain_name(ap, a.name, "--name")
    checks.file_in(ap, a.scene, "--scene")
    for opt, v in (("--seeds", a.seeds), ("--ramp-seeds", a.ramp_seeds), ("--jobs", a.jobs)):
        checks.at_least(ap, v, 1, opt)
    for opt, v in (("--time", a.time), ("--ramp-time", a.ramp_time), ("--v-min", a.v_min)):
        checks.positive(ap, v, opt)
    for opt, vs in (("--forces-075", a.forces_075), ("--forces-080", a.forces_080), ("--stress-force", [a.stress_force])):
        for v in vs:
            checks.finite(ap, v, opt)
    checks.executable(ap, a.sim, "--sim", "build first, or --sim / GD_SIM")
    variants = [by_id[v] for v in a.only] if a.only else VARIANTS  # in --only's order
    preflight(ap, a, variants)
    top = checks.folder_out(ap, os.path.join(a.results, a.name), "sensitivity folder")
    rows = []  # merged with what an earlier invocation wrote, by variant id, in VARIANTS order
    out_path = os.path.join(top, "sensitivity.json")
    if os.path.exists(out_path):
        checks.file_in(ap, out_path, "earlier sensitivity.json")
        try:
            with open(out_path) as f:
                rows = json.load(f)
        except (ValueError, RecursionError) as e:  # RecursionError: nested too deep
            ap.error("earlier '%s' is not JSON (%s): move it away to start afresh" % (out_path, e))
        if not (isinstance(rows, list) and all(isinstance(r, dict) for r in rows)):
            ap.error("earlier '%s' is not a list of rows (objects): move it away to start afresh" % out_path)
    for vid, choice, value, sets in variants:
        base = os.path.join(top, vid)
        extra = sum((["--set", s] for s in sets), [])
        for out, phi, forces, seeds, time, opts in sweeps(a, base, extra):
            rc = sweep(a, out, phi, forces, seeds, time, opts)
            if rc != 0:  # no row of Nones for this variant; the rows before it are kept
                logs = failed_logs(out, phi, forces, seeds)
                sys.stderr.write("sensitivity: variant %s: the sweep %s (phi %.2f) failed (exit %d)%s; "
                                 "fix it and rerun to resume\n" % (
                                     vid, out, phi, rc, ": see " + ", ".join(logs) if logs else " (its message above)"))
                return 1
        yp = yield_protocols.analyse(
            yield_protocols.load([os.path.join(base, p) for p in ("rest", "stop", "ramp")]), a.v_min)
        t0, t0e, c, ce = theta0_of(os.path.join(base, "stress"), a.v_min)
        row = dict(id=vid, choice=choice, value=value, set=sets, theta0=t0, theta0_err=t0e,
                   C_over_eq7=c, C_over_eq7_err=ce)
        for proto, tag in (("rest", ""), ("stopping", "_stopping"), ("ramp", "_ramp"), ("stopping_fit", "_fit")):
            for pk, k in (("0.75", "075"), ("0.80", "080")):
                e = yp.get(proto, {}).get(pk, {})
                row["F_Y%s_%s" % (tag, k)] = e.get("value")
                row["F_Y%s_%s_err" % (tag, k)] = e.get("uncertainty")
                if "bracket" in e:
                    row["bracket%s_%s" % (tag, k)] = e["bracket"]
        rows = [r for r in rows if r.get("id") != vid] + [row]
        sys.stderr.write("sensitivity: %-10s rest %s/%s stop %s/%s ramp %s/%s fit %s/%s theta0 %s\n" % (
            vid, row["F_Y_075"], row["F_Y_080"], row["F_Y_stopping_075"], row["F_Y_stopping_080"],
            row["F_Y_ramp_075"], row["F_Y_ramp_080"], row["F_Y_fit_075"], row["F_Y_fit_080"], t0))
        order = {v[0]: i for i, v in enumerate(VARIANTS)}
        rows.sort(key=lambda r: order.get(r.get("id"), len(order)))
        checks.write_whole(out_path, json.dumps(rows, indent=1), "sensitivity")  # a full disk: one line, 3
    return 0


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "sensitivity", "complete runs and variants are kept: rerun to resume"))
