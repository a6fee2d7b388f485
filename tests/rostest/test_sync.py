#!/usr/bin/python3
"""Sync mode (~sync_mode, sync.test: period 0.4 t0, timeout 60 wall s): the
rig advances one control period per command, so a deliberately slow Python
controller (it sleeps before it answers each sample) sees every intruder
sample one period apart, with no gap, and every command it sends starts
exactly one period; before the first command the rig does not move.  The
sync timeout itself is unit-tested (RigAdvance.SyncModeTimesOut...); wall
limits here are hang guards only."""
import os
import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import TwistStamped
from std_msgs.msg import Float64

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dynamic_reconfigure.client import Client  # noqa: E402
from rig import HANG_S, Rig, stamp, wait_until  # noqa: E402

PERIOD = 0.4  # sync.test's ~sync_period; the scene's output.velocity_rate is 2 /t0


class SlowController:
    """Answers every intruder/velocity sample with a force command, after `delay` wall s."""

    def __init__(self, n, delay=0.02):
        self.n, self.delay = n, delay
        self.samples, self.sent = [], 0
        self.lock = threading.Lock()
        self.done = threading.Event()
        self.pub = rospy.Publisher("drag_force", Float64, queue_size=10, latch=True)
        self.sub = rospy.Subscriber("intruder/velocity", TwistStamped, self.on_sample, queue_size=1)

    def start(self):
        wait_until(lambda: self.pub.get_num_connections() > 0, 60, "the rig's drag_force subscriber")
        self.send()  # the first command: the rig waits for it

    def send(self):
        self.pub.publish(Float64(0.001))
        self.sent += 1

    def on_sample(self, m):
        with self.lock:
            self.samples.append(stamp(m))
            last = len(self.samples) >= self.n
        time.sleep(self.delay)  # slow: a free-running rig would run far ahead meanwhile
        if last:
            self.done.set()
        else:
            self.send()

    def close(self):
        self.sub.unregister()
        self.pub.unregister()


class SyncTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_sync")
        cls.rig = Rig()
        cls.dt = rospy.get_param("/granular_drag/dt")

    def test_1_slow_controller_misses_nothing(self):
        self.assertTrue(self.rig.call("resume")[0])
        d0 = self.rig.diagnostics()
        self.assertEqual(d0["sync mode"], "True")
        t0 = self.rig.sim_time()
        time.sleep(1.0)  # the rig waits for a command: time stands still
        d1 = self.rig.diagnostics()
        self.assertEqual(int(d1["sync periods"]), int(d0["sync periods"]))
        self.assertEqual(self.rig.sim_time(), t0)
        c = SlowController(100)
        c.start()
        self.assertTrue(c.done.wait(HANG_S), "the controller saw %d of 100 samples" % len(c.samples))
        c.close()
        ts = c.samples
        self.assertEqual(len(ts), 100)
        gaps = [b - a for a, b in zip(ts, ts[1:])]
        # the k-th sample on the first step at or after k * period: spacings within one dt of it
        for g in gaps:
            self.assertAlmostEqual(g, PERIOD, delta=self.dt + 1e-9)
        self.assertAlmostEqual(ts[-1] - ts[0], 99 * PERIOD, delta=self.dt + 1e-9)
        d2 = wait_until(lambda: (lambda d: int(d["sync periods"]) >= int(d0["sync periods"]) + 100 and d)(
            self.rig.diagnostics()), 60, "the diagnostics to count the periods")
        # one period per command: 100 commands (the last answers nothing), 100 periods, no timeout
        self.assertEqual(c.sent, 100)
        self.assertEqual(int(d2["sync periods"]), int(d0["sync periods"]) + 100)
        self.assertEqual(int(d2["sync timeouts"]), int(d0["sync timeouts"]))
        # and then it waits again
        t_end = self.rig.sim_time()
        time.sleep(1.0)
        self.assertLessEqual(self.rig.sim_time() - t_end, PERIOD + self.dt)

    def test_2_pause_while_waiting(self):
        self.assertTrue(self.rig.call("resume")[0])
        ok, info, _ = self.rig.call("pause")  # never blocked by the wait for a command
        self.assertTrue(ok)
        self.assertEqual(info["paused"], "true")

    def test_3_a_reconfigure_keeps_the_period(self):
        # the period is ~sync_period's, not the scene's velocity rate: a change of another
        # setting used to send the scene's rate along and halve the period unasked
        self.assertAlmostEqual(rospy.get_param("/granular_drag/velocity_rate"), 1.0 / PERIOD, places=9)
        client = Client("/granular_drag", timeout=HANG_S)
        c = client.update_configuration({"marker_rate": 4.0})
        self.assertEqual(c["marker_rate"], 4.0)
        self.assertAlmostEqual(c["velocity_rate"], 1.0 / PERIOD, places=9)
        d = wait_until(lambda: (lambda d: float(d["velocity rate [1/t0]"]) == 1.0 / PERIOD and d)(
            self.rig.diagnostics()), HANG_S, "the diagnostics' velocity rate")
        self.assertAlmostEqual(float(d["velocity rate [1/t0]"]), 1.0 / PERIOD, places=6)
        self.assertTrue(self.rig.call("resume")[0])
        ctl = SlowController(12, delay=0.0)
        ctl.start()
        self.assertTrue(ctl.done.wait(HANG_S), "the controller saw %d of 12 samples" % len(ctl.samples))
        ctl.close()
        for g in [b - a for a, b in zip(ctl.samples, ctl.samples[1:])]:
            self.assertAlmostEqual(g, PERIOD, delta=self.dt + 1e-9)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_sync", SyncTest)
