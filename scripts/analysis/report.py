#!/usr/bin/python3
"""Validation report: figures and docs/validation/results.json from sweep folders.

    scripts/analysis/report.py results/full [results/more ...] [--out docs/validation]

Reads each run folder's summary.json (only "complete": true runs) and run.bag.
A run's parameters come from its folder name <phi>_<F>_<D>_<seed> (as
scripts/sweep.py writes it), else from the summary and the bag's scene.

results.json holds, each as {"value": x, "uncertainty": u, "paper": p, ...}:
yield_force {"0.75", "0.80"}, theta0, C_over_eq7, sigma_xy_sim_over_airy,
sigma_xx_sim_over_airy, dyn_coeff_over_eq3 {phi}, drop_peak_large; a value
that the runs cannot give is null with a "note" saying why.  Methods:
docs/VALIDATION_METHODS.md.
"""
import argparse
import json
import math
import os
import shutil
import sys
import tempfile
from collections import defaultdict

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    __package__ = "analysis"

from analysis import bagio, checks, drag_law, stress_field, surface_stress, velocity_drops, yield_protocols  # noqa: E402

PAPER = dict(yield_force={"0.75": 1.1e-2, "0.80": 1.8e-2}, theta0=1.1, C_over_eq7=1.0,
             sigma_xy_sim_over_airy=1.0, sigma_xx_sim_over_airy=2.0, drop_peak_large=1.0)


# coarse-graining width of Eq. 4 in the paper (2 d), used to smooth sigma_rr(theta)
SURFACE_SMOOTHING_W = 2.0


def _entry(value, unc, paper=None, note=None, **extra):
    def clean(x):
        if x is None:
            return None
        x = float(x)
        return x if math.isfinite(x) else None
    e = {"value": clean(value), "uncertainty": clean(unc)}
    if paper is not None:
        e["paper"] = paper
    if note:
        e["note"] = note
    e.update(extra)
    return e


def _phi_key(phi):
    return "%.2f" % phi


def mean_over_points(vals, errs):
    """The mean of per-point estimates (theta0 or C/C_Eq7 at each (phi, F))
    and its standard error from their scatter, sd/sqrt(n); one point: its
    own error.  Not inverse-variance weighted: the points' errors are of two
    kinds (a bootstrap over >= 3 seeds, a fit covariance with 2), and a
    covariance error that comes out small would hand the mean to one point;
    the quantities are meant to be independent of F, so their scatter over F
    is the honest error (the per-point values are in meta.details)."""
    v = np.asarray(vals, float)
    e = np.asarray(errs, float)
    if v.size == 0:
        return math.nan, math.nan
    if v.size == 1:
        return float(v[0]), float(e[0]) if math.isfinite(e[0]) and e[0] > 0 else math.nan
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(v.size))


def run_key(r):
    """What makes two runs the same run: the same scene point and seed give
    the same packing and trajectory (sweeps of one scene that differ only in
    length or output rates, e.g. results/paper and results/paper_drops)."""
    return (round(r.phi, 9), r.F, r.D, r.seed)


def run_length(r):
    return float(r.data.vel_t[-1] - r.data.vel_t[0]) if r.data.vel_t.size > 1 else 0.0


def velocity_period(r):
    """The run's velocity sampling interval [t0] (the median gap), inf without samples."""
    return float(np.median(np.diff(r.data.vel_t))) if r.data.vel_t.size > 1 else math.inf


def distinct_runs(runs, log=None):
    """One run per run_key, the longest (its velocity series), so that a seed
    that two sweeps hold counts once."""
    best = {}
    for r in runs:
        k = run_key(r)
        if k not in best or run_length(r) > run_length(best[k]):
            best[k] = r
    if log and len(best) < len(runs):
        log("report: %d run(s) repeat another folder's (phi, F, D, seed): the longest of each is used"
            % (len(runs) - len(best)))
    return [r for r in runs if best[run_key(r)] is r]


# ------------------------------------------------------------------ loading
class Run:
    def __init__(self, path, phi, F, D, seed, summary, data):
        self.path, self.phi, self.F, self.D, self.seed = path, phi, F, D, seed
        self.summary, self.data = summary, data
        # V and its error by the one steady-state estimator (drag_law.steady_speed,
        # the same definition as the tool's summary): from the bag's velocity
        # series with the run's own run.transient setting (auto: MSER-5), or,
        # when the bag holds no velocity samples, the summary's numbers, which
        # the tool computed from the same series by the same definition.
        scene = data.scene()
        if data.vel_t.size:
            self.V, self.V_err, self.transient = drag_law.steady_speed(data.vel_t, data.vel_x,
                                                                       bagio.transient_setting(scene))
        else:
            def num(key):
                return bagio.number(summary.get(key), math.nan)
            self.V, self.V_err, tr = num("mean_speed"), num("speed_stderr"), num("transient")
            self.transient = tr if math.isfinite(tr) else None
        self.e_n = bagio.grain_intruder_en(summary)
        et = summary.get("e_t")
        if isinstance(et, dict):
            vals = [v for k, v in et.items() if "intruder" in k and isinstance(v, (int, float))]
            et = float(np.mean(vals)) if vals else None
        self.e_t = float(et) if isinstance(et, (int, float)) else None
        m = bagio.scene_value(scene, "intruder.mass")
        self.M = float(m) if isinstance(m, (int, float)) else D ** 2


