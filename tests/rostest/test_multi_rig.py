#!/usr/bin/python3
"""Two rigs on one master (multi_rig.launch, namespaces rig1 and rig2): one
/clock publisher (rig1) and a monotonic clock; each rig's topics and services
only under its namespace; distinct tf frames; distinct default checkpoint
files; a second /clock publisher makes the publishing rig warn, not the other.
Each method sets up what it needs; wall-clock timeouts are hang guards only."""
import os
import sys
import unittest

import rosgraph
import rospkg
import rospy
import rostest
from geometry_msgs.msg import TwistStamped
from rosgraph_msgs.msg import Clock, Log
from granular_drag.srv import SaveCheckpoint
from tf2_msgs.msg import TFMessage

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Collector, Rig, spacings, wait_until  # noqa: E402

RIGS = ("rig1", "rig2")


def node(rig):
    return "/%s/granular_drag" % rig


def system_state():
    pubs, subs, srvs = rosgraph.Master("/test_multi_rig").getSystemState()
    return dict((t, set(n)) for t, n in pubs), dict((t, set(n)) for t, n in srvs)


class MultiRigTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_multi_rig")
        cls.rig = Rig()  # /clock (rig1's) and /diagnostics
        for r in RIGS:
            rospy.wait_for_service("/%s/pause" % r, timeout=HANG_S)
        cls.rig.wait_sim(1.0)

    def test_one_clock_publisher_and_a_monotonic_clock(self):
        pubs, _ = system_state()
        self.assertEqual(pubs.get("/clock"), {node("rig1")})
        n0 = len(self.rig.clock.snapshot())
        self.rig.wait_sim_advance(5.0)
        ts = [m.clock.to_sec() for m in self.rig.clock.snapshot()[n0:]]
        self.assertGreater(len(ts), 10)
        self.assertGreaterEqual(min(spacings(ts)), 0.0, "/clock went back in time")

    def test_topics_and_services_per_namespace(self):
        pubs, srvs = system_state()
        for r in RIGS:
            for t in ("intruder/velocity", "intruder/pose", "intruder/wrench", "scene"):
                self.assertEqual(pubs.get("/%s/%s" % (r, t)), {node(r)}, t)
            for s in ("pause", "resume", "step", "reset", "save_checkpoint"):
                self.assertEqual(srvs.get("/%s/%s" % (r, s)), {node(r)}, s)
        # the only topics both rigs publish are the global ones, shared by design
        shared = {t for t, n in pubs.items() if {node("rig1"), node("rig2")} <= n}
        self.assertLessEqual(shared, {"/tf", "/diagnostics", "/rosout"})
        self.assertNotIn("/clock", shared)
        # diagnostics statuses are named per node
        d = self.rig.diag
        n0 = len(d.snapshot())

        def both():
            names = {s.name for m in d.snapshot()[n0:] for s in m.status}
            return {"rig1/granular_drag: rig", "rig2/granular_drag: rig"} <= names
        wait_until(both, HANG_S, "diagnostics from both rigs")

    def test_tf_frames_distinct(self):
        tf = Collector("/tf", TFMessage)
        vel = {r: Collector("/%s/intruder/velocity" % r, TwistStamped) for r in RIGS}
        try:
            def seen():
                pairs = {(t.header.frame_id, t.child_frame_id) for m in tf.snapshot() for t in m.transforms}
                return {("rig1/bed", "rig1/intruder"), ("rig2/bed", "rig2/intruder")} <= pairs and pairs
            pairs = wait_until(seen, HANG_S, "tf from both rigs")
            parents = {}
            for p, c in pairs:
                parents.setdefault(c, set()).add(p)
            for c, ps in parents.items():
                self.assertEqual(len(ps), 1, "child frame %s has several parents %s" % (c, ps))
            self.assertNotIn("intruder", parents)  # no unprefixed frame
            for r in RIGS:
                wait_until(lambda: vel[r].last(), HANG_S, "%s/intruder/velocity" % r)
                self.assertEqual(vel[r].last().header.frame_id, "%s/bed" % r)
        finally:
            tf.close()
            for c in vel.values():
                c.close()

    def test_checkpoint_files_distinct(self):
        paths = {}
        for r in RIGS:
            rospy.wait_for_service("/%s/save_checkpoint" % r, timeout=HANG_S)
            res = rospy.ServiceProxy("/%s/save_checkpoint" % r, SaveCheckpoint)(path="")  # empty: the default file
            self.assertTrue(res.success, res.message)
            path = res.path
            self.assertEqual(os.path.basename(path), "%s.granular_drag.ckpt" % r)
            # named absolutely: the node's cwd (ROS_HOME under roslaunch) is not the caller's
            self.assertTrue(os.path.isabs(path), path)
            self.assertEqual(os.path.realpath(os.path.dirname(path)), os.path.realpath(rospkg.get_ros_home()))
            self.assertTrue(os.path.isfile(path), path)
            paths[r] = os.path.realpath(path)
        self.assertNotEqual(paths["rig1"], paths["rig2"])

    def test_second_clock_publisher_makes_the_clock_rig_warn(self):
        log = Collector("/rosout", Log)
        # advertised, never published: ROS time is untouched
        intruder = rospy.Publisher("/clock", Clock, queue_size=1)
        try:
            me = rospy.get_name()

            def warned(src):
                return [m for m in log.snapshot()
                        if m.name == src and m.level == Log.WARN and "/clock" in m.msg and me in m.msg]
            w = wait_until(lambda: warned(node("rig1")), HANG_S, "rig1's WARN about a second /clock publisher")
            self.assertIn("publish_clock", w[0].msg)
            self.assertEqual(warned(node("rig2")), [], "rig2 (publish_clock false) must not warn")
        finally:
            intruder.unregister()
            log.close()


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_multi", MultiRigTest)
