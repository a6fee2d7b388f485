#!/usr/bin/python3
"""Run-time parameters (dynamic_reconfigure, cfg/Rig.cfg): a new
real_time_factor shows in the diagnostics' target; an out-of-range value is
refused (the old value comes back, a WARN names key, value and range); a
velocity rate above one per step is refused naming 1/dt; a new velocity rate
and new command limits take effect.  Each method restores what it changed;
wall-clock timeouts are hang guards only."""
import os
import sys
import unittest

import rospy
import rostest
from dynamic_reconfigure.client import Client
from geometry_msgs.msg import TwistStamped
from rosgraph_msgs.msg import Log
from std_msgs.msg import Float64

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Collector, Rig, median, spacings, stamp, wait_until  # noqa: E402


class ReconfigureTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_reconfigure")
        cls.rig = Rig()
        cls.log = Collector("/rosout", Log)
        cls.client = Client("/granular_drag", timeout=HANG_S)
        cls.rig.wait_sim(1.0)

    def warned(self, *parts):
        return [m for m in self.log.snapshot() if m.name == "/granular_drag" and m.level == Log.WARN
                and all(p in m.msg for p in parts)]

    def target(self, value):
        return wait_until(lambda: (lambda d: float(d["real-time factor target"]) == value and d)(
            self.rig.diagnostics()), HANG_S, "real-time factor target %g in the diagnostics" % value)

    def test_real_time_factor_takes_effect(self):
        try:
            c = self.client.update_configuration({"real_time_factor": 7.0})
            self.assertEqual(c["real_time_factor"], 7.0)
            self.target(7.0)
        finally:
            self.client.update_configuration({"real_time_factor": 20.0})
        self.target(20.0)

    def test_out_of_range_is_refused(self):
        before = self.client.get_configuration(timeout=HANG_S)["real_time_factor"]
        c = self.client.update_configuration({"real_time_factor": -0.5})
        self.assertEqual(c["real_time_factor"], before)  # the old value comes back
        wait_until(lambda: self.warned("~real_time_factor = -0.5", "valid 0 or (0, 1e6]"), HANG_S,
                   "the WARN naming ~real_time_factor, its value and range")
        self.target(before)

    def test_far_out_of_range_is_refused_naming_the_value_sent(self):
        # dynamic_reconfigure clamps to Rig.cfg's bounds before the node sees a value: with
        # bounds at the valid maximum 5e6 became 1e6 and was accepted, 5000 markers a t0 became
        # 1000, -7 became -1 and was refused as -1.  Rig.cfg has no bounds: what was sent is refused
        for key, value, said in (("real_time_factor", 5e6, "~real_time_factor = 5e+06"),
                                 ("marker_rate", 5000.0, "~marker_rate = 5000"),
                                 ("max_drag_velocity", -7.0, "~max_drag_velocity = -7")):
            before = self.client.get_configuration(timeout=HANG_S)[key]
            c = self.client.update_configuration({key: value})
            self.assertEqual(c[key], before, key)
            wait_until(lambda: self.warned(said), HANG_S, "the WARN naming %s" % said)
        self.target(20.0)

    def test_velocity_rate_above_one_per_step_is_refused(self):
        dt = rospy.get_param("/granular_drag/dt")
        before = self.client.get_configuration(timeout=HANG_S)["velocity_rate"]
        c = self.client.update_configuration({"velocity_rate": 2.0 / dt})
        self.assertEqual(c["velocity_rate"], before)
        wait_until(lambda: self.warned("output.velocity_rate", "above one per step", "at most 1/dt"), HANG_S,
                   "the WARN naming the velocity rate's limit 1/dt")

    def test_velocity_rate_takes_effect(self):
        vel = Collector("intruder/velocity", TwistStamped)
        try:
            c = self.client.update_configuration({"velocity_rate": 4.0})
            self.assertEqual(c["velocity_rate"], 4.0)
            t = self.rig.sim_time()
            wait_until(lambda: len([m for m in vel.snapshot() if stamp(m) > t + 1.0]) > 20, HANG_S,
                       "20 velocity messages at the new rate")
            ts = [stamp(m) for m in vel.snapshot() if stamp(m) > t + 1.0]
            self.assertAlmostEqual(median(spacings(ts)), 0.25, delta=0.02)
        finally:
            self.client.update_configuration({"velocity_rate": 2.0})
            vel.close()

    def test_command_limits_take_effect(self):
        pub = rospy.Publisher("drag_force", Float64, queue_size=10)
        wait_until(lambda: pub.get_num_connections() > 0, HANG_S, "the rig's drag_force subscriber")
        try:
            self.client.update_configuration({"max_drag_force": 0.01})
            r0 = int(self.rig.diagnostics()["commands rejected"])
            pub.publish(Float64(0.05))
            wait_until(lambda: int(self.rig.diagnostics()["commands rejected"]) > r0, HANG_S,
                       "0.05 rejected with max_drag_force 0.01")
        finally:
            self.client.update_configuration({"max_drag_force": 0.1})
            pub.publish(Float64(0.001))
            pub.unregister()


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_reconfigure", ReconfigureTest)
