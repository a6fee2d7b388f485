#!/usr/bin/python3
"""Yield force by three protocols, from the JSON summaries of a sweep
(docs/VALIDATION_METHODS.md, "Yield force: three protocols").

Each run folder <phi>_<F>_<D>_<seed>/summary.json is one of:
  rest      no drive.schedule: F from t = 0; it moves when its
            last_half_speed (displacement over the run's second half / time)
            exceeds v_min.
  stopping  drive.schedule "0:F_hi, t1:F" (steps): the intruder is set moving
            at F_hi, then the force is stepped down to F; it moves when the
            last segment's late_speed (mean v_x over its second half) exceeds
            v_min.
  ramp      drive.schedule_shape linear, "0:0, T:F_max": the force rises
            slowly; the run gives the force at which the intruder has first
            moved schedule_move_distance (1 d) from its start.

rest and stopping give, per phi, the fraction of seeds moving at each F; F_Y
is where that fraction crosses 1/2 (linear interpolation between the two
grid forces around the crossing), its uncertainty half that grid interval;
the bracket is [largest F with fraction < 1/2, smallest F above it with
fraction >= 1/2].  ramp gives the mean over seeds and its standard error.

    scripts/analysis/yield_protocols.py results/stop results/ramp results/rest [--v-min 1e-3] [--json out.json]
"""
import argparse
import json
import math
import os
import statistics
import sys
from collections import defaultdict

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
from sweep import parse_run_name, phi_text  # noqa: E402

from analysis import bagio, checks, drag_law  # noqa: E402

PROTOCOLS = ("rest", "stopping", "ramp")


def protocol_of(summary):
    seg = summary.get("schedule")
    if not seg:
        return "rest"
    # a ramp's first segment starts at 0 and ends at a different force
    if seg[0].get("force_start") != seg[0].get("force_end"):
        return "ramp"
    return "stopping"


def schedule_problem(summary):
    """Why summary's "schedule" is not the tool's (absent or null: no
    schedule; else a list of segments, each an object with numbers
    t_end, force_start, force_end), or None."""
    seg = summary.get("schedule")
    if seg is None:
        return None
    if not isinstance(seg, list):
        return "its schedule is %s, not a list of segments" % type(seg).__name__
    for i, g in enumerate(seg):
        if not isinstance(g, dict):
            return "its schedule[%d] is %s, not an object" % (i, type(g).__name__)
        for k in ("t_end", "force_start", "force_end"):
            if not _is_num(g.get(k)):
                return "its schedule[%d].%s is %s, not a number" % (i, k, json.dumps(g.get(k)))
    return None


def load(dirs, log=sys.stderr.write):
    """[(phi, F, D, seed, summary)] of every complete run under dirs (a run
    whose schedule is malformed is skipped, with a line to log)."""
    out = []
    for top in dirs:
        if not os.path.isdir(top):
            continue
        for name in sorted(os.listdir(top)):
            p = parse_run_name(name)
            if p is None:
                continue
            path = os.path.join(top, name, "summary.json")
            s = bagio.load_summary(path)
            if s and s.get("complete") is True:
                why = schedule_problem(s)
                if why:
                    log("yield_protocols: %s skipped: %s\n" % (path, why))
                    continue
                out.append(p + (s,))
    return out


def _is_num(x):
    return bagio.number(x) is not None


def _num(x):
    return bagio.number(x, math.nan)


def moving(summary, protocol, v_min):
    if protocol == "rest":
        v = _num(summary.get("last_half_speed"))
    else:
        v = _num(summary["schedule"][-1].get("late_speed"))
    return math.isfinite(v) and v > v_min


def crossing(fractions):
    """fractions: sorted [(F, fraction moving, n)] -> (F_Y, uncertainty, bracket) or Nones."""
    below = [i for i, (_, p, _) in enumerate(fractions) if p < 0.5]
    if not below:
        return None, None, [None, fractions[0][0] if fractions else None]
    i = max(below)
    if i + 1 >= len(fractions):
        return None, None, [fractions[i][0], None]
    (f0, p0, _), (f1, p1, _) = fractions[i], fractions[i + 1]
    F = f0 + (0.5 - p0) * (f1 - f0) / (p1 - p0) if p1 > p0 else 0.5 * (f0 + f1)
    return F, 0.5 * (f1 - f0), [f0, f1]


