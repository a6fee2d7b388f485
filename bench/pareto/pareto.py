#!/usr/bin/python3
"""Run time against error: sweep the engine's speed options and plot the Pareto front.

    /usr/bin/python3 bench/pareto/pareto.py [--quick] [--jobs J] [--bench PATH] [--out docs]
    /usr/bin/python3 bench/pareto/pareto.py --phase timing     # re-time only, reuse accuracy runs

Two phases, because accuracy and cost need different conditions:

1. accuracy: every setting (dt_fraction, neighbour skin, sleeping,
   threads; mixed precision was measured here and removed, docs/PERFORMANCE.md) is run with the ledger on over SEEDS seeds x T t0 on
   the phi = 0.80 scene (J runs at a time: the results do not depend on the
   load).  It records the steady intruder speed V (after the transient), the
   energy residual per unit work and the fraction asleep; and, per dt, the
   restitution error of one head-on small-small collision.  The error in V is
   relative to the reference (dt = t_c/200, double) and is taken seed by seed
   (paired: the same packing for every setting), so that its standard error
   is that of the paired differences, not the seed-to-seed spread of V.
   Results are cached in OUT/perf_pareto.json.
2. timing: each setting once more, one at a time (nothing else of ours
   running), seed 1 for TT t0, REPS rounds alternating over the settings;
   the median wall time per run of T t0 and the particle-steps per second.

Writes OUT/perf_pareto.png and OUT/perf_pareto_table.md and prints the table;
the default setting is chosen as the cheapest whose |dV| is within the
tolerance (1 %) and statistically consistent with it (|dV| + 2 s.e. <= 1 %
is "resolved within 1 %").

Default: N = 2000, F_drag = 0.05 (at the paper's 2.5e-2 the intruder is stuck
at phi = 0.80 in this engine, docs/VALIDATION.md), 16 seeds x 2000 t0
(transient 200 t0): about 25 minutes of one core for the accuracy phase,
1 minute for the timing.  --quick: 4 seeds x 400 t0.  --force, --n, --seeds,
--time, --transient and --dt-only (time-step settings only) set up other
sweeps, e.g. well above yield, where the intruder crosses the box several
times per run and V self-averages:

    bench/pareto/pareto.py --force 0.08 --seeds 8 --time 1000 --transient 100 --dt-only --out docs/pareto_f008

Every option is checked before any run: --n a whole number in [1, 2e7],
--force in [-0.1, 0.1], --phi in (0.05, 0.835] (the scene's ranges),
--time and --timing-time in (0, 1e6] t0, --transient in [0, --time),
--seeds >= 2 (the paired standard error needs two), and the bench is asked
to accept every setting at these values.  --phase timing and --phase report
read the accuracy phase from OUT/perf_pareto.json: it must exist and match
the command line (--n, --phi, --force, --time, --transient, --seeds when
given, taken from it when not; the settings: --dt-only or not).  The cache
is written (whole) after the accuracy phase and again after the timing
phase.  A failed run stops the sweep with the bench's own message.  Ctrl-C
stops the runs in flight and ends with one line and exit status 130.
"""
import argparse
import importlib.util
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
sys.path.insert(0, os.path.join(ROOT, "bench"))
from analysis import checks  # noqa: E402
import children  # noqa: E402

# Every run of the bench: stopped (SIGINT to its group) on Ctrl-C, the ones
# in flight in the accuracy phase's threads too (the executor would wait
# for them: 28 s).
POOL = children.Pool()


class RunFailed(Exception):
    """A bench run that failed: its command, exit status and stderr."""

SETTINGS = [
    dict(name="reference dt=t_c/200", dt=0.005),
    dict(name="dt=t_c/100", dt=0.01),
    dict(name="dt=t_c/50", dt=0.02),
    dict(name="dt=t_c/25 (default)", dt=0.04),
    dict(name="dt=t_c/20", dt=0.05),
    dict(name="dt=t_c/10", dt=0.1),
    dict(name="t_c/50, skin 0.1", dt=0.02, skin=0.1),
    dict(name="t_c/50, skin 1.0", dt=0.02, skin=1.0),
    dict(name="t_c/50, sleep", dt=0.02, sleep=True),
    dict(name="t_c/25, sleep", dt=0.04, sleep=True),
    dict(name="t_c/50, 2 threads", dt=0.02, threads=2),
]


