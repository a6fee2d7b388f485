"""The Python commands check their options before any work
(scripts/analysis/checks.py): a missing or hostile input, an output that
cannot be written, a name that leaves its folder or a grid the tool refuses
stop with exit status 2 and a message naming the option and why; no results
at all is exit status 1 and leaves an earlier results.json alone.  Run as a
user runs them: as processes."""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import unittest

import _paths

SCRIPTS = _paths.SCRIPTS
SIM = os.environ.get("GD_SIM", os.path.join(_paths.ROOT, "build", "devel", "lib", "granular_drag",
                                            "granular_drag_sim"))


def run(script, *args):
    return subprocess.run([sys.executable, os.path.join(SCRIPTS, script)] + list(args),
                          capture_output=True, text=True, timeout=120, env=dict(os.environ, MPLBACKEND="Agg"))


class CliChecks(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="gd_cli_")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def refused(self, r, *parts):
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        for p in parts:
            self.assertIn(p, r.stderr)

    def test_sweep(self):
        base = ["--force", "0.01", "--seeds", "1", "--time", "1", "--results", self.tmp, "--sim", SIM]
        self.refused(run("sweep.py", "--name", "../up", *base), "--name '../up' must be a plain name")
        self.refused(run("sweep.py", "--name", "t", "--scene", "/nonexistent.yaml", *base),
                     "--scene '/nonexistent.yaml' does not exist")
        self.refused(run("sweep.py", "--name", "t", "--scene", "/dev/zero", *base), "is not a regular file")
        self.refused(run("sweep.py", "--name", "t", *base[:2], "--seeds", "0", *base[4:]), "--seeds = 0")
        self.refused(run("sweep.py", "--name", "t", *base[:6], "--results", "/dev/null", *base[8:]),
                     "--results '/dev/null' exists and is not a folder")
        # the grid is checked by the tool itself before any run starts
        self.assertTrue(os.access(SIM, os.X_OK), "build the tool first (%s)" % SIM)
        r = run("sweep.py", "--name", "t", "--phi", "0.80", "--force", "0.01", "0.5", "--seeds", "1",
                "--time", "1", "--results", self.tmp, "--sim", SIM)
        self.refused(r, "run 0.80_0.5_10_1 is refused by the tool", "drag_force = 0.5 is out of range")
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "t")), "nothing ran, nothing was made")

    def test_report(self):
        self.refused(run("analysis/report.py", "/nonexistent"), "results folder '/nonexistent' does not exist")
        self.refused(run("analysis/report.py", "/dev/zero"), "results folder '/dev/zero' is not a folder")
        out = os.path.join(self.tmp, "out")
        self.refused(run("analysis/report.py", self.tmp, "--out", "/dev/null"),
                     "--out '/dev/null' exists and is not a folder")
        self.refused(run("analysis/report.py", self.tmp, "--out", out, "--sensitivity", self.tmp),
                     "--sensitivity '%s' is a folder" % self.tmp)
        # no runs: exit 1, an earlier results.json untouched
        os.makedirs(out)
        with open(os.path.join(out, "results.json"), "w") as f:
            json.dump({"earlier": True}, f)
        r = run("analysis/report.py", self.tmp, "--out", out)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("no complete runs under %s: nothing to report" % self.tmp, r.stderr)
        with open(os.path.join(out, "results.json")) as f:
            self.assertEqual(json.load(f), {"earlier": True})
        # hostile run folders are skipped with the reason, not read: a FIFO
        # run.bag had blocked the report forever, a summary.json linked to
        # /dev/zero would have been read without end
        sweep = os.path.join(self.tmp, "sweep")
        for name in ("0.80_0.05_10_1", "0.80_0.05_10_2", "0.80_0.05_10_3"):
            os.makedirs(os.path.join(sweep, name))
        with open(os.path.join(sweep, "0.80_0.05_10_1", "summary.json"), "w") as f:
            json.dump({"complete": True}, f)
        os.mkfifo(os.path.join(sweep, "0.80_0.05_10_1", "run.bag"))
        os.symlink("/dev/zero", os.path.join(sweep, "0.80_0.05_10_2", "summary.json"))
        os.mkfifo(os.path.join(sweep, "0.80_0.05_10_3", "summary.json"))
        r = run("analysis/report.py", sweep, "--out", out)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("0.80_0.05_10_1/run.bag is not a regular file", r.stderr)
        self.assertIn("skip %s: summary.json missing, unreadable or not complete" % os.path.join(
            sweep, "0.80_0.05_10_2"), r.stderr)
        self.assertIn("0.80_0.05_10_3: summary.json missing", r.stderr)
        self.assertIn("[##########----", r.stderr)  # a progress line a run folder
        r = run("analysis/yield_protocols.py", sweep)  # reads the one readable summary, and ends
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_outputs_where_no_file_can_be_made(self):
        # access(2) says yes to root on /proc: the outputs are probed before the work, or its
        # end tracebacked on writing them (FileNotFoundError)
        if not os.path.isfile("/proc/self/status"):
            self.skipTest("no /proc")
        self.refused(run("analysis/yield_protocols.py", self.tmp, "--json", "/proc/x.json"),
                     "--json '/proc/x.json' cannot be written: no file can be created in '/proc' (")
        self.refused(run("analysis/report.py", self.tmp, "--out", "/proc"),
                     "--out '/proc' cannot be written: no file can be created in '/proc' (")
        self.refused(run("analysis/yield_protocols.py", self.tmp, "--json", "/proc/self/status"),
                     "--json '/proc/self/status' cannot be written (")
        out = os.path.join(self.tmp, "y.json")
        with open(out, "w") as f:
            f.write("kept")
        r = run("analysis/yield_protocols.py", self.tmp, "--json", out)  # a writable file passes, untouched
        self.assertEqual(r.returncode, 1, r.stderr)  # no runs
        with open(out) as f:
            self.assertEqual(f.read(), "kept")
        self.assertEqual([f for f in os.listdir(self.tmp) if f.startswith(".granular_drag_probe")], [])

    def test_yield_protocols(self):
        self.refused(run("analysis/yield_protocols.py", "/nonexistent"), "results folder '/nonexistent'")
        self.refused(run("analysis/yield_protocols.py", self.tmp, "--json", "/nonexistent/y.json"),
                     "--json '/nonexistent/y.json' cannot be written: its folder '/nonexistent' does not exist")
        r = run("analysis/yield_protocols.py", self.tmp)
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("no complete runs", r.stderr)

    def test_validation_table(self):
        self.refused(run("analysis/validation_table.py", "/dev/zero"), "results '/dev/zero' is not a regular file")
        bad = os.path.join(self.tmp, "bad.json")
        with open(bad, "w") as f:
            f.write("not json")
        self.refused(run("analysis/validation_table.py", bad), "results '%s' is not JSON" % bad)
        with open(bad, "w") as f:
            f.write("5")
        self.refused(run("analysis/validation_table.py", bad), "is not report.py's results.json")
        good = os.path.join(self.tmp, "good.json")
        with open(good, "w") as f:
            json.dump({}, f)
        self.refused(run("analysis/validation_table.py", good, "--doc", "/nonexistent.md"),
                     "--doc '/nonexistent.md' does not exist")

    def test_sensitivity(self):
        base = ["--results", self.tmp, "--sim", SIM]
        self.refused(run("sensitivity.py", "--name", "a/b", *base), "--name 'a/b' must be a plain name")
        self.refused(run("sensitivity.py", "--scene", "/nonexistent.yaml", *base), "--scene '/nonexistent.yaml'")
        self.refused(run("sensitivity.py", "--sim", "/nonexistent", "--results", self.tmp),
                     "--sim '/nonexistent' is not an executable")
        self.assertEqual(os.listdir(self.tmp), [], "nothing was made")

    def test_stability_plot(self):
        # --help and an empty or missing results folder draw nothing and leave the output as it was
        # (an argument parser-less plot.py took '--help' for the folder and drew an empty map over
        # docs/stability_map.png); records draw the map, written whole
        out = os.path.join(self.tmp, "map.png")
        with open(out, "w") as f:
            f.write("earlier")
        r = run("stability/plot.py", "--help")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("usage: plot.py", r.stdout)
        res = os.path.join(self.tmp, "res")
        self.refused(run("stability/plot.py", res, out), "results folder '%s' does not exist" % res)
        os.mkdir(res)
        self.refused(run("stability/plot.py", res, out), "has no records of dt_kn.jsonl",
                     "'%s' is left as it is" % out)
        with open(os.path.join(res, "dt_kn.jsonl"), "w") as f:
            f.write('{"sets": {"contact.kn": 1, "dt_fraction": 0.04}, "outcome": "completed", '
                    '"energy_residual": 1e-3, "label": "a"}\nnot json\n')
        self.refused(run("stability/plot.py", res, out), "dt_kn.jsonl', line 2, is not a JSON record")
        with open(out) as f:
            self.assertEqual(f.read(), "earlier")
        with open(os.path.join(res, "dt_kn.jsonl"), "w") as f:
            f.write('{"sets": {"contact.kn": 1, "dt_fraction": 0.04}, "outcome": "completed", '
                    '"energy_residual": 1e-3, "label": "a"}\n')
        r = run("stability/plot.py", res, out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        self.assertEqual(sorted(os.listdir(self.tmp)), ["map.png", "res"])

    def test_rig_run(self):
        # the main job's options, before roslaunch starts
        self.refused(run("rig_run.py", "--time", "0", "--out", self.tmp), "--time = 0.0 is out of range: valid > 0")
        self.refused(run("rig_run.py", "--scene", "/nonexistent.yaml"), "--scene '/nonexistent.yaml' does not exist")
        self.refused(run("rig_run.py", "--real-time-factor", "-2", "--out", self.tmp),
                     "--real-time-factor = -2 is out of range")
        self.refused(run("rig_run.py", "--real-time-factor", "nan", "--out", self.tmp),
                     "--real-time-factor = nan is out of range")
        os.mkfifo(os.path.join(self.tmp, ".rig_run.lock"))  # the lock's open blocked for good
        self.refused(run("rig_run.py", "--out", self.tmp), "lock file '%s' is not a regular file"
                     % os.path.join(self.tmp, ".rig_run.lock"))
        os.remove(os.path.join(self.tmp, ".rig_run.lock"))
        self.refused(run("rig_run.py", "--out", "/dev/null"), "--out '/dev/null' exists and is not a folder")
        os.mkdir(os.path.join(self.tmp, "run.bag"))  # an output's name taken by a folder
        self.refused(run("rig_run.py", "--out", self.tmp), "output '%s' is a folder" % os.path.join(self.tmp, "run.bag"))
        os.rmdir(os.path.join(self.tmp, "run.bag"))
        # a folder another rig_run is recording into: refused, its files left alone
        import fcntl
        with open(os.path.join(self.tmp, ".rig_run.lock"), "w") as held:
            fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
            with open(os.path.join(self.tmp, "run.bag"), "w") as f:
                f.write("being recorded")
            self.refused(run("rig_run.py", "--out", self.tmp), "--out '%s' is in use by another rig_run" % self.tmp)
            with open(os.path.join(self.tmp, "run.bag")) as f:
                self.assertEqual(f.read(), "being recorded")
        os.remove(os.path.join(self.tmp, "run.bag"))
        # not built or setup.bash not sourced: one line saying so, not an ImportError's traceback
        path = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if "devel" not in p]
        r = subprocess.run([sys.executable, os.path.join(SCRIPTS, "rig_run.py"), "--out", self.tmp],
                           capture_output=True, text=True, timeout=120,
                           env=dict(os.environ, PYTHONPATH=os.pathsep.join(path)))
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("rig_run: the granular_drag Python package is not on the path: build the package and "
                      "source build/devel/setup.bash first", r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        # ... and an earlier run's results stay: nothing was run to replace them
        with open(os.path.join(self.tmp, "summary.json"), "w") as f:
            f.write("{}")
        r = subprocess.run([sys.executable, os.path.join(SCRIPTS, "rig_run.py"), "--out", self.tmp],
                           capture_output=True, text=True, timeout=120,
                           env=dict(os.environ, PYTHONPATH=os.pathsep.join(path)))
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertTrue(os.path.exists(os.path.join(self.tmp, "summary.json")))

    def test_results_are_written_whole_or_not_at_all(self):
        # checks.write_whole: a full disk (here a file-size limit) leaves the earlier file as it was
        # and no temporary file, and ends with one line and status 3; validation_table rewrites a
        # document through it, which a plain open(..., "w") had left cut
        doc = os.path.join(self.tmp, "doc.md")
        before = "<!-- results:t:begin -->\nold\n<!-- results:t:end -->\n" + "x" * 3000 + "\n"
        with open(doc, "w") as f:
            f.write(before)
        code = ("import sys; sys.path.insert(0, %r); from analysis import checks; "
                "checks.write_whole(sys.argv[1], sys.argv[2] * int(sys.argv[3]), 'probe')" % SCRIPTS)

        def limited():
            import resource
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails with EFBIG instead of a kill
            resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

        r = subprocess.run([sys.executable, "-c", code, doc, "y", "5000"], capture_output=True, text=True, timeout=60,
                           preexec_fn=limited)
        self.assertEqual(r.returncode, 3, r.stderr)
        self.assertIn("probe: cannot write '%s': File too large (nothing of it was written" % doc, r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        with open(doc) as f:
            self.assertEqual(f.read(), before)
        self.assertEqual(os.listdir(self.tmp), ["doc.md"])
        # within the limit: the new text, whole
        r = subprocess.run([sys.executable, "-c", code, doc, "z", "2000"], capture_output=True, text=True, timeout=60,
                           preexec_fn=limited)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(doc) as f:
            self.assertEqual(f.read(), "z" * 2000)
        self.assertEqual(os.listdir(self.tmp), ["doc.md"])

    def test_benchmarks(self):
        bench = os.path.join(_paths.ROOT, "bench")

        def brun(script, *args):
            return subprocess.run([sys.executable, os.path.join(bench, script)] + list(args),
                                  capture_output=True, text=True, timeout=120)

        self.refused(brun("user_costs.py", "--reps", "0"), "--reps = 0 is out of range")
        self.refused(brun("user_costs.py", "--skip", "stres"), "--skip: unknown row(s) stres")
        self.refused(brun("user_costs.py", "--out", "/nonexistent/t.md"), "its folder '/nonexistent' does not exist")
        self.refused(brun("stress_sampling.py", "--dense", "20"), "--dense = 20.0 is out of range: valid (0, 10]")
        self.refused(brun("node_overhead.py", "--build", "/nonexistent"), "--build '/nonexistent' does not exist")
        self.refused(brun("lockstep.py", "--steps", "1,x"), "--steps '1,x' must be a comma list")
        self.refused(brun("pareto/pareto.py", "--bench", "/nonexistent"), "--bench '/nonexistent' is not an executable")
        self.refused(brun("pareto/pareto.py", "--phase", "report", "--out", "/dev/null"),
                     "--out '/dev/null' exists and is not a folder")
        cost = os.path.join(bench, "stress_cost.sh")
        self.refused(subprocess.run(["bash", cost, "--sim", SIM, "--versus", "/nonexistent"], capture_output=True,
                                    text=True, timeout=120), "--versus /nonexistent is not an executable")
        for args, said in ((["--reps"], "--reps needs a value"), (["--reps", "0"], "--reps 0: a whole number >= 1"),
                           (["--time", "nan"], "--time / --callgrind nan: a number > 0")):
            self.refused(subprocess.run(["bash", cost, "--sim", SIM] + args, capture_output=True, text=True,
                                        timeout=120), said)


class Interrupt(unittest.TestCase):
    """Ctrl-C in a long command (report.py reading bags, sensitivity.py's
    sweeps): one line saying what is kept and exit status 130, no traceback
    (checks.interruptible)."""

    def test_sigint_ends_with_a_line_and_130(self):
        prog = ("import sys, time; sys.path.insert(0, %r)\n"
                "from analysis import checks\n"
                "def main():\n"
                "    print('working', flush=True)\n"
                "    time.sleep(60)\n"
                "    return 0\n"
                "sys.exit(checks.interruptible(main, 'demo', 'partial.json kept'))\n" % SCRIPTS)
        # SIGINT restored: a child of a background job starts with it ignored
        p = subprocess.Popen([sys.executable, "-c", prog], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        self.addCleanup(p.kill)
        self.assertEqual(p.stdout.readline().strip(), "working")
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
        self.assertEqual(p.returncode, 130, err)
        self.assertIn("demo: interrupted (partial.json kept)", err)
        self.assertNotIn("Traceback", err)

    def test_the_long_commands_use_it(self):
        for script in ("analysis/report.py", "sensitivity.py"):
            with open(os.path.join(SCRIPTS, script)) as f:
                self.assertIn("sys.exit(checks.interruptible(main, ", f.read(), script)


if __name__ == "__main__":
    unittest.main()
