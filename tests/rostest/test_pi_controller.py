#!/usr/bin/python3
"""examples/pi_speed.py in lockstep on the paper's scene for 1000 t0: every
Step call's command applied exactly once (the controller's count against the
rig's "advance commands applied"), and the mean speed after a 200 t0
transient within 5 % of the 0.03 d/t0 target.  No wall-clock assertion (the
wall time is printed, not checked)."""
import os
import sys
import unittest

import rospy
import rostest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from examples_run import run_example  # noqa: E402


class PIControllerTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_pi_controller")

    def test_pi_holds_the_speed_in_lockstep(self):
        s = run_example("pi_speed.py", "--target", "0.03", "--duration", "1000", "--transient", "200", "--seed", "1")
        print("PI: mean speed %.5f d/t0 (error %+.2f %%), %d periods, %.1f wall s (%.0f periods/s)" % (
            s["mean_speed"], 100 * s["relative_error"], s["periods"], s["wall_s"], s["periods_per_wall_s"]))
        self.assertGreaterEqual(s["sim_time"], 1000.0)
        self.assertEqual(s["commands_sent"], s["periods"])
        self.assertEqual(s["commands_applied"], s["commands_sent"], "commands lost or applied twice")
        self.assertLess(abs(s["relative_error"]), 0.05)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_pi_controller", PIControllerTest)
