import json
import os
import subprocess
import sys
import tempfile
import textwrap
import unittest

import _paths

sys.path.insert(0, _paths.SCRIPTS)
import sweep  # noqa: E402

FAKE = textwrap.dedent("""\
    #!/usr/bin/python3
    # stand-in for granular_drag_sim: records its argv, writes a summary
    import json, os, sys
    a = sys.argv[1:]
    def opt(k):
        return a[a.index(k) + 1]
    sets = [a[i + 1] for i, x in enumerate(a) if x == "--set"]
    if "--print-scene" in a:  # sweep.py's check of the grid before the runs: not a run
        print("phi: 0.8")
        sys.exit(0)
    with open(os.environ["FAKE_LOG"], "a") as f:
        f.write(json.dumps(a) + "\\n")
    seed = int(opt("--seed"))
    if seed == int(os.environ.get("FAKE_FAIL_SEED", "-1")):
        sys.exit(3)
    open(opt("--bag"), "w").close()
    json.dump({"complete": True, "seed": seed, "drag_force": float(opt("--drag-force")), "sets": sets},
              open(opt("--summary"), "w"))
    """)


class TestSweep(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.sim = os.path.join(self.tmp.name, "fake_sim")
        with open(self.sim, "w") as f:
            f.write(FAKE)
        os.chmod(self.sim, 0o755)
        self.log = os.path.join(self.tmp.name, "calls.log")
        os.environ["FAKE_LOG"] = self.log
        os.environ.pop("FAKE_FAIL_SEED", None)
        self.base = ["--name", "t", "--results", self.tmp.name, "--sim", self.sim, "--phi", "0.75", "0.8",
                     "--force", "0.01", "0.02", "--seeds", "3", "--jobs", "2", "--no-nice", "--time", "5",
                     "--set", "grains.n=300"]

    def tearDown(self):
        self.tmp.cleanup()
        os.environ.pop("FAKE_FAIL_SEED", None)

    def calls(self):
        if not os.path.exists(self.log):
            return []
        with open(self.log) as f:
            return [json.loads(l) for l in f]

    def test_runs_grid_then_resumes(self):
        self.assertEqual(sweep.main(self.base), 0)
        calls = self.calls()
        self.assertEqual(len(calls), 2 * 2 * 3)
        d = os.path.join(self.tmp.name, "t", sweep.run_name(0.8, 0.02, 10.0, 2))
        self.assertTrue(os.path.exists(os.path.join(d, "run.bag")))
        with open(os.path.join(d, "summary.json")) as f:
            s = json.load(f)
        self.assertIn("phi=0.8", s["sets"])
        self.assertIn("intruder.diameter=10", s["sets"])
        self.assertIn("grains.n=300", s["sets"])
        self.assertEqual(s["seed"], 2)
        self.assertTrue(os.path.exists(os.path.join(self.tmp.name, "t", "sweep.json")))
        # second time: nothing to do
        self.assertEqual(sweep.main(self.base), 0)
        self.assertEqual(len(self.calls()), 12)
        # an interrupted run is redone, and only it
        with open(os.path.join(d, "summary.json"), "w") as f:
            json.dump({"complete": False, "interrupted": True}, f)
        self.assertEqual(sweep.main(self.base), 0)
        calls = self.calls()
        self.assertEqual(len(calls), 13)
        self.assertEqual(calls[-1][calls[-1].index("--seed") + 1], "2")

    def test_failure_is_reported_and_redone(self):
        os.environ["FAKE_FAIL_SEED"] = "3"
        self.assertEqual(sweep.main(self.base), 1)
        self.assertEqual(len(self.calls()), 12)
        os.environ.pop("FAKE_FAIL_SEED")
        self.assertEqual(sweep.main(self.base), 0)
        self.assertEqual(len(self.calls()), 12 + 4)   # the four seed-3 runs

    def test_a_folder_in_an_outputs_place_fails_that_run_alone(self):
        import contextlib
        import io
        d = os.path.join(self.tmp.name, "t", sweep.run_name(0.8, 0.02, 10.0, 2))
        os.makedirs(os.path.join(d, "run.bag", "x"))  # not empty: rmdir would not do either
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            self.assertEqual(sweep.main(self.base), 1)  # no traceback: one failed run
        self.assertEqual(len(self.calls()), 11)  # every other run ran
        self.assertIn("%s failed (its folder cannot be prepared: " % os.path.basename(d), err.getvalue())
        self.assertIn("Is a directory", err.getvalue())
        os.rmdir(os.path.join(d, "run.bag", "x"))
        os.rmdir(os.path.join(d, "run.bag"))
        self.assertEqual(sweep.main(self.base), 0)  # and it is redone, alone
        self.assertEqual(len(self.calls()), 12)

    def test_print_commands_are_runnable(self):
        out = subprocess.run([sys.executable, os.path.join(_paths.SCRIPTS, "sweep.py")] + self.base + ["--print-commands"],
                             capture_output=True, text=True, check=True).stdout.splitlines()
        self.assertEqual(len(out), 12)
        self.assertEqual(self.calls(), [])          # printing runs nothing
        subprocess.run(["bash", "-c", out[0]], check=True)
        self.assertEqual(len(self.calls()), 1)
        out2 = subprocess.run([sys.executable, os.path.join(_paths.SCRIPTS, "sweep.py")] + self.base + ["--print-commands"],
                              capture_output=True, text=True, check=True).stdout.splitlines()
        self.assertEqual(len(out2), 11)             # the completed one is no longer pending

    def test_run_name_roundtrip(self):
        n = sweep.run_name(0.75, 0.016, 10.0, 7)
        self.assertEqual(n, "0.75_0.016_10_7")
        self.assertEqual(sweep.parse_run_name(n), (0.75, 0.016, 10.0, 7))
        self.assertIsNone(sweep.parse_run_name("junk"))


if __name__ == "__main__":
    unittest.main()
