import math
import unittest

import numpy as np

import _paths  # noqa: F401
from analysis import velocity_drops as vd


class TestDrops(unittest.TestCase):
    def test_known_drops_in_sawtooth(self):
        # rises of 10 samples, then drops spanning 1..4 samples with known totals
        drops = [0.01, 0.003, 0.02, 0.0005, 0.007]
        lens = [1, 3, 2, 1, 4]
        v = [0.05]
        for dv, n in zip(drops, lens):
            for _ in range(10):
                v.append(v[-1] + 0.001)
            for _ in range(n):
                v.append(v[-1] - dv / n)
        v.append(v[-1] + 0.001)
        t = np.arange(len(v)) * 0.5
        dV, ts, te = vd.detect_drops(t, np.array(v))
        np.testing.assert_allclose(dV, drops, rtol=1e-9)
        np.testing.assert_allclose(te - ts, np.array(lens) * 0.5)

    def test_flat_step_splits_and_t_min(self):
        v = np.array([1.0, 0.8, 0.8, 0.5, 0.6, 0.4])
        t = np.arange(6.0)
        dV, _, _ = vd.detect_drops(t, v)
        np.testing.assert_allclose(dV, [0.2, 0.3, 0.2])
        dV2, _, _ = vd.detect_drops(t, v, t_min=2.0)
        np.testing.assert_allclose(dV2, [0.3, 0.2])

    def test_monotone_increase_has_no_drops(self):
        dV, _, _ = vd.detect_drops(np.arange(10.0), np.arange(10.0))
        self.assertEqual(dV.size, 0)

    def test_scaling_and_eq12(self):
        self.assertAlmostEqual(vd.scaled_drops([0.001], 0.05, 10.0)[0], 101 * 0.001 / 0.05)
        # one head-on collision with e_n = 1 and a unit grain: x = 2 exactly
        V, D = 0.04, 10.0
        self.assertAlmostEqual(vd.scaled_drops([vd.eq12_drop(V, D)], V, D)[0], 2.0, places=12)

    def test_histogram_normalisation(self):
        rng = np.random.default_rng(0)
        x = 10 ** rng.uniform(-4, 1, 5000)
        c, dens, counts, edges = vd.log_histogram(x, bins_per_decade=10, lo=1e-6, hi=1e2)
        self.assertAlmostEqual(np.sum(dens) * 0.1, 1.0, places=12)
        self.assertEqual(counts.sum(), 5000)
        self.assertEqual(len(c), 80)

    def test_two_peaks_located(self):
        rng = np.random.default_rng(1)
        small = 10 ** rng.normal(-3.0, 0.3, 20000)
        large = 10 ** rng.normal(0.0, 0.25, 8000)
        x = np.concatenate([small, large])
        c, dens, _, _ = vd.log_histogram(x, bins_per_decade=10)
        pos, _ = vd.find_peaks_log(c, dens)
        self.assertEqual(len(pos), 2)
        self.assertAlmostEqual(math.log10(pos[0]), -3.0, delta=0.08)
        self.assertAlmostEqual(math.log10(pos[1]), 0.0, delta=0.08)
        self.assertAlmostEqual(math.log10(vd.large_peak(x)), 0.0, delta=0.08)

    def test_bootstrap_peak(self):
        rng = np.random.default_rng(2)
        runs = [np.concatenate([10 ** rng.normal(-3, 0.3, 2000), 10 ** rng.normal(math.log10(2.0), 0.2, 800)])
                for _ in range(8)]
        p, u = vd.bootstrap_large_peak(runs, n_boot=100, rng=3)
        self.assertLess(abs(p - 2.0), max(3 * u, 0.15))
        self.assertGreater(u, 0)
        self.assertLess(u, 0.5)


if __name__ == "__main__":
    unittest.main()
