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
    import json, os, signal, sys, time
    a = sys.argv[1:]
    def opt(k):
        return a[a.index(k) + 1]
    sets = [a[i + 1] for i, x in enumerate(a) if x == "--set"]
    def slow(env):  # says it has started, then waits to be interrupted
        open(os.environ[env], "a").close()
        time.sleep(60)
    if "--print-scene" in a:  # sweep.py's check of the grid before the runs: not a run
        if os.environ.get("FAKE_SLOW_SCENE"):
            slow("FAKE_SLOW_SCENE")
        print("phi: 0.8")
        sys.exit(0)
    if os.environ.get("FAKE_SLOW_RUN"):  # Ctrl-C: an interrupted summary, as the tool writes it
        def on_int(*_):
            json.dump({"complete": False, "interrupted": True}, open(opt("--summary"), "w"))
            sys.exit(130)
        signal.signal(signal.SIGINT, on_int)
        slow("FAKE_SLOW_RUN")
    with open(os.environ["FAKE_LOG"], "a") as f:
        f.write(json.dumps(a) + "\\n")
    seed = int(opt("--seed"))
    if seed == int(os.environ.get("FAKE_FAIL_SEED", "-1")):
        sys.exit(3)
    # a bag whose file header says it is indexed (sweep.py reads no more of it)
    field = b"index_pos=" + (200).to_bytes(8, "little")
    header = len(field).to_bytes(4, "little") + field
    with open(opt("--bag"), "wb") as b:
        b.write(b"#ROSBAG V2.0\\n" + len(header).to_bytes(4, "little") + header + bytes(4) + bytes(300))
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
        for k in ("FAKE_SLOW_SCENE", "FAKE_SLOW_RUN"):
            os.environ.pop(k, None)
        self.base = ["--name", "t", "--results", self.tmp.name, "--sim", self.sim, "--phi", "0.75", "0.8",
                     "--force", "0.01", "0.02", "--seeds", "3", "--jobs", "2", "--no-nice", "--time", "5",
                     "--set", "grains.n=300"]

    def tearDown(self):
        self.tmp.cleanup()
        for k in ("FAKE_FAIL_SEED", "FAKE_SLOW_SCENE", "FAKE_SLOW_RUN"):
            os.environ.pop(k, None)

    def command(self, *args, **kw):
        return subprocess.run([sys.executable, os.path.join(_paths.SCRIPTS, "sweep.py")] + list(args),
                              capture_output=True, text=True, timeout=kw.get("timeout", 120))

    def refused(self, r, said):
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        self.assertIn("sweep.py: error: " + said, r.stderr)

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

    def test_a_resume_with_other_options_is_refused_and_a_damaged_bag_redone(self):
        self.assertEqual(sweep.main(self.base), 0)
        self.assertEqual(len(self.calls()), 12)
        # other run options over complete runs: they would be skipped as if made with these
        for changed, said in ((["--time", "7"], "time 5.0 -> 7.0"),
                              (["--set", "contact.e_n=0.5"], "contact.e_n=0.5"),
                              (["--schedule", "0:0.06, 500:{F}"], "schedule null")):
            args = [a for a in self.base]
            if changed[0] == "--time":
                args[args.index("--time") + 1] = changed[1]
            else:
                args += changed
            r = self.command(*args)
            self.refused(r, "")
            self.assertIn("holds runs made with other options", r.stderr)
            self.assertIn(said, r.stderr)
        self.assertEqual(len(self.calls()), 12)  # nothing ran
        # a complete summary over a cut or missing bag: the run is redone (report.py would leave it out)
        d1 = os.path.join(self.tmp.name, "t", sweep.run_name(0.8, 0.02, 10.0, 1))
        d2 = os.path.join(self.tmp.name, "t", sweep.run_name(0.8, 0.02, 10.0, 2))
        with open(os.path.join(d1, "run.bag"), "r+b") as f:
            f.truncate(100)
        os.remove(os.path.join(d2, "run.bag"))
        self.assertEqual(sweep.main(self.base), 0)
        calls = self.calls()
        self.assertEqual(len(calls), 14)
        self.assertEqual(sorted(c[c.index("--seed") + 1] for c in calls[12:]), ["1", "2"])

    def test_the_grid_keys_are_not_set_twice(self):
        for extra, said in ((["--set", "phi=0.7"], "--set phi=0.7: phi is the grid's own (--phi)"),
                            (["--set", "drag_force=0.02"], "--set drag_force=0.02: drag_force is the grid's own (--force)"),
                            (["--set", "seed=4"], "--set seed=4: seed is the grid's own"),
                            (["--set", "intruder.diameter=5"], "--set intruder.diameter=5: intruder.diameter is the"),
                            (["--set", "run.time=3"], "--set run.time=3 and --time"),
                            (["--first-seed", str(2 ** 64 - 2)], "seed %d is above the tool's largest" % (2 ** 64))):
            self.refused(self.command(*(self.base + extra)), said)
        self.assertEqual(self.calls(), [])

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
        # two decimals where exact (the earlier sweeps' folders), else as F and D: 0.751 had been 0.75
        self.assertEqual(sweep.run_name(0.8, 0.01, 10.0, 1), "0.80_0.01_10_1")
        self.assertEqual(sweep.parse_run_name("0.80_0.01_10_1"), (0.8, 0.01, 10.0, 1))
        for phi in (0.751, 0.754, 0.7512, 0.5):
            self.assertEqual(sweep.parse_run_name(sweep.run_name(phi, 0.01, 10.0, 1))[0], phi)
        self.assertEqual(sweep.run_name(0.751, 0.01, 10.0, 1), "0.751_0.01_10_1")

    def test_grid_points_are_one_folder_each(self):
        # --phi 0.751 0.754 had run both into 0.75_...; 0.80 0.8 twice into one folder
        base = [a for a in self.base]
        i = base.index("--phi")
        base[i + 1:i + 3] = ["0.751", "0.754"]
        self.assertEqual(sweep.main(base), 0)
        dirs = sorted(os.listdir(os.path.join(self.tmp.name, "t")))
        self.assertEqual(len(dirs), 2 * 2 * 3 + 1, dirs)  # and sweep.json
        self.assertIn("0.751_0.01_10_1", dirs)
        self.assertIn("0.754_0.01_10_1", dirs)
        self.assertEqual(len(self.calls()), 12)
        base[i + 1:i + 3] = ["0.80", "0.8"]
        base[base.index("--name") + 1] = "u"
        self.assertEqual(sweep.main(base + ["--force", "0.01", "0.010", "--seed-list", "2", "2"]), 0)
        self.assertEqual(len(self.calls()), 12 + 1)  # one run: the values are one grid point
        self.assertEqual(sorted(os.listdir(os.path.join(self.tmp.name, "u"))), ["0.80_0.01_10_2", "sweep.json"])
        # two values the tool (and the folder name) cannot tell apart: refused before any work
        base[i + 1:i + 3] = ["0.7510000001", "0.7510000002"]
        self.refused(self.command(*base), "--phi 0.7510000001 and 0.7510000002 are one run to the tool and one "
                                          "folder (0.751)")
        self.refused(self.command(*(self.base + ["--force", "0.0100001", "0.01000012"])),
                     "--force 0.0100001 and 0.01000012 are one run")
        self.assertEqual(len(self.calls()), 13)

    def test_options_are_checked(self):
        for args, said in ((["--time", "nan"], "--time = nan is out of range: valid > 0, finite"),
                           (["--time", "0"], "--time = 0.0 is out of range"),
                           (["--jobs", "0"], "--jobs = 0 is out of range: valid >= 1"),
                           (["--first-seed", "-1"], "--first-seed = -1 is out of range: valid >= 0"),
                           (["--seed-list", "3", "-2"], "--seed-list = -2 is out of range: valid >= 0"),
                           (["--force", "nan"], "--force = nan is out of range: valid a finite number"),
                           (["--phi", "inf"], "--phi = inf is out of range"),
                           (["--D", "nan"], "--D = nan is out of range")):
            self.refused(self.command(*(self.base + args)), said)
        # a folder as --sim: access(X_OK) is true for it (a PermissionError's traceback at the first run)
        self.refused(self.command(*(self.base + ["--sim", self.tmp.name])),
                     "--sim '%s' is not an executable (build first, or --sim / GD_SIM)" % self.tmp.name)
        self.assertEqual(self.calls(), [])
        self.assertFalse(os.path.exists(os.path.join(self.tmp.name, "t")))

    def test_a_fifo_summary_does_not_block(self):
        # a FIFO as summary.json had blocked the sweep's open() for ever: it is no complete run
        d = os.path.join(self.tmp.name, "t", sweep.run_name(0.8, 0.02, 10.0, 2))
        os.makedirs(d)
        os.mkfifo(os.path.join(d, "summary.json"))
        r = self.command(*(self.base + ["--dry-run"]), timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("12 runs, 0 complete, 12 to run", r.stdout)
        self.assertEqual(sweep.main(self.base), 0)  # and it is run, into a summary.json of its own
        self.assertEqual(len(self.calls()), 12)
        self.assertTrue(sweep.summary_complete(os.path.join(d, "summary.json")))

    def interrupt(self, env, *args):
        """sweep.py interrupted (SIGINT) once the fake tool has made the file env names."""
        import signal
        import time
        flag = os.path.join(self.tmp.name, "started")
        os.environ[env] = flag
        p = subprocess.Popen([sys.executable, os.path.join(_paths.SCRIPTS, "sweep.py")] + list(args),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        self.addCleanup(p.kill)
        for _ in range(600):
            if os.path.exists(flag) or p.poll() is not None:
                break
            time.sleep(0.05)
        self.assertTrue(os.path.exists(flag), p.stderr.read() if p.poll() is not None else "")
        time.sleep(0.2)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        os.environ.pop(env)
        return p.returncode, err

    def test_ctrl_c_in_the_preflight_is_one_line(self):
        rc, err = self.interrupt("FAKE_SLOW_SCENE", *self.base)
        self.assertEqual(rc, 130, err)
        self.assertNotIn("Traceback", err)
        self.assertIn("sweep: interrupted (complete runs are kept; a run cut short says complete: false", err)
        self.assertEqual(self.calls(), [])

    def test_ctrl_c_in_the_runs_keeps_them_and_resumes(self):
        rc, err = self.interrupt("FAKE_SLOW_RUN", *self.base)
        self.assertEqual(rc, 130, err)
        self.assertNotIn("Traceback", err)
        self.assertIn("sweep: interrupted; rerun the same command to resume", err)
        cut = [d for d in os.listdir(os.path.join(self.tmp.name, "t")) if d != "sweep.json"]
        self.assertEqual(len(cut), 2)  # --jobs 2: the two runs going
        for d in cut:
            with open(os.path.join(self.tmp.name, "t", d, "summary.json")) as f:
                self.assertEqual(json.load(f)["complete"], False)
        self.assertEqual(sweep.main(self.base), 0)  # the rerun does everything, those two included
        self.assertEqual(len(self.calls()), 12)  # (the fake logs a run once past its wait)


if __name__ == "__main__":
    unittest.main()
