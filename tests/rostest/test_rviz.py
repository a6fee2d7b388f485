#!/usr/bin/python3
"""rviz starts headless (drag.launch headless:=true) with rviz/drag.rviz,
subscribes to the rig and renders the bed: the screenshot is not blank."""
import os
import sys
import time
import unittest

import rosgraph
import rospy
import rostest
from PIL import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import Rig, wait_until  # noqa: E402

SHOT = os.path.join(os.environ.get("ROS_HOME", "/tmp"), "granular_drag_rviz_test.png")


class RvizTest(unittest.TestCase):
    def test_headless_rviz_renders_the_bed(self):
        start = time.time()
        rospy.init_node("test_rviz")
        rig = Rig()
        master = rosgraph.Master("/test_rviz")
        wait_until(lambda: "/rviz" in rosnode_names(master),
                   60, "the rviz node")
        # rviz subscribes to the particles: marker snapshots are now built
        d = wait_until(lambda: (lambda d: int(d["marker snapshots"]) > 0 and d)(rig.diagnostics()),
                       60, "marker snapshots for rviz")
        self.assertGreater(int(d["marker snapshots"]), 0)
        subs = dict((t, n) for t, n in master.getSystemState()[1])
        self.assertIn("/rviz", subs.get("/particles", []))
        self.assertIn("/rviz", subs.get("/stress_markers", []))
        # the screenshot of the virtual display (taken by the launch's headless wrapper)
        wait_until(lambda: os.path.exists(SHOT) and os.path.getmtime(SHOT) > start - 1, 60, SHOT)
        img = Image.open(SHOT).convert("RGB")
        self.assertEqual(img.size, (1280, 720))
        colours = img.getcolors(maxcolors=1 << 20)
        self.assertGreater(len(colours), 200, "screenshot has almost no colours: blank?")
        # the 3D view (right of the displays panel) shows the bed: many pixels differ from the background
        view = img.crop((400, 80, 1260, 680))
        bg = (30, 30, 36)
        px = list(view.getdata())
        non_bg = sum(1 for p in px if max(abs(p[0] - bg[0]), abs(p[1] - bg[1]), abs(p[2] - bg[2])) > 20)
        print("screenshot: %d colours, %.1f%% of the view is not background" % (len(colours), 100.0 * non_bg / len(px)))
        self.assertGreater(non_bg / len(px), 0.05)
        # the grains' blues and the intruder's orange are there
        self.assertTrue(any(b > 100 and r < 80 for r, g, b in px[::7]), "no grain colour")
        self.assertTrue(any(r > 200 and 100 < g < 180 and b < 60 for r, g, b in px[::3]), "no intruder colour")


def rosnode_names(master):
    pubs, subs, srvs = master.getSystemState()
    names = set()
    for _, nodes in pubs + subs + srvs:
        names.update(nodes)
    return names


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_rviz", RvizTest)
