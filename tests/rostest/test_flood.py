#!/usr/bin/python3
"""Command floods: thousands of drag commands per second on drag_force and
drag_velocity, alternating, with NaN, inf and out-of-range values mixed in,
while running, while paused and across resets.  The rig keeps publishing at
its rate (gapless stamps, sim time advancing), counts what it rejects, and
its state (mode and command in /diagnostics) is always one valid command
that was sent, and after the flood exactly the last one.

Nothing here asserts a speed: a flood is a fixed number of commands (sent
at up to FLOOD_HZ; how fast they go depends on the machine), and the rig's
progress is judged in sim time.  Each method sets up what it needs (running
or paused), so the methods pass in any order."""
import math
import os
import random
import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import TwistStamped
from std_msgs.msg import Float64

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Collector, Rig, spacings, stamp, wait_until  # noqa: E402

RATE = 2.0          # output.velocity_rate of small_scene.yaml [1/t0]
FLOOD_HZ = 3000     # the most commands per wall second, both topics together (not asserted)
FLOOD_N = 9000      # commands in a flood while running (about 3 s at FLOOD_HZ)
BAD = [float("nan"), float("inf"), float("-inf"), -float("nan"), 1e3, -11.0, 1e308]


class Flood:
    """Publishes `count` alternating force / velocity commands, at most FLOOD_HZ."""

    def __init__(self, force_pub, speed_pub, seed):
        self.force, self.speed = force_pub, speed_pub
        self.rng = random.Random(seed)
        self.sent = {"force": 0, "velocity": 0}
        self.bad = 0
        self.valid = set()  # (mode, value) pairs that the rig may show
        self.last = None

    def run(self, count):
        n = 0
        t0 = time.time()
        while n < count:
            mode = "force" if n % 2 == 0 else "velocity"
            if self.rng.random() < 0.15:
                v = self.rng.choice(BAD)
                self.bad += 1
            else:
                # force commands below yield, speeds small: the bed stays healthy
                v = round(self.rng.uniform(0.0, 0.04), 6) if mode == "force" else round(self.rng.uniform(0.01, 0.1), 6)
                self.valid.add((mode, v))
                self.last = (mode, v)
            (self.force if mode == "force" else self.speed).publish(Float64(v))
            self.sent[mode] += 1
            n += 1
            # hold the rate: sleep whenever ahead of schedule
            ahead = n / FLOOD_HZ - (time.time() - t0)
            if ahead > 0.002:
                time.sleep(ahead)
        return n


class FloodTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_flood")
        cls.rig = Rig()
        cls.vel = Collector("intruder/velocity", TwistStamped, queue_size=100000)
        cls.force = rospy.Publisher("drag_force", Float64, queue_size=100000)
        cls.speed = rospy.Publisher("drag_velocity", Float64, queue_size=100000)
        wait_until(lambda: cls.force.get_num_connections() > 0 and cls.speed.get_num_connections() > 0,
                   30, "the rig's subscribers")
        cls.rig.wait_sim(1.0)

    # ------------------------------------------------------------ helpers
    def counters(self):
        d = self.rig.diagnostics()
        return int(d["commands accepted"]), int(d["commands rejected"]), d

    def settle(self, mode, value):
        """Send one final valid command until the rig shows it: (diagnostics, times sent).
        (The two topics are two queues: a command on one may overtake older
        ones still queued on the other, so it is sent again until it is the
        last one the rig applied.)"""
        pub = self.force if mode == "force" else self.speed
        sent = [0]

        def ok():
            pub.publish(Float64(value))
            sent[0] += 1
            d = self.rig.diagnostics()
            d = self.rig.diagnostics()  # one newer than the publication
            return d["mode"] == mode and abs(float(d["command"]) - value) < 1e-12 and d
        d = wait_until(ok, HANG_S, "mode %s command %g after the flood" % (mode, value))
        return d, sent[0]

    def running(self):
        ok, _, msg = self.rig.call("resume")  # a method must not depend on another one's pause/resume
        self.assertTrue(ok, msg)

    def check_state_valid(self, d, flood):
        mode, cmd = d["mode"], float(d["command"])
        self.assertTrue(math.isfinite(cmd), d)
        self.assertIn(mode, ("force", "velocity"))
        # the command shown is one valid command that was sent (or the one before the flood)
        self.assertTrue(any(m == mode and abs(v - cmd) < 1e-12 for m, v in flood.valid | self.before),
                        "diagnostics show %s %r, never sent as a valid command" % (mode, cmd))

    def check_publishing(self):
        """Intruder velocity since the last clear(): gapless at RATE, finite."""
        msgs = self.vel.snapshot()
        st = [stamp(m) for m in msgs]
        self.assertGreater(len(st), 10)
        # the k-th message goes out on the first step at or after k/rate: spacings within one dt
        dt = rospy.get_param("/granular_drag/dt")
        gaps = [s for s in spacings(st) if abs(s - 1.0 / RATE) > dt + 1e-9]
        self.assertEqual(gaps, [], "velocity stamps not at 1/rate (dt %g): %s" % (dt, gaps[:5]))
        for m in msgs:
            v = m.twist.linear
            self.assertTrue(all(math.isfinite(x) for x in (v.x, v.y, m.twist.angular.z)))

    def flood_while(self, count, seed, during=None):
        flood = Flood(self.force, self.speed, seed)
        diag_samples = []
        stop = threading.Event()

        def sample():
            while not stop.is_set():
                try:
                    diag_samples.append(self.rig.diagnostics(timeout=5))
                except AssertionError:
                    pass
        th = threading.Thread(target=sample, daemon=True)
        th.start()
        if during:
            dt = threading.Thread(target=during, daemon=True)
            dt.start()
        n = flood.run(count)
        if during:
            dt.join(HANG_S)
        stop.set()
        th.join(10)
        return flood, n, diag_samples

    # ------------------------------------------------------------ tests
    def test_1_flood_while_running(self):
        self.running()
        a0, r0, d0 = self.counters()
        self.before = {(d0["mode"], float(d0["command"]))}
        sim0, w0 = self.rig.sim_time(), time.time()
        self.vel.clear()
        flood, n, samples = self.flood_while(FLOOD_N, seed=1)
        w1 = time.time()
        sim1 = self.rig.sim_time()
        print("flood: %d commands (%d invalid) in %.2f s; sim advanced %.1f t0 meanwhile (for the log only)"
              % (n, flood.bad, w1 - w0, sim1 - sim0))
        self.assertEqual(n, FLOOD_N)
        # the rig kept running through the flood: 10 t0 of sim time since it began, stamps gapless at RATE
        self.rig.wait_sim(sim0 + 10.0)
        self.check_publishing()
        self.assertGreater(len(samples), 1)
        for d in samples:
            self.check_state_valid(d, flood)
            self.assertNotIn("health", d.get("_message", "").lower())
        d, settles = self.settle("velocity", 0.05)
        a1, r1, _ = self.counters()
        print("accepted +%d, rejected +%d of %d sent (%d invalid)" % (a1 - a0, r1 - r0, n + settles, flood.bad))
        # the subscriber queue may drop some of a flood, never invent any
        self.assertLessEqual((a1 - a0) + (r1 - r0), n + settles)
        self.assertGreaterEqual(r1 - r0, 1)
        self.assertLessEqual(r1 - r0, flood.bad)
        self.assertGreaterEqual(a1 - a0, 1)

    def test_2_exact_counts_at_a_moderate_rate(self):
        # 200 commands at 200 /s: nothing is dropped, every invalid one is counted
        a0, r0, _ = self.counters()
        bad = 0
        for i in range(200):
            if i % 4 == 0:
                self.force.publish(Float64(BAD[i % len(BAD)]))
                bad += 1
            elif i % 4 == 1:
                self.speed.publish(Float64(float("nan") if i % 8 == 1 else 0.02))
                bad += i % 8 == 1
            else:
                self.force.publish(Float64(0.01))
            time.sleep(0.005)

        def done():
            a, r, _ = self.counters()
            return (a - a0) + (r - r0) >= 200 and (a, r)
        a1, r1 = wait_until(done, HANG_S, "200 commands counted")
        self.assertEqual(r1 - r0, bad)
        self.assertEqual(a1 - a0, 200 - bad)

    def test_3_flood_while_paused(self):
        ok, info, _ = self.rig.call("pause")
        self.assertTrue(ok)
        t_paused = float(info["sim_time"])
        d0 = self.rig.diagnostics()
        self.before = {(d0["mode"], float(d0["command"]))}
        flood, n, samples = self.flood_while(FLOOD_N * 3 // 4, seed=2)
        d, _ = self.settle("force", 0.015)
        self.assertEqual(d["paused"].lower(), "true")
        # paused: no step was taken during the flood
        d2 = self.rig.diagnostics()
        self.assertAlmostEqual(float(d2["sim time [t0]"]), t_paused, delta=1e-3)  # printed to 6 digits
        self.assertEqual(int(d2["step"]), int(info["step"]))
        for s in samples:
            self.check_state_valid(s, flood)
        # resume: it runs again with the last command
        self.vel.clear()
        ok, _, _ = self.rig.call("resume")
        self.assertTrue(ok)
        self.rig.wait_sim(t_paused + 20.0)
        d3 = self.rig.diagnostics()
        self.assertEqual((d3["mode"], float(d3["command"])), ("force", 0.015))
        self.check_publishing()

    def test_4_flood_across_resets(self):
        self.running()
        d0 = self.rig.diagnostics()
        self.before = {(d0["mode"], float(d0["command"]))}
        self.vel.clear()
        clock0 = len(self.rig.clock.snapshot())
        resets = []

        def do_resets():
            for _ in range(3):
                time.sleep(0.6)
                ok, info, _ = self.rig.call("reset")
                resets.append(ok)
        flood, n, samples = self.flood_while(FLOOD_N * 3 // 4, seed=3, during=do_resets)
        self.assertEqual(resets, [True, True, True])
        d, _ = self.settle("velocity", 0.03)
        self.assertGreaterEqual(int(d["resets"]), 3)
        for s in samples:
            self.check_state_valid(s, flood)
        # time stayed monotonic across the resets, and the topics kept their rate
        clk = [m.clock.to_sec() for m in self.rig.clock.snapshot()[clock0:]]
        self.assertTrue(all(b >= a for a, b in zip(clk, clk[1:])), "clock went back")
        self.rig.wait_sim_advance(10.0)
        self.check_publishing()
        d2 = self.rig.diagnostics()
        self.assertEqual((d2["mode"], float(d2["command"])), ("velocity", 0.03))
        self.assertNotEqual(d2["_level"], 2, d2.get("_message"))


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_flood", FloodTest)
