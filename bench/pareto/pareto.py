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
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
from analysis import checks  # noqa: E402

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


def run(bench, args, env=None):
    out = subprocess.run([bench] + args, capture_output=True, text=True, check=True, env=env).stdout
    last = [l for l in out.splitlines() if l.strip() and not l.startswith("#")][-1].split()
    # N pack_s steps run_s pstep_per_s kick nbr force kick2 rebuilds V res asleep
    return dict(pack_s=float(last[1]), run_s=float(last[3]), pps=float(last[4]), V=float(last[10]),
                res=float(last[11]), asleep=float(last[12]))


def restitution_err(bench, s):
    out = subprocess.run([bench] + option_args(s) + ["--restitution"], capture_output=True, text=True,
                         check=True).stdout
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
    with ThreadPoolExecutor(max_workers=a.jobs) as ex:
        for name, seed, r in ex.map(one, jobs):
            res.setdefault(name, {})[str(seed)] = r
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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--phase", choices=["both", "accuracy", "timing", "report"], default="both",
                    help="report: table and plot from OUT/perf_pareto.json only")
    ap.add_argument("--overlay", help="another sweep's perf_pareto.json (e.g. F_drag = 0.08, --dt-only) whose V "
                    "errors are drawn on the same plot at this sweep's run times")
    ap.add_argument("--jobs", type=int, default=2, help="accuracy runs at a time")
    ap.add_argument("--reps", type=int, default=3, help="timing rounds")
    ap.add_argument("--timing-time", default="300", help="t0 per timing run")
    ap.add_argument("--bench", default=os.path.join(ROOT, "build-perf/devel/lib/granular_drag/granular_drag_bench"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--n", default="2000")
    ap.add_argument("--force", default="0.05")
    ap.add_argument("--phi", default="0.80")
    ap.add_argument("--tolerance", type=float, default=0.01)
    ap.add_argument("--tol-res", type=float, default=1e-3, help="default rule: median |residual|/work bound")
    ap.add_argument("--tol-en", type=float, default=5e-3, help="default rule: restitution error bound")
    ap.add_argument("--seeds", type=int, help="number of seeds (default 16, --quick 4)")
    ap.add_argument("--time", help="t0 per accuracy run (default 2000, --quick 400)")
    ap.add_argument("--transient", help="t0 left out of V (default 200, --quick 100)")
    ap.add_argument("--dt-only", action="store_true", help="only the time-step settings")
    a = ap.parse_args()
    for opt, v in (("--jobs", a.jobs), ("--reps", a.reps), ("--seeds", a.seeds)):
        checks.at_least(ap, v, 1, opt)
    if a.overlay:
        checks.file_in(ap, a.overlay, "--overlay")
    if a.phase != "report":
        checks.executable(ap, a.bench, "--bench", "build it: docs/PERFORMANCE.md, first lines")
    checks.folder_out(ap, a.out, "--out")
    if a.dt_only:
        SETTINGS[:] = [s for s in SETTINGS if set(s) <= {"name", "dt"}]
    seeds = list(range(1, (a.seeds or (4 if a.quick else 16)) + 1))
    T = a.time or ("400" if a.quick else "2000")
    tr = a.transient or ("100" if a.quick else "200")
    cache = os.path.join(a.out, "perf_pareto.json")
    data = {}
    if os.path.exists(cache):
        with open(cache) as f:
            data = json.load(f)
    if a.phase in ("both", "accuracy"):
        data["accuracy"] = accuracy(a, seeds, T, tr)
    if a.phase in ("both", "timing"):
        data["timing"] = timing(a, a.timing_time, a.reps)
        data["timing_time"] = a.timing_time
    os.makedirs(a.out, exist_ok=True)
    if a.phase != "report":
        with open(cache, "w") as f:
            json.dump(data, f, indent=1)
    report(a, data)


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
    with open(os.path.join(a.out, "perf_pareto_table.md"), "w") as f:
        f.write(table + "\n")
    if any(math.isnan(r["run"]) for r in rows):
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
    fig.savefig(os.path.join(a.out, "perf_pareto.png"), dpi=110)


if __name__ == "__main__":
    main()
