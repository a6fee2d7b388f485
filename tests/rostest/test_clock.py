#!/usr/bin/python3
"""A clean clock.  While the rig is paused /clock keeps coming (wall-timed),
at the paused time, so a node that starts late sees the current time, not 0.
A bag recorded with record:=true has no /clock, and `rosbag play --clock` of
it gives a monotonic /clock (on a master of its own).  Reset keeping time
monotonic is test_services.py's.  Wall-clock timeouts are hang guards only."""
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import rosbag
import rospy
import rostest
from rosgraph_msgs.msg import Clock

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Collector, Rig, wait_until  # noqa: E402
from test_launch_cli import SMALL, roslaunch, ros_cmd, wait_sim_time  # noqa: E402
from granular_drag.processes import free_port, stop  # noqa: E402


class ClockTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_clock")
        cls.rig = Rig()
        cls.rig.wait_sim(1.0)

    def test_clock_repeats_while_paused(self):
        ok, p, msg = self.rig.call("pause")
        self.assertTrue(ok, msg)
        try:
            t = float(p["sim_time"])
            # a subscriber that arrives after the pause still gets the time, repeatedly
            late = Collector("/clock", Clock)
            try:
                wait_until(lambda: len(late.snapshot()) >= 3, HANG_S, "3 /clock messages while paused")
                for m in late.snapshot():
                    self.assertAlmostEqual(m.clock.to_sec(), t, delta=1e-6)
            finally:
                late.close()
        finally:
            self.rig.call("resume")

    def test_rosbag_play_clock_is_monotonic(self):
        tmp = tempfile.mkdtemp(prefix="gd_clock_")
        self.addCleanup(shutil.rmtree, tmp, ignore_errors=True)  # on a failure too
        bag = os.path.join(tmp, "run.bag")
        port = free_port()
        p = roslaunch("scene_overrides:=" + SMALL, "record:=true", "bag:=" + bag, "real_time_factor:=20", port=port)
        try:
            end = time.time() + HANG_S
            while time.time() < end and not os.path.exists(bag + ".active"):
                time.sleep(0.2)
            self.assertTrue(os.path.exists(bag + ".active"), "rosbag record did not start")
            self.assertTrue(wait_sim_time(port, 40), "sim time did not reach 40 t0")
            p.send_signal(signal.SIGINT)
            p.communicate(timeout=60)
        finally:
            stop(p)
        with rosbag.Bag(bag) as b:
            topics = b.get_type_and_topic_info().topics
            self.assertNotIn("/clock", topics)
            self.assertIn("intruder/velocity", topics)

        # play it on a master of its own, at 10x, and record what /clock says
        port = free_port()
        env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
        core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        echo = None
        try:
            wait_until(lambda: ros_cmd(port, "rosparam", "get", "/rosdistro").returncode == 0, HANG_S, "roscore")
            out = open(os.path.join(tmp, "clock.csv"), "w")
            echo = subprocess.Popen(["rostopic", "echo", "-p", "/clock"], env=env, stdout=out,
                                    stderr=subprocess.DEVNULL)
            # `rostopic echo` subscribes once /clock is advertised: -d 3 waits after advertising
            play = subprocess.run(["rosbag", "play", "--clock", "-d", "3", "-r", "10", "-q", bag], env=env,
                                  capture_output=True, text=True, timeout=HANG_S)
            self.assertEqual(play.returncode, 0, play.stderr)
            time.sleep(1.0)
            echo.send_signal(signal.SIGINT)
            echo.wait(timeout=30)
            out.close()
        finally:
            if echo and echo.poll() is None:
                echo.kill()
            stop(core, group=True, grace=30)
        with open(os.path.join(tmp, "clock.csv")) as f:
            rows = [line.split(",") for line in f.read().splitlines()[1:] if line.strip()]
        ts = [int(r[1]) * 1e-9 for r in rows]
        self.assertGreater(len(ts), 50, "too few /clock messages from rosbag play")
        back = [(a, b) for a, b in zip(ts, ts[1:]) if b < a]
        self.assertEqual(back, [], "rosbag play --clock went back in time")
        self.assertGreater(ts[-1] - ts[0], 20.0)  # it covers the recording (sim time as ROS time)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_clock", ClockTest)