def option_args(s):
    a = ["--dt-fraction", str(s["dt"]), "--skin", str(s.get("skin", 0.3)), "--threads", str(s.get("threads", 1))]
    if s.get("sleep"):
        a.append("--sleep")
    return a


def bench_out(bench, args, env=None):
    """The bench's stdout; RunFailed with its stderr if it fails."""
    r = POOL.run([bench] + args, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        raise RunFailed("granular_drag_bench failed (exit status %d): %s %s\n%s" % (
            r.returncode, bench, " ".join(args), r.stderr.strip()[-2000:]))
    return r.stdout


def run(bench, args, env=None):
    out = bench_out(bench, args, env)
    last = [l for l in out.splitlines() if l.strip() and not l.startswith("#")][-1].split()
    # N pack_s steps run_s pstep_per_s kick nbr force kick2 rebuilds V res asleep
    return dict(pack_s=float(last[1]), run_s=float(last[3]), pps=float(last[4]), V=float(last[10]),
                res=float(last[11]), asleep=float(last[12]))


def restitution_err(bench, s):
    out = bench_out(bench, option_args(s) + ["--restitution"])
    return float(out.split("rel_err=")[1])


def accuracy(a, seeds, T, tr):
    jobs = []
    for s in SETTINGS:
        for seed in seeds:
            jobs.append((s, seed))
    env = dict(os.environ, OMP_WAIT_POLICY="passive")

    def one(job):
        s, seed = job
        args = ["--n", a.n, "--phi", a.phi, "--drag-force", a.force, "--time", T, "--transient", tr, "--ledger",
                "--seed", str(seed)] + option_args(s)
        r = run(a.bench, args, env)
        print(f"  {s['name']:26s} seed {seed:2d}: V={r['V']:.5f} res={r['res']:.2e}", file=sys.stderr, flush=True)
        return s["name"], seed, r

    res = {}
    ex = ThreadPoolExecutor(max_workers=a.jobs)
    try:
        for name, seed, r in ex.map(one, jobs):
            res.setdefault(name, {})[str(seed)] = r
    except BaseException:  # Ctrl-C or a failed run: stop the runs in flight, start no other
        POOL.stop_all()
        ex.shutdown(wait=True, cancel_futures=True)
        raise
    ex.shutdown()
    out = {"n": a.n, "phi": a.phi, "force": a.force, "T": T, "transient": tr, "seeds": seeds, "runs": res,
           "e_err": {s["name"]: restitution_err(a.bench, s) for s in SETTINGS}}
    return out


def timing(a, T, reps):
    env = dict(os.environ, OMP_WAIT_POLICY="passive")
    t = {s["name"]: [] for s in SETTINGS}
    for rep in range(reps):
        for s in SETTINGS:
            args = ["--n", a.n, "--phi", a.phi, "--drag-force", a.force, "--time", T, "--transient", "0",
                    "--ledger", "--seed", "1"] + option_args(s)
            r = run(a.bench, args, env)
            t[s["name"]].append(r)
            print(f"  timing {rep}: {s['name']:26s} {r['run_s']:.2f} s {r['pps']:.3g} p-s/s", file=sys.stderr,
                  flush=True)
    return {k: dict(run_s=statistics.median(x["run_s"] for x in v), pps=statistics.median(x["pps"] for x in v),
                    all_pps=[x["pps"] for x in v]) for k, v in t.items()}


def number(ap, text, opt, lo, hi, integer=False, lo_open=False):
    """text as a number in [lo, hi] ((lo, hi] with lo_open), else ap.error."""
    try:
        v = float(text)
        if integer and v != int(v):
            raise ValueError
    except (TypeError, ValueError, OverflowError):
        v = math.nan
    if not (math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi):
        ap.error("%s = %s is out of range: valid %s%g, %g]%s" % (opt, text, "(" if lo_open else "[", lo, hi,
                                                               ", a whole number" if integer else ""))
    return int(v) if integer else v


def load_cache(ap, path):
    checks.file_in(ap, path, "the cache")
    try:
        with open(path) as f:
            data = json.load(f)
        if not isinstance(data, dict):
            raise ValueError("not an object")
    except (OSError, ValueError, RecursionError) as e:  # RecursionError: nested too deep
        ap.error("the cache '%s' is no perf_pareto.json (%s): remove it or give another --out" % (path, e))
    return data


def check_accuracy(ap, acc, where, names, hint=""):
    """acc (an accuracy phase read back) has every setting of names (the
    reference first), each over the reference's seeds, and at least two
    seeds; else ap.error naming where and what to do."""
    try:
        runs, e_err = acc["runs"], acc["e_err"]
        missing = [n for n in names if n not in runs or n not in e_err]
        if missing:
            ap.error("%s has no runs for %s%s" % (where, ", ".join(repr(n) for n in missing),
                                                 hint or ": rerun the accuracy phase"))
        seeds = set(runs[names[0]])
        if len(seeds) < 2:
            ap.error("%s has %d seed(s): the paired standard error needs at least 2: rerun the accuracy phase "
                     "with --seeds >= 2" % (where, len(seeds)))
        short = [n for n in names if len(seeds & set(runs[n])) < 2]
        if short:
            ap.error("%s has fewer than 2 of the reference's seeds for %s: rerun the accuracy phase" % (
                where, ", ".join(repr(n) for n in short)))
        for k in ("n", "phi", "force", "T", "transient"):
            float(acc[k])
        len(acc["seeds"])
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        ap.error("%s is no accuracy phase of pareto.py (%s %s): rerun the accuracy phase" % (
            where, type(e).__name__, e))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--phase", choices=["both", "accuracy", "timing", "report"], default="both",
                    help="report: table and plot from OUT/perf_pareto.json only")
    ap.add_argument("--overlay", help="another sweep's perf_pareto.json (e.g. F_drag = 0.08, --dt-only) whose V "
                    "errors are drawn on the same plot at this sweep's run times")
    ap.add_argument("--jobs", type=int, default=2, help="accuracy runs at a time")
    ap.add_argument("--reps", type=int, default=3, help="timing rounds")
    ap.add_argument("--timing-time", default="300", help="t0 per timing run, (0, 1e6]")
    ap.add_argument("--bench", default=os.path.join(ROOT, "build/devel/lib/granular_drag/granular_drag_bench"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--n", help="grains, [1, 2e7] (default 2000; timing, report: the cache's)")
    ap.add_argument("--force", help="F_drag, [-0.1, 0.1] (default 0.05; timing, report: the cache's)")
    ap.add_argument("--phi", help="area fraction, (0.05, 0.835] (default 0.80; timing, report: the cache's)")
    ap.add_argument("--tolerance", type=float, default=0.01)
    ap.add_argument("--tol-res", type=float, default=1e-3, help="default rule: median |residual|/work bound")
    ap.add_argument("--tol-en", type=float, default=5e-3, help="default rule: restitution error bound")
    ap.add_argument("--seeds", type=int, help="number of seeds, >= 2 (default 16, --quick 4)")
    ap.add_argument("--time", help="t0 per accuracy run, (0, 1e6] (default 2000, --quick 400)")
    ap.add_argument("--transient", help="t0 left out of V, [0, --time) (default 200, --quick 100)")
    ap.add_argument("--dt-only", action="store_true", help="only the time-step settings")
    a = ap.parse_args()
    for opt, v in (("--jobs", a.jobs), ("--reps", a.reps)):
        checks.at_least(ap, v, 1, opt)
    checks.at_least(ap, a.seeds, 2, "--seeds")
    for opt, v in (("--tolerance", a.tolerance), ("--tol-res", a.tol_res), ("--tol-en", a.tol_en)):
        checks.positive(ap, v, opt)
    if a.dt_only:
        SETTINGS[:] = [s for s in SETTINGS if set(s) <= {"name", "dt"}]
    names = [s["name"] for s in SETTINGS]
    # the numbers, as numbers, before any run (the text goes on to the bench)
    checked = {}
    for opt, attr, lo, hi, integer, lo_open in (("--n", "n", 1, 2e7, True, False),
                                                ("--force", "force", -0.1, 0.1, False, False),
                                                ("--phi", "phi", 0.05, 0.835, False, True),
                                                ("--time", "time", 0, 1e6, False, True),
                                                ("--transient", "transient", 0, 1e6, False, False),
                                                ("--timing-time", "timing_time", 0, 1e6, False, True)):
        if getattr(a, attr) is not None:
            checked[attr] = number(ap, getattr(a, attr), opt, lo, hi, integer, lo_open)
    if a.overlay:
        checks.file_in(ap, a.overlay, "--overlay")
        ov = load_cache(ap, a.overlay)
        if "accuracy" not in ov:
            ap.error("--overlay '%s' has no accuracy phase" % a.overlay)
        runs = ov["accuracy"].get("runs") if isinstance(ov["accuracy"], dict) else None
        check_accuracy(ap, ov["accuracy"], "--overlay '%s'" % a.overlay,
                       [SETTINGS[0]["name"]] + [n for n in (runs or {}) if n != SETTINGS[0]["name"]])
    if a.phase != "report":
        checks.executable(ap, a.bench, "--bench",
                          "build it: bash scripts/quickstart.sh run (or cmake --build build --target granular_drag_bench)")
    cache = os.path.join(a.out, "perf_pareto.json")
    if os.path.exists(a.out) and not os.path.isdir(a.out):
        ap.error("--out '%s' exists and is not a folder" % a.out)
    if a.phase == "report":
        checks.folder_in(ap, a.out, "--out")  # read only: nothing is made
    data = load_cache(ap, cache) if os.path.exists(cache) else {}
    if a.phase in ("timing", "report"):
        # the accuracy phase is the cache's: it must be there and be the sweep the command line names
        if "accuracy" not in data:
            ap.error("--phase %s reads the accuracy phase from '%s', which %s: run --phase accuracy (or both) "
                     "first, or give the --out it was written to" % (
                         a.phase, cache, "has none" if data else "does not exist"))
        acc = data["accuracy"]
        check_accuracy(ap, acc, "the cache '%s'" % cache, names,
                       "" if a.dt_only else " (made with --dt-only?): add --dt-only, or rerun the accuracy phase")
        for opt, attr, key in (("--n", "n", "n"), ("--force", "force", "force"), ("--phi", "phi", "phi"),
                               ("--time", "time", "T"), ("--transient", "transient", "transient")):
            if attr in checked and checked[attr] != float(acc[key]):
                ap.error("%s = %s does not match the cache '%s' (its accuracy runs have %s %s): give the "
                         "cache's value, leave the option out, or rerun the accuracy phase" % (
                             opt, getattr(a, attr), cache, key, acc[key]))
            setattr(a, attr, str(acc[key]))
        if a.seeds is not None and a.seeds != len(acc["runs"][names[0]]):
            ap.error("--seeds = %d does not match the cache '%s' (%d seeds)" % (
                a.seeds, cache, len(acc["runs"][names[0]])))
    a.n = a.n or "2000"
    a.force = a.force or "0.05"
    a.phi = a.phi or "0.80"
    T = a.time or ("400" if a.quick else "2000")
    tr = a.transient or ("100" if a.quick else "200")
    if not float(tr) < float(T):
        ap.error("--transient = %s is out of range: valid [0, --time = %s)" % (tr, T))
    seeds = list(range(1, (a.seeds or (4 if a.quick else 16)) + 1))
    if a.phase != "report":  # made (and probed) once every option has passed: a refusal leaves no --out
        checks.folder_out(ap, a.out, "--out")
        # the bench itself accepts every setting at these values (its own message if not), before any run
        for s in SETTINGS:
            r = subprocess.run([a.bench, "--phi", a.phi, "--drag-force", a.force] + option_args(s) +
                               ["--restitution"], capture_output=True, text=True)
            if r.returncode != 0:
                ap.error("the bench refuses setting '%s' at phi %s, F_drag %s: %s" % (
                    s["name"], a.phi, a.force, r.stderr.strip()[-1000:]))
    if importlib.util.find_spec("matplotlib") is None:  # said now, not only after the sweep
        print("pareto: matplotlib is not installed (python3-matplotlib): the table will be written, not the plot",
              file=sys.stderr)
    scene = {"n": a.n, "phi": a.phi, "force": a.force}
    try:
        if a.phase in ("both", "accuracy"):
            data["accuracy"] = accuracy(a, seeds, T, tr)
            old = data.get("timing_scene", scene if "timing" in data else None)
            if old is not None and {k: float(v) for k, v in old.items()} != {k: float(v) for k, v in scene.items()}:
                # timing of another N, phi or F_drag: not this sweep's cost
                for k in ("timing", "timing_time", "timing_scene"):
                    data.pop(k, None)
                print("pareto: the cached timing phase was of N %s, phi %s, F_drag %s: dropped" % (
                    old["n"], old["phi"], old["force"]), file=sys.stderr)
            checks.write_whole(cache, json.dumps(data, indent=1), "pareto")
        if a.phase in ("both", "timing"):
            data["timing"] = timing(a, a.timing_time, a.reps)
            data["timing_time"] = a.timing_time
            data["timing_scene"] = scene
            checks.write_whole(cache, json.dumps(data, indent=1), "pareto")
    except RunFailed as e:
        sys.stderr.write("pareto: %s\n" % e)
        return 1
    ts = data.get("timing_scene")
    if ts is not None and {k: float(v) for k, v in ts.items()} != {
            k: float(data["accuracy"][k]) for k in ("n", "phi", "force")}:
        print("pareto: the cached timing phase is of N %s, phi %s, F_drag %s, not the accuracy phase's: "
              "reported without run times (rerun --phase timing)" % (ts["n"], ts["phi"], ts["force"]),
              file=sys.stderr)
        data = {k: v for k, v in data.items() if k not in ("timing", "timing_time")}
    report(a, data)
    return 0


def v_errors(acc):
    """Per setting: mean paired dV/V_ref and its standard error."""
    runs = acc["runs"]
    ref = runs[SETTINGS[0]["name"]]
    seeds = sorted(ref, key=int)
    Vr = statistics.mean(ref[k]["V"] for k in seeds)
    out = {}
    for name, rr in runs.items():
        d = [(rr[k]["V"] - ref[k]["V"]) / Vr for k in seeds if k in rr]
        out[name] = (statistics.mean(d), statistics.stdev(d) / math.sqrt(len(d)) if name != SETTINGS[0]["name"] else 0.0)
    return out


def report(a, data):
    acc, tim = data["accuracy"], data.get("timing", {})
    runs = acc["runs"]
    ref_name = SETTINGS[0]["name"]
    ref = runs[ref_name]
    seeds = sorted(ref, key=int)
    Vr = statistics.mean(ref[k]["V"] for k in seeds)
    Vr_se = statistics.stdev(ref[k]["V"] for k in seeds) / math.sqrt(len(seeds))
    ve = v_errors(acc)
    rows = []
    for s in SETTINGS:
        rr = runs[s["name"]]
        V = statistics.mean(rr[k]["V"] for k in seeds)
        dV, dse = ve[s["name"]]
        t = tim.get(s["name"], {})
        rows.append(dict(name=s["name"], V=V, dV=dV, dse=dse,
                         res=statistics.median(abs(rr[k]["res"]) for k in seeds),
                         resmax=max(abs(rr[k]["res"]) for k in seeds),
                         asleep=statistics.mean(rr[k]["asleep"] for k in seeds), e_err=acc["e_err"][s["name"]],
                         run=t.get("run_s", float("nan")), pps=t.get("pps", float("nan"))))
    tol = a.tolerance
    def num(x, fmt):
        return "-" if math.isnan(x) else format(x, fmt)

    lines = [f"N = {acc['n']}, phi = {acc['phi']}, F_drag = {acc['force']}; accuracy: {len(seeds)} seeds x "
             f"{acc['T']} t0 (V after {acc['transient']} t0), ledger on; V_ref = {Vr:.5f} +- {Vr_se:.5f} (1 s.e. "
             f"over seeds); dV paired by seed; cost: median of the timing runs ({data.get('timing_time', '?')} t0, "
             "seed 1, one run at a time)",
             "",
             "| setting | run [s] | particle-steps/s | V | dV/V_ref | +- (1 s.e., paired) | res/work (median, max) | "
             "e_n err (1 collision) | asleep |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['name']} | {num(r['run'], '.2f')} | {num(r['pps'], '.3g')} | {r['V']:.5f} | {100*r['dV']:+.2f}% | "
                     f"{100*r['dse']:.2f}% | {r['res']:.1e}, {r['resmax']:.1e} | {r['e_err']:.1e} | "
                     f"{r['asleep']:.2f} |")
    ok = [r for r in rows[1:] if abs(r["dV"]) + 2 * r["dse"] <= tol and not math.isnan(r["run"])]
    lines.append("")
    if ok:
        c = min(ok, key=lambda r: r["run"])
        lines.append(f"Cheapest setting resolved within {100*tol:.0f}% of the reference (|dV| + 2 s.e. <= "
                     f"{100*tol:.0f}%): **{c['name']}** ({c['run']:.2f} s per run).")
    else:
        lines.append(f"No setting is resolved within {100*tol:.0f}% (|dV| + 2 s.e.) at this precision.")
    # The default rule (docs/PERFORMANCE.md): V consistent with the reference
    # (|dV| <= 2 paired s.e., here and in the overlay sweep), median energy
    # residual per unit work <= --tol-res, restitution error <= --tol-en;
    # the cheapest such setting.
    ov = None
    if a.overlay:
        with open(a.overlay) as f:
            ov = v_errors(json.load(f)["accuracy"])

    def passes(r):
        if abs(r["dV"]) > 2 * r["dse"] or r["res"] > a.tol_res or r["e_err"] > a.tol_en:
            return False
        if ov is not None:
            if r["name"] not in ov:
                return False
            d, se = ov[r["name"]]
            if abs(d) > 2 * se:
                return False
        return True

    cand = [r for r in rows[1:] if not math.isnan(r["run"]) and passes(r)]
    if cand:
        c = min(cand, key=lambda r: r["run"])
        lines.append(f"Cheapest setting by the default rule (|dV| <= 2 s.e.{' in both sweeps' if ov else ''}, "
                     f"res/work <= {a.tol_res:g}, e_n error <= {a.tol_en:g}): **{c['name']}** "
                     f"({c['run']:.2f} s per run).")
    table = "\n".join(lines)
    print(table)
    checks.write_whole(os.path.join(a.out, "perf_pareto_table.md"), table + "\n", "pareto")
    if any(math.isnan(r["run"]) for r in rows):
        return
    if importlib.util.find_spec("matplotlib") is None:
        print("pareto: no plot: matplotlib is not installed (python3-matplotlib); the table is written",
              file=sys.stderr)
        return
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    pts = sorted(rows[1:], key=lambda r: r["run"])
    front, best = [], float("inf")
    for r in pts:
        err = abs(r["dV"]) + 2 * r["dse"]
        if err < best:
            front.append(r)
            best = err
    for r in rows[1:]:
        ax[0].errorbar(r["run"], 100 * abs(r["dV"]), yerr=200 * r["dse"], fmt="o", capsize=3)
        ax[0].annotate(r["name"], (r["run"], 100 * abs(r["dV"])), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax[0].plot([r["run"] for r in front], [100 * abs(r["dV"]) for r in front], "k--", lw=1, label="Pareto front")
    if a.overlay:
        with open(a.overlay) as f:
            ov = json.load(f)["accuracy"]
        ve = v_errors(ov)
        xs = [(r["run"], ve[r["name"]]) for r in rows[1:] if r["name"] in ve]
        ax[0].errorbar([x for x, _ in xs], [100 * abs(e[0]) for _, e in xs], yerr=[200 * e[1] for _, e in xs],
                       fmt="s", mfc="none", color="gray", capsize=2,
                       label=f"F_drag = {ov['force']} ({len(ov['seeds'])} seeds x {ov['T']} t0)")
    ax[0].axhline(100 * tol, color="r", lw=0.8, label=f"{100*tol:.0f}% tolerance")
    ax[0].set_xscale("log"); ax[0].set_xlabel(f"run time of {data.get('timing_time')} t0 [s]")
    ax[0].set_ylabel("|V - V_ref| / V_ref [%]  (bars: 2 s.e., paired)")
    ax[0].legend(fontsize=8); ax[0].set_title(f"steady speed error, N = {acc['n']}")
    for r in rows:
        ax[1].plot(r["run"], r["res"], "s")
        ax[1].annotate(r["name"], (r["run"], r["res"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax[1].set_xscale("log"); ax[1].set_yscale("log"); ax[1].set_xlabel(f"run time of {data.get('timing_time')} t0 [s]")
    ax[1].set_ylabel("|energy residual| / work (median over seeds)"); ax[1].set_title("energy balance")
    fig.tight_layout()
    # whole or not at all, as the table: into a file beside it, then renamed over it
    fd, tmp = tempfile.mkstemp(prefix=".perf_pareto.", suffix=".png", dir=a.out)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, os.path.join(a.out, "perf_pareto.png"))
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "pareto", "the phases completed are kept in OUT/perf_pareto.json; the "
                                  "runs in flight were stopped"))
