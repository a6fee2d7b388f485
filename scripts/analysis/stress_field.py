"""Stress field around the intruder (paper Eq. 4, 10, 11; Fig. 5).

Convention: compression positive (StressGrid.msg).  The Airy field of Eq. 11
is written in the same convention, with the intruder at the origin and the
drag along +x.  Simulated stress = contact + kinetic parts of the grid; the
shear compared with Eq. 11 is the symmetric part (xy + yx)/2.

Method (docs/VALIDATION_METHODS.md):
* time average of one run: the StressGrid messages after the transient,
  weighted by `samples`, each first moved into the intruder frame.  A
  lab-frame grid (the tool's whole box, periodic in x) is shifted by the
  whole number of cells nearest to the intruder's displacement, wrapping in
  x; the sub-cell remainder (< cell/2) is neglected.  Intruder-frame grids
  are used as they are;
* ensemble average: the mean of the runs' time averages;
* sim/Airy ratio of a component in the annulus D/2 + 2d < r < D/2 + 8d: the
  least-squares scale k = sum(s a)/sum(a^2) over the annulus cells (a pointwise
  ratio diverges where Eq. 11 changes sign); uncertainty: std of k over
  bootstrap replicates of the seeds.
"""
import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from . import resample


# ------------------------------------------------------------------ Airy (Eq. 10, 11)
def airy_chi(x, y, F_drag: float, D: float, theta0: float):
    """Eq. 10: chi = F/(4 pi) [exp(theta0^2/4) D ln r + 2 r theta sin theta],
    theta = atan2(y, x) in (-pi, pi] (a cut on the negative x axis)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    r = np.hypot(x, y)
    th = np.arctan2(y, x)
    A = math.exp(theta0 ** 2 / 4.0)
    return F_drag / (4.0 * math.pi) * (A * D * np.log(r) + 2.0 * r * th * np.sin(th))


def airy_stress(x, y, F_drag: float, D: float, theta0: float):
    """Eq. 11: (sigma_xx, sigma_xy, sigma_yy) = (d2chi/dy2, -d2chi/dxdy, d2chi/dx2)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    r = np.hypot(x, y)
    th = np.arctan2(y, x)
    A = math.exp(theta0 ** 2 / 4.0)
    c, s = np.cos(th), np.sin(th)
    k = F_drag / math.pi
    sxx = k * (A * D * np.cos(2 * th) / (4 * r ** 2) + c ** 3 / r)
    sxy = k * (A * D * np.sin(2 * th) / (4 * r ** 2) + c ** 2 * s / r)
    syy = k * (-A * D * np.cos(2 * th) / (4 * r ** 2) + c * s ** 2 / r)
    return sxx, sxy, syy


def airy_sigma_rr(theta, r: float, F_drag: float, D: float, theta0: float):
    """Radial stress of the Airy field, sigma_rr = sxx c^2 + 2 sxy c s + syy s^2."""
    theta = np.asarray(theta, float)
    sxx, sxy, syy = airy_stress(r * np.cos(theta), r * np.sin(theta), F_drag, D, theta0)
    c, s = np.cos(theta), np.sin(theta)
    return sxx * c * c + 2 * sxy * c * s + syy * s * s


# ------------------------------------------------------------------ averaging grids
@dataclass
class FieldAverage:
    """A stress field in the intruder frame: X, Y cell centres relative to the
    intruder centre, arrays (ny, nx); NaN where no frame covered a cell."""
    X: np.ndarray
    Y: np.ndarray
    xx: np.ndarray
    xy: np.ndarray   # symmetric part (xy + yx)/2
    yy: np.ndarray
    samples: int
    frames: int


def _interp_pose(t, pose_t, pose_v):
    if pose_t is None or len(pose_t) == 0:
        return 0.0
    return float(np.interp(t, pose_t, pose_v))


