"""yield_protocols: the three yield-force protocols on hand-made summaries
with known answers (docs/VALIDATION_METHODS.md, "Yield force: three protocols")."""
import json
import os
import shutil
import tempfile
import unittest

import _paths
from analysis import yield_protocols as yp


def rest(v):
    return {"complete": True, "last_half_speed": v}


def stop(F, v):
    return {"complete": True, "schedule": [
        {"force_start": 0.06, "force_end": 0.06, "late_speed": 0.02, "force_move": 0.06, "t_end": 500},
        {"force_start": F, "force_end": F, "late_speed": v, "force_move": None, "t_end": 3500}]}


def ramp(fm):
    return {"complete": True, "schedule": [
        {"force_start": 0.0, "force_end": 0.06, "late_speed": 0.01, "force_move": fm, "t_end": 3000}]}


class YieldProtocols(unittest.TestCase):
    def test_protocol_of(self):
        self.assertEqual(yp.protocol_of(rest(0)), "rest")
        self.assertEqual(yp.protocol_of(stop(0.01, 0)), "stopping")
        self.assertEqual(yp.protocol_of(ramp(0.01)), "ramp")

    def test_crossing_interpolates_between_grid_forces(self):
        # 0 of 2 moving at 0.01, 1 of 2 at 0.02 (exactly 1/2), 2 of 2 at 0.03
        F, u, br = yp.crossing([(0.01, 0.0, 2), (0.02, 0.5, 2), (0.03, 1.0, 2)])
        self.assertAlmostEqual(F, 0.02)
        self.assertAlmostEqual(u, 0.005)
        self.assertEqual(br, [0.01, 0.02])
        F, u, br = yp.crossing([(0.01, 0.0, 4), (0.02, 0.25, 4), (0.03, 0.75, 4)])
        self.assertAlmostEqual(F, 0.025)
        self.assertEqual(br, [0.02, 0.03])
        self.assertEqual(yp.crossing([(0.01, 1.0, 2)])[0], None)  # moving everywhere: no crossing
        self.assertEqual(yp.crossing([(0.01, 0.0, 2)])[0], None)  # stuck everywhere

    def test_analyse_reads_a_sweep_folder(self):
        top = tempfile.mkdtemp()
        try:
            runs = {"0.80_0.01_10_1": stop(0.01, 1e-5), "0.80_0.01_10_2": stop(0.01, 2e-4),
                    "0.80_0.02_10_1": stop(0.02, 4e-3), "0.80_0.02_10_2": stop(0.02, 5e-3),
                    "0.80_0.03_10_1": stop(0.03, 8e-3),
                    "0.75_0.06_10_1": ramp(0.010), "0.75_0.06_10_2": ramp(0.012),
                    "0.75_0.005_10_1": rest(0.0), "0.75_0.01_10_1": rest(3e-3)}
            for name, s in runs.items():
                os.makedirs(os.path.join(top, name))
                with open(os.path.join(top, name, "summary.json"), "w") as f:
                    json.dump(s, f)
            os.makedirs(os.path.join(top, "0.80_0.05_10_1"))  # no summary: skipped
            res = yp.analyse(yp.load([top]), v_min=1e-3)
            st = res["stopping"]["0.80"]
            self.assertAlmostEqual(st["value"], 0.015)  # 0 -> 1 between 0.01 and 0.02
            self.assertEqual(st["bracket"], [0.01, 0.02])
            self.assertAlmostEqual(res["ramp"]["0.75"]["value"], 0.011)
            self.assertAlmostEqual(res["ramp"]["0.75"]["uncertainty"], 0.001)
            self.assertAlmostEqual(res["rest"]["0.75"]["value"], 0.0075)
            # the V^2 fit over the moving stopping runs: three points, F = F_Y + a V^2
            fit = res["stopping_fit"]["0.80"]
            self.assertEqual(fit["n_points"], 3)
            self.assertLess(fit["value"], 0.02)
        finally:
            shutil.rmtree(top)

    def test_a_malformed_schedule_skips_that_run_with_a_line(self):
        # "schedule": [5] or "abc" had tracebacked (AttributeError, TypeError); the others are read
        top = tempfile.mkdtemp()
        try:
            runs = {"0.80_0.01_10_1": {"complete": True, "schedule": [5]},
                    "0.80_0.01_10_2": {"complete": True, "schedule": "abc"},
                    "0.80_0.01_10_3": {"complete": True, "schedule": [{"force_start": "x", "force_end": 0.01,
                                                                        "t_end": 500}]},
                    "0.80_0.01_10_4": {"complete": True, "schedule": {}},
                    "0.80_0.02_10_1": stop(0.02, 4e-3), "0.75_0.01_10_1": rest(3e-3),
                    "0.75_0.01_10_2": dict(rest(0.0), schedule=None)}
            for name, s in runs.items():
                os.makedirs(os.path.join(top, name))
                with open(os.path.join(top, name, "summary.json"), "w") as f:
                    json.dump(s, f)
            said = []
            got = yp.load([top], log=said.append)
            self.assertEqual(sorted((r[0], r[1], r[3]) for r in got), [(0.75, 0.01, 1), (0.75, 0.01, 2),
                                                                      (0.8, 0.02, 1)])
            text = "".join(said)
            self.assertIn("0.80_0.01_10_1/summary.json skipped: its schedule[0] is int, not an object", text)
            self.assertIn("0.80_0.01_10_2/summary.json skipped: its schedule is str, not a list of segments", text)
            self.assertIn("0.80_0.01_10_3/summary.json skipped: its schedule[0].force_start is \"x\", not a number",
                          text)
            self.assertIn("0.80_0.01_10_4/summary.json skipped: its schedule is dict", text)
            yp.analyse(got)  # and the rest analyses
            # as a command: the lines, no traceback
            import subprocess
            import sys
            r = subprocess.run([sys.executable, os.path.join(_paths.SCRIPTS, "analysis", "yield_protocols.py"), top],
                               capture_output=True, text=True, timeout=120)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertNotIn("Traceback", r.stderr)
            self.assertIn("skipped: its schedule is str", r.stderr)
        finally:
            shutil.rmtree(top)

    def test_v_min_must_be_a_positive_number(self):
        import subprocess
        import sys
        top = tempfile.mkdtemp()
        try:
            for v in ("nan", "0", "-1e-3", "inf"):
                r = subprocess.run([sys.executable, os.path.join(_paths.SCRIPTS, "analysis", "yield_protocols.py"),
                                    top, "--v-min=" + v], capture_output=True, text=True, timeout=120)
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertIn("--v-min = %s is out of range: valid > 0, finite" % float(v), r.stderr)
                self.assertNotIn("Traceback", r.stderr)
        finally:
            shutil.rmtree(top)

    def test_phis_apart_in_their_folders_are_apart_here(self):
        runs = [(0.751, 0.01, 10.0, 1, rest(0.0)), (0.751, 0.02, 10.0, 1, rest(3e-3)),
                (0.754, 0.02, 10.0, 1, rest(0.0)), (0.754, 0.03, 10.0, 1, rest(3e-3)),
                (0.8, 0.02, 10.0, 1, rest(0.0)), (0.8, 0.03, 10.0, 1, rest(3e-3))]
        res = yp.analyse(runs)["rest"]
        self.assertEqual(sorted(res), ["0.751", "0.754", "0.80"])
        self.assertAlmostEqual(res["0.751"]["value"], 0.015)
        self.assertAlmostEqual(res["0.754"]["value"], 0.025)

    def test_a_seed_two_folders_hold_counts_once_its_longest(self):
        # seed 1 at F = 0.02 twice (as results/paper and paper_drops share
        # seeds): a short run that moved and the 3000 t0 one that stuck; seed 2 moves
        short, long_ = dict(rest(3e-3), steps=20000), dict(rest(0.0), steps=30000)
        runs = [(0.8, 0.01, 10.0, 1, rest(0.0)), (0.8, 0.01, 10.0, 2, rest(0.0)),
                (0.8, 0.02, 10.0, 1, short), (0.8, 0.02, 10.0, 1, long_), (0.8, 0.02, 10.0, 2, rest(3e-3))]
        e = yp.analyse(runs)["rest"]["0.80"]
        self.assertEqual(e["n_seeds"], 2)
        self.assertEqual(e["fraction_moving"], {"0.01": 0.0, "0.02": 0.5})
        self.assertEqual(yp.analyse(runs[:2] + [runs[3], runs[2], runs[4]])["rest"]["0.80"]["fraction_moving"],
                         {"0.01": 0.0, "0.02": 0.5})

    def test_fit_recovers_a_known_law(self):
        FY, a = 0.012, 15.0
        runs = []
        for i, F in enumerate((0.02, 0.03, 0.04, 0.05)):
            runs.append((0.75, F, 10.0, 1, stop(F, ((F - FY) / a) ** 0.5)))
        fit = yp.analyse(runs)["stopping_fit"]["0.75"]
        self.assertAlmostEqual(fit["value"], FY, places=12)
        self.assertAlmostEqual(fit["a"], a, places=9)


if __name__ == "__main__":
    unittest.main()
