"""Radial stress on the intruder surface (paper Eq. 5-9; Fig. 3, 4).

sigma_rr(D/2, theta) = C exp(-(theta/theta0)^2), theta from +x (the drag
direction) in (-pi, pi], compression positive (as in SurfaceStress.msg).

Method (docs/VALIDATION_METHODS.md):
* one run's profile: the SurfaceStress messages after the transient, averaged
  with weights = their `samples`;
* one (phi, F_drag) point: the mean profile over seeds; Gaussian fit by
  unweighted nonlinear least squares (scipy curve_fit).  Not weighted by the
  per-bin standard error over seeds: behind the intruder no grain touches it
  in any seed, so that error is ~1e-7 of the peak's there, and Eq. 5, which
  is a fit and not the exact shape of the tail, would be pulled to the few
  empty bins (measured on the paper set: theta0 0.65 weighted against ~1.1
  unweighted; docs/VALIDATION_METHODS.md);
* uncertainties of theta0 and C: std over bootstrap replicates resampling the
  seeds (>= 3 seeds), else the fit's covariance scaled by the residuals;
* C is compared with Eq. 7 evaluated at the fitted theta0.
"""
import math
from typing import Optional, Sequence

import numpy as np
from scipy.optimize import curve_fit

from . import resample


def gaussian(theta, C, theta0):
    """Eq. 5."""
    return C * np.exp(-(np.asarray(theta, float) / theta0) ** 2)


def eq7_C(F_drag: float, D: float, theta0: float) -> float:
    """Eq. 7: C = 2 F_drag exp(theta0^2/4) / (sqrt(pi) D theta0)."""
    return 2.0 * F_drag * math.exp(theta0 ** 2 / 4.0) / (math.sqrt(math.pi) * D * theta0)


def eq9_profile(theta, F_drag: float, D: float, theta0: float):
    """Eq. 9: the two-Fourier-term form (2 F/(pi D)) [exp(theta0^2/4)/2 + cos theta]."""
    return 2.0 * F_drag / (math.pi * D) * (math.exp(theta0 ** 2 / 4.0) / 2.0 + np.cos(theta))


def force_from_profile(theta, sigma_rr, D: float) -> float:
    """F_x = (D/2) Int sigma_rr cos(theta) dtheta, on uniform bins covering the circle
    (the surface force balance of Eq. 6; equals F_drag for an intruder at rest)."""
    theta = np.asarray(theta, float)
    dth = 2.0 * math.pi / theta.size
    return float(D / 2.0 * np.sum(np.asarray(sigma_rr, float) * np.cos(theta)) * dth)


def average_frames(frames, t_min: float = -math.inf):
    """Sample-weighted mean profile of SurfaceFrame-like objects with t >= t_min.
    Returns (theta, sigma_rr) or None when no frame qualifies."""
    fr = [f for f in frames if f.t >= t_min and f.samples > 0]
    if not fr:
        return None
    theta = fr[0].theta
    for f in fr:
        if f.theta.shape != theta.shape or not np.allclose(f.theta, theta):
            raise ValueError("surface_stress bins differ between messages")
    w = np.array([f.samples for f in fr], float)
    s = np.sum([wi * f.sigma_rr for wi, f in zip(w, fr)], axis=0) / w.sum()
    return theta, s


def smooth_periodic(theta, sigma, width: float):
    """Periodic Gaussian smoothing of a binned profile, exp(-(dtheta/width)^2)
    normalised per bin: the angular counterpart of the paper's 2 d
    coarse-graining (width = w / (D/2)).  A Gaussian of width theta0 comes out
    with width sqrt(theta0^2 + width^2); the integral is kept."""
    theta = np.asarray(theta, float)
    sigma = np.asarray(sigma, float)
    if width <= 0:
        return sigma.copy()
    d = theta[:, None] - theta[None, :]
    d = (d + math.pi) % (2 * math.pi) - math.pi
    k = np.exp(-(d / width) ** 2)
    k /= k.sum(axis=1, keepdims=True)
    return k @ sigma


