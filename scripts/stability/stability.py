#!/usr/bin/python3
"""Stability map of the default integrator (docs/STABILITY.md).

Drives the headless tool (granular_drag_sim) with --set overrides over the
groups below and records, for each case, the outcome

    completed   exit 0
    health      exit 4: the engine's health guard stopped the run (message kept)
    refused     exit 2: the scene validation refused it (message kept)
    timeout     the case ran past --timeout (packing near jamming)

with max_overlap, energy_residual (ledger residual / work, summary), dt and
steps.  Two groups use the probe (probe.cpp, build it with build_probe.sh):
`past_limit` runs dt_fraction beyond the scene's 0.25 by bypassing the
validation, and `long` tracks the energy residual over a long run.

Results: one JSON line per case in <out>/<group>.jsonl (default
results/stability/); a rerun skips cases already recorded (delete the file
to redo a group).  Cases run one at a time under nice.

    scripts/stability/stability.py                        # every group except long
    scripts/stability/stability.py --group dt_speed force
    scripts/stability/stability.py --group long --long-steps 1000000     # ~2 min
    scripts/stability/stability.py --group long --long-steps 10000000    # the 10^7 run
    scripts/stability/stability.py --report               # markdown tables on stdout
    scripts/stability/plot.py                             # docs/stability_map.png
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from analysis import checks  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SCENE = os.path.join(ROOT, "config", "paper_phi080.yaml")

DT = [0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.24, 0.25]
STEPS = 10000  # steps per case in the dt groups


def cases():
    """(group, label, sets, how): how = ('steps', N) or ('time', T) or ('probe', args)."""
    out = []
    # dt against stiffness: kn and kt scaled together (kt = kn, the paper's ratio)
    for kn in [0.01, 0.1, 1, 10, 100]:
        for f in DT:
            out.append(("dt_kn", f"kn={kn} kt=kn dt={f}",
                        {"contact.kn": kn, "contact.kt": kn, "dt_fraction": f}, ("steps", STEPS)))
    # kn alone (kt stays 1): the ratio kt/kn changes too
    for kn in [0.01, 0.1, 10, 100]:
        for f in [0.02, 0.1, 0.25]:
            out.append(("dt_kn_only", f"kn={kn} kt=1 dt={f}",
                        {"contact.kn": kn, "dt_fraction": f}, ("steps", STEPS)))
    # kt/kn ratio at kn = 1
    for kt in [0.1, 0.5, 2, 3, 4, 6, 10, 100]:
        for f in [0.02, 0.1, 0.25]:
            out.append(("dt_kt", f"kt={kt} dt={f}", {"contact.kt": kt, "dt_fraction": f}, ("steps", STEPS)))
    # dt against speed: velocity-controlled drags
    for v in [0.03, 0.1, 0.3, 0.5, 1, 2, 5, 10]:
        for f in DT:
            out.append(("dt_speed", f"v={v} dt={f}",
                        {"drive.mode": "velocity", "drive.velocity": v, "dt_fraction": f}, ("steps", STEPS)))
    # the same speeds with the overlap guard at its widest (2 d): what the integrator does unguarded
    for v in [0.5, 1, 2, 5, 10]:
        for f in [0.02, 0.25]:
            out.append(("speed_unguarded", f"v={v} dt={f} max_overlap=2",
                        {"drive.mode": "velocity", "drive.velocity": v, "dt_fraction": f,
                         "health.max_overlap": 2}, ("steps", STEPS)))
    # drag force 0 .. 100x the yield (~0.02-0.03 kn d)
    for F in [0, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2, 3, 10]:
        for f in [0.02, 0.25]:
            out.append(("force", f"F={F} dt={f}", {"drag_force": F, "dt_fraction": f}, ("time", 300)))
    # packing fraction up to the scene limit
    for phi in [0.5, 0.7, 0.75, 0.8, 0.82, 0.83, 0.835, 0.84, 0.85]:
        out.append(("phi", f"phi={phi}", {"phi": phi}, ("time", 300)))
    # intruder diameter; grains.n grows so the box stays ~5.5 D wide (default 10 d in ~55 d)
    for D in [1, 2, 5, 10, 20, 30, 40]:
        n = max(2000, int(round(20 * D * D)))
        out.append(("diameter", f"D={D} n={n}", {"intruder.diameter": D, "grains.n": n}, ("time", 300)))
    for D, n in [(40, 200), (40, 1200), (40, 1300)]:  # too few grains: the box error names the fix
        out.append(("diameter", f"D={D} n={n}", {"intruder.diameter": D, "grains.n": n}, ("time", 300)))
    # restitution
    for e in [0.1, 0.2, 0.3, 0.5, 0.8, 0.9, 1.0]:
        for f in [0.02, 0.1, 0.25]:
            out.append(("e_n", f"e_n={e} dt={f}", {"contact.e_n": e, "dt_fraction": f}, ("time", 300)))
    # tangential dashpot given on its own (the scene checks the dashpot limit for eta_n only)
    for et in [1, 2, 5, 10, 100]:
        for f in [0.02, 0.25]:
            out.append(("eta_t", f"eta_t={et} dt={f}", {"contact.eta_t": et, "dt_fraction": f}, ("steps", STEPS)))
    # the limit, finer: default scene (force mode, F = 0.025 and 0.05) and v = 0.1
    for f in [0.1, 0.11, 0.12, 0.13, 0.14, 0.15]:
        for F in [0.025, 0.05]:
            out.append(("dt_fine", f"F={F} dt={f}", {"drag_force": F, "dt_fraction": f}, ("steps", 20000)))
        out.append(("dt_fine", f"v=0.1 dt={f}", {"drive.mode": "velocity", "drive.velocity": 0.1,
                                                "dt_fraction": f}, ("steps", 20000)))
    # dashpots: dt against the dashpot's own time scale m_eff / eta
    for e in [0.1, 0.15, 0.2, 0.3, 0.5]:
        for f in [0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1]:
            out.append(("dashpot", f"e_n={e} dt={f}", {"contact.e_n": e, "dt_fraction": f}, ("steps", STEPS)))
    for et in [0.5, 1, 2, 3, 5]:
        for f in [0.01, 0.02, 0.05]:
            out.append(("dashpot", f"eta_t={et} dt={f}", {"contact.eta_t": et, "dt_fraction": f}, ("steps", STEPS)))
    # beyond the scene's dt_fraction limit (probe, validation bypassed)
    for f in [0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.7, 0.8]:
        out.append(("past_limit", f"dt={f} force F=0.05", {"drag_force": 0.05}, ("probe", f)))
        out.append(("past_limit", f"dt={f} velocity v=0.3",
                    {"drive.mode": "velocity", "drive.velocity": 0.3}, ("probe", f)))
    return out


def fmt(v):
    return repr(v) if isinstance(v, float) else str(v)


def run_tool(sim, sets, how, timeout):
    base = [sim, "--scene", SCENE, "--quiet"]
    for k, v in sets.items():
        base += ["--set", f"{k}={fmt(v)}"]
    with tempfile.TemporaryDirectory() as td:
        js = os.path.join(td, "s.json")
        rec = {}
        if how[0] == "steps":
            # dt first (a zero-step run), then the run time for the step count
            p = subprocess.run(base + ["--time", "1e-9", "--summary", js], capture_output=True, text=True,
                               timeout=timeout)
            if p.returncode != 0:
                return {"outcome": "refused" if p.returncode == 2 else f"exit {p.returncode}",
                        "rc": p.returncode, "message": p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ""}
            dt = json.load(open(js))["dt"]
            run_time = how[1] * dt
        else:
            run_time = how[1]
        cmd = ["nice", "-n", "10"] + base + ["--time", fmt(run_time), "--summary", js]
        t0 = time.time()
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"outcome": "timeout", "rc": None, "wall": timeout, "message": f"over {timeout} s"}
        rec["wall"] = round(time.time() - t0, 2)
        rec["rc"] = p.returncode
        rec["outcome"] = {0: "completed", 2: "refused", 4: "health"}.get(p.returncode, f"exit {p.returncode}")
        err = [l for l in p.stderr.strip().splitlines() if l.strip()]
        if p.returncode != 0:
            rec["message"] = err[-1].replace("granular_drag_sim: ", "") if err else ""
        if os.path.exists(js):
            s = json.load(open(js))
            for k in ["dt", "steps", "sim_time", "max_overlap", "energy_residual", "mean_speed", "work_in",
                      "intruder_x", "run_seconds", "phi", "error"]:
                if k in s:
                    rec[k] = s[k]
        rec["command"] = " ".join(cmd[3:])
        return rec


def run_probe(probe, sets, frac, steps, every, timeout, series=None):
    cmd = ["nice", "-n", "10", probe, "--scene", SCENE, "--steps", str(steps), "--every", str(every)]
    for k, v in sets.items():
        cmd += ["--set", f"{k}={fmt(v)}"]
    if frac is not None and frac > 0.25:
        cmd += ["--dt-fraction-unchecked", fmt(frac)]
    elif frac is not None:
        cmd += ["--set", f"dt_fraction={fmt(frac)}"]
    t0 = time.time()
    rows, end, start = [], {}, {}
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    try:
        for line in p.stdout:
            r = json.loads(line)
            if "end" in r:
                end = r
            elif "start" in r:
                start = r
            else:
                rows.append(r)
                if series:
                    series.write(line)
                    series.flush()
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        end = {"end": "timeout"}
    rec = {"outcome": end.get("end", f"exit {p.returncode}"), "rc": p.returncode, "wall": round(time.time() - t0, 2),
           "dt": start.get("dt"), "steps": rows[-1]["step"] if rows else 0,
           "max_overlap": end.get("overlap_seen", rows[-1]["overlap_seen"] if rows else None),
           "energy_residual": end.get("relative_residual", rows[-1]["relative_residual"] if rows else None),
           "command": " ".join(cmd[3:])}
    if "error" in end:
        rec["message"] = end["error"]
    if rows:
        rec["max_abs_residual_seen"] = max(abs(r["relative_residual"]) for r in rows)
    return rec


def report(outdir):
    groups = {}
    for name in sorted(os.listdir(outdir)):
        if name.endswith(".jsonl") and not name.startswith("long_series"):
            try:
                with open(os.path.join(outdir, name)) as f:
                    groups[name[:-6]] = [json.loads(l) for l in f if l.strip()]
            except (OSError, ValueError, RecursionError) as e:  # a record cut by a kill, or not ours
                sys.exit("stability: %s is not this script's records (%s): move it away or rerun its group"
                         % (os.path.join(outdir, name), e))
    for g, rows in groups.items():
        print(f"\n#### {g}\n")
        print("| case | outcome | dt [t0] | steps | max_overlap [d] | energy_residual | note |")
        print("|---|---|---|---|---|---|---|")
        for r in rows:
            def n(k, f="%.3g"):
                v = r.get(k)
                return f % v if isinstance(v, (int, float)) else "-"
            msg = r.get("message", "")
            if len(msg) > 150:
                msg = msg[:147] + "..."
            print(f"| {r['label']} | {r['outcome']} | {n('dt', '%.4g')} | {n('steps', '%d')} | {n('max_overlap')} | "
                  f"{n('energy_residual')} | {msg.replace('|', '/')} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim", default=os.environ.get(
        "GD_SIM", os.path.join(ROOT, "build", "devel", "lib", "granular_drag", "granular_drag_sim")))
    ap.add_argument("--probe", default=os.environ.get("GD_PROBE", os.path.join(ROOT, "build", "stability_probe")))
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "stability"))
    ap.add_argument("--group", nargs="*", help="groups to run (default: all but long)")
    ap.add_argument("--timeout", type=float, default=900)
    ap.add_argument("--long-steps", type=int, default=1000000)
    ap.add_argument("--long-every", type=int, default=10000)
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args()
    # before any work (python/granular_drag/checks.py, as every command)
    if not 0 < a.timeout < float("inf"):  # NaN too
        ap.error("--timeout = %g is out of range: valid > 0, finite [wall s]" % a.timeout)
    checks.at_least(ap, a.long_steps, 1, "--long-steps")
    checks.at_least(ap, a.long_every, 1, "--long-every")
    if a.report:
        checks.folder_in(ap, a.out, "--out")
    else:
        checks.folder_out(ap, a.out, "--out")
        checks.executable(ap, a.sim, "--sim", "build first, or --sim / GD_SIM")
    if a.report:
        report(a.out)
        return
    all_cases = cases()
    names = sorted({c[0] for c in all_cases}) + ["long"]
    groups = a.group or [g for g in names if g != "long"]
    for g in groups:
        if g not in names:
            sys.exit(f"unknown group {g}: one of {', '.join(names)}")
    for g in groups:
        path = os.path.join(a.out, f"{g}.jsonl")
        if g == "long":
            with open(os.path.join(a.out, f"long_series_{a.long_steps}.jsonl"), "w") as series:
                rec = run_probe(a.probe, {}, None, a.long_steps, a.long_every, 10 ** 6, series)
            rec.update(group="long", label=f"default scene, {a.long_steps} steps")
            with open(path, "a") as f:
                f.write(json.dumps(rec) + "\n")
            print(json.dumps(rec), flush=True)
            continue
        done = set()
        if os.path.exists(path):
            with open(path) as f:
                done = {json.loads(l)["label"] for l in f if l.strip()}
        for grp, label, sets, how in all_cases:
            if grp != g or label in done:
                continue
            if how[0] == "probe":
                rec = run_probe(a.probe, sets, how[1], STEPS, 500, a.timeout)
            else:
                rec = run_tool(a.sim, sets, how, a.timeout)
            rec.update(group=grp, label=label, sets=sets)
            with open(path, "a") as f:
                f.write(json.dumps(rec) + "\n")
            print(f"{grp:16s} {label:40s} {rec['outcome']:10s} ov={rec.get('max_overlap')} "
                  f"res={rec.get('energy_residual')} {rec.get('message', '')[:120]}", flush=True)


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "stability", "each case's record is appended when it ends: rerun to go on"))
