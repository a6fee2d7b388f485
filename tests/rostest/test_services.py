#!/usr/bin/python3
"""pause, step K and resume do what they say (sim time advances by exactly
K dt on a step), reset keeps time monotonic, the watchdog drops the force
after command_timeout of sim time.  Each method sets up what it needs (the
methods pass in any order); wall-clock timeouts are hang guards only."""
import os
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import TwistStamped
from std_msgs.msg import Float64

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Collector, Rig, spacings, stamp, wait_until  # noqa: E402


class ServicesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_services")
        cls.rig = Rig()
        cls.vel = Collector("intruder/velocity", TwistStamped)
        cls.force = rospy.Publisher("drag_force", Float64, queue_size=10)
        wait_until(lambda: cls.force.get_num_connections() > 0, 30, "the rig's drag_force subscriber")
        cls.rig.wait_sim(1.0)
        cls.dt = rospy.get_param("/granular_drag/dt")

    def test_1_pause_step_resume(self):
        ok, p1, _ = self.rig.call("pause")
        self.assertTrue(ok)
        self.assertEqual(p1["paused"], "true")
        t1, n1 = float(p1["sim_time"]), int(p1["step"])
        time.sleep(1.0)  # 20 t0 of sim time if it were running
        ok, p2, _ = self.rig.call("pause")
        self.assertEqual(float(p2["sim_time"]), t1)
        self.assertEqual(int(p2["step"]), n1)
        wait_until(lambda: abs(self.rig.sim_time() - t1) < 1e-9, 5, "/clock at the paused time")
        n_vel = len(self.vel.snapshot())

        for k in (1, 25, 300):
            ok, s, msg = self.rig.call("step", steps=k)
            self.assertTrue(ok, msg)
            t2, n2 = float(s["sim_time"]), int(s["step"])
            self.assertEqual(n2 - n1, k)
            self.assertAlmostEqual(t2 - t1, k * self.dt, delta=1e-9 * max(1.0, t2))
            # /clock shows the new time, and it stays there (still paused)
            wait_until(lambda: abs(self.rig.sim_time() - t2) < 1e-9, 5, "/clock after the step")
            t1, n1 = t2, n2
        time.sleep(0.5)
        self.assertAlmostEqual(self.rig.sim_time(), t1, delta=1e-9)
        # the 326 steps (14.5 t0) published intruder messages at the configured rate
        self.assertGreaterEqual(len(self.vel.snapshot()) - n_vel, 25)

        ok, r, _ = self.rig.call("resume")
        self.assertTrue(ok)
        self.assertEqual(r["paused"], "false")
        self.assertEqual(float(r["sim_time"]), t1)
        self.rig.wait_sim(t1 + 5.0)
        # step is refused while running
        ok, s, msg = self.rig.call("step")
        self.assertFalse(ok)
        self.assertIn("not paused", msg)

    def test_2_reset_keeps_time_monotonic(self):
        self.assertTrue(self.rig.call("resume")[0])
        self.rig.wait_sim_advance(2.0)
        d0 = self.rig.diagnostics()
        t_before = self.rig.sim_time()
        ok, r, msg = self.rig.call("reset", seed=7)
        self.assertTrue(ok, msg)
        self.assertEqual(int(r["seed"]), 7)
        # (t_before is /clock's, a ROS time rounded to the nanosecond: a reset served at once, at the
        # time of the last tick, can read up to 0.5 ns below it)
        self.assertGreaterEqual(float(r["sim_time"]), t_before - 1e-9)
        d1 = self.rig.diagnostics_at(float(r["sim_time"]) + 10.0)  # published after the reset
        self.assertEqual(int(d1["resets"]), int(d0["resets"]) + 1)
        for name, ts in (("/clock", [m.clock.to_sec() for m in self.rig.clock.snapshot()]),
                         ("intruder/velocity", [stamp(m) for m in self.vel.snapshot()])):
            self.assertGreater(len(ts), 10)
            self.assertGreaterEqual(min(spacings(ts)), 0.0, "%s went back in time" % name)

    def test_3_watchdog(self):
        # command_timeout is 100 t0 of sim time (services.test).  The watchdog
        # reads sim time only, so every check here is in sim time; the wall
        # timeouts are hang guards.
        self.assertTrue(self.rig.call("resume")[0])

        def tripped(d):
            return d["watchdog tripped"] == "True"
        # with no command for 100 t0 (the scene's, or whatever came last) it trips
        d = wait_until(lambda: (lambda d: tripped(d) and d)(self.rig.diagnostics()), HANG_S, "the watchdog to trip")
        self.assertEqual(float(d["command"]), 0.0)
        self.assertEqual(d["_level"], 1)  # WARN
        # a command re-arms it; it is applied at a sim time >= the /clock read before sending it
        t_sent = self.rig.sim_time()
        self.force.publish(Float64(0.002))
        d = wait_until(lambda: (lambda d: not tripped(d) and d)(self.rig.diagnostics()), HANG_S,
                       "a command to re-arm the watchdog")
        self.assertEqual(float(d["command"]), 0.002)
        # it trips again 100 t0 of sim time after the command, not before
        seen = []

        def trips_again():
            d = self.rig.diagnostics()
            seen.append(d)
            return tripped(d) and d
        d = wait_until(trips_again, HANG_S, "the watchdog to trip again")
        self.assertGreaterEqual(float(d["sim time [t0]"]), t_sent + 100.0 - 0.1)  # diagnostics print 6 digits
        self.assertEqual(float(d["command"]), 0.0)
        early = [float(x["sim time [t0]"]) for x in seen if tripped(x) and float(x["sim time [t0]"]) < t_sent + 99.9]
        self.assertEqual(early, [], "tripped before command_timeout of sim time")
        self.assertGreater(len(seen), 1)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_services", ServicesTest)
