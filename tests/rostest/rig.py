"""Helpers shared by the rig's rostests: they talk to the node only through ROS.

No test asserts a wall-clock speed: every wait is on a sim-time or count
condition, and its wall-clock timeout is only a hang guard (HANG_S), generous
enough for a loaded CI machine.  Each test method sets up what it needs, so
the methods pass in any order: GD_TEST_ORDER=reverse runs them backwards
(set it in the environment of `ctest -R rostest` or `rostest`)."""
import math
import os
import threading
import time
import unittest

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from granular_drag.srv import Reset, SaveCheckpoint, Step


HANG_S = 180.0  # wall seconds before a wait is declared hung (not a speed requirement)
SIM_TIME_RTOL = 1e-5  # the diagnostics print sim time to 6 significant digits

if os.environ.get("GD_TEST_ORDER") == "reverse":
    # rostest.rosrun loads with a fresh unittest.TestLoader: reverse its method order
    unittest.TestLoader.sortTestMethodsUsing = staticmethod(lambda a, b: (a < b) - (a > b))


class Collector:
    """Keeps every message of one topic, with the wall time it arrived."""

    def __init__(self, topic, cls, queue_size=10000):
        self.msgs = []
        self.lock = threading.Lock()
        self.sub = rospy.Subscriber(topic, cls, self._cb, queue_size=queue_size)

    def _cb(self, m):
        with self.lock:
            self.msgs.append(m)

    def snapshot(self):
        with self.lock:
            return list(self.msgs)

    def last(self):
        with self.lock:
            return self.msgs[-1] if self.msgs else None

    def clear(self):
        with self.lock:
            self.msgs = []

    def close(self):
        self.sub.unregister()


def wait_until(pred, timeout, what):
    end = time.time() + timeout
    while time.time() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError("timed out after %.0f s waiting for %s" % (timeout, what))


def stamp(m):
    return m.header.stamp.to_sec()


class Rig:
    """The rig's clock, diagnostics and services (node name `granular_drag`)."""

    def __init__(self, node="granular_drag"):
        self.node = node
        self.clock = Collector("/clock", Clock)
        self.diag = Collector("/diagnostics", DiagnosticArray, queue_size=100)

    def sim_time(self):
        m = self.clock.last()
        return m.clock.to_sec() if m else 0.0

    def wait_sim(self, t, timeout=HANG_S):
        wait_until(lambda: self.sim_time() >= t, timeout, "sim time %g" % t)

    def wait_sim_advance(self, dt, timeout=HANG_S):
        self.wait_sim(self.sim_time() + dt, timeout)

    def diagnostics(self, newer_than=None, timeout=60.0, at_sim=None):
        """The rig's diagnostic values (key -> string) from the next /diagnostics message;
        with at_sim, from the first one whose sim time is at least at_sim.

        (The next message received is not always one published after the call: a
        message published earlier may still be in flight while /clock, another
        connection, has moved on.  So where a test needs the rig's state at a sim
        time, it asks for at_sim rather than the next message, within SIM_TIME_RTOL:
        sim time is printed to 6 significant digits.)"""
        n0 = len(self.diag.snapshot()) if newer_than is None else newer_than

        def get():
            msgs = self.diag.snapshot()
            for m in reversed(msgs[n0:]):
                for s in m.status:
                    if s.name.endswith(": rig") or s.name == "rig":
                        d = {kv.key: kv.value for kv in s.values}
                        d["_level"] = s.level
                        d["_message"] = s.message
                        if at_sim is not None and float(d["sim time [t0]"]) < at_sim - SIM_TIME_RTOL * abs(at_sim):
                            return None  # the newest is too old: wait for the next
                        return d
            return None

        return wait_until(get, timeout, "a /diagnostics message from the rig")

    def diagnostics_at(self, t):
        """The rig's diagnostic values as of sim time t: once /clock has reached t,
        the first /diagnostics message published at t or later."""
        self.wait_sim(t)
        return self.diagnostics(at_sim=t)

    def call(self, name, timeout=HANG_S, **request):
        """(success, {key: value} from the message's `key: value` lines, message) of
        a Trigger service (pause, resume), or of the typed reset / step /
        save_checkpoint with `request` as their fields (Reset's seed 0: the
        current seed; step's steps 1 without a command unless given)."""
        cls = {"reset": Reset, "step": Step, "save_checkpoint": SaveCheckpoint}.get(name.split("/")[-1], Trigger)
        if cls is Step:
            request.setdefault("steps", 1)
        rospy.wait_for_service(name, timeout=timeout)
        res = rospy.ServiceProxy(name, cls)(**request)
        info = {}
        for line in res.message.splitlines():
            if ":" in line:
                k, v = line.split(":", 1)
                info[k.strip()] = v.strip()
        return res.success, info, res.message


    def wait_counters_settle(self, keys, sim_gap=5.0):
        """Diagnostics once the counters `keys` stay unchanged over `sim_gap` t0
        of sim time (e.g. until the node has seen a subscriber leave)."""
        prev = self.diagnostics()

        def settled():
            nonlocal prev
            d = self.diagnostics_at(float(prev["sim time [t0]"]) + sim_gap)
            same = all(d[k] == prev[k] for k in keys)
            prev = d
            return same and d
        return wait_until(settled, HANG_S, "counters %s to settle" % (keys,))


def median(xs):
    s = sorted(xs)
    return s[len(s) // 2] if s else math.nan


def spacings(ts):
    return [b - a for a, b in zip(ts, ts[1:])]
