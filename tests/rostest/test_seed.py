#!/usr/bin/python3
"""A seed of 3000000000 (>= 2^31, quoted in seed.test's scene YAML, as
XML-RPC ints are 32-bit) through ROS only: the node starts, its latched
`scene` topic says `seed: 3000000000`, `reset` with seed 0 (the current
seed) reports 3000000000, and the packing the node started from is the
packing of seed 3000000000: K steps from the start and K steps after
`reset(3000000000)` (or `reset(0)`) end in the same intruder state, bit for
bit, while seed 1 gives another.  The steps carry no command: the drive
stays the scene's throughout (a command takes effect at the next force
phase, so one given right after a packing would not meet the same forces
as one already in force when a reset packs).  Wall-clock limits are hang
guards only."""
import os
import re
import sys
import unittest

import rospy
import rostest
from std_msgs.msg import String

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Collector, wait_until  # noqa: E402

from granular_drag.rig_client import RigClient  # noqa: E402

SEED = 3000000000
K = 200
FIELDS = ("x", "y", "theta", "vx", "vy", "w", "fx", "fy", "torque")


def intruder(s):
    return tuple(getattr(s, f) for f in FIELDS)


class SeedTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_seed")
        cls.scene = Collector("scene", String)
        cls.rig = RigClient(timeout=HANG_S)
        # before any test resets it: K steps from the packing the node started with
        cls.rig.pause()
        cls.start = intruder(cls.rig.step(None, K))
        cls.seed0 = cls.rig.reset(0)[0]  # 0: the current seed, the scene's

    def test_reported(self):
        m = wait_until(self.scene.last, HANG_S, "the latched scene topic")
        self.assertRegex(m.data, re.compile(r"^seed: *'?%d'?\s*$" % SEED, re.M))
        self.assertEqual(self.seed0, SEED)

    def test_used_for_the_packing(self):
        rig = self.rig
        rig.pause()
        self.assertEqual(rig.reset(SEED)[0], SEED)
        self.assertEqual(intruder(rig.step(None, K)), self.start)  # the node's start was this packing
        self.assertEqual(rig.reset(0)[0], SEED)
        self.assertEqual(intruder(rig.step(None, K)), self.start)
        self.assertEqual(rig.reset(1)[0], 1)
        self.assertNotEqual(intruder(rig.step(None, K)), self.start)  # the comparison can fail


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_seed", SeedTest)
