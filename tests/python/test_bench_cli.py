"""The benchmark commands (bench/) check their options before any work and
end on Ctrl-C with one line, exit status 130 and their children stopped:
granular_drag_bench's own options, stress_cost.sh's failed runs and its
SIGINT, pareto.py's numbers and cache, compare's options and temporary
folder, node_overhead.py's and stress_sampling.py's ranges, and
bench/children.py, which forwards a Ctrl-C to a child script's whole group
(user_costs.py -> node_overhead.py -> roslaunch).  Run as a user runs them:
as processes, with tiny runs.  Waits are hang guards; no duration is
asserted beyond them."""
import glob
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import _paths

BENCH_DIR = os.path.join(_paths.ROOT, "bench")
LIB = os.path.join(_paths.ROOT, "build", "devel", "lib", "granular_drag")
SIM = os.environ.get("GD_SIM", os.path.join(LIB, "granular_drag_sim"))
BENCH = os.environ.get("GD_BENCH", os.path.join(LIB, "granular_drag_bench"))

_spec = importlib.util.spec_from_file_location(
    "granular_drag_processes", os.path.join(_paths.ROOT, "python", "granular_drag", "processes.py"))
processes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(processes)


def py(script, *args, **kw):
    return subprocess.run([sys.executable, os.path.join(BENCH_DIR, script)] + list(args), capture_output=True,
                          text=True, timeout=kw.pop("timeout", 120), env=dict(os.environ, MPLBACKEND="Agg"), **kw)


def bench(*args):
    return subprocess.run([BENCH] + list(args), capture_output=True, text=True, timeout=60)


def comm(pid):
    try:
        with open("/proc/%d/comm" % pid) as f:
            return f.read().strip()
    except OSError:
        return None


alive = processes.alive


class Interrupted:
    """Starts cmd (SIGINT restored: a background job's child starts with it
    ignored), waits until ``count`` processes named ``name`` run below it,
    sends SIGINT to its pid alone (not its group: the command must pass it
    on), and collects the result and what was running below it."""

    def __init__(self, test, cmd, name, count=1, wait=300.0):  # a hang guard: a loaded machine starts slowly
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  start_new_session=True, cwd=_paths.ROOT,
                                  preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        test.addCleanup(self.cleanup)
        deadline = time.monotonic() + wait
        self.below = []
        while time.monotonic() < deadline and self.p.poll() is None:
            self.below = processes.descendants(self.p.pid)
            if sum(comm(c) == name for c in self.below) >= count:
                break
            time.sleep(0.02)
        if self.p.poll() is not None:  # (its output read only then: communicate() waits for the end)
            test.fail("ended before it was interrupted: %s" % (self.p.communicate(),))
        test.assertGreaterEqual(sum(comm(c) == name for c in self.below), count, "no %s below it" % name)
        self.p.send_signal(signal.SIGINT)
        self.out, self.err = self.p.communicate(timeout=60)
        time.sleep(0.2)
        self.left = [c for c in self.below if alive(c)]

    def cleanup(self):
        for c in processes.descendants(self.p.pid) + getattr(self, "below", []):
            try:
                os.kill(c, signal.SIGKILL)
            except OSError:
                pass
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()


