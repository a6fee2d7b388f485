#!/usr/bin/python3
"""The example controllers on the small bed, each run as its own process:
force_ramp.py finds a yield force (every force below it creeps slower than
the threshold, the yield force flows faster), velocity_drag.py holds v_x
exactly and logs a positive drag from the load cell to CSV, and
live_plot.py --save writes a PNG of speed and force while the rig is driven.
Each method pauses the rig itself (any order); no wall-clock assertion."""
import contextlib
import csv
import io
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from examples_run import EXAMPLES, run_example  # noqa: E402
from rig import HANG_S  # noqa: E402


class ControllersTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_controllers")
        cls.tmp = tempfile.mkdtemp(prefix="gd_controllers_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def test_force_ramp_finds_the_yield_force(self):
        s = run_example("force_ramp.py", "--seed", "3", "--f-step", "0.002", "--hold", "20", "--v-yield", "0.002")
        fy, table = s["yield_force"], s["table"]
        self.assertIsNotNone(fy)
        self.assertGreater(fy, 0.0)
        self.assertEqual(table[-1][0], fy)
        self.assertGreater(table[-1][1], 0.002)
        for F, v in table[:-1]:
            self.assertLessEqual(v, 0.002, "F = %g flowed below the reported yield force" % F)

    def test_the_readmes_pi_controller_runs(self):
        # the README's ten-line PI controller, as a user pastes it (its 2000 periods cut to 150): it clamped
        # F at 0.5, above every ~max_drag_force the rig accepts, and stopped with RigError once I grew
        readme = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "README.md")
        with open(readme) as f:
            text = f.read()
        start = text.index("```python\nimport rospy\nfrom granular_drag.rig_client import RigClient, force")
        code = text[start + len("```python\n"):text.index("```", start + 3)]
        clamp = float(re.search(r"F = min\(([0-9.]+),", code).group(1))
        self.assertLessEqual(clamp, rospy.get_param("/granular_drag/max_drag_force", 0.1))
        self.assertIn("range(2000)", code)
        code = code.replace("range(2000)", "range(150)") + "\nprint('final speed', (s.x - prev.x) / (s.sim_time - prev.sim_time))\n"
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=HANG_S)
        self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        self.assertIn("final speed", p.stdout)

    def test_velocity_drag_logs_the_load_cell(self):
        path = os.path.join(self.tmp, "drag.csv")
        s = run_example("velocity_drag.py", "--v", "0.1", "--duration", "50", "--csv", path)
        with open(path) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), s["rows"])
        self.assertGreaterEqual(len(rows), 90)  # 50 t0 at one row per ~0.5 t0
        for r in rows:
            self.assertAlmostEqual(float(r["vx"]), 0.1, places=12)
        self.assertGreater(s["mean_drag"], 0.0)  # the grains resist: -F_x > 0

    def test_bad_options_are_refused_before_the_run(self):
        # checked before the rig is touched: an output that cannot be written
        # would otherwise be found after the whole run, and the run lost
        missing = os.path.join(self.tmp, "no_such_dir", "x.csv")
        for name, args, must in (
                ("pi_speed.py", ["--duration", "0"], "--duration = 0.0 is out of range: valid > 0"),
                ("pi_speed.py", ["--transient", "2000"], "--transient = 2000 must lie in [0, --duration - --period"),
                # no period left for the mean: an IndexError, or a NaN mean force, after the run
                ("pi_speed.py", ["--duration", "1e-12"], "--duration = 1e-12 is shorter than one --period"),
                ("pi_speed.py", ["--duration", "1", "--transient", "0.99"], "--transient = 0.99 must lie in"),
                # a seed the rig's reset cannot take: a SerializationError after the rig was paused
                ("pi_speed.py", ["--seed", "-1"], "--seed = -1 is out of range: valid [0, 2^64 - 1]"),
                ("force_ramp.py", ["--seed", str(2 ** 64)], "--seed = %d is out of range" % 2 ** 64),
                # a format matplotlib does not write: a ValueError once the data had been taken
                ("live_plot.py", ["--save", os.path.join(self.tmp, "plot.txt")], "is no image format matplotlib"),
                ("pi_speed.py", ["--csv", missing], "--csv '%s' cannot be written: its folder" % missing),
                ("force_ramp.py", ["--f-step", "0"], "--f-step = 0.0 is out of range"),
                ("force_ramp.py", ["--f-start", "0.05", "--f-max", "0.01"], "--f-max = 0.01 is below --f-start"),
                ("force_ramp.py", ["--f-start", "nan"], "--f-start = nan is out of range: valid >= 0, finite"),
                ("pi_speed.py", ["--kp", "nan"], "--kp = nan is out of range: valid >= 0, finite"),
                ("pi_speed.py", ["--target", "inf"], "--target = inf is out of range: valid > 0, finite"),
                ("velocity_drag.py", ["--v", "inf"], "--v = inf is out of range: valid a finite number"),
                ("velocity_drag.py", ["--csv", "/dev/null"], "--csv '/dev/null' is not a regular file"),
                ("live_plot.py", ["--save", missing], "--save '%s' cannot be written" % missing)):
            p = subprocess.run([sys.executable, os.path.join(EXAMPLES, name)] + args, capture_output=True,
                               text=True, timeout=HANG_S)
            self.assertEqual(p.returncode, 2, "%s %s: %s" % (name, args, p.stderr))
            self.assertIn(must, p.stderr, name)
            self.assertNotIn("Traceback", p.stderr, name)
        # a live window with no display: said before the rig is touched (plt.show() returned at once)
        env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
        p = subprocess.run([sys.executable, os.path.join(EXAMPLES, "live_plot.py")], capture_output=True,
                           text=True, timeout=HANG_S, env=dict(env, MPLBACKEND="Agg"))
        self.assertEqual(p.returncode, 2, p.stderr)
        self.assertIn("no window can be shown (matplotlib backend 'agg'", p.stderr.lower())

    def test_no_master_is_said_and_ctrl_c_ends_the_wait(self):
        # rospy alone waited silently and took ~5 s to a ROSInitException traceback
        from granular_drag.processes import free_port
        uri = "http://localhost:%d" % free_port()
        p = subprocess.Popen([sys.executable, os.path.join(EXAMPLES, "pi_speed.py")], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=dict(os.environ, ROS_MASTER_URI=uri),
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        self.addCleanup(p.kill)
        line = p.stderr.readline()
        self.assertEqual(line, "pi_speed: waiting for the ROS master at %s (start the rig: roslaunch "
                         "granular_drag drag.launch ...; Ctrl-C gives up)\n" % uri)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=HANG_S)
        self.assertEqual(p.returncode, 130, err)
        self.assertEqual(err, "pi_speed: interrupted\n")

    def test_no_rig_in_a_namespace_is_one_line(self):
        # RigClient names what it waited for; an example turns that into one line, status 1
        from granular_drag import controllers
        from granular_drag.rig_client import RigClient, RigError
        with self.assertRaises(RigError) as c:
            RigClient("/nowhere", timeout=1.0)
        self.assertIn("no rig in namespace '/nowhere/': its service /nowhere/step did not appear within 1 s",
                      str(c.exception))

        def main():
            RigClient("/nowhere", timeout=0.5)

        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            self.assertEqual(controllers.run_example(main, "example"), 1)
        self.assertTrue(err.getvalue().startswith("example: no rig in namespace '/nowhere/'"), err.getvalue())

    def test_live_plot_saves_a_png(self):
        png = os.path.join(self.tmp, "live.png")
        plot = subprocess.Popen([sys.executable, os.path.join(EXAMPLES, "live_plot.py"), "--save", png,
                                 "--duration", "20", "--timeout", str(HANG_S)],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                env=dict(os.environ, MPLBACKEND="Agg"))
        try:
            # drive the rig meanwhile (the plot subscribes first: its samples start when it is connected)
            time.sleep(3.0)
            run_example("velocity_drag.py", "--v", "0.05", "--duration", "60", "--csv",
                        os.path.join(self.tmp, "plot_drag.csv"))
            out, _ = plot.communicate(timeout=HANG_S)
        finally:
            if plot.poll() is None:
                plot.kill()
        self.assertEqual(plot.returncode, 0, out)
        from PIL import Image
        im = Image.open(png)
        self.assertEqual(im.size, (800, 500))
        self.assertGreater(len(set(im.convert("RGB").getdata())), 10)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_controllers", ControllersTest)
