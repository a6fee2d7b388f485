"""analysis.resample.over_runs, the bootstrap over runs of the surface-stress
fit, the stress-field ratios and the velocity-drop peak."""
import unittest

import numpy as np

import _paths  # noqa: F401
from analysis import resample


class OverRuns(unittest.TestCase):
    def test_replicates_are_resamples_of_the_runs(self):
        reps = resample.over_runs(5, lambda idx: idx.copy(), 200, rng=7)
        self.assertEqual(len(reps), 200)
        for idx in reps:
            self.assertEqual(idx.shape, (5,))
            self.assertTrue(((idx >= 0) & (idx < 5)).all())
        # with replacement: some replicate repeats a run
        self.assertTrue(any(len(set(idx.tolist())) < 5 for idx in reps))

    def test_a_seed_gives_the_same_replicates(self):
        a = resample.over_runs(4, lambda idx: idx.tolist(), 50, rng=3)
        b = resample.over_runs(4, lambda idx: idx.tolist(), 50, rng=3)
        c = resample.over_runs(4, lambda idx: idx.tolist(), 50, rng=4)
        self.assertEqual(a, b)
        self.assertNotEqual(a, c)

    def test_failed_replicates_are_left_out(self):
        def stat(idx):
            if idx[0] == 0:
                raise RuntimeError("no fit")
            return None if idx[0] == 1 else int(idx[0])
        reps = resample.over_runs(3, stat, 300, rng=1, fails=(RuntimeError,))
        self.assertTrue(0 < len(reps) < 300)
        self.assertEqual(set(reps), {2})
        with self.assertRaises(RuntimeError):  # only the errors named are a failed replicate
            resample.over_runs(3, stat, 300, rng=1)

    def test_the_mean_of_the_replicates_estimates_the_standard_error(self):
        x = np.random.default_rng(0).normal(0, 1, 40)
        reps = resample.over_runs(x.size, lambda idx: x[idx].mean(), 2000, rng=2)
        self.assertAlmostEqual(np.std(reps, ddof=1), x.std(ddof=1) / np.sqrt(x.size), delta=0.03)


if __name__ == "__main__":
    unittest.main()
