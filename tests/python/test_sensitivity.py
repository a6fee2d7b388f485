"""scripts/sensitivity.py with a stand-in tool: every scene is checked by the
tool before the first run, and a failed sweep stops the command (exit 1,
naming the failed run's run.log) instead of writing a row of nulls."""
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import unittest

import _paths

FAKE = textwrap.dedent("""\
    #!/usr/bin/python3
    # stand-in for granular_drag_sim: the tool's drag_force range, records its runs, writes a summary
    import json, os, sys
    a = sys.argv[1:]
    def opt(k):
        return a[a.index(k) + 1]
    sets = [a[i + 1] for i, x in enumerate(a) if x == "--set"]
    F = float(opt("--drag-force"))
    if not abs(F) <= 0.1:
        sys.stderr.write("granular_drag_sim: drag_force = %g is out of range: valid [-0.1, 0.1]\\n" % F)
        sys.exit(2)
    if "--print-scene" in a:
        print("phi: 0.8")
        sys.exit(0)
    with open(os.environ["FAKE_LOG"], "a") as f:
        f.write(json.dumps(a) + "\\n")
    if os.environ.get("FAKE_FAIL_SET") in sets and "phi=0.8" in sets:
        sys.stderr.write("granular_drag_sim: the health guard stopped the run\\n")
        sys.exit(4)
    # a bag whose file header says it is indexed (sweep.py reads no more of it)
    field = b"index_pos=" + (200).to_bytes(8, "little")
    header = len(field).to_bytes(4, "little") + field
    with open(opt("--bag"), "wb") as b:
        b.write(b"#ROSBAG V2.0\\n" + len(header).to_bytes(4, "little") + header + bytes(4) + bytes(300))
    json.dump({"complete": True, "last_half_speed": 1.0 if F > 0.015 else 0.0}, open(opt("--summary"), "w"))
    """)


class Sensitivity(unittest.TestCase):
    def setUp(self):
        self.tmpdir = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmpdir.cleanup)
        self.tmp = self.tmpdir.name
        self.sim = os.path.join(self.tmp, "fake_sim")
        with open(self.sim, "w") as f:
            f.write(FAKE)
        os.chmod(self.sim, 0o755)
        self.log = os.path.join(self.tmp, "calls.log")
        self.res = os.path.join(self.tmp, "res")
        self.base = ["--name", "s", "--results", self.res, "--sim", self.sim, "--seeds", "1", "--ramp-seeds", "1",
                     "--jobs", "2", "--forces-075", "0.01", "0.02", "--forces-080", "0.01", "0.02"]

    def run_it(self, *args, fail_set=""):
        env = dict(os.environ, FAKE_LOG=self.log, FAKE_FAIL_SET=fail_set, MPLBACKEND="Agg")
        return subprocess.run([sys.executable, os.path.join(_paths.SCRIPTS, "sensitivity.py")] + self.base + list(args),
                              capture_output=True, text=True, timeout=300, env=env)

    def runs(self):
        if not os.path.exists(self.log):
            return 0
        with open(self.log) as f:
            return len(f.readlines())

    def test_a_refused_force_stops_before_any_run(self):
        # --forces-080 0.02 0.5: had been found after the phi 0.75 runs, and a row of nulls written
        r = self.run_it("--only", "reference", "--forces-080", "0.02", "0.5")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        self.assertIn("sensitivity.py: error: variant reference, reference/rest at phi 0.80 is refused by the tool: "
                      "granular_drag_sim: drag_force = 0.5 is out of range: valid [-0.1, 0.1]", r.stderr)
        self.assertEqual(self.runs(), 0)
        self.assertFalse(os.path.exists(self.res), "nothing ran, nothing was made")
        # the stress force too, whichever variant
        r = self.run_it("--only", "en09", "--stress-force", "-0.2")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("variant en09, en09/stress at phi 0.75 is refused by the tool", r.stderr)

    def test_numeric_options_are_checked(self):
        for args, said in ((["--v-min", "nan"], "--v-min = nan is out of range: valid > 0, finite"),
                           (["--time", "0"], "--time = 0.0 is out of range: valid > 0"),
                           (["--ramp-time", "inf"], "--ramp-time = inf is out of range"),
                           (["--forces-075", "0.01", "nan"], "--forces-075 = nan is out of range: valid a finite"),
                           (["--stress-force", "nan"], "--stress-force = nan is out of range")):
            r = self.run_it(*args)
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn(said, r.stderr)
            self.assertNotIn("Traceback", r.stderr)
        os.makedirs(os.path.join(self.res, "s"))
        with open(os.path.join(self.res, "s", "sensitivity.json"), "w") as f:
            f.write("[1, 2]")
        r = self.run_it("--only", "reference")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("sensitivity.json' is not a list of rows (objects)", r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        r = self.run_it("--sim", self.tmp)  # a folder: access(X_OK) is true for it
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("--sim '%s' is not an executable" % self.tmp, r.stderr)
        self.assertEqual(self.runs(), 0)

    def test_a_failed_sweep_stops_without_a_row(self):
        # the second variant's phi 0.80 runs fail: exit 1 naming a run.log; the first variant's row is kept
        r = self.run_it("--only", "reference", "pergrain", fail_set="bottom.mass_weighted=false")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        log = os.path.join(self.res, "s", "pergrain", "rest", "0.80_0.01_10_1", "run.log")
        self.assertIn("sensitivity: variant pergrain: the sweep %s (phi 0.80) failed (exit 1): see %s"
                      % (os.path.join(self.res, "s", "pergrain", "rest"), log), r.stderr)
        self.assertTrue(os.path.isfile(log))
        with open(os.path.join(self.res, "s", "sensitivity.json")) as f:
            rows = json.load(f)
        self.assertEqual([row["id"] for row in rows], ["reference"])
        self.assertIsNotNone(rows[0]["F_Y_080"])


if __name__ == "__main__":
    unittest.main()
