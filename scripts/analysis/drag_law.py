"""Drag law (paper Eq. 2, 3; Fig. 2): F_drag = F_Y + a V^2.

Method (docs/VALIDATION_METHODS.md):
* steady speed V of one run: mean of v_x after the transient, with a
  batch-means standard error (20 batches), by the one definition the tool's
  summary also uses (steady_speed below);
* per drag force, the ensemble mean of V over seeds and its standard error;
* points whose ensemble-mean V exceeds v_min are "moving"; on those a linear
  least-squares fit of F against V^2 gives the intercept F_Y (the yield
  force) and the slope a (the dynamic coefficient);
* the uncertainty of F_Y and a is the standard deviation of the same fit over
  bootstrap replicates that resample the seeds (with replacement) at each
  force independently;
* the bracket [largest F that does not move, smallest F that moves] is
  reported next to F_Y as a consistency check.
"""
import math
from typing import Dict, Optional, Sequence

import numpy as np


# ------------------------------------------------------------------ steady state
# One definition of the steady-state mean and its error, the same as the
# tool's summary (src/io/summary.cpp, steadyState; stated in
# include/granular_drag/io/summary.h and docs/VALIDATION_METHODS.md):
#
#  1. truncation i0: with a transient T >= 0, the first sample with t >= T
#     (none: the last sample alone); with none, MSER-5 (mser5_truncation);
#  2. transient = t[i0];
#  3. mean over all samples from i0;
#  4. standard error from B = min(20, m) batches of floor(m/B) samples from
#     i0: the sample standard deviation of the batch means about their own
#     mean (the mean over whole batches), over sqrt(B); NaN when m < 2.
#
# Every sum runs left to right (np.cumsum), as the C++ loops do, so that both
# round alike: tests/python/test_steady_state.py and
# tests/unit/test_steady_state.cpp check the same cases to 1e-12.

def _seqsum(a: np.ndarray) -> float:
    """Left-to-right sum (np.sum sums pairwise and rounds differently)."""
    return float(np.cumsum(a)[-1]) if a.size else 0.0


def _seqmean(a: np.ndarray) -> float:
    return _seqsum(a) / a.size if a.size else 0.0


def _batch_means(v: np.ndarray, nb: int, length: int) -> np.ndarray:
    """Means of nb consecutive batches of `length` samples, each summed left to right."""
    return np.cumsum(v[:nb * length].reshape(nb, length), axis=1)[:, -1] / length


def mser5_truncation(v: np.ndarray) -> int:
    """Index where the steady state starts, by MSER-5 (White 1997): batch
    means of 5 samples (the tail of n mod 5 takes no part); with fewer than 4
    batches 0; else the d in 0..nb//2 that minimises the sum of squared
    deviations of the remaining batch means over (nb - d)^2 (the smallest d
    on a tie), times 5."""
    v = np.asarray(v, float)
    nb = v.size // 5
    if nb < 4:
        return 0
    bm = _batch_means(v, nb, 5).tolist()
    # every tail's deviations in one pass from the end (Welford's update),
    # as the C++ does, step for step: O(nb); walking down, <= keeps the
    # smallest d on a tie
    best, best_d = math.inf, 0
    mu = ss = 0.0
    for d in range(nb - 1, -1, -1):
        m = nb - d
        dev = bm[d] - mu
        mu += dev / float(m)
        ss += dev * (bm[d] - mu)
        if d > nb // 2:
            continue
        crit = ss / (float(m) * m)
        if crit <= best:
            best, best_d = crit, d
    return best_d * 5


