#!/usr/bin/python3
"""Run time against error: sweep the engine's speed options and plot the Pareto front.

    /usr/bin/python3 bench/pareto/pareto.py [--quick] [--bench PATH] [--out docs]

For each setting (dt_fraction, neighbour skin, sleeping, threads) it runs the
bench binary (granular_drag_bench --time ...) on the phi = 0.80 scene with the
ledger on, over several seeds, and records wall time, particle-steps/s, the
steady intruder speed V, the energy residual per unit work and the
restitution error of a head-on small-small collision at that dt.  The error
in V is relative to the reference (smallest dt, double), with its standard
error over seeds (the reference's and the setting's combined).  Writes
OUT/perf_pareto.png and OUT/perf_pareto_table.md and prints the table.

Default: N = 2000, F_drag = 0.05 (the intruder is stuck at 2.5e-2 at
phi = 0.80), 4 seeds x 600 t0 (transient 100 t0): about 10 minutes on 2 free
cores.  --quick: 2 seeds x 300 t0, about 3 minutes.
"""
import argparse
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(bench, args):
    out = subprocess.run([bench] + args, capture_output=True, text=True, check=True).stdout
    last = [l for l in out.splitlines() if l.strip() and not l.startswith("#")][-1].split()
    # N pack_s steps run_s pstep_per_s kick nbr force kick2 rebuilds V res asleep
    return dict(run_s=float(last[3]), pps=float(last[4]), V=float(last[10]), res=float(last[11]),
                asleep=float(last[12]))


