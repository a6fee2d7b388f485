import math
import unittest

import numpy as np

import _paths  # noqa: F401
from analysis import surface_stress as ss


def bins(n=36):
    # bin centres in (-pi, pi], as SurfaceStress.msg
    return -math.pi + (np.arange(n) + 1.0) * 2 * math.pi / n - math.pi / n


class TestGaussianFit(unittest.TestCase):
    def test_exact_gaussian(self):
        th = bins()
        C, t0 = 3.2e-3, 1.1
        r = ss.fit_gaussian(th, ss.gaussian(th, C, t0))
        self.assertAlmostEqual(r["theta0"], t0, places=6)
        self.assertAlmostEqual(r["C"] / C, 1.0, places=8)

    def test_noisy_seeds_bootstrap(self):
        rng = np.random.default_rng(4)
        th = bins()
        C, t0, noise = 2.0e-3, 0.9, 2.0e-4
        prof = np.array([ss.gaussian(th, C, t0) + rng.normal(0, noise, th.size) for _ in range(10)])
        r = ss.ensemble_fit(th, prof, n_boot=300, rng=0)
        self.assertEqual(r["method"], "bootstrap")
        self.assertGreater(r["theta0_err"], 0)
        self.assertLess(abs(r["theta0"] - t0), 4 * r["theta0_err"])
        self.assertLess(abs(r["C"] - C), 4 * r["C_err"])
        # the errors are of the right size: noise/sqrt(10) per bin over ~10 bins in the peak
        self.assertLess(r["C_err"], 1.5e-4)
        self.assertGreater(r["C_err"], 1e-5)

    def test_empty_tail_bins_do_not_set_the_width(self):
        # Behind the intruder no grain touches it in any seed: those bins are
        # ~0 with almost no scatter, where Eq. 5 is only approximate.  A fit
        # weighted by the per-bin scatter over seeds follows those bins and
        # narrows theta0 (0.65 against ~1.1 on the paper set); the ensemble
        # fit is unweighted and keeps the width of the peak.
        rng = np.random.default_rng(11)
        th = bins()
        C, t0 = 2.0e-3, 1.1
        prof = []
        for _ in range(3):
            s = ss.gaussian(th, C, t0) * (1 + rng.normal(0, 0.1, th.size))
            back = np.abs(th) > 2.2
            s[back] = 1e-9 * C * (1 + rng.normal(0, 0.1, back.sum()))
            prof.append(s)
        r = ss.ensemble_fit(th, np.array(prof), n_boot=200, rng=0)
        self.assertAlmostEqual(r["theta0"], t0, delta=0.05)
        self.assertAlmostEqual(r["C"] / C, 1.0, delta=0.05)

    def test_eq7_balances_force(self):
        # A Gaussian with Eq. 7's C gives back F_drag by the surface force balance,
        # up to the tails of the approximation (theta0 ~ 1 makes them small).
        D, F, t0 = 10.0, 0.016, 1.1
        th = bins(3600)
        C = ss.eq7_C(F, D, t0)
        # Eq. 7 extends the Gaussian integral to infinity; on (-pi, pi] the error is < 1e-3 relative
        self.assertAlmostEqual(ss.force_from_profile(th, ss.gaussian(th, C, t0), D) / F, 1.0, places=3)

    def test_eq7_value(self):
        self.assertAlmostEqual(ss.eq7_C(0.01, 10.0, 1.0),
                               2 * 0.01 * math.exp(0.25) / (math.sqrt(math.pi) * 10.0), places=14)

    def test_eq9_has_the_right_force(self):
        D, F, t0 = 10.0, 0.02, 1.1
        th = bins(720)
        self.assertAlmostEqual(ss.force_from_profile(th, ss.eq9_profile(th, F, D, t0), D) / F, 1.0, places=6)

    def test_c_over_eq7_error_propagation(self):
        D, F, t0 = 10.0, 0.016, 1.1
        C = 1.2 * ss.eq7_C(F, D, t0)
        r, e = ss.c_over_eq7(C, 0.0, t0, 0.0, F, D)
        self.assertAlmostEqual(r, 1.2, places=12)
        self.assertEqual(e, 0.0)
        _, e2 = ss.c_over_eq7(C, 0.05 * C, t0, 0.0, F, D)
        self.assertAlmostEqual(e2, 1.2 * 0.05, places=12)

    def test_average_frames_weights_by_samples(self):
        class Fr:
            def __init__(self, t, s, n):
                self.t, self.theta, self.sigma_rr, self.samples = t, bins(4), np.full(4, s), n
        th, s = ss.average_frames([Fr(0, 1.0, 1), Fr(10, 2.0, 3), Fr(20, 4.0, 1)], t_min=5)
        np.testing.assert_allclose(s, (2.0 * 3 + 4.0) / 4)


if __name__ == "__main__":
    unittest.main()