def batch_stderr(v: np.ndarray, batches: int = 20) -> float:
    """Standard error of the mean of a correlated series from batch means:
    B = min(batches, n) batches of n // B samples, the sample standard
    deviation of their means about the mean over whole batches, over
    sqrt(B).  NaN for fewer than 2 samples."""
    v = np.asarray(v, float)
    b = min(batches, v.size)
    if b < 2:
        return float("nan")
    c = _batch_means(v, b, v.size // b)
    ss = _seqsum((c - _seqmean(c)) ** 2)
    return float(math.sqrt(ss / (b - 1) / b))


def steady_speed(t: np.ndarray, v: np.ndarray, transient: Optional[float] = None):
    """(mean, stderr, transient) of v after the transient, by the definition
    above (the tool's summary computes the same numbers).

    transient: sim time to discard; None or < 0 means detect it by MSER-5."""
    t = np.asarray(t, float)
    v = np.asarray(v, float)
    if t.size == 0:
        return float("nan"), float("nan"), float("nan")
    if transient is None or not transient >= 0:
        i0 = mser5_truncation(v)
    else:
        i0 = int(np.searchsorted(t, transient, side="left"))  # first t >= transient
        i0 = min(i0, t.size - 1)
    vs = v[i0:]
    return _seqmean(vs), batch_stderr(vs), float(t[i0])


def reduced_mass(M: float, m: float = 1.0) -> float:
    return M * m / (M + m)


def eq3_coefficient(phi: float, D: float, e_n: float, e_t: float, d: float = 1.0,
                    M: Optional[float] = None, m: float = 1.0) -> float:
    """a of Eq. 3, F_dyn = a V^2:
    a = (2/pi) phi m_r (D + d) / d^2 * (14/9 + 4/3 e_n + 2/9 e_t),
    m_r = M m / (M + m); M defaults to (D/d)^2 m (the paper's areal density)."""
    if M is None:
        M = (D / d) ** 2 * m
    m_r = reduced_mass(M, m)
    return (2.0 / math.pi) * phi * m_r * (D + d) / d ** 2 * (14.0 / 9.0 + 4.0 / 3.0 * e_n + 2.0 / 9.0 * e_t)


def impulse_per_collision(theta, e_n: float, e_t: float, m_r: float, V: float):
    """dp_x of one collision at contact angle theta (the integrand behind Eq. 3)."""
    c2 = np.cos(theta) ** 2
    return ((2.0 / 3.0 + e_n - e_t / 3.0) * c2 + (1.0 + e_t) / 3.0) * m_r * V


def fit_drag_law(F: Sequence[float], V: Sequence[float], v_min: float = 1e-3,
                 weights: Optional[Sequence[float]] = None):
    """Least-squares fit of F = F_Y + a V^2 on the points with V > v_min.

    Returns (F_Y, a).  Raises ValueError with fewer than 2 moving points."""
    F = np.asarray(F, float)
    V = np.asarray(V, float)
    sel = V > v_min
    if np.count_nonzero(sel) < 2:
        raise ValueError("need at least two drag forces with V > v_min = %g (have %d)"
                         % (v_min, np.count_nonzero(sel)))
    X = np.column_stack([np.ones(np.count_nonzero(sel)), V[sel] ** 2])
    y = F[sel]
    if weights is not None:
        w = np.sqrt(np.asarray(weights, float)[sel])
        X, y = X * w[:, None], y * w
    (F_Y, a), *_ = np.linalg.lstsq(X, y, rcond=None)
    return float(F_Y), float(a)


def ensemble(groups: Dict[float, Sequence[float]]):
    """(F, mean V, stderr of V over seeds, n seeds), sorted by F."""
    Fs = np.array(sorted(groups))
    mean = np.array([np.mean(groups[f]) for f in Fs])
    n = np.array([len(groups[f]) for f in Fs])
    sem = np.array([np.std(groups[f], ddof=1) / math.sqrt(len(groups[f])) if len(groups[f]) > 1
                    else float("nan") for f in Fs])
    return Fs, mean, sem, n


def yield_bracket(F, V, v_min: float = 1e-3):
    """(largest F with V <= v_min below the first moving F, smallest F with V > v_min);
    either is None when absent."""
    F = np.asarray(F, float)
    V = np.asarray(V, float)
    order = np.argsort(F)
    F, V = F[order], V[order]
    moving = V > v_min
    if not np.any(moving):
        return (float(F[-1]) if F.size else None), None
    first = int(np.argmax(moving))
    lo = float(F[first - 1]) if first > 0 else None
    return lo, float(F[first])


def bootstrap_fit(groups: Dict[float, Sequence[float]], n_boot: int = 2000, v_min: float = 1e-3,
                  rng=None):
    """Fit on the ensemble means, and bootstrap over seeds.

    groups: {F_drag: [V of each seed]}.  Returns a dict with F_Y, a (fit on the
    ensemble means), F_Y_err, a_err (std over replicates), F_Y_ci, a_ci (16th
    and 84th percentiles), n_boot_ok (replicates with a valid fit), bracket."""
    rng = np.random.default_rng(rng)
    Fs, mean, _, _ = ensemble(groups)
    F_Y, a = fit_drag_law(Fs, mean, v_min)
    reps = []
    arrays = [np.asarray(groups[f], float) for f in Fs]
    for _ in range(n_boot):
        m = np.array([arr[rng.integers(0, arr.size, arr.size)].mean() for arr in arrays])
        try:
            reps.append(fit_drag_law(Fs, m, v_min))
        except ValueError:
            continue
    reps = np.array(reps) if reps else np.zeros((0, 2))
    out = dict(F_Y=F_Y, a=a, n_boot_ok=int(reps.shape[0]), bracket=yield_bracket(Fs, mean, v_min))
    if reps.shape[0] >= 2:
        out["F_Y_err"] = float(reps[:, 0].std(ddof=1))
        out["a_err"] = float(reps[:, 1].std(ddof=1))
        out["F_Y_ci"] = tuple(float(x) for x in np.percentile(reps[:, 0], [16, 84]))
        out["a_ci"] = tuple(float(x) for x in np.percentile(reps[:, 1], [16, 84]))
    else:
        out["F_Y_err"] = out["a_err"] = float("nan")
        out["F_Y_ci"] = out["a_ci"] = (float("nan"), float("nan"))
    return out


def ratio_with_error(x: float, dx: float, y: float, dy: float = 0.0):
    """x/y and its first-order propagated uncertainty."""
    r = x / y
    return r, abs(r) * math.sqrt((dx / x) ** 2 + (dy / y) ** 2) if x != 0 else abs(dx / y)