def load_runs(dirs, want_grid, log=print, show_progress=False):
    """Every complete constant-force run under dirs, bag read (its stress
    grids where want_grid(phi, F, D))."""
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    from sweep import Progress, parse_run_name
    todo = [d for top in dirs for d in bagio.run_dirs(top)]
    # reading the bags is the long part (a 3000 t0 run's is ~10 MB): a
    # progress line a run, sweep.py's
    progress = Progress(len(todo), 0, 1) if show_progress else None
    say = log
    if progress and progress.tty:
        def log(s):  # a skip's line replaces the bar, which is drawn again after it
            say("\r\033[K" + s)
    runs = []
    for d in todo:
        r = _load_run(d, want_grid, log, parse_run_name)
        if r is not None:
            runs.append(r)
        if progress:
            progress.update(True, 0.0, os.path.basename(d))
    if progress and progress.tty:
        sys.stderr.write("\n")
    return runs


def _load_run(d, want_grid, log, parse_run_name):
    summ = bagio.load_summary(os.path.join(d, "summary.json"))
    if not summ or summ.get("complete") is not True:
        log("skip %s: summary.json missing, unreadable or not complete" % d)
        return None
    if summ.get("schedule"):
        return None  # a yield-protocol run (drive.schedule): yield_protocols.py reads its summary
    bag = os.path.join(d, "run.bag")
    if not os.path.exists(bag):
        log("skip %s: no run.bag" % d)
        return None
    p = parse_run_name(os.path.basename(d))
    try:
        pre = bagio.read_bag(bag, stress_grids=False, topics=("scene",))
        scene = pre.scene()
    except Exception as e:  # noqa: BLE001 - report and go on
        log("skip %s: %s" % (d, e))
        return None
    if p is None:
        try:  # a summary's values may be of any JSON type (null, a string): skipped with the reason
            phi = float(bagio.scene_value(scene, "phi", summ.get("phi", math.nan)))
            F = float(summ.get("drag_force", bagio.scene_value(scene, "drag_force", math.nan)))
            D = float(bagio.scene_value(scene, "intruder.diameter", 10.0))
            seed = int(summ.get("seed", bagio.scene_value(scene, "seed", 0)))
        except (TypeError, ValueError) as e:
            log("skip %s: its summary's phi, drag_force or seed is not a number (%s)" % (d, e))
            return None
    else:
        phi, F, D, seed = p
    try:
        data = bagio.read_bag(bag, stress_grids=want_grid(phi, F, D))
    except (IOError, ValueError) as e:  # a record damaged past the scene's, a stress grid of the wrong size
        log("skip %s: %s" % (d, e))
        return None
    return Run(d, phi, F, D, seed, summ, data)


# ------------------------------------------------------------------ the analyses
def analyse_drag(runs, v_min, n_boot, e_t_arg, rng):
    out = {}
    by_phi = defaultdict(lambda: defaultdict(list))
    for r in distinct_runs(runs):
        if abs(r.D - 10.0) < 1e-9 and math.isfinite(r.V):
            by_phi[_phi_key(r.phi)][r.F].append(r)
    for pk, groups in sorted(by_phi.items()):
        vg = {F: [r.V for r in rs] for F, rs in groups.items()}
        Fs, mean, sem, n = drag_law.ensemble(vg)
        res = dict(F=Fs.tolist(), V=mean.tolist(), V_sem=sem.tolist(), n=n.tolist())
        try:
            fit = drag_law.bootstrap_fit(vg, n_boot=n_boot, v_min=v_min, rng=rng)
            res.update(fit=fit)
        except ValueError as e:
            res.update(error=str(e))
        allr = [r for rs in groups.values() for r in rs]
        ens = [r.e_n for r in allr if r.e_n is not None]
        ets = [r.e_t for r in allr if r.e_t is not None]
        e_n = float(np.mean(ens)) if ens else None
        if e_t_arg is not None:
            e_t, e_t_src = e_t_arg, "--e-t"
        elif ets:
            e_t, e_t_src = float(np.mean(ets)), "summary e_t"
        else:
            e_t, e_t_src = None, None
        res.update(e_n=e_n, e_t=e_t, e_t_source=e_t_src)
        if e_n is not None and "fit" in res:
            phi = float(pk)
            M = float(np.mean([r.M for r in allr]))
            if e_t is not None:
                a3 = drag_law.eq3_coefficient(phi, 10.0, e_n, e_t, M=M)
                a3_err = 0.0
            else:
                # e_t unknown: the midpoint of its range [-1, 1], the half range as uncertainty
                a3 = drag_law.eq3_coefficient(phi, 10.0, e_n, 0.0, M=M)
                a3_err = abs(drag_law.eq3_coefficient(phi, 10.0, e_n, 1.0, M=M) - a3)
                res["e_t_source"] = "unknown: e_t = 0 +- 1"
            res["a_eq3"], res["a_eq3_err"] = a3, a3_err
        out[pk] = res
    return out