def gaussian_offset(theta, C, theta0, c0):
    """Eq. 5 plus a constant: the load-induced profile sigma_rr(F) - sigma_rr(0)
    goes below zero behind the intruder, where the load relieves the bed's own
    pressure, so it is fitted with a free baseline c0."""
    return gaussian(theta, C, theta0) + c0


def fit_gaussian(theta, sigma, sigma_err: Optional[Sequence[float]] = None, offset: bool = False):
    """Fit Eq. 5 (offset: plus a constant c0, returned too).  Returns dict C,
    theta0, C_err, theta0_err (from the covariance; with sigma_err None the
    residual scatter sets the scale)."""
    theta = np.asarray(theta, float)
    sigma = np.asarray(sigma, float)
    err = None
    if sigma_err is not None:
        err = np.asarray(sigma_err, float)
        good = np.isfinite(err) & (err > 0)
        if not np.all(good):
            floor = np.nanmedian(err[good]) if np.any(good) else 1.0
            err = np.where(good, err, floor)
    C0 = float(np.max(sigma)) if np.max(sigma) > 0 else float(np.max(np.abs(sigma)) or 1.0)
    # initial theta0 from the half-maximum width: exp(-(t/t0)^2) = 1/2 at t = t0 sqrt(ln 2)
    above = np.abs(theta[sigma >= 0.5 * C0]) if C0 > 0 else np.array([1.0])
    t0 = float(above.max() / math.sqrt(math.log(2.0))) if above.size and above.max() > 0 else 1.0
    if offset:
        c00 = float(np.min(sigma))
        p, cov = curve_fit(gaussian_offset, theta, sigma, p0=(C0 - c00, max(t0, 0.1), c00), sigma=err,
                           absolute_sigma=err is not None,
                           bounds=([-np.inf, 1e-3, -np.inf], [np.inf, math.pi, np.inf]), maxfev=20000)
    else:
        p, cov = curve_fit(gaussian, theta, sigma, p0=(C0, max(t0, 0.1)), sigma=err,
                           absolute_sigma=err is not None,
                           bounds=([-np.inf, 1e-3], [np.inf, math.pi]), maxfev=20000)
    perr = np.sqrt(np.diag(cov)) if np.all(np.isfinite(cov)) else (math.nan,) * len(p)
    out = dict(C=float(p[0]), theta0=float(abs(p[1])), C_err=float(perr[0]), theta0_err=float(perr[1]))
    if offset:
        out.update(c0=float(p[2]), c0_err=float(perr[2]))
    return out


def ensemble_fit(theta, profiles, n_boot: int = 500, rng=None, offset: bool = False):
    """Fit the seed-averaged profile, unweighted (the module's docstring says
    why); bootstrap over seeds for the uncertainty.

    profiles: array (n_seeds, n_bins).  Returns fit_gaussian's dict plus
    'mean', 'sem' (per bin), 'n_seeds', 'method' ('bootstrap' or 'covariance')."""
    P = np.atleast_2d(np.asarray(profiles, float))
    n = P.shape[0]
    mean = P.mean(axis=0)
    sem = P.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else None
    res = fit_gaussian(theta, mean, offset=offset)
    res.update(mean=mean, sem=sem, n_seeds=n, method="covariance")
    if n >= 3 and n_boot > 0:
        def fit(idx):
            r = fit_gaussian(theta, P[idx].mean(axis=0), offset=offset)
            return r["C"], r["theta0"]
        reps = resample.over_runs(n, fit, n_boot, rng, fails=(RuntimeError,))
        if len(reps) >= 2:
            reps = np.array(reps)
            res["C_err"] = float(reps[:, 0].std(ddof=1))
            res["theta0_err"] = float(reps[:, 1].std(ddof=1))
            res["method"] = "bootstrap"
    return res


def c_over_eq7(C: float, C_err: float, theta0: float, theta0_err: float, F_drag: float, D: float):
    """C / C_Eq7(theta0) and its uncertainty (C and theta0 errors propagated,
    d ln C7/d theta0 = theta0/2 - 1/theta0)."""
    c7 = eq7_C(F_drag, D, theta0)
    r = C / c7
    dlog7 = (theta0 / 2.0 - 1.0 / theta0) * theta0_err
    return r, abs(r) * math.sqrt((C_err / C) ** 2 + dlog7 ** 2)
