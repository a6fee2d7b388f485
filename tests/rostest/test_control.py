#!/usr/bin/python3
"""Below the yield force the intruder stays put, above it moves; velocity
control holds the speed and the load cell reads a positive drag; bad
commands are rejected and the rig keeps publishing.  Each method sends the
command it needs (the methods pass in any order); all waits are in sim time,
with wall-clock timeouts as hang guards only."""
import math
import os
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import TwistStamped, WrenchStamped
from std_msgs.msg import Float64

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Collector, Rig, stamp, wait_until  # noqa: E402


def window(msgs, t0, t1):
    return [m for m in msgs if t0 <= stamp(m) <= t1]


class ControlTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_control")
        cls.rig = Rig()
        cls.vel = Collector("intruder/velocity", TwistStamped)
        cls.wrench = Collector("intruder/wrench", WrenchStamped)
        cls.force = rospy.Publisher("drag_force", Float64, queue_size=10, latch=True)
        cls.speed = rospy.Publisher("drag_velocity", Float64, queue_size=10, latch=True)
        wait_until(lambda: cls.force.get_num_connections() > 0 and cls.speed.get_num_connections() > 0,
                   30, "the rig's subscribers")
        cls.rig.wait_sim(1.0)

    def wait_mode(self, mode, command):
        def ok():
            d = self.rig.diagnostics()
            return d["mode"] == mode and abs(float(d["command"]) - command) < 1e-12 and d
        return wait_until(ok, HANG_S, "mode %s, command %g" % (mode, command))

    def test_1_below_yield_stays(self):
        # 0.001, the scene's drag_force (small_scene.yaml): below the yield force, on a fresh
        # packing (another method may have sheared the bed, which then creeps for a long time)
        ok, _, msg = self.rig.call("reset")
        self.assertTrue(ok, msg)
        self.force.publish(Float64(0.001))
        d = self.wait_mode("force", 0.001)
        t0 = float(d["sim time [t0]"])
        self.rig.wait_sim(t0 + 200.0)
        w = window(self.vel.snapshot(), t0 + 50.0, t0 + 200.0)
        self.assertGreater(len(w), 200)
        mean_v = sum(m.twist.linear.x for m in w) / len(w)
        print("below yield: mean vx %.3g over %d samples" % (mean_v, len(w)))
        self.assertLess(abs(mean_v), 2e-3)

    def test_2_above_yield_moves(self):
        self.force.publish(Float64(0.05))
        d = self.wait_mode("force", 0.05)
        t0 = float(d["sim time [t0]"])
        self.rig.wait_sim(t0 + 200.0)
        w = window(self.vel.snapshot(), t0 + 100.0, t0 + 200.0)
        self.assertGreater(len(w), 150)
        mean_v = sum(m.twist.linear.x for m in w) / len(w)
        print("above yield: mean vx %.3g" % mean_v)
        self.assertGreater(mean_v, 0.01)

    def test_3_velocity_control_and_drag(self):
        v = 0.1
        self.speed.publish(Float64(v))
        d = self.wait_mode("velocity", v)
        t0 = float(d["sim time [t0]"])
        self.rig.wait_sim(t0 + 100.0)
        w = window(self.vel.snapshot(), t0 + 1.0, t0 + 100.0)
        self.assertGreater(len(w), 150)
        for m in w:
            self.assertAlmostEqual(m.twist.linear.x, v, delta=1e-9)
        fw = window(self.wrench.snapshot(), t0 + 20.0, t0 + 100.0)
        # the wrench is the force of the grains on the intruder: it points against +x
        drag = -sum(m.wrench.force.x for m in fw) / len(fw)
        print("velocity control %.3g: mean drag %.4g kn d" % (v, drag))
        self.assertGreater(drag, 0.0)

    def test_4_bad_commands_rejected(self):
        # a known valid command first (velocity mode, so the kept command shows in v_x)
        self.speed.publish(Float64(0.03))
        self.wait_mode("velocity", 0.03)
        d0 = self.rig.diagnostics()
        rejected0 = int(d0["commands rejected"])
        mode0, cmd0 = d0["mode"], float(d0["command"])
        bad = [("force", math.nan), ("force", math.inf), ("force", -math.inf), ("force", -1e3),
               ("force", 11.0), ("velocity", math.nan), ("velocity", 100.0)]
        for kind, value in bad:
            (self.force if kind == "force" else self.speed).publish(Float64(value))
            time.sleep(0.15)
        d1 = wait_until(lambda: (lambda d: int(d["commands rejected"]) >= rejected0 + len(bad) and d)(
            self.rig.diagnostics()), HANG_S, "the rejections counted")
        self.assertEqual(int(d1["commands rejected"]), rejected0 + len(bad))
        self.assertEqual(d1["mode"], mode0)
        self.assertEqual(float(d1["command"]), cmd0)
        # still running and publishing, last valid command kept
        n = len(self.vel.snapshot())
        t = self.rig.sim_time()
        self.rig.wait_sim(t + 20.0)
        self.assertGreater(len(self.vel.snapshot()), n + 20)
        self.assertAlmostEqual(self.vel.last().twist.linear.x, cmd0, delta=1e-9)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_control", ControlTest)