class BenchCli(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="gd_bench_cli_")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def refused(self, r, *parts, rc=2):
        self.assertEqual(r.returncode, rc, r.stderr)
        self.assertNotIn("Traceback", r.stderr)
        for p in parts:
            self.assertIn(p, r.stderr)

    def need(self, exe):
        if not os.access(exe, os.X_OK):
            self.skipTest("%s is not built" % exe)

    # ------------------------------------------------------------ granular_drag_bench
    def test_bench_engine_options(self):
        self.need(BENCH)
        self.refused(bench("--n", "200", "--time", "20", "--transient", "50"),
                     "--transient = 50 is out of range: valid [0, --time = 20)")
        self.refused(bench("--n", "200", "--time", "20", "--transient", "20"), "--transient = 20 is out of range")
        self.refused(bench("--n", "100", "--transient", "3"), "--transient needs --time")
        # the step count in double: not -2^63 (lround overflow) or 0 steps and a -nan row
        self.refused(bench("--n", "100", "--dt-fraction", "1e-300", "--time", "1"),
                     "--time = 1 at dt = ", "valid 1 to 1e+09 steps")
        self.refused(bench("--n", "100", "--time", "1e-9"), "is 0 steps: valid 1 to 1e+09 steps")
        # --restitution at a tiny dt: refused at once, not a hang (timeout 60 s above)
        self.refused(bench("--dt-fraction", "1e-300", "--restitution"),
                     "--dt-fraction = 1e-300 gives dt", "above the 1e+09 allowed")
        self.refused(bench("--n", ""), "--n = '' is not valid: a comma list")
        self.refused(bench("--n", "100", "--stress"), "--stress accumulates the recorded contacts: give --record-every")
        self.refused(bench("--n", "100", "--surface"), "--surface accumulates")
        # --restitution acts after every option: the dt_fraction given after it is the one used
        r = bench("--restitution", "--dt-fraction", "0.02")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("restitution dt_fraction=0.02 ", r.stdout)
        self.assertIn("--record-every (refused without it)", bench("--help").stdout)
        # a run still runs: one data row with a finite V
        r = bench("--n", "100", "--time", "5", "--transient", "1")
        self.assertEqual(r.returncode, 0, r.stderr)
        row = [l.split() for l in r.stdout.splitlines() if l.strip() and not l.lstrip().startswith(("#", "N "))]
        self.assertEqual(len(row), 1, r.stdout)
        self.assertGreater(int(row[0][2]), 0)
        self.assertNotIn("nan", row[0][10])

    # ------------------------------------------------------------ stress_cost.sh
    def cost(self, *args):
        return subprocess.run(["bash", os.path.join(BENCH_DIR, "stress_cost.sh"), "--sim", SIM] + list(args),
                              capture_output=True, text=True, timeout=120)

    def test_stress_cost_fails_on_a_failed_run(self):
        self.need(SIM)
        r = self.cost("--time", "1e30", "--reps", "2")
        self.refused(r, "stress_cost: the on-run failed (exit status 2)", "run.time = 1e+30 is out of range", rc=1)
        self.assertNotIn("median", r.stdout)
        bad = os.path.join(self.tmp, "bad.sh")
        with open(bad, "w") as f:
            f.write("#!/bin/sh\necho versus refuses >&2\nexit 3\n")
        os.chmod(bad, 0o755)
        r = self.cost("--time", "1", "--reps", "1", "--versus", bad)
        self.refused(r, "the on-run failed (exit status 3)", "versus refuses", rc=1)
        self.assertNotIn("median", r.stdout)
        if shutil.which("valgrind"):
            r = self.cost("--time", "1", "--reps", "1", "--callgrind", "1e30")
            self.refused(r, "callgrind of the on-run failed (exit status 2); valgrind's log:",
                         "run.time = 1e+30 is out of range", rc=1)

    def test_stress_cost_sigint_stops_its_run(self):
        self.need(SIM)
        before = set(glob.glob(os.path.join(tempfile.gettempdir(), "tmp.*")))
        i = Interrupted(self, ["bash", os.path.join(BENCH_DIR, "stress_cost.sh"), "--sim", SIM, "--time", "1e6",
                               "--reps", "1", "--no-pin"], "granular_drag_s")
        self.assertEqual(i.p.returncode, 130, i.err)
        self.assertIn("stress_cost: interrupted", i.err)
        self.assertEqual(i.left, [], "the sim was left running")
        made = set(glob.glob(os.path.join(tempfile.gettempdir(), "tmp.*"))) - before
        self.assertEqual([m for m in made if os.path.exists(os.path.join(m, "err"))], [], "temp folder left")

    # ------------------------------------------------------------ pareto.py
    def test_pareto_checks_before_any_run(self):
        self.need(BENCH)
        out = os.path.join(self.tmp, "p")
        base = ["--bench", BENCH, "--out", out]
        self.refused(py("pareto/pareto.py", "--timing-time", "abc", *base), "--timing-time = abc is out of range")
        self.refused(py("pareto/pareto.py", "--seeds", "1", *base), "--seeds = 1 is out of range: valid >= 2")
        self.refused(py("pareto/pareto.py", "--force", "5", *base), "--force = 5 is out of range: valid [-0.1, 0.1]")
        self.refused(py("pareto/pareto.py", "--n", "x", *base), "--n = x is out of range")
        self.refused(py("pareto/pareto.py", "--time", "10", "--transient", "10", *base),
                     "--transient = 10 is out of range: valid [0, --time = 10)")
        self.refused(py("pareto/pareto.py", "--phase", "timing", *base), "reads the accuracy phase from",
                     "which does not exist")
        self.refused(py("pareto/pareto.py", "--phase", "report", "--out", out), "--out '%s' does not exist" % out)
        self.assertFalse(os.path.exists(out), "--phase report made its --out")

    def test_pareto_cache_must_match(self):
        self.need(BENCH)
        out = os.path.join(self.tmp, "p")
        sweep = ["--bench", BENCH, "--out", out, "--n", "100", "--seeds", "2", "--time", "20", "--transient", "5",
                 "--dt-only", "--jobs", "1"]
        r = py("pareto/pareto.py", *sweep, "--phase", "accuracy", timeout=300)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "perf_pareto.json")) as f:
            self.assertEqual(json.load(f)["accuracy"]["n"], "100")
        base = ["--bench", BENCH, "--out", out]
        self.refused(py("pareto/pareto.py", *base, "--phase", "timing", "--n", "300", "--dt-only"),
                     "--n = 300 does not match the cache", "its accuracy runs have n 100")
        self.refused(py("pareto/pareto.py", *base, "--phase", "report"), "has no runs for 't_c/50, skin 0.1'",
                     "add --dt-only")
        r = py("pareto/pareto.py", *base, "--phase", "report", "--dt-only")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("N = 100, phi = 0.80", r.stdout)
        # a cache of one seed (an earlier version wrote one): refused by name, not a StatisticsError
        with open(os.path.join(out, "perf_pareto.json")) as f:
            data = json.load(f)
        for runs in data["accuracy"]["runs"].values():
            runs.pop("2")
        with open(os.path.join(out, "perf_pareto.json"), "w") as f:
            json.dump(data, f)
        self.refused(py("pareto/pareto.py", *base, "--phase", "report", "--dt-only"), "has 1 seed(s)")

    def test_pareto_shows_a_failed_run(self):
        self.need(BENCH)
        fake = os.path.join(self.tmp, "bench.sh")
        with open(fake, "w") as f:  # accepts the settings (--restitution), fails every run
            f.write('#!/bin/sh\nfor x in "$@"; do [ "$x" = --restitution ] && exec "%s" "$@"; done\n'
                    'echo "bench: this run fails" >&2\nexit 2\n' % BENCH)
        os.chmod(fake, 0o755)
        r = py("pareto/pareto.py", "--bench", fake, "--out", os.path.join(self.tmp, "p"), "--n", "100", "--seeds",
               "2", "--time", "20", "--transient", "5", "--dt-only")
        self.refused(r, "pareto: granular_drag_bench failed (exit status 2)", "bench: this run fails", rc=1)

    def test_pareto_sigint_stops_the_runs_in_flight(self):
        self.need(BENCH)
        i = Interrupted(self, [sys.executable, os.path.join(BENCH_DIR, "pareto", "pareto.py"), "--bench", BENCH,
                               "--out", self.tmp, "--n", "2000", "--seeds", "2", "--time", "2000", "--jobs", "2",
                               "--dt-only"], "granular_drag_b", count=2)
        self.assertEqual(i.p.returncode, 130, i.err)
        self.assertIn("pareto: interrupted", i.err)
        self.assertNotIn("Traceback", i.err)
        self.assertEqual(i.left, [], "runs left in flight")

    # ------------------------------------------------------------ compare
    def test_compare_checks(self):
        def refused(args, said):
            self.refused(py("compare", *args), said)
        refused(["--dt-fraction", "0"], "--dt-fraction = 0.0 is out of range: valid (0, 0.1]")
        refused(["--reps", "0"], "--reps = 0 is out of range")
        refused(["--sizes", "abc"], "--sizes = 'abc' is out of range")
        refused(["--sizes", "0"], "--sizes = '0' is out of range")
        refused(["--steps-at", "foo"], "--steps-at 'foo' must be N=S")
        refused(["--steps", "0"], "--steps = 0 is out of range")
        refused(["--steps", "-3"], "--steps = -3 is out of range")
        afile = os.path.join(self.tmp, "f")
        open(afile, "w").close()
        refused(["--keep", afile], "--keep '%s' exists and is not a folder" % afile)

    def test_compare_sigint_removes_its_folder(self):
        self.need(SIM)
        if not os.access("/usr/bin/lmp", os.X_OK) and not shutil.which("lmp"):
            self.skipTest("no LAMMPS (lmp)")
        before = set(glob.glob(os.path.join(tempfile.gettempdir(), "gd_compare_*")))
        i = Interrupted(self, [sys.executable, os.path.join(BENCH_DIR, "compare"), "--sizes", "20000", "--reps",
                               "1", "--no-user"], "granular_drag_s")
        self.assertEqual(i.p.returncode, 130, i.err)
        self.assertIn("compare: interrupted", i.err)
        self.assertNotIn("Traceback", i.err)
        self.assertEqual(i.left, [])
        self.assertEqual(set(glob.glob(os.path.join(tempfile.gettempdir(), "gd_compare_*"))) - before, set())

    # ------------------------------------------------------------ node_overhead.py, stress_sampling.py
    def test_node_overhead_ranges(self):
        self.refused(py("node_overhead.py", "--reps", "1", "--seconds", "2", "--time", "5"),
                     "--time = 5.0 is out of range: valid >= 100")
        self.refused(py("node_overhead.py", "--seconds", "1e30"), "--seconds = 1e+30 is out of range: valid (0, 86400]")

    def test_lockstep_ranges(self):
        self.refused(py("lockstep.py", "--interrupts", "-1"), "--interrupts = -1 is out of range: valid >= 0")
        self.refused(py("lockstep.py", "--periods", "0"), "--periods = 0 is out of range: valid >= 1")

    def test_stress_sampling_window(self):
        self.need(SIM)
        self.refused(py("stress_sampling.py", "--window", "0.1", "--dense", "1", "--time", "30", "--transient", "5"),
                     "--window = 0.1 x --dense = 1 is 0 snapshot(s) a window: valid at least 2")
        self.refused(py("stress_sampling.py", "--window", "1.4", "--dense", "1", "--time", "30", "--transient", "5"),
                     "is 1 snapshot(s) a window")
        self.refused(py("stress_sampling.py", "--window", "50", "--time", "100", "--transient", "60"),
                     "leaves less than one --window = 50")

    def test_user_costs_relative_build(self):
        # checked and run from the caller's folder, not bench/'s parent
        rel = os.path.relpath(os.path.join(_paths.ROOT, "build"), self.tmp)
        self.need(os.path.join(_paths.ROOT, "build", "devel", "lib", "granular_drag", "granular_drag_bench"))
        r = py("user_costs.py", "--build", rel, "--skip", "stress,node,threads,sleep", cwd=self.tmp)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.refused(py("user_costs.py", "--build", "build", "--skip", "stress,node,threads,sleep", cwd=self.tmp),
                     "--build 'build' does not exist")

    # ------------------------------------------------------------ bench/children.py
    def test_children_forward_sigint_to_the_group(self):
        # the parent (as user_costs.py) runs a child script (as node_overhead.py) through children.run; the
        # child started a grandchild (as roslaunch) that it stops in its `finally`. SIGINT to the parent's
        # pid alone: the child's clean-up runs, nothing is left, the parent ends with 130
        mark = os.path.join(self.tmp, "mark")
        child = ("import subprocess, sys, time\n"
                 "g = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])\n"
                 "open(sys.argv[1] + '.pid', 'w').write(str(g.pid))\n"
                 "try:\n"
                 "    time.sleep(600)\n"
                 "finally:\n"
                 "    g.terminate(); g.wait(); open(sys.argv[1], 'w').write('cleaned')\n")
        parent = ("import sys; sys.path.insert(0, %r); sys.path.insert(0, %r)\n"
                  "import children\n"
                  "from analysis import checks\n"
                  "def main():\n"
                  "    children.run([sys.executable, '-c', sys.argv[1], sys.argv[2]], grace=30)\n"
                  "    return 0\n"
                  "sys.exit(checks.interruptible(main, 'parent', 'nothing'))\n" % (BENCH_DIR, _paths.SCRIPTS))
        p = subprocess.Popen([sys.executable, "-c", parent, child, mark], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        self.addCleanup(lambda: p.poll() is None and p.kill())
        deadline = time.monotonic() + 30
        while not os.path.exists(mark + ".pid") and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(0.2)
        with open(mark + ".pid") as f:
            g = int(f.read())
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        self.assertEqual(p.returncode, 130, err)
        self.assertIn("parent: interrupted (nothing)", err)
        with open(mark) as f:
            self.assertEqual(f.read(), "cleaned", "the child's finally did not run")
        self.assertFalse(alive(g), "the grandchild was left running")

    def test_the_bench_commands_use_interruptible(self):
        for script in ("compare", "node_overhead.py", "user_costs.py", "pareto/pareto.py", "lockstep.py",
                       "stress_sampling.py"):
            with open(os.path.join(BENCH_DIR, script)) as f:
                text = f.read()
            self.assertIn("sys.exit(checks.interruptible(", text, script)
        with open(os.path.join(BENCH_DIR, "lockstep.py")) as f:
            self.assertIn("disable_signals=True", f.read())  # rospy's handler had turned Ctrl-C into rc 1


if __name__ == "__main__":
    unittest.main()
