#!/usr/bin/python3
"""Master loss (README, "Master loss"): a rig whose master is restarted under
it notices (the new master does not know it), logs a FATAL saying so and
exits with status 2, and drag.launch (required="true") ends.  The test runs
its own roscore on a free port, the rig on it through drag.launch, kills the
master and starts a new one on the same port.  Wall-clock timeouts are hang
guards only."""
import os
import subprocess
import sys
import time
import unittest

import rostest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, wait_until  # noqa: E402
from test_launch_cli import SMALL, ros_cmd, wait_service, wait_sim_time  # noqa: E402
from granular_drag.processes import free_port, stop  # noqa: E402


def roscore(port):
    env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
    p = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
    wait_until(lambda: ros_cmd(port, "rosparam", "get", "/rosdistro").returncode == 0, HANG_S, "roscore")
    return p


class MasterLossTest(unittest.TestCase):
    def test_restarted_master_ends_the_rig_with_a_fatal(self):
        port = free_port()
        env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
        core = roscore(port)
        launch = subprocess.Popen(["roslaunch", "granular_drag", "drag.launch", "scene_overrides:=" + SMALL,
                                   "real_time_factor:=20"], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, start_new_session=True)
        core2 = None
        try:
            self.assertTrue(wait_service(port, "/pause"), "the rig did not come up")
            self.assertTrue(wait_sim_time(port, 2), "the rig does not run")
            stop(core, group=True, grace=30)
            time.sleep(3.0)  # the rig's check (every 2 wall s) sees no master
            core2 = roscore(port)
            out, _ = launch.communicate(timeout=HANG_S)
        finally:
            stop(launch, group=True, grace=30)  # SIGINT first: roslaunch stops the node it started
            if core2:
                stop(core2, group=True, grace=30)
            stop(core, group=True, grace=30)
        self.assertIn("cannot be reached", out)
        self.assertIn("FATAL", out)
        self.assertIn("was restarted", out)
        self.assertIn("exit code 2", out)
        # the new master has none of the rig's registrations left
        self.assertIsNotNone(launch.returncode)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_master_loss", MasterLossTest)
