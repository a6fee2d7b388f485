"""The bootstrap over runs (seeds) of the surface-stress fit (theta0, C),
the stress-field ratios and the velocity-drop peak: resample the n runs
with replacement, recompute the statistic, keep the replicates that give
one (docs/VALIDATION_METHODS.md).  (drag_law.bootstrap_fit resamples the
seeds of each force on its own: another scheme, kept there.)"""
from typing import Callable, List, Tuple, Type

import numpy as np


def over_runs(n: int, stat: Callable[[np.ndarray], object], n_boot: int, rng=None,
              fails: Tuple[Type[BaseException], ...] = ()) -> List[object]:
    """stat(idx) for n_boot replicates, idx = n run indices drawn with
    replacement (numpy's default_rng(rng), one integers(0, n, n) draw per
    replicate, so a seed gives the same replicates every time).  A replicate
    whose stat raises one of `fails` (a fit that does not converge) or
    returns None is left out; the caller decides how many it needs."""
    rng = np.random.default_rng(rng)
    reps = []
    for _ in range(n_boot):
        idx = rng.integers(0, n, n)
        try:
            r = stat(idx)
        except fails:
            continue
        if r is not None:
            reps.append(r)
    return reps
