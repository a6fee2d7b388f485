"""Helpers shared by the rig's rostests: they talk to the node only through ROS."""
import math
import threading
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger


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

    def wait_sim(self, t, timeout=60.0):
        wait_until(lambda: self.sim_time() >= t, timeout, "sim time %g" % t)

    def wait_sim_advance(self, dt, timeout=60.0):
        self.wait_sim(self.sim_time() + dt, timeout)

    def diagnostics(self, newer_than=None, timeout=15.0):
        """The rig's diagnostic values (key -> string) from the next /diagnostics message."""
        n0 = len(self.diag.snapshot()) if newer_than is None else newer_than

        def get():
            msgs = self.diag.snapshot()
            for m in reversed(msgs[n0:]):
                for s in m.status:
                    if s.name.endswith(": rig") or s.name == "rig":
                        d = {kv.key: kv.value for kv in s.values}
                        d["_level"] = s.level
                        d["_message"] = s.message
                        return d
            return None

        return wait_until(get, timeout, "a /diagnostics message from the rig")

    def call(self, name, timeout=60.0):
        rospy.wait_for_service(name, timeout=timeout)
        res = rospy.ServiceProxy(name, Trigger)()
        info = {}
        for line in res.message.splitlines():
            if ":" in line:
                k, v = line.split(":", 1)
                info[k.strip()] = v.strip()
        return res.success, info, res.message


def median(xs):
    s = sorted(xs)
    return s[len(s) // 2] if s else math.nan


def spacings(ts):
    return [b - a for a, b in zip(ts, ts[1:])]