def analyse(runs, v_min=1e-3, D=10.0):
    """{protocol: {phi key: entry}}; an entry is {"value", "uncertainty", ...}.
    A (phi, F, D, seed) and protocol that two folders hold (results/paper
    and results/paper_drops share seeds) is one run, its longest (most
    steps): a seed counts once in a fraction moving."""
    groups = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    ramps = defaultdict(list)
    fitpts = defaultdict(list)
    longest = {}
    for r in runs:
        k = (round(r[0], 9), r[1], r[2], r[3], protocol_of(r[4]))
        if k not in longest or _num(r[4].get("steps")) > _num(longest[k][4].get("steps")):
            longest[k] = r
    for phi, F, d, seed, s in longest.values():
        if abs(d - D) > 1e-9:
            continue
        pk = phi_text(phi)  # "0.80"; 0.751 and 0.754 apart, as their folders
        proto = protocol_of(s)
        if proto == "ramp":
            fm = _num(s["schedule"][0].get("force_move"))
            ramps[pk].append((seed, fm, _num(s["schedule"][0].get("t_end")), _num(s["schedule"][0].get("force_end"))))
        else:
            groups[proto][pk][F].append(moving(s, proto, v_min))
            if proto == "stopping" and moving(s, proto, v_min):
                fitpts[pk].append((F, _num(s["schedule"][-1].get("late_speed"))))
    out = {p: {} for p in PROTOCOLS}  # and "stopping_fit" below
    for proto, by_phi in groups.items():
        for pk, byF in by_phi.items():
            fr = [(F, sum(m) / len(m), len(m)) for F, m in sorted(byF.items())]
            val, unc, br = crossing(fr)
            e = dict(value=val, uncertainty=unc, bracket=br, n_seeds=max(n for _, _, n in fr),
                     fraction_moving={"%g" % F: p for F, p, _ in fr}, v_min=v_min)
            if val is None:
                e["note"] = "the fraction moving never crosses 1/2 inside the force grid"
            out[proto][pk] = e
    # The paper's own F_Y (its Fig. 2): the intercept of F = F_Y + a V^2 over
    # the moving stopping runs (V: the last segment's late_speed), when at
    # least two forces move; the fit is drag_law.fit_drag_law's.
    out["stopping_fit"] = {}
    for pk, pts in fitpts.items():
        Fs = sorted(set(F for F, _ in pts))
        if len(Fs) < 2:
            continue
        y = [F for F, _ in pts]
        x = [v * v for _, v in pts]
        b, a = drag_law.fit_drag_law(y, [v for _, v in pts], v_min=-math.inf)
        # the intercept's standard error from the residuals (ordinary least squares)
        n = len(x)
        mx = sum(x) / n
        sxx = sum((xi - mx) ** 2 for xi in x)
        ub = None
        if n > 2 and sxx > 0:
            s2 = sum((yi - (b + a * xi)) ** 2 for xi, yi in zip(x, y)) / (n - 2)
            ub = math.sqrt(s2 * (1.0 / n + mx * mx / sxx))
        out["stopping_fit"][pk] = dict(value=b, uncertainty=ub, a=a, n_points=n, forces=Fs)
    for pk, rows in ramps.items():
        vals = [fm for _, fm, _, _ in rows if math.isfinite(fm)]
        e = dict(n_seeds=len(rows), n_moved=len(vals), per_seed=[fm for _, fm, _, _ in rows],
                 rate=rows[0][3] / rows[0][2] if rows[0][2] > 0 else None)
        if vals:
            e["value"] = statistics.mean(vals)
            e["uncertainty"] = statistics.stdev(vals) / math.sqrt(len(vals)) if len(vals) > 1 else None
        else:
            e["value"], e["uncertainty"] = None, None
            e["note"] = "no seed moved 1 d before the ramp's end"
        if len(vals) < len(rows):
            e["note"] = "%d of %d seeds never moved 1 d" % (len(rows) - len(vals), len(rows))
        out["ramp"][pk] = e
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", nargs="+", help="sweep folders")
    ap.add_argument("--v-min", type=float, default=1e-3, help="speed above which the intruder moves [d/t0]")
    ap.add_argument("--json", help="write the result here")
    a = ap.parse_args(argv)
    checks.positive(ap, a.v_min, "--v-min")
    for d in a.results:
        checks.folder_in(ap, d, "results folder")
    if a.json:
        checks.file_out(ap, a.json, "--json")
    runs = load(a.results)
    if not runs:
        sys.stderr.write("yield_protocols: no complete runs under %s: nothing to analyse\n" % ", ".join(a.results))
        return 1
    res = analyse(runs, a.v_min)
    for proto in PROTOCOLS + ("stopping_fit",):
        for pk, e in sorted(res[proto].items()):
            v, u = e.get("value"), e.get("uncertainty")
            print("%-9s phi %s  F_Y = %s +- %s  %s" % (
                proto, pk, "%.4g" % v if v is not None else "-", "%.2g" % u if u is not None else "-",
                e.get("bracket", e.get("per_seed"))))
    if a.json:
        # strict JSON: a NaN or inf (a seed that never moved) is null
        checks.write_whole(a.json, json.dumps(checks.strict_json(res), indent=1, allow_nan=False) + "\n", "yield_protocols")
    return 0


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "yield_protocols", "nothing written: --json is written at the end"))