def surface_profile(r):
    """One run's sigma_rr(theta) after its transient, as measured: (theta,
    profile) or None."""
    t_min = r.transient if r.transient is not None else -math.inf
    prof = surface_stress.average_frames(r.data.surface, t_min)
    return prof if prof is not None else surface_stress.average_frames(r.data.surface)


def smoothed(r, prof):
    """prof (surface_profile's) smoothed over the angle the paper's 2 d
    coarse-graining spans at r = D/2 (w / (D/2) rad): the contact forces on
    the intruder are a few dozen spikes, Eq. 4's field at r = D/2 is not."""
    return prof[0], surface_stress.smooth_periodic(prof[0], prof[1], SURFACE_SMOOTHING_W / (0.5 * r.D))


def unloaded_profiles(runs):
    """({phi key: mean smoothed sigma_rr(theta)}, {(phi key, seed): profile}) of
    the D = 10 runs at F = 0: the bed's own stress on the resting intruder,
    which Eq. 5-7 do not contain.  A loaded run is compared with the F = 0
    run of its own seed (the same packing) when there is one, else with the
    mean over seeds."""
    acc, per_seed = defaultdict(list), {}
    for r in distinct_runs([r for r in runs if r.data.surface]):
        if abs(r.D - 10.0) < 1e-9 and r.F == 0:
            p = surface_profile(r)
            if p is not None:
                p = smoothed(r, p)
                acc[_phi_key(r.phi)].append(p[1])
                per_seed[(_phi_key(r.phi), r.seed)] = p[1]
    return {pk: np.mean(np.array(v), axis=0) for pk, v in acc.items()}, per_seed


def analyse_surface(runs, drag, v_min, n_boot, rng, unloaded=None):
    """Gaussian fits per (phi, F) below yield (D = 10, intruder at rest).
    unloaded: unloaded_profiles()'s pair, subtracted first (the load-induced
    stress; groups whose phi has no F = 0 run are left out)."""
    groups, raw = defaultdict(list), defaultdict(list)
    for r in distinct_runs([r for r in runs if r.data.surface]):
        if abs(r.D - 10.0) > 1e-9 or r.F <= 0:
            continue
        if unloaded is not None and _phi_key(r.phi) not in unloaded[0]:
            continue
        fy = drag.get(_phi_key(r.phi), {}).get("fit", {}).get("F_Y")
        below = (r.V <= v_min) and (fy is None or r.F < fy)
        if not below:
            continue
        prof = surface_profile(r)
        if prof is not None:
            theta_p, sm = smoothed(r, prof)
            if unloaded is not None:
                means, per_seed = unloaded
                sm = sm - per_seed.get((_phi_key(r.phi), r.seed), means[_phi_key(r.phi)])
            groups[(_phi_key(r.phi), r.F)].append((theta_p, sm))
            raw[(_phi_key(r.phi), r.F)].append(prof[1])
    points = []
    for (pk, F), profs in sorted(groups.items()):
        theta = profs[0][0]
        P = np.array([p[1] for p in profs])
        try:
            fit = surface_stress.ensemble_fit(theta, P, n_boot=n_boot, rng=rng, offset=unloaded is not None)
        except (RuntimeError, ValueError) as e:
            points.append(dict(phi=pk, F=F, error=str(e)))
            continue
        # undo the smoothing's widening: a Gaussian of width theta0 smoothed by
        # a Gaussian kernel of width ws has width sqrt(theta0^2 + ws^2) and
        # peak C theta0 / sqrt(theta0^2 + ws^2)
        ws = SURFACE_SMOOTHING_W / 5.0
        tf = fit["theta0"]
        if tf > ws:
            t0 = math.sqrt(tf * tf - ws * ws)
            fit["C"], fit["C_err"] = fit["C"] * tf / t0, fit["C_err"] * tf / t0
            fit["theta0_err"] = fit["theta0_err"] * tf / t0
            fit["theta0"] = t0
        # the force balance of the profile as measured: smoothing scales its
        # cos(theta) term by the kernel's exp(-ws^2/4) (0.96 at ws = 0.4)
        balance = surface_stress.force_from_profile(theta, np.mean(raw[(pk, F)], axis=0), 10.0) / F
        if unloaded is not None:
            balance = math.nan  # the raw profile still holds the bed's own stress
        ratio, ratio_err = surface_stress.c_over_eq7(fit["C"], fit["C_err"], fit["theta0"], fit["theta0_err"], F, 10.0)
        points.append(dict(phi=pk, F=F, n_seeds=fit["n_seeds"], c0=fit.get("c0"), theta0=fit["theta0"], theta0_err=fit["theta0_err"],
                           C=fit["C"], C_err=fit["C_err"], C_over_eq7=ratio, C_over_eq7_err=ratio_err,
                           method=fit["method"], theta=theta.tolist(), mean=fit["mean"].tolist(),
                           sem=None if fit["sem"] is None else fit["sem"].tolist(),
                           force_balance=balance))
    return points


def pick_force(Fs, target):
    Fs = sorted(set(Fs))
    return min(Fs, key=lambda f: abs(f - target)) if Fs else None


def _run_field(r):
    t_min = r.transient if r.transient is not None else -math.inf
    a = stress_field.average_grids(r.data.stress_grids, t_min, r.data.pose_t, r.data.pose_x, r.data.pose_y)
    if a is None:
        a = stress_field.average_grids(r.data.stress_grids, -math.inf, r.data.pose_t, r.data.pose_x, r.data.pose_y)
    return a


