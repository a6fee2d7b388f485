#!/usr/bin/python3
"""Every documented topic appears with its type and publishes at its configured
rate (sim time); the stress grid costs nothing while nobody subscribes.  The
two methods are independent (either order)."""
import math
import os
import sys
import unittest

import rosgraph
import rospy
import rostest
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from std_msgs.msg import String
import struct
from visualization_msgs.msg import Marker, MarkerArray

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, SIM_TIME_RTOL, Collector, Rig, median, spacings, stamp, wait_until  # noqa: E402

from granular_drag.msg import StressGrid, SurfaceStress  # noqa: E402

VELOCITY_RATE = 2.0   # small_scene.yaml output.velocity_rate [1/t0]
STRESS_RATE = 0.5     # output.stress_rate
CLOCK_RATE = 10.0     # topics.test clock_rate
MARKER_RATE = 2.0


def parse_tf(buf):
    """tf2_msgs/TFMessage wire format -> [(frame_id, child_frame_id, (x, y, z))]
    (python3-tf2-msgs is not needed for this one check)."""
    out, o = [], 0
    n, = struct.unpack_from("<I", buf, o); o += 4
    for _ in range(n):
        o += 12  # seq, stamp
        ln, = struct.unpack_from("<I", buf, o); o += 4
        frame = buf[o:o + ln].decode(); o += ln
        ln, = struct.unpack_from("<I", buf, o); o += 4
        child = buf[o:o + ln].decode(); o += ln
        xyz = struct.unpack_from("<3d", buf, o); o += 7 * 8
        out.append((frame, child, xyz))
    return out


class TopicsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_topics")
        cls.rig = Rig()
        cls.rig.wait_sim(1.0, timeout=60)
        cls.dt = rospy.get_param("/granular_drag/dt")

    def test_1_no_stress_work_without_subscribers(self):
        # nobody (not this test, not rviz, not rosbag) subscribes to stress_grid / surface_stress /
        # stress_markers / particles: wait until the master says so (another method may have
        # subscribed before) and the node's counters have stopped moving
        master = rosgraph.Master("/test_topics")
        watched = ("/stress_grid", "/surface_stress", "/stress_markers", "/particles")

        def unsubscribed():
            subs = dict(master.getSystemState()[1])
            return all(not subs.get(t) for t in watched)
        wait_until(unsubscribed, HANG_S, "no subscribers on %s" % (watched,))
        counters = ("stress snapshots", "stress messages", "marker snapshots")
        d0 = self.rig.wait_counters_settle(counters)
        t0 = float(d0["sim time [t0]"])
        # 20 t0 of sim time: 40 snapshots and 10 grids if anybody listened
        d1 = self.rig.diagnostics_at(t0 + 20.0)  # the counters as of 20 t0 later
        self.assertGreaterEqual(float(d1["sim time [t0]"]), (t0 + 20.0) * (1 - SIM_TIME_RTOL))
        self.assertEqual(int(d1["stress snapshots"]), int(d0["stress snapshots"]))
        self.assertEqual(int(d1["stress messages"]), int(d0["stress messages"]))
        self.assertEqual(int(d1["marker snapshots"]), int(d0["marker snapshots"]),
                         "particle markers built with no subscriber")

    def test_2_topics_types_rates(self):
        topics = {
            "/intruder/velocity": TwistStamped, "/intruder/pose": PoseStamped,
            "/intruder/wrench": WrenchStamped, "/stress_grid": StressGrid,
            "/surface_stress": SurfaceStress, "/particles": MarkerArray,
            "/stress_markers": Marker, "/scene": String, "/tf": rospy.AnyMsg,
        }
        cols = {t: Collector(t, c) for t, c in topics.items()}
        t_start = self.rig.sim_time()
        # three stress windows (2 t0 each) plus a margin
        self.rig.wait_sim(t_start + 30.0)
        d = self.rig.diagnostics()
        for c in cols.values():
            c.close()

        published = dict(rospy.get_published_topics())
        expected_types = {t: c._type for t, c in topics.items() if c is not rospy.AnyMsg}
        expected_types.update({"/tf": "tf2_msgs/TFMessage"})
        expected_types.update({"/clock": "rosgraph_msgs/Clock", "/diagnostics": "diagnostic_msgs/DiagnosticArray"})
        for t, ty in expected_types.items():
            self.assertEqual(published.get(t), ty, "topic %s" % t)
        for t, c in cols.items():
            self.assertGreater(len(c.snapshot()), 0, "no message on %s" % t)

        # stress work happens now that somebody listens
        self.assertGreater(int(d["stress snapshots"]), 0)
        self.assertGreater(int(d["stress messages"]), 0)

        # rates in sim time.  /clock: every round(1/(rate dt)) steps (the node's
        # tick).  The observer's topics: the first step at or after each k/rate
        # (src/ros/observer.cpp), so spacings are floor or ceil of 1/(rate dt)
        # steps and the mean rate is the rate itself.
        def check_rate(name, ts, rate):
            period = max(1, round(1.0 / (rate * self.dt))) * self.dt
            self.assertAlmostEqual(period, 1.0 / rate, delta=self.dt / 2 + 1e-12)
            sp = spacings(ts)
            self.assertGreater(len(sp), 3, name)
            self.assertAlmostEqual(median(sp), period, delta=1e-6, msg=name)
            # no gaps either: the count matches the span
            span = ts[-1] - ts[0]
            self.assertAlmostEqual((len(ts) - 1) / span, 1.0 / period, delta=0.05 / period, msg=name)

        def check_rate_mean(name, ts, rate):
            x = 1.0 / (rate * self.dt)
            lo, hi = math.floor(x + 1e-9) * self.dt, math.ceil(x - 1e-9) * self.dt
            sp = spacings(ts)
            self.assertGreater(len(sp), 3, name)
            for s in sp:
                self.assertTrue(lo - 1e-6 <= s <= hi + 1e-6, "%s: spacing %g outside [%g, %g]" % (name, s, lo, hi))
            span = ts[-1] - ts[0]
            self.assertAlmostEqual((len(ts) - 1) / span, rate, delta=max(0.02 * rate, 1.0 / span), msg=name)

        vel = [stamp(m) for m in cols["/intruder/velocity"].snapshot()]
        check_rate_mean("intruder/velocity", vel, VELOCITY_RATE)
        check_rate_mean("intruder/pose", [stamp(m) for m in cols["/intruder/pose"].snapshot()], VELOCITY_RATE)
        check_rate_mean("intruder/wrench", [stamp(m) for m in cols["/intruder/wrench"].snapshot()], VELOCITY_RATE)
        grids = cols["/stress_grid"].snapshot()
        check_rate_mean("stress_grid", [stamp(m) for m in grids], STRESS_RATE)
        clk = [m.clock.to_sec() for m in self.rig.clock.snapshot() if m.clock.to_sec() >= t_start]
        check_rate("/clock", clk, CLOCK_RATE)
        # markers: at most marker_rate (snapshots are skipped while one is still being sent)
        mk = [m.markers[0].header.stamp.to_sec() for m in cols["/particles"].snapshot()]
        self.assertGreater(len(mk), 3)
        self.assertGreaterEqual(min(spacings(mk)), 1.0 / MARKER_RATE - self.dt)

        # content: a grid of the documented shape; one list marker per size class + walls + intruder
        g = grids[-1]
        self.assertEqual(len(g.contact_xx), g.nx * g.ny)
        self.assertGreater(g.samples, 0)
        arr = cols["/particles"].last()
        by_ns = {m.ns: m for m in arr.markers}
        self.assertEqual(by_ns["grains_small"].type, Marker.SPHERE_LIST)
        self.assertEqual(by_ns["grains_large"].type, Marker.SPHERE_LIST)
        self.assertEqual(len(by_ns["grains_small"].points) + len(by_ns["grains_large"].points), 300)
        self.assertAlmostEqual(by_ns["grains_small"].scale.x, 1.0)
        self.assertAlmostEqual(by_ns["grains_large"].scale.x, 1.4)
        self.assertEqual(len(by_ns["grains_small"].colors), len(by_ns["grains_small"].points))
        self.assertGreater(len(by_ns["walls"].points), 0)
        self.assertAlmostEqual(by_ns["intruder"].scale.x, 4.0)
        self.assertLess(len(arr.markers), 10)  # never one marker per grain
        hm = cols["/stress_markers"].last()
        self.assertEqual(hm.type, Marker.CUBE_LIST)
        self.assertEqual(len(hm.points), g.nx * g.ny)
        tfs = [t for m in cols["/tf"].snapshot() for t in parse_tf(m._buff)]
        self.assertTrue(any(f == "bed" and c == "intruder" for f, c, _ in tfs))
        self.assertIn("grains:", cols["/scene"].last().data)

        # diagnostics carry what issue 3 lists.  The measured real-time factor is a
        # wall-clock speed (a loaded machine lowers it; bench/ measures it): only its
        # target is checked, and the sim-time bookkeeping (time = step x dt)
        for k in ("real-time factor", "particle-steps per second", "largest overlap now [d]",
                  "energy residual [kn d^2]", "mode", "command"):
            self.assertIn(k, d)
        self.assertEqual(d["mode"], "force")
        self.assertAlmostEqual(float(d["command"]), 0.001)
        self.assertEqual(float(d["real-time factor target"]), 20.0)
        self.assertGreaterEqual(float(d["real-time factor"]), 0.0)
        self.assertAlmostEqual(float(d["sim time [t0]"]), int(d["step"]) * self.dt,
                               delta=SIM_TIME_RTOL * float(d["sim time [t0]"]) + 1e-6)

    def test_3_readme_lists_what_the_node_offers(self):
        """README's tables of topics and services are what the node offers
        (the master's view): no more, no less, with the types it gives."""
        node = "/granular_drag"
        pubs, subs, srvs = rosgraph.Master("/test_topics").getSystemState()

        def of_node(entries, also_internal=()):
            # less roscpp's /rosout, the node's private names (dynamic_reconfigure, loggers) and the
            # advance action's topics (the services table names the action)
            return {t for t, nodes in entries if node in nodes and t != "/rosout" and t not in also_internal
                    and not t.startswith((node + "/", "/advance/"))}

        def absolute(names):
            return {n if n.startswith("/") else "/" + n for n in names}

        published = readme_table("Topics published")
        self.assertEqual(of_node(pubs), absolute(published))
        types = dict(rospy.get_published_topics())
        for t, ty in published.items():
            self.assertEqual(types.get(absolute([t]).pop()), ty, t)
        # roscpp subscribes to /clock on sim time, even in the node that publishes it
        self.assertEqual(of_node(subs, ("/clock",)), absolute(readme_table("Topics subscribed")))
        services = readme_table("Services and the action")
        self.assertEqual(of_node(srvs), absolute(t for t, ty in services.items() if "actionlib" not in ty))
        for t, ty in services.items():
            if "actionlib" in ty:
                self.assertIn("/%s/goal" % t, {x for x, nodes in subs if node in nodes})


def readme_table(heading):
    """The first column (a `name`) and second (its type, before any comma
    or parenthesis) of the table under README.md's `#### heading`."""
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "README.md")) as f:
        lines = f.read().split("\n")
    i = lines.index("#### " + heading)
    rows = {}
    for line in lines[i + 1:]:
        if line.startswith("#### "):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith("| `") else []
        if len(cells) >= 2:
            rows[cells[0].strip("`")] = cells[1].split(",")[0].split(" (")[0].strip()
    return rows


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_topics", TopicsTest)