def average_grids(frames, t_min: float = -math.inf, pose_t=None, pose_x=None, pose_y=None,
                  periodic_x: bool = True) -> Optional[FieldAverage]:
    """Sample-weighted time average of StressGridFrame-like objects with t >= t_min,
    in the intruder frame.  For lab-frame grids the intruder position at the
    centre of each averaging window is taken from the pose series (x unwrapped);
    periodic_x: the lab grid spans the periodic box width nx*cell_size."""
    fr = [f for f in frames if f.t >= t_min and f.samples > 0]
    if not fr:
        return None
    g0 = fr[0]
    nx, ny, h = g0.nx, g0.ny, g0.cell_size
    for f in fr:
        if (f.nx, f.ny) != (nx, ny) or abs(f.cell_size - h) > 1e-12 or f.intruder_frame != g0.intruder_frame:
            raise ValueError("stress_grid geometry changes between messages")
    acc = {c: np.zeros((ny, nx)) for c in ("xx", "xy", "yy")}
    wsum = np.zeros((ny, nx))
    X0, Y0 = g0.cell_centres()
    if g0.intruder_frame:
        Xr, Yr = X0, Y0
        ref = None
    else:
        # reference: the intruder at the first frame, placed at the cell nearest to it
        tc = g0.t - 0.5 * g0.averaging_window
        xi0 = _interp_pose(tc, pose_t, pose_x)
        yi0 = _interp_pose(tc, pose_t, pose_y)
        Lx = nx * h
        if periodic_x:
            xi0w = g0.origin_x + ((xi0 - g0.origin_x) % Lx)
        else:
            xi0w = xi0
        # place the intruder at the grid's middle column, so the average covers +-Lx/2
        ix_ref = int(np.floor((xi0w - g0.origin_x) / h))
        shift0 = nx // 2 - ix_ref if periodic_x else 0
        ref = (xi0, yi0, shift0)
        # after np.roll by shift0, column ix holds the cell first at ix - shift0
        Xr = X0 - shift0 * h - xi0w
        Yr = Y0 - yi0
    for f in fr:
        w = float(f.samples)
        fields = {"xx": f.total("xx"), "xy": 0.5 * (f.total("xy") + f.total("yx")), "yy": f.total("yy")}
        if ref is None:
            for c in acc:
                acc[c] += w * fields[c]
            wsum += w
            continue
        tc = f.t - 0.5 * f.averaging_window
        xi = _interp_pose(tc, pose_t, pose_x)
        yi = _interp_pose(tc, pose_t, pose_y)
        sx = ref[2] - int(round((xi - ref[0]) / h))
        sy = -int(round((yi - ref[1]) / h))
        valid = np.ones((ny, nx), bool)
        for c in acc:
            a = fields[c]
            if periodic_x:
                a = np.roll(a, sx, axis=1)
            else:
                a = _shift(a, sx, axis=1)
            a = _shift(a, sy, axis=0)
            m = np.isfinite(a)
            acc[c] += np.where(m, w * a, 0.0)
            valid &= m
        wsum += w * valid
    with np.errstate(invalid="ignore", divide="ignore"):
        out = {c: np.where(wsum > 0, acc[c] / wsum, np.nan) for c in acc}
    return FieldAverage(X=Xr, Y=Yr, xx=out["xx"], xy=out["xy"], yy=out["yy"],
                        samples=int(sum(f.samples for f in fr)), frames=len(fr))


def _shift(a, s, axis):
    """Shift by s cells along axis, filling with NaN (no wrap)."""
    if s == 0:
        return a
    out = np.full_like(a, np.nan)
    if axis == 0:
        if s > 0:
            out[s:] = a[:-s]
        else:
            out[:s] = a[-s:]
    else:
        if s > 0:
            out[:, s:] = a[:, :-s]
        else:
            out[:, :s] = a[:, -s:]
    return out


def ensemble_average(avgs: Sequence[FieldAverage]) -> FieldAverage:
    """Mean of several runs' time averages on the same intruder-frame grid."""
    # Runs of one scene share the grid up to where each intruder sat (a
    # sub-cell offset in x, any offset in y): each run is interpolated
    # linearly onto the first run's coordinates (cells with no data become
    # NaN and are left out of the mean).  Different shapes or cells are an
    # error.
    from scipy import ndimage
    a0 = avgs[0]
    h = abs(a0.X[0, 1] - a0.X[0, 0]) if a0.X.shape[1] > 1 else 1.0
    fields = {c: [] for c in ("xx", "xy", "yy")}
    for a in avgs:
        dx, dy = float(a.X[0, 0] - a0.X[0, 0]), float(a.Y[0, 0] - a0.Y[0, 0])
        same_cells = a.X.shape[1] < 2 or abs(abs(a.X[0, 1] - a.X[0, 0]) - h) < 1e-9
        ny_, nx_ = a0.xx.shape
        # x offsets are below a cell (each run is centred on its intruder);
        # y offsets are where the intruder sat across the bed: any shift that
        # keeps most of the grid overlapping is interpolated
        if (a.xx.shape != a0.xx.shape or not same_cells or abs(dx) > 0.25 * nx_ * h
                or abs(dy) > 0.25 * ny_ * h):
            raise ValueError("runs have different stress grids")
        for c in fields:
            f = getattr(a, c)
            if abs(dx) > 1e-12 or abs(dy) > 1e-12:
                f = ndimage.shift(f, (dy / h, dx / h), order=1, mode="constant", cval=np.nan)
            fields[c].append(f)
    with np.errstate(invalid="ignore"):
        mean = {c: np.nanmean(np.stack(fields[c]), axis=0) for c in ("xx", "xy", "yy")}
    return FieldAverage(X=a0.X, Y=a0.Y, samples=sum(a.samples for a in avgs), frames=sum(a.frames for a in avgs),
                        **mean)