def restitution_err(bench, f):
    out = subprocess.run([bench, "--dt-fraction", str(f), "--restitution"], capture_output=True, text=True,
                         check=True).stdout
    return float(out.split("rel_err=")[1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--bench", default=os.path.join(ROOT, "build-perf/devel/lib/granular_drag/granular_drag_bench"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--n", default="2000")
    ap.add_argument("--force", default="0.05")
    ap.add_argument("--phi", default="0.80")
    a = ap.parse_args()
    seeds = [1, 2] if a.quick else [1, 2, 3, 4]
    T, tr = ("300", "60") if a.quick else ("600", "100")
    ref = dict(name="reference dt=t_c/200", dt=0.005, skin=0.3, sleep=False, threads=1)
    settings = [ref] + [
        dict(name="dt=t_c/100", dt=0.01, skin=0.3, sleep=False, threads=1),
        dict(name="dt=t_c/50 (default)", dt=0.02, skin=0.3, sleep=False, threads=1),
        dict(name="dt=t_c/20", dt=0.05, skin=0.3, sleep=False, threads=1),
        dict(name="dt=t_c/10", dt=0.1, skin=0.3, sleep=False, threads=1),
        dict(name="t_c/50, skin 0.1", dt=0.02, skin=0.1, sleep=False, threads=1),
        dict(name="t_c/50, skin 1.0", dt=0.02, skin=1.0, sleep=False, threads=1),
        dict(name="t_c/50, sleep", dt=0.02, skin=0.3, sleep=True, threads=1),
        dict(name="t_c/20, sleep", dt=0.05, skin=0.3, sleep=True, threads=1),
        dict(name="t_c/50, 2 threads", dt=0.02, skin=0.3, sleep=False, threads=2),
    ]
    rows = []
    for s in settings:
        Vs, ts, ppss, ress, asl = [], [], [], [], []
        for seed in seeds:
            args = ["--n", a.n, "--phi", a.phi, "--drag-force", a.force, "--time", T, "--transient", tr, "--ledger",
                    "--seed", str(seed), "--dt-fraction", str(s["dt"]), "--skin", str(s["skin"]),
                    "--threads", str(s["threads"])]
            if s["sleep"]:
                args.append("--sleep")
            r = run(a.bench, args)
            Vs.append(r["V"]); ts.append(r["run_s"]); ppss.append(r["pps"]); ress.append(abs(r["res"]))
            asl.append(r["asleep"])
            print(f"  {s['name']:24s} seed {seed}: V={r['V']:.5f} run={r['run_s']:.2f}s", file=sys.stderr, flush=True)
        m = sum(Vs) / len(Vs)
        se = math.sqrt(sum((v - m) ** 2 for v in Vs) / (len(Vs) - 1) / len(Vs)) if len(Vs) > 1 else float("nan")
        rows.append(dict(s, V=m, Vse=se, run=sorted(ts)[len(ts) // 2], pps=sorted(ppss)[len(ppss) // 2],
                         res=max(ress), asleep=sum(asl) / len(asl), e_err=restitution_err(a.bench, s["dt"])))
    Vr, Vrse = rows[0]["V"], rows[0]["Vse"]
    for r in rows:
        r["dV"] = (r["V"] - Vr) / Vr
        r["dVse"] = math.sqrt(r["Vse"] ** 2 + Vrse ** 2) / abs(Vr) if r is not rows[0] else r["Vse"] / abs(Vr)
    lines = [f"N = {a.n}, phi = {a.phi}, F_drag = {a.force}, {len(seeds)} seeds x {T} t0 (V after {tr} t0), ledger on; "
             "run time = median wall seconds per run",
             "",
             "| setting | run [s] | particle-steps/s | V | dV/V_ref | +- (1 s.e.) | max res/work | e_n err (1 collision) | asleep |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['name']} | {r['run']:.2f} | {r['pps']:.3g} | {r['V']:.5f} | {100*r['dV']:+.2f}% | "
                     f"{100*r['dVse']:.2f}% | {r['res']:.2e} | {r['e_err']:.1e} | {r['asleep']:.2f} |")
    # cheapest within 1% of the reference (mean deviation), and within its uncertainty
    ok = [r for r in rows[1:] if abs(r["dV"]) <= 0.01]
    ok_stat = [r for r in rows[1:] if abs(r["dV"]) <= max(0.01, 2 * r["dVse"])]
    lines.append("")
    if ok:
        c = min(ok, key=lambda r: r["run"])
        lines.append(f"Cheapest setting with |dV/V_ref| <= 1%: **{c['name']}** ({c['run']:.2f} s).")
    else:
        lines.append("No setting has |dV/V_ref| <= 1% at this statistical precision.")
    if ok_stat:
        c = min(ok_stat, key=lambda r: r["run"])
        lines.append(f"Cheapest setting consistent with the reference (|dV| <= max(1%, 2 s.e.)): **{c['name']}** "
                     f"({c['run']:.2f} s).")
    table = "\n".join(lines)
    print(table)
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "perf_pareto_table.md"), "w") as f:
        f.write(table + "\n")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    pts = sorted(rows[1:], key=lambda r: r["run"])
    front, best = [], float("inf")
    for r in pts:
        err = abs(r["dV"])
        if err < best:
            front.append(r); best = err
    for r in rows[1:]:
        ax[0].errorbar(r["run"], 100 * abs(r["dV"]), yerr=100 * r["dVse"], fmt="o", capsize=3)
        ax[0].annotate(r["name"], (r["run"], 100 * abs(r["dV"])), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax[0].plot([r["run"] for r in front], [100 * abs(r["dV"]) for r in front], "k--", lw=1, label="Pareto front")
    ax[0].axhline(1.0, color="r", lw=0.8, label="1% tolerance")
    ax[0].set_xscale("log"); ax[0].set_xlabel("run time [s]"); ax[0].set_ylabel("|V - V_ref| / V_ref [%]")
    ax[0].legend(fontsize=8); ax[0].set_title("steady speed error")
    for r in rows:
        ax[1].plot(r["run"], r["res"], "s")
        ax[1].annotate(r["name"], (r["run"], r["res"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax[1].set_xscale("log"); ax[1].set_yscale("log"); ax[1].set_xlabel("run time [s]")
    ax[1].set_ylabel("|energy residual| / work"); ax[1].set_title("energy balance")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "perf_pareto.png"), dpi=110)


if __name__ == "__main__":
    main()