def analyse_field(runs, phi_target, F_target, theta0, n_boot, rng, load_induced=False):
    """sim/Airy ratios in the annulus at the F nearest F_target.  load_induced:
    the F = 0 runs' mean field (same phi) is subtracted from every run first
    (None when there are none, or their grid differs)."""
    cand = distinct_runs([r for r in runs if abs(r.D - 10.0) < 1e-9 and abs(r.phi - phi_target) < 0.026
                          and r.data.stress_grids])
    base = None
    if load_induced:
        zero = [a for a in (_run_field(r) for r in cand if r.F == 0) if a is not None]
        if not zero:
            return None
        try:
            base = stress_field.ensemble_average(zero)
        except ValueError:
            return None
        cand = [r for r in cand if r.F > 0]
    F = pick_force([r.F for r in cand], F_target)
    if F is None:
        return None
    sel = [r for r in cand if r.F == F]
    avgs = []
    for r in sel:
        a = _run_field(r)
        if a is not None and base is not None:
            if a.xx.shape != base.xx.shape:
                return None
            a = stress_field.FieldAverage(X=a.X, Y=a.Y, xx=a.xx - base.xx, xy=a.xy - base.xy, yy=a.yy - base.yy,
                                          samples=a.samples, frames=a.frames)
        if a is not None:
            avgs.append(a)
    if not avgs:
        return None
    k, err = stress_field.bootstrap_ratios(avgs, F, 10.0, theta0, n_boot=n_boot, rng=rng)
    return dict(F=F, phi=sel[0].phi, n_runs=len(avgs), ratio=k, ratio_err=err,
                field=stress_field.ensemble_average(avgs), theta0=theta0)


def analyse_drops(runs, v_min, n_boot, rng, bins_per_decade):
    """The scaled drops of the moving runs sampled at the finest velocity
    rate present (a drop is a fall between two samples, so runs sampled at
    2 and 11 per t0 measure different things and are not pooled), one run a
    (phi, F, D, seed)."""
    per_run, groups = [], defaultdict(list)
    moving = [r for r in runs if r.V > v_min and r.data.vel_t.size >= 3]
    if not moving:
        return None
    period = min(velocity_period(r) for r in moving)
    moving = distinct_runs([r for r in moving if velocity_period(r) <= period * 1.01])
    for r in moving:
        t_min = r.transient if r.transient is not None else -math.inf
        dV, _, _ = velocity_drops.detect_drops(r.data.vel_t, r.data.vel_x, t_min)
        x = velocity_drops.scaled_drops(dV, r.V, r.D)
        per_run.append(x)
        groups[(r.D, _phi_key(r.phi), r.F)].append(x)
    if not per_run:
        return None
    if not any(x.size for x in per_run):
        return dict(peak=math.nan, n_runs=len(per_run), n_drops=0, velocity_rate=1.0 / period)
    peak, unc = velocity_drops.bootstrap_large_peak(per_run, n_boot=n_boot, rng=rng, bins_per_decade=bins_per_decade)
    pooled = np.concatenate(per_run)
    c, dens, _, _ = velocity_drops.log_histogram(pooled, bins_per_decade)
    pos, _ = velocity_drops.find_peaks_log(c, dens)
    group_peaks = {}
    for key, xs in groups.items():
        group_peaks["D=%g phi=%s F=%g" % key] = velocity_drops.large_peak(np.concatenate(xs), bins_per_decade)
    return dict(peak=peak, peak_err=unc, peaks=pos.tolist(), n_runs=len(per_run), n_drops=int(pooled.size),
                velocity_rate=1.0 / period,
                groups=groups, group_peaks=group_peaks, bins_per_decade=bins_per_decade)


# every figure a report can make (build_results), by name in --out
FIGURES = ("fig2_drag_law.png", "fig4_surface_stress.png", "fig5_stress_field.png", "fig6_velocity.png",
           "fig7_velocity_drops.png")