# ------------------------------------------------------------------ comparison
def annulus_mask(X, Y, D: float, inner: float = 2.0, outer: float = 8.0, d: float = 1.0):
    r = np.hypot(X, Y)
    return (r > D / 2 + inner * d) & (r < D / 2 + outer * d)


def scale_ratio(sim, airy, mask) -> float:
    """Least-squares k minimising sum (sim - k airy)^2 over mask (finite cells)."""
    m = mask & np.isfinite(sim) & np.isfinite(airy)
    den = float(np.sum(airy[m] ** 2))
    if den == 0.0:
        return float("nan")
    return float(np.sum(sim[m] * airy[m]) / den)


def annulus_ratios(field: FieldAverage, F_drag: float, D: float, theta0: float,
                   inner: float = 2.0, outer: float = 8.0):
    """{'xx': k_xx, 'xy': k_xy}: sim/Airy least-squares scale in the annulus
    D/2 + inner < r < D/2 + outer.  Eq. 11's sigma_xx and sigma_xy average to
    zero over a full annulus, so a uniform confining pressure (which Eq. 11
    does not contain) does not bias k."""
    sxx, sxy, _ = airy_stress(field.X, field.Y, F_drag, D, theta0)
    m = annulus_mask(field.X, field.Y, D, inner, outer)
    return {"xx": scale_ratio(field.xx, sxx, m), "xy": scale_ratio(field.xy, sxy, m)}


def bootstrap_ratios(avgs: Sequence[FieldAverage], F_drag: float, D: float, theta0: float,
                     n_boot: int = 300, rng=None, **kw):
    """Annulus ratios of the ensemble average, with std over bootstrap replicates of the runs."""
    base = annulus_ratios(ensemble_average(avgs), F_drag, D, theta0, **kw)
    err = {"xx": float("nan"), "xy": float("nan")}
    n = len(avgs)
    if n >= 2:
        def ratios(idx):
            r = annulus_ratios(ensemble_average([avgs[i] for i in idx]), F_drag, D, theta0, **kw)
            return r["xx"], r["xy"]
        reps = np.array(resample.over_runs(n, ratios, n_boot, rng))
        err = {"xx": float(np.nanstd(reps[:, 0], ddof=1)), "xy": float(np.nanstd(reps[:, 1], ddof=1))}
    return base, err


def ray_profiles(field: FieldAverage, F_drag: float, D: float, theta0: float,
                 angles=(0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi),
                 r_min: Optional[float] = None, r_max: Optional[float] = None, n: int = 40):
    """Sim and Airy components along rays from the intruder centre (bilinear
    interpolation of the grid).  Returns {angle: dict(r, sim_xx, airy_xx, sim_xy, airy_xy)}."""
    from scipy.interpolate import RegularGridInterpolator
    xs, ys = field.X[0, :], field.Y[:, 0]
    r_min = D / 2 + 1.0 if r_min is None else r_min
    r_max = D / 2 + 10.0 if r_max is None else r_max
    r = np.linspace(r_min, r_max, n)
    out = {}
    interp = {c: RegularGridInterpolator((ys, xs), getattr(field, c), bounds_error=False, fill_value=np.nan)
              for c in ("xx", "xy")}
    for a in angles:
        px, py = r * math.cos(a), r * math.sin(a)
        pts = np.column_stack([py, px])
        sxx, sxy, _ = airy_stress(px, py, F_drag, D, theta0)
        out[a] = dict(r=r, sim_xx=interp["xx"](pts), airy_xx=sxx, sim_xy=interp["xy"](pts), airy_xy=sxy)
    return out
