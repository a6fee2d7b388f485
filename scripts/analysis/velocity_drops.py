"""Velocity drops of the intruder above yield (paper Eq. 12; Fig. 6, 7).

A drop dV_i is the total decrease of v_x over one maximal run of consecutive
sampling intervals on which v_x decreases (dv_x/dt < 0 on the samples):
dV_i = v(start of the run) - v(end of the run) > 0.  The scaled drop is
x = ((D/d)^2 + 1) dV/V, V the run's steady speed.

The distribution is histogrammed on logarithmic bins (bins_per_decade per
decade) and reported as the probability density in log10 x,
P(log10 x) = count / (N * bin width in log10 x), which integrates to 1 over
log10 x.  Peaks: local maxima of that density with prominence >= 10 % of its
maximum; the "large" peak is the one at the largest x (Eq. 12 puts it near
x ~ 1); its position is refined by a parabola through the three bins around
it (in log10 x).  The sampling rate of v_x bounds the smallest resolvable
drops (the tool's output.velocity_rate).
"""
import math
from typing import Optional, Sequence

import numpy as np

from . import resample


def detect_drops(t, v, t_min: float = -math.inf):
    """Drops of a sampled signal v(t) for t >= t_min.

    Returns (dV, t_start, t_end): arrays, one entry per maximal run of
    consecutive decreasing samples.  Flat steps (dv = 0) end a run."""
    t = np.asarray(t, float)
    v = np.asarray(v, float)
    keep = t >= t_min
    t, v = t[keep], v[keep]
    if v.size < 2:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    dec = np.diff(v) < 0
    # run boundaries of True segments in dec
    edges = np.diff(np.concatenate([[0], dec.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)      # first decreasing interval
    ends = np.flatnonzero(edges == -1)       # one past the last
    dV = v[starts] - v[ends]
    return dV, t[starts], t[ends]


def scaled_drops(dV, V: float, D: float, d: float = 1.0):
    """((D/d)^2 + 1) dV / V (Eq. 12's scale)."""
    return ((D / d) ** 2 + 1.0) * np.asarray(dV, float) / V


def eq12_drop(V: float, D: float, e_n: float = 1.0, m_i: float = 1.0, M: Optional[float] = None, d: float = 1.0):
    """Eq. 12: dV = (1 + e_n) m_i/(M + m_i) V (one head-on collision)."""
    if M is None:
        M = (D / d) ** 2
    return (1.0 + e_n) * m_i / (M + m_i) * V


def log_histogram(x, bins_per_decade: int = 10, lo: float = 1e-6, hi: float = 1e2):
    """(centres, density, counts, edges) of log10 x on uniform bins of 1/bins_per_decade
    decades over [lo, hi]; density = P(log10 x) normalised by the number of
    positive x inside the range."""
    x = np.asarray(x, float)
    x = x[(x > 0) & np.isfinite(x)]
    nb = int(round(math.log10(hi / lo) * bins_per_decade))
    edges = np.logspace(math.log10(lo), math.log10(hi), nb + 1)
    counts, _ = np.histogram(x, edges)
    n = counts.sum()
    width = 1.0 / bins_per_decade
    density = counts / (n * width) if n else counts.astype(float)
    centres = np.sqrt(edges[:-1] * edges[1:])
    return centres, density, counts, edges


def find_peaks_log(centres, density, min_prominence: float = 0.1, smooth: int = 1):
    """Peak positions (x) of a log-binned density, sorted by x.

    smooth: half-width of a running mean over bins (0: none) applied before
    the search; min_prominence: fraction of the maximum.  Each position is
    refined by a parabola in log10 x through the peak bin and its neighbours."""
    from scipy.signal import find_peaks
    y = np.asarray(density, float)
    if smooth > 0:
        k = np.ones(2 * smooth + 1) / (2 * smooth + 1)
        ys = np.convolve(np.pad(y, smooth, mode="edge"), k, mode="valid")
    else:
        ys = y
    if not np.any(ys > 0):
        return np.zeros(0), np.zeros(0)
    # pad with zeros so a maximum in the first/last bin counts as a peak
    idx, props = find_peaks(np.concatenate([[0.0], ys, [0.0]]), prominence=min_prominence * ys.max())
    idx = idx - 1
    lx = np.log10(np.asarray(centres, float))
    pos = []
    for i in idx:
        if 0 < i < len(ys) - 1:
            y0, y1, y2 = ys[i - 1], ys[i], ys[i + 1]
            den = y0 - 2 * y1 + y2
            off = 0.5 * (y0 - y2) / den if den != 0 else 0.0
            off = max(-0.5, min(0.5, off))
            step = lx[i + 1] - lx[i]
            pos.append(10 ** (lx[i] + off * step))
        else:
            pos.append(10 ** lx[i])
    return np.array(pos), ys[idx]


def large_peak(x, bins_per_decade: int = 10, lo: float = 1e-6, hi: float = 1e2, **kw) -> float:
    """Position of the peak at the largest x of the scaled drop distribution (nan if none)."""
    c, dens, _, _ = log_histogram(x, bins_per_decade, lo, hi)
    pos, _ = find_peaks_log(c, dens, **kw)
    return float(pos[-1]) if pos.size else float("nan")


def bootstrap_large_peak(x_per_run: Sequence[np.ndarray], n_boot: int = 300, rng=None, **kw):
    """Large-peak position of the pooled runs and its uncertainty: the std of
    log10(peak) over bootstrap replicates of the runs, converted to a
    symmetric error in x (x ln10 sigma_log10), floored at a quarter of a bin
    (the resolution).  Returns (peak, uncertainty)."""
    bpd = kw.get("bins_per_decade", 10)
    pooled = np.concatenate([np.asarray(a, float) for a in x_per_run]) if x_per_run else np.zeros(0)
    peak = large_peak(pooled, **kw)
    if not np.isfinite(peak):
        return peak, float("nan")
    res_log = 0.25 / bpd
    sig = res_log
    n = len(x_per_run)
    if n >= 2:
        def log_peak(idx):
            p = large_peak(np.concatenate([x_per_run[i] for i in idx]), **kw)
            return math.log10(p) if np.isfinite(p) else None
        reps = resample.over_runs(n, log_peak, n_boot, rng)
        if len(reps) >= 2:
            sig = max(res_log, float(np.std(reps, ddof=1)))
    return peak, peak * math.log(10.0) * sig
