"""The steady-state estimator (drag_law.steady_speed: truncation, mean,
batch-means error) is one definition implemented twice, here and in the
tool's summary (src/io/summary.cpp).  Both read the cases of
steady_state_cases.txt (this folder) and must reproduce the numbers stored
there to 1e-12; tests/unit/test_steady_state.cpp is the C++ half.  A
hand-computed case pins the definition itself.

The stored numbers come from this implementation:
    python3 tests/python/test_steady_state.py --regenerate
rewrites the file; the C++ test then fails unless the tool agrees."""
import math
import os
import sys
import unittest

import numpy as np

import _paths  # noqa: F401
from analysis import drag_law as dl

CASES = os.path.join(os.path.dirname(os.path.abspath(__file__)), "steady_state_cases.txt")
TOL = 1e-12


def hand_case():
    """28 samples at t = 0.5 i: five at 5, then 0, 1, 0, 1, ... (23 samples).
    MSER-5: batch means [5, .4, .6, .4, .6] (3 tail samples left out); the
    criterion is 0.0025 at d = 1 and 0.02667/9 = 0.00296 at d = 2 (d = 0 is
    far larger), so i0 = 5, transient 2.5.  23 samples remain (12 zeros, 11
    ones): mean 11/23.  20 batches of 1 sample (the last 3 left out), their
    mean 1/2, squared deviations 20/4 = 5: stderr sqrt(5/19/20) = sqrt(1/76)."""
    t = 0.5 * np.arange(28)
    v = np.array([5.0] * 5 + [float(i % 2) for i in range(23)])
    return t, v, dict(mean=11 / 23, stderr=math.sqrt(1 / 76), transient=2.5, samples=23)


def generated_series():
    """Series shaped like a run's v_x: relaxation plus correlated noise."""
    rng = np.random.default_rng(20261215)
    out = []
    n = 1003
    t = 0.5 * np.arange(n)
    noise = np.zeros(n)
    for i in range(1, n):
        noise[i] = 0.9 * noise[i - 1] + rng.normal(0, 0.003)
    v = 0.02 + 0.05 * np.exp(-t / 40) + noise
    out += [("relax_auto", "auto", t, v), ("relax_at_sample", "100", t, v),
            ("relax_between_samples", "100.25", t, v), ("beyond_end", "1e9", t, v)]
    t4 = 0.5 * np.arange(2000)
    v4 = 0.03 + 0.01 * rng.standard_normal(2000).cumsum() / 60 + 0.04 * np.exp(-t4 / 100)
    out += [("long_auto", "auto", t4, v4), ("long_given", "300", t4, v4)]
    out += [("short_auto", "auto", t[:17], v[:17]), ("constant", "auto", t[:50], np.full(50, 0.25)),
            ("one_sample", "auto", t[:1], v[:1]), ("empty", "auto", t[:0], v[:0])]
    return out


def estimate(t, v, transient):
    tr = None if transient == "auto" else float(transient)
    mean, se, t0 = dl.steady_speed(t, v, tr)
    i0 = int(np.searchsorted(t, t0)) if t.size else t.size
    return dict(mean=mean, stderr=se, transient=t0, samples=t.size - i0)


def read_cases(path=CASES):
    cases, cur = [], None
    with open(path) as f:
        for line in f:
            w = line.split()
            if not w or w[0].startswith("#"):
                continue
            if w[0] == "case":
                cur = dict(name=w[1], transient=w[2], expect=dict(mean=float(w[3]), stderr=float(w[4]),
                                                                   transient=float(w[5]), samples=int(w[6])))
                cases.append(cur)
            else:
                cur[w[0]] = np.array([float(x) for x in w[1:]])
    return cases


def regenerate(path=CASES):
    with open(path, "w") as f:
        f.write("# Steady-state cases shared by tests/python/test_steady_state.py and\n"
                "# tests/unit/test_steady_state.cpp (regenerate with the first, --regenerate).\n"
                "# case <name> <transient setting> <mean> <stderr> <transient> <samples>, then t and v\n")
        for name, tr, t, v in generated_series():
            e = estimate(t, v, tr)
            f.write("case %s %s %r %r %r %d\n" % (name, tr, e["mean"], e["stderr"], e["transient"], e["samples"]))
            f.write("t" + "".join(" %r" % float(x) for x in t) + "\n")
            f.write("v" + "".join(" %r" % float(x) for x in v) + "\n")


def close(a, b):
    if math.isnan(b):
        return math.isnan(a)
    return abs(a - b) <= TOL * max(1.0, abs(b))


class TestSteadyState(unittest.TestCase):
    def test_hand_computed_case(self):
        t, v, want = hand_case()
        got = estimate(t, v, "auto")
        for k in want:
            self.assertTrue(close(got[k], want[k]), "%s: %r != %r" % (k, got[k], want[k]))
        # the same truncation given as a setting, at a sample and between two
        for tr in ("2.5", "2.25"):
            got = estimate(t, v, tr)
            for k in want:
                self.assertTrue(close(got[k], want[k]), "%s %s: %r != %r" % (tr, k, got[k], want[k]))

    def test_shared_cases(self):
        cases = read_cases()
        self.assertEqual(len(cases), 10)
        for c in cases:
            self.assertEqual(c["t"].size, c["v"].size, c["name"])
            got = estimate(c["t"], c["v"], c["transient"])
            for k, want in c["expect"].items():
                self.assertTrue(close(got[k], want), "%s %s: %r != %r" % (c["name"], k, got[k], want))

    def test_cases_exercise_every_branch(self):
        cases = {c["name"]: c for c in read_cases()}
        self.assertGreater(cases["relax_auto"]["expect"]["transient"], 0.0)      # MSER truncated
        self.assertEqual(cases["short_auto"]["expect"]["transient"], 0.0)        # fewer than 4 batches
        self.assertEqual(cases["beyond_end"]["expect"]["samples"], 1)            # the last sample alone
        self.assertTrue(math.isnan(cases["beyond_end"]["expect"]["stderr"]))
        self.assertEqual(cases["constant"]["expect"]["stderr"], 0.0)
        self.assertTrue(math.isnan(cases["empty"]["expect"]["mean"]))
        # a series whose steady part is not a whole number of batches
        self.assertNotEqual(cases["relax_auto"]["expect"]["samples"] % 20, 0)


if __name__ == "__main__":
    if "--regenerate" in sys.argv:
        regenerate()
        print("wrote", CASES)
    else:
        unittest.main()
