#!/usr/bin/python3
"""The engine's health guard seen through ROS: when the engine stops itself
(here: an overlap above a tight health.max_overlap under a hard push), the
node pauses, reports ERROR on /diagnostics naming what happened, publishes
nothing non-finite, keeps serving its services, and a reset clears it.  Each
method brings the rig into the state it starts from (the methods pass in any
order); wall-clock timeouts are hang guards only."""
import math
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import TwistStamped
from std_msgs.msg import Float64

from rig import HANG_S, Collector, Rig, wait_until  # noqa


class HealthTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_health")
        cls.rig = Rig()
        cls.vel = Collector("intruder/velocity", TwistStamped)
        cls.force = rospy.Publisher("drag_force", Float64, queue_size=10, latch=True)

    def level_is(self, level):
        def check():
            d = self.rig.diagnostics()
            return d if d["_level"] == level else None
        return check

    def stopped_by_the_guard(self):
        """The rig stopped by its guard: already, or after a hard push (0.1 kn d, the scene's
        and the largest ~max_drag_force accepts, against health.max_overlap 0.005) on a running rig."""
        d = self.rig.diagnostics()
        if d["_level"] == 2:
            return d
        self.force.publish(Float64(0.1))
        if d["paused"].lower() == "true":
            self.assertTrue(self.rig.call("resume")[0])
        return wait_until(self.level_is(2), HANG_S, "ERROR on /diagnostics")

    def test_1_guard_pauses_reports_and_keeps_serving(self):
        d = self.stopped_by_the_guard()
        self.assertIn("health: overlap", d["_message"])
        self.assertIn("health.max_overlap", d["_message"])
        # stopped: sim time does not move while the services still answer
        ok, info, _ = self.rig.call("pause")  # also publishes /clock once
        self.assertTrue(ok)
        wait_until(lambda: self.rig.sim_time() > 0, 10, "/clock")
        t1 = self.rig.sim_time()
        self.assertAlmostEqual(t1, float(info["sim_time"]), places=6)
        time.sleep(2.0)
        self.assertEqual(self.rig.sim_time(), t1)
        ok, _, msg = self.rig.call("step", steps=10)  # refused, saying why
        self.assertFalse(ok)
        self.assertIn("health guard stopped the rig", msg)
        self.assertEqual(self.rig.sim_time(), t1)
        self.assertEqual(self.rig.diagnostics()["_level"], 2)
        for m in self.vel.snapshot():
            self.assertTrue(math.isfinite(m.twist.linear.x) and math.isfinite(m.twist.linear.y))

    def test_2_reset_clears_the_stop(self):
        self.stopped_by_the_guard()
        self.force.publish(Float64(0.001))  # a gentle command, applied between steps
        ok, info, _ = self.rig.call("reset")
        self.assertTrue(ok)
        ok, _, _ = self.rig.call("resume")
        self.assertTrue(ok)
        d = wait_until(self.level_is(0), HANG_S, "OK on /diagnostics after reset")
        self.assertNotIn("health", d["_message"])
        t = self.rig.sim_time()
        self.rig.wait_sim(t + 5.0)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_health", HealthTest)
