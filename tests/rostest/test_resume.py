#!/usr/bin/python3
"""~resume_from through ROS only: the rig of resume.test steps, saves a
checkpoint with its save_checkpoint service and steps on; a second
granular_drag_node (namespace /resumed, started here by roslaunch's API with
~resume_from the file the service named) starts at the saved sim time and
step (its pause reply and its first intruder messages say so) and, given the
same steps, ends bit for bit where the first one did: time, step, the
intruder's position, rotation angle, velocity and load cell, the drive.  A
directory as ~resume_from ends the node with status 1 (its FATAL), not an
abort.  Wall-clock limits are hang guards only."""
import os
import sys
import tempfile
import unittest

import roslaunch
import rospy
import rostest
from geometry_msgs.msg import TwistStamped

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Collector, Rig, stamp, wait_until  # noqa: E402

from granular_drag.rig_client import RigClient, force  # noqa: E402

NS = "/resumed"
FIELDS = ("sim_time", "step", "x", "y", "theta", "vx", "vy", "w", "fx", "fy", "torque", "mode", "command")


class ResumeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_resume")
        cls.rig = Rig()
        cls.a = RigClient()
        cls.launch = roslaunch.scriptapi.ROSLaunch()
        cls.launch.start()
        cls.procs = []

    @classmethod
    def tearDownClass(cls):
        for p in cls.procs:
            p.stop()
        cls.launch.stop()

    def start_resumed(self, path, ns=NS):
        """granular_drag_node in `ns` from the checkpoint `path`, paused, not publishing /clock."""
        node = ns + "/granular_drag"
        rospy.set_param(node + "/resume_from", path)
        rospy.set_param(node + "/start_paused", True)
        rospy.set_param(node + "/real_time_factor", 0.0)
        rospy.set_param(node + "/publish_clock", False)  # the first rig publishes it
        p = self.launch.launch(roslaunch.core.Node("granular_drag", "granular_drag_node", name="granular_drag",
                                                   namespace=ns, output="screen"))
        self.procs.append(p)
        return p

    def test_resumed_node_continues_at_the_saved_time_and_step(self):
        a = self.a
        a.pause()
        a.step(force(0.05), 400)           # a moving, turning intruder
        saved = a.step(None, 1)
        path = os.path.join(os.environ.get("ROS_HOME", tempfile.gettempdir()), "resume_test.ckpt")
        written = a.save(path)
        self.assertEqual(written, path)
        self.assertTrue(os.path.isfile(path))
        end_a = a.step(None, 300)        # the reference: the first rig goes on
        self.assertNotEqual(saved.theta, 0.0)

        vel = Collector(NS + "/intruder/velocity", TwistStamped)
        proc = self.start_resumed(written)
        b = RigClient(NS, timeout=HANG_S)
        self.assertTrue(proc.is_alive())
        # it starts where the checkpoint was saved
        ok, info, msg = self.rig.call(NS + "/pause")
        self.assertTrue(ok, msg)
        self.assertEqual(int(info["step"]), saved.step)
        self.assertEqual(float(info["sim_time"]), saved.sim_time)
        self.assertEqual(rospy.get_param(NS + "/granular_drag/dt"), a.dt)
        wait_until(lambda: vel.sub.get_num_connections() > 0, HANG_S, "the resumed rig's intruder/velocity")
        end_b = b.step(None, 300)
        for f in FIELDS:
            self.assertEqual(getattr(end_b, f), getattr(end_a, f), f)
        # its intruder topic is stamped with the continued sim time: after the save, up to the end
        msgs = wait_until(lambda: len(vel.snapshot()) >= 2 and vel.snapshot(), HANG_S,
                          "intruder/velocity from the resumed rig")
        ts = [stamp(m) for m in msgs]
        self.assertGreater(min(ts), saved.sim_time - 1e-9)
        self.assertLessEqual(max(ts), end_b.sim_time + 1e-9)
        # and the first rig, untouched, is where it was
        self.assertEqual(a.step(None, 1).step, end_a.step + 1)
        os.remove(path)

    def test_a_directory_is_refused_not_a_crash(self):
        # issue 13: resume_from:=<a directory> died with SIGABRT; now init() reports a FATAL
        # naming the reason (tests/unit: InputFiles.*) and the node exits with status 1
        proc = self.start_resumed(os.environ.get("ROS_HOME", tempfile.gettempdir()), ns="/bad_resume")
        wait_until(lambda: not proc.is_alive(), HANG_S, "the node with a directory as ~resume_from to exit")
        self.assertEqual(proc.exit_code, 1)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_resume", ResumeTest)