# ------------------------------------------------------------------ figures
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def fig_drag(drag, path):
    plt = _plt()
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for (pk, res), mk in zip(sorted(drag.items()), "osd^v"):
        F, V, e = np.array(res["F"]), np.array(res["V"]), np.array(res["V_sem"])
        for ax in axs:
            ax.errorbar(V, F, xerr=np.nan_to_num(e), fmt=mk, mfc="none", label="phi = %s" % pk)
        fit = res.get("fit")
        if fit:
            vv = np.linspace(0, max(V.max(), 1e-3) * 1.1, 100)
            axs[0].plot(vv, fit["F_Y"] + fit["a"] * vv ** 2, "-", lw=1,
                        label="fit F_Y=%.3g a=%.3g" % (fit["F_Y"], fit["a"]))
            if "a_eq3" in res:
                axs[0].plot(vv, fit["F_Y"] + res["a_eq3"] * vv ** 2, "--", lw=1, label="F_Y + Eq. 3 (phi=%s)" % pk)
                vl = np.logspace(-3, 0, 50)
                axs[1].plot(vl, fit["F_Y"] + res["a_eq3"] * vl ** 2, "--", lw=1)
    axs[0].set_xlabel("V [d sqrt(kn/m)]")
    axs[0].set_ylabel("F_drag [kn d]")
    axs[0].legend(fontsize=7)
    axs[1].set_xscale("log")
    axs[1].set_yscale("log")
    axs[1].set_xlabel("V")
    axs[1].set_ylabel("F_drag")
    fig.suptitle("Drag law (Fig. 2), D = 10 d")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig_surface(points, path):
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(13, 4))
    for p in points:
        if "error" in p:
            continue
        th = np.array(p["theta"])
        lab = "phi=%s F=%.3g" % (p["phi"], p["F"])
        l, = axs[0].plot(th, p["mean"], "o", ms=3, label=lab)
        tt = np.linspace(-math.pi, math.pi, 200)
        axs[0].plot(tt, surface_stress.gaussian(tt, p["C"], p["theta0"]), "-", color=l.get_color(), lw=1)
    axs[0].set_xlabel("theta [rad]")
    axs[0].set_ylabel("sigma_rr(D/2) [kn]")
    axs[0].legend(fontsize=6)
    for pk, mk in (("0.75", "o"), ("0.80", "s")):
        ps = [p for p in points if p.get("phi") == pk and "error" not in p]
        if not ps:
            continue
        F = [p["F"] for p in ps]
        axs[1].errorbar(F, [p["theta0"] for p in ps], yerr=[p["theta0_err"] for p in ps], fmt=mk, mfc="none",
                        label="phi=%s" % pk)
        axs[2].errorbar(F, [p["C"] for p in ps], yerr=[p["C_err"] for p in ps], fmt=mk, mfc="none", label="phi=%s" % pk)
        axs[2].plot(F, [surface_stress.eq7_C(p["F"], 10.0, p["theta0"]) for p in ps], "x", color="k")
    axs[1].axhline(1.1, ls=":", color="gray")
    axs[1].set_xlabel("F_drag")
    axs[1].set_ylabel("theta0")
    axs[2].set_xlabel("F_drag")
    axs[2].set_ylabel("C [kn] (x: Eq. 7)")
    for ax in axs[1:]:
        ax.legend(fontsize=7)
    fig.suptitle("Surface stress below yield (Fig. 3, 4)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig_field(fres, path):
    plt = _plt()
    f = fres["field"]
    F, th0 = fres["F"], fres["theta0"]
    sxx, sxy, _ = stress_field.airy_stress(f.X, f.Y, F, 10.0, th0)
    r = np.hypot(f.X, f.Y)
    inside = r < 5.0
    fig, axs = plt.subplots(2, 2, figsize=(11, 9))
    for ax, sim, airy, name, levels in ((axs[0, 0], f.xx, sxx, "sigma_xx", [5e-4, 1e-3]),
                                        (axs[0, 1], f.xy, sxy, "sigma_xy", [-2e-4, -1e-4, 1e-4, 2e-4])):
        s = np.where(inside, np.nan, sim)
        a = np.where(inside, np.nan, airy)
        vmax = np.nanpercentile(np.abs(s), 98) if np.any(np.isfinite(s)) else 1.0
        im = ax.pcolormesh(f.X, f.Y, s, cmap="RdBu_r", vmin=-vmax, vmax=vmax, shading="auto")
        fig.colorbar(im, ax=ax, label="sim %s [kn]" % name)
        lv = [l for l in levels if np.nanmin(a) < l < np.nanmax(a)]
        if lv:
            cs = ax.contour(f.X, f.Y, a, levels=lv, colors="k", linewidths=0.8)
            ax.clabel(cs, fontsize=6, fmt="%.0e")
        ax.add_patch(plt.Circle((0, 0), 5.0, color="gray"))
        for rr in (7.0, 13.0):
            ax.add_patch(plt.Circle((0, 0), rr, fill=False, ls=":", color="g"))
        ax.set_aspect("equal")
        ax.set_xlim(-25, 25)
        ax.set_ylim(-25, 25)
        ax.set_title("%s: sim (colour), Eq. 11 (contours); k = %.2f" % (name, fres["ratio"][name[-2:]]), fontsize=9)
    rays = stress_field.ray_profiles(f, F, 10.0, th0)
    for a, pr in rays.items():
        with np.errstate(invalid="ignore", divide="ignore"):
            axs[1, 0].plot(pr["r"], pr["sim_xx"] / pr["airy_xx"], label="theta=%.2f" % a)
            axs[1, 1].plot(pr["r"], pr["sim_xy"] / pr["airy_xy"], label="theta=%.2f" % a)
    for ax, n in ((axs[1, 0], "sigma_xx"), (axs[1, 1], "sigma_xy")):
        ax.set_ylim(-2, 5)
        ax.axhline(1, color="gray", ls=":")
        ax.axvspan(7, 13, color="g", alpha=0.1)
        ax.set_xlabel("r [d]")
        ax.set_ylabel("%s sim / Eq. 11 along rays" % n)
        ax.legend(fontsize=7)
    fig.suptitle("Stress field, phi = %.2f, F_drag = %.3g, %d runs (Fig. 5)" % (fres["phi"], F, fres["n_runs"]))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_trace(runs, path, phi=0.80, F_target=0.025):
    plt = _plt()
    cand = [r for r in runs if abs(r.D - 10) < 1e-9 and abs(r.phi - phi) < 0.026 and r.data.vel_t.size and r.data.pose_t.size]
    F = pick_force([r.F for r in cand], F_target)
    if F is None:
        return False
    r = sorted([r for r in cand if r.F == F], key=lambda r: r.seed)[0]
    x = np.interp(r.data.vel_t, r.data.pose_t, r.data.pose_x)
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(x, r.data.vel_x, lw=0.7)
    ax.axhline(r.V, color="k", ls=":", label="V = %.3g" % r.V)
    ax.set_xlabel("x [d]")
    ax.set_ylabel("v_x [d sqrt(kn/m)]")
    ax.set_title("Intruder velocity, phi = %.2f, F_drag = %.3g, seed %d (Fig. 6)" % (r.phi, F, r.seed))
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def fig_drops(dres, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    bpd = dres["bins_per_decade"]
    for key, xs in sorted(dres["groups"].items()):
        c, dens, _, _ = velocity_drops.log_histogram(np.concatenate(xs), bpd)
        ax.plot(c[dens > 0], dens[dens > 0], ".-", lw=0.7, ms=3, label="D=%g phi=%s F=%g" % key)
    ax.axvline(dres["peak"], color="k", ls=":", label="large peak %.3g" % dres["peak"])
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("((D/d)^2 + 1) dV / V")
    ax.set_ylabel("P(log10 x)")
    ax.legend(fontsize=6)
    ax.set_title("Velocity drops (Fig. 7)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ------------------------------------------------------------------ main
def build_results(runs, args, log=print):
    rng = np.random.default_rng(args.rng_seed)
    res, details, figures = {}, {}, []
    os.makedirs(args.out, exist_ok=True)
    n_distinct = len(distinct_runs(runs, log))

    drag = analyse_drag(runs, args.v_min, args.n_boot, args.e_t, rng)
    yf, dyn = {}, {}
    for pk in ("0.75", "0.80"):
        d = drag.get(pk)
        fit = d.get("fit") if d else None
        if fit:
            yf[pk] = _entry(fit["F_Y"], fit["F_Y_err"], PAPER["yield_force"][pk], bracket=fit["bracket"],
                            method="intercept of F = F_Y + a V^2 on moving points; bootstrap over seeds")
        else:
            yf[pk] = _entry(None, None, PAPER["yield_force"][pk],
                            note=(d or {}).get("error", "no D = 10 runs at phi = %s" % pk))
    for pk, d in sorted(drag.items()):
        fit = d.get("fit")
        if fit and "a_eq3" in d:
            r, e = drag_law.ratio_with_error(fit["a"], fit["a_err"], d["a_eq3"], d["a_eq3_err"])
            dyn[pk] = _entry(r, e, 1.0 if pk == "0.75" else None, a_fit=fit["a"], a_eq3=d["a_eq3"],
                             e_n=d["e_n"], e_t=d["e_t"], e_t_source=d["e_t_source"])
        else:
            dyn[pk] = _entry(None, None, note=d.get("error") or "no grain-intruder e_n in the summaries")
    for pk in ("0.75", "0.80"):
        dyn.setdefault(pk, _entry(None, None, note="no D = 10 runs at phi = %s" % pk))
    res["yield_force"], res["dyn_coeff_over_eq3"] = yf, dyn
    # The three protocols (docs/VALIDATION_METHODS.md, "Yield force: three
    # protocols"): from the summaries, constant-force runs included (rest).
    yp = yield_protocols.analyse(yield_protocols.load(args.results), args.v_min)
    for proto, key in (("rest", "yield_force_rest"), ("stopping", "yield_force_stopping"),
                       ("ramp", "yield_force_ramp")):
        res[key] = {}
        for pk in ("0.75", "0.80"):
            e = dict(yp[proto].get(pk) or {})
            if not e:
                res[key][pk] = _entry(None, None, PAPER["yield_force"][pk],
                                      note="no %s-protocol runs at phi = %s" % (proto, pk))
                continue
            v, u = e.pop("value", None), e.pop("uncertainty", None)
            res[key][pk] = _entry(v, u, PAPER["yield_force"][pk], **e)
    if args.sensitivity:
        res["sensitivity"] = args.sensitivity_data
    details["drag"] = {pk: {k: v for k, v in d.items()} for pk, d in drag.items()}
    if drag:
        fig_drag(drag, os.path.join(args.out, "fig2_drag_law.png"))
        figures.append("fig2_drag_law.png")

    pts = analyse_surface(runs, drag, args.v_min, args.n_boot, rng)
    good = [p for p in pts if "error" not in p and math.isfinite(p["theta0"])]
    if good:
        t0, t0e = mean_over_points([p["theta0"] for p in good], [p["theta0_err"] for p in good])
        cr, cre = mean_over_points([p["C_over_eq7"] for p in good], [p["C_over_eq7_err"] for p in good])
        res["theta0"] = _entry(t0, t0e, PAPER["theta0"], n_points=len(good))
        res["C_over_eq7"] = _entry(cr, cre, PAPER["C_over_eq7"], n_points=len(good))
        fig_surface(good, os.path.join(args.out, "fig4_surface_stress.png"))
        figures.append("fig4_surface_stress.png")
    else:
        t0 = None
        note = "no surface_stress from runs below yield (D = 10, V <= v_min, F < F_Y)"
        res["theta0"] = _entry(None, None, PAPER["theta0"], note=note)
        res["C_over_eq7"] = _entry(None, None, PAPER["C_over_eq7"], note=note)
    details["surface"] = [{k: v for k, v in p.items() if k not in ("theta", "mean", "sem")} for p in pts]

    # The load-induced comparison (issue 14 item 4): the bed's own stress on
    # the resting intruder (the F = 0 runs of the same phi) subtracted first.
    unloaded = unloaded_profiles(runs)
    lpts = analyse_surface(runs, drag, args.v_min, args.n_boot, rng, unloaded=unloaded) if unloaded[0] else []
    lgood = [p for p in lpts if "error" not in p and math.isfinite(p["theta0"])]
    if lgood:
        lt, lte = mean_over_points([p["theta0"] for p in lgood], [p["theta0_err"] for p in lgood])
        lc, lce = mean_over_points([p["C_over_eq7"] for p in lgood], [p["C_over_eq7_err"] for p in lgood])
        res["theta0_load"] = _entry(lt, lte, PAPER["theta0"], n_points=len(lgood),
                                    method="sigma_rr(F) - sigma_rr(F = 0) of the same seed, Eq. 5 plus a free constant")
        res["C_over_eq7_load"] = _entry(lc, lce, PAPER["C_over_eq7"], n_points=len(lgood),
                                        method="sigma_rr(F) - sigma_rr(F = 0) of the same seed, Eq. 5 plus a free constant")
    else:
        note = "no F = 0 runs with surface_stress to subtract"
        res["theta0_load"] = _entry(None, None, PAPER["theta0"], note=note)
        res["C_over_eq7_load"] = _entry(None, None, PAPER["C_over_eq7"], note=note)
    details["surface_load"] = [{k: v for k, v in p.items() if k not in ("theta", "mean", "sem")} for p in lpts]

    theta0_used = t0 if t0 is not None and math.isfinite(t0) else PAPER["theta0"]
    fres = analyse_field(runs, 0.80, args.field_force, theta0_used, args.n_boot, rng)
    if fres:
        extra = dict(F_drag=fres["F"], phi=fres["phi"], n_runs=fres["n_runs"], theta0_used=theta0_used,
                     annulus="D/2+2d < r < D/2+8d", method="least-squares scale sum(s a)/sum(a^2)")
        res["sigma_xy_sim_over_airy"] = _entry(fres["ratio"]["xy"], fres["ratio_err"]["xy"],
                                               PAPER["sigma_xy_sim_over_airy"], **extra)
        res["sigma_xx_sim_over_airy"] = _entry(fres["ratio"]["xx"], fres["ratio_err"]["xx"],
                                               PAPER["sigma_xx_sim_over_airy"], **extra)
        fig_field(fres, os.path.join(args.out, "fig5_stress_field.png"))
        figures.append("fig5_stress_field.png")
    else:
        note = "no stress_grid from D = 10, phi = 0.80 runs"
        res["sigma_xy_sim_over_airy"] = _entry(None, None, PAPER["sigma_xy_sim_over_airy"], note=note)
        res["sigma_xx_sim_over_airy"] = _entry(None, None, PAPER["sigma_xx_sim_over_airy"], note=note)

    lf = analyse_field(runs, 0.80, args.field_force, theta0_used, args.n_boot, rng, load_induced=True)
    for comp in ("xy", "xx"):
        key = "sigma_%s_sim_over_airy_load" % comp
        if lf:
            res[key] = _entry(lf["ratio"][comp], lf["ratio_err"][comp], PAPER["sigma_%s_sim_over_airy" % comp],
                              F_drag=lf["F"], phi=lf["phi"], n_runs=lf["n_runs"], theta0_used=theta0_used,
                              annulus="D/2+2d < r < D/2+8d", method="field(F) - field(F = 0), same scale fit")
        else:
            res[key] = _entry(None, None, PAPER["sigma_%s_sim_over_airy" % comp],
                              note="no F = 0 runs with stress_grid at phi = 0.80 to subtract")

    if fig_trace(runs, os.path.join(args.out, "fig6_velocity.png"), 0.80, args.trace_force):
        figures.append("fig6_velocity.png")
    dres = analyse_drops(runs, args.v_min, args.n_boot, rng, args.bins_per_decade)
    if dres and math.isfinite(dres["peak"]):
        res["drop_peak_large"] = _entry(dres["peak"], dres["peak_err"], PAPER["drop_peak_large"],
                                        peaks=dres["peaks"], n_runs=dres["n_runs"], n_drops=dres["n_drops"],
                                        velocity_rate=dres["velocity_rate"],
                                        per_group=dres["group_peaks"])
        fig_drops(dres, os.path.join(args.out, "fig7_velocity_drops.png"))
        figures.append("fig7_velocity_drops.png")
    else:
        if not dres:
            note = "no moving runs (V > v_min) with velocity samples"
        elif dres["n_drops"] == 0:
            note = "%d moving runs but no velocity drops after the transient" % dres["n_runs"]
        else:
            note = "no peak found in the scaled drop distribution (%d drops)" % dres["n_drops"]
        res["drop_peak_large"] = _entry(None, None, PAPER["drop_peak_large"], note=note)
    res["meta"] = dict(results=[os.path.abspath(d) for d in args.results], n_runs=n_distinct,
                       repeated_runs=len(runs) - n_distinct, figures=figures,
                       v_min=args.v_min, n_boot=args.n_boot, rng_seed=args.rng_seed,
                       methods="docs/VALIDATION_METHODS.md", details=details)
    return res


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, tuple):
        return list(o)
    return str(o)


def main(argv=None):
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", nargs="+", help="sweep folders (results/<sweep>)")
    p.add_argument("--out", default=os.path.join(here, "docs", "validation"), help="results.json + figures")
    p.add_argument("--v-min", type=float, default=1e-3, help="V above which the intruder moves [d/t0]")
    p.add_argument("--e-t", type=float, help="tangential restitution for Eq. 3 (default: the summaries' e_t)")
    p.add_argument("--n-boot", type=int, default=500, help="bootstrap replicates")
    p.add_argument("--field-force", type=float, default=1.6e-2, help="F_drag of the stress-field figure")
    p.add_argument("--trace-force", type=float, default=2.5e-2, help="F_drag of the velocity trace")
    p.add_argument("--bins-per-decade", type=int, default=10)
    p.add_argument("--rng-seed", type=int, default=12345)
    p.add_argument("--sensitivity", help="sensitivity.json of scripts/sensitivity.py, copied into results.json")
    args = p.parse_args(argv)
    for d in args.results:
        checks.folder_in(p, d, "results folder")
    checks.positive(p, args.v_min, "--v-min")
    checks.at_least(p, args.n_boot, 2, "--n-boot")  # a spread needs two replicates (0 crashed the stress fit)
    checks.positive(p, args.field_force, "--field-force")
    checks.positive(p, args.trace_force, "--trace-force")
    checks.at_least(p, args.bins_per_decade, 1, "--bins-per-decade")
    checks.at_least(p, args.rng_seed, 0, "--rng-seed")
    if args.e_t is not None and not (-1.0 <= args.e_t <= 1.0):
        p.error("--e-t = %s is out of range: valid [-1, 1]" % args.e_t)
    if args.sensitivity:
        checks.file_in(p, args.sensitivity, "--sensitivity")
        try:  # read now, not after the bags: a bad file must not cost the whole load
            with open(args.sensitivity) as f:
                args.sensitivity_data = json.load(f)
        except (OSError, ValueError, RecursionError) as e:  # RecursionError: nested too deep
            p.error("--sensitivity '%s' is not readable JSON: %s" % (args.sensitivity, e))
        d = args.sensitivity_data
        if not (isinstance(d, list) and all(isinstance(r, dict) for r in d)):
            p.error("--sensitivity '%s' is not a list of rows (JSON objects), which sensitivity.py writes"
                    % args.sensitivity)
    out_existed = os.path.isdir(args.out)
    checks.folder_out(p, args.out, "--out")

    def want_grid(phi, F, D):
        return abs(D - 10.0) < 1e-9 and abs(phi - 0.80) < 0.026

    runs = load_runs(args.results, want_grid, log=lambda s: sys.stderr.write(s + "\n"), show_progress=True)
    sys.stderr.write("report: %d complete runs\n" % len(runs))
    if not runs:  # an empty report would overwrite a real one
        sys.stderr.write("report: no complete runs under %s: nothing to report, %s left as it was\n"
                         % (", ".join(args.results), os.path.join(args.out, "results.json")))
        if not out_existed:  # the folder the check made for it: not left behind, empty
            try:
                os.rmdir(args.out)
            except OSError:
                pass
        return 1
    # The figures and results.json are made in a folder of their own inside
    # --out and moved into place together at the end (results.json last), so
    # an interrupted or failed report leaves --out as it was, not new figures
    # beside an old results.json.
    out = args.out
    staging = tempfile.mkdtemp(prefix=".report.", dir=out)
    try:
        res = build_results(runs, argparse.Namespace(**dict(vars(args), out=staging)))
        with open(os.path.join(staging, "results.json"), "w") as f:
            json.dump(checks.strict_json(json.loads(json.dumps(res, default=_json_default))), f, indent=1, allow_nan=False)
        made = sorted(os.listdir(staging), key=lambda n: (n == "results.json", n))
        for name in made:
            os.replace(os.path.join(staging, name), os.path.join(out, name))
        # an earlier report's figure this one did not make (its analysis had no data now) would sit
        # beside a results.json that does not list it
        for name in FIGURES:
            if name not in made and os.path.isfile(os.path.join(out, name)):
                os.remove(os.path.join(out, name))
    except OSError as e:  # a full disk: one line and the tool's status for an output (--out as it was)
        sys.stderr.write("report: cannot write the report into %s: %s (--out left as it was)\n" % (out, e.strerror or e))
        return 3
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    sys.stderr.write("report: wrote %s (and %s)\n" % (os.path.join(out, "results.json"),
                                                       ", ".join(n for n in made if n != "results.json") or "no figure"))
    return 0


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "report", "--out left as it was"))
