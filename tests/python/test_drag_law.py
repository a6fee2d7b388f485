import math
import unittest

import numpy as np

import _paths  # noqa: F401
from analysis import drag_law as dl


class TestDragLaw(unittest.TestCase):
    def test_fit_recovers_known_law_exactly(self):
        F_Y, a = 0.018, 15.0
        V = np.linspace(0.01, 0.06, 6)
        F = F_Y + a * V ** 2
        fy, aa = dl.fit_drag_law(F, V)
        self.assertAlmostEqual(fy, F_Y, places=12)
        self.assertAlmostEqual(aa, a, places=9)

    def test_fit_ignores_points_below_yield(self):
        F_Y, a = 0.011, 12.0
        F = np.array([0.002, 0.006, 0.010, 0.013, 0.016, 0.020, 0.025])
        V = np.where(F > F_Y, np.sqrt(np.clip(F - F_Y, 0, None) / a), 0.0)
        fy, aa = dl.fit_drag_law(F, V, v_min=1e-3)
        self.assertAlmostEqual(fy, F_Y, places=10)
        self.assertAlmostEqual(aa, a, places=7)

    def test_bootstrap_over_seeds(self):
        rng = np.random.default_rng(3)
        F_Y, a, noise = 0.018, 15.0, 0.002
        groups = {}
        for F in [0.005, 0.01, 0.015, 0.02, 0.025, 0.03, 0.04, 0.05]:
            v0 = math.sqrt(max(F - F_Y, 0.0) / a)
            groups[F] = [max(0.0, v0 + rng.normal(0, noise)) if v0 > 0 else 0.0 for _ in range(10)]
        res = dl.bootstrap_fit(groups, n_boot=400, rng=1)
        self.assertGreater(res["F_Y_err"], 0.0)
        self.assertLess(res["F_Y_err"], 0.003)
        self.assertLess(abs(res["F_Y"] - F_Y), 4 * res["F_Y_err"] + 1e-4)
        self.assertLess(abs(res["a"] - a), 4 * res["a_err"] + 0.5)
        lo, hi = res["bracket"]
        self.assertEqual((lo, hi), (0.015, 0.02))

    def test_bootstrap_error_shrinks_with_less_noise(self):
        def err(noise):
            rng = np.random.default_rng(5)
            groups = {F: [math.sqrt((F - 0.01) / 10.0) + rng.normal(0, noise) for _ in range(10)]
                      for F in [0.015, 0.02, 0.03, 0.04]}
            return dl.bootstrap_fit(groups, n_boot=300, rng=2)["F_Y_err"]
        self.assertLess(err(0.0005), 0.5 * err(0.004))

    def test_too_few_moving_points_raises(self):
        with self.assertRaises(ValueError):
            dl.fit_drag_law([0.01, 0.02], [0.0, 0.05])

    def test_eq3_value(self):
        # phi = 0.8, D = 10, M = 100, e_n = 0.8, e_t = 0.5:
        # (2/pi) 0.8 (100/101) 11 (14/9 + 16/15 + 1/9)
        expect = 2 / math.pi * 0.8 * (100 / 101) * 11 * (14 / 9 + 4 / 3 * 0.8 + 2 / 9 * 0.5)
        self.assertAlmostEqual(dl.eq3_coefficient(0.8, 10, 0.8, 0.5), expect, places=12)
        self.assertAlmostEqual(expect, 15.1612, places=3)  # 5.54678 * 2.73333

    def test_eq3_is_angular_average_of_impulse(self):
        # Eq. 3 = n (D+d)/2 V Int_{-pi/2}^{pi/2} cos(theta) dp_x(theta) dtheta, n = 4 phi/(pi d^2)
        phi, D, en, et, V = 0.75, 10.0, 0.7, 0.3, 0.04
        mr = 100 / 101
        th = np.linspace(-math.pi / 2, math.pi / 2, 20001)
        integrand = np.cos(th) * dl.impulse_per_collision(th, en, et, mr, V)
        n = 4 * phi / math.pi
        F = n * (D + 1) / 2 * V * np.trapz(integrand, th)
        self.assertAlmostEqual(F / V ** 2, dl.eq3_coefficient(phi, D, en, et), places=5)

    def test_steady_speed_discards_transient(self):
        t = np.linspace(0, 100, 2001)
        v = 0.05 + 0.1 * np.exp(-t / 2.0)
        m, se, tr = dl.steady_speed(t, v, transient=30.0)
        self.assertAlmostEqual(m, 0.05, places=6)
        self.assertEqual(tr, 30.0)
        m2, _, tr2 = dl.steady_speed(t, v, transient=None)  # MSER-5
        self.assertLess(abs(m2 - 0.05), 2e-3)
        self.assertGreater(tr2, 1.0)

    def test_batch_stderr_white_noise(self):
        rng = np.random.default_rng(0)
        v = rng.normal(0, 1, 40000)
        self.assertAlmostEqual(dl.batch_stderr(v), 1 / math.sqrt(40000), delta=0.4 / math.sqrt(40000))


if __name__ == "__main__":
    unittest.main()
