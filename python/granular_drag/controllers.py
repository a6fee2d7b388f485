"""Controllers in the box, each over a RigClient in lockstep (rig paused; one
Step call per control period, so no command is ever lost or late):

  pi_speed(rig, target, ...)       hold v_x at `target` with drag_force (PI)
  force_ramp(rig, ...)             quasi-static force ramp: the yield force
  velocity_drag(rig, v, ...)       velocity-controlled drag, logging the load cell

Speeds are measured from the unwrapped position over each period (the mean
speed of that period, not a sample of the noisy instantaneous v_x).  Units:
forces kn d, speeds d/t0, times t0 of sim time."""
import csv
import io
import math
import os
import sys
import time

import rospy

from granular_drag import checks
from granular_drag.rig_client import force, held, velocity


def init_node(name):
    """rospy.init_node(name, anonymous=True) once the master answers.  rospy
    alone waits for a missing master silently in init_node (reading
    /use_sim_time), and a Ctrl-C there takes ~5 s and ends in a
    ROSInitException; here the wait is said in one line and polled, so
    Ctrl-C ends it at once (run_example: status 130)."""
    import rosgraph
    if not rosgraph.is_master_online():
        sys.stderr.write("%s: waiting for the ROS master at %s (start the rig: roslaunch granular_drag "
                         "drag.launch ...; Ctrl-C gives up)\n" % (name, rosgraph.get_master_uri()))
        while not rosgraph.is_master_online():
            time.sleep(0.2)
    rospy.init_node(name, anonymous=True)


def run_example(main, name):
    """An example's entry point: its exit status, a refusal by the rig as one
    line (`name: ...`, status 1) instead of a traceback, Ctrl-C as status 130."""
    from granular_drag.rig_client import RigError
    try:
        return main()
    except RigError as e:
        sys.stderr.write("%s: %s\n" % (name, e))
        return 1
    except (KeyboardInterrupt, rospy.ROSInterruptException):
        sys.stderr.write("%s: interrupted\n" % name)
        return 130
    except rospy.ROSInitException as e:  # no master: rospy.init_node cannot read /use_sim_time
        sys.stderr.write("%s: cannot start a ROS node (%s): is a master running at ROS_MASTER_URI=%s? "
                         "Start the rig first (roslaunch granular_drag drag.launch ...)\n"
                         % (name, e, os.environ.get("ROS_MASTER_URI", "(unset)")))
        return 1


class PI:
    """u = kp e + ki int(e dt), clamped to [u_min, u_max] with a conditional
    integrator (no wind-up while clamped in the direction of the error)."""

    def __init__(self, kp, ki, u_min, u_max, u0=0.0):
        self.kp, self.ki, self.u_min, self.u_max = kp, ki, u_min, u_max
        self.i = u0  # the integral term, in units of u (starts at the feed-forward)

    def update(self, e, dt):
        u_free = self.i + self.kp * e + self.ki * e * dt
        if (u_free < self.u_max or e < 0) and (u_free > self.u_min or e > 0):
            self.i += self.ki * e * dt
        return min(self.u_max, max(self.u_min, self.i + self.kp * e))


def pi_speed(rig, target=0.03, duration=1000.0, period=0.5, kp=0.5, ki=0.05, f0=None, f_max=0.1, log=None):
    """Holds the intruder's mean speed at `target` [d/t0] with the drag force.

    One Step per control period (`period` t0 of sim time, a whole number of
    steps): apply F, advance, read x; e = target - (period's mean speed).
    f0: the starting force (None: the rig's current command).  Returns the
    list of (t, v_period, F) and the number of commands sent."""
    k = rig.steps_for(period)
    s = rig.step(None, 1)
    F = s.command if f0 is None else f0
    pi = PI(kp, ki, 0.0, f_max, u0=F)
    rows = []
    sent0 = rig.commands_sent
    t_end = s.sim_time + duration
    while s.sim_time < t_end - 1e-9:
        prev = s
        s = rig.step(force(F), k)
        v = (s.x - prev.x) / (s.sim_time - prev.sim_time)
        rows.append((s.sim_time, v, F))
        if log:
            log(s, v, F)
        F = pi.update(target - v, s.sim_time - prev.sim_time)
    return rows, rig.commands_sent - sent0


def force_ramp(rig, f_start=0.0, f_step=0.001, f_max=0.1, hold=20.0, v_yield=0.002, log=None):
    """Raises F in steps of f_step, holding each for `hold` t0; the intruder's
    mean speed over the second half of each hold is compared with v_yield
    [d/t0], starting from rest (one step held).  Returns (yield force or
    None, [(F, mean speed), ...]): the first
    F whose mean speed exceeds v_yield."""
    half = rig.steps_for(hold / 2)
    rig.step(held(), 1)  # from rest, whatever drove the intruder before
    table = []
    n = 0
    F = f_start
    while F <= f_max + 1e-12:
        F = min(F, f_max)  # never above the rig's bound by a rounding (~max_drag_force, 0.1 by default)
        rig.step(force(F), half)             # settle at the new force
        a = rig.step(None, 1)
        b = rig.step(None, half)             # measure
        v = (b.x - a.x) / (b.sim_time - a.sim_time)
        table.append((F, v))
        if log:
            log(F, v)
        if v > v_yield:
            return F, table
        n += 1
        F = f_start + n * f_step
    return None, table


def velocity_drag(rig, v=0.1, duration=50.0, period=0.5, csv_path=None):
    """Drags the intruder at v_x = v [d/t0] for `duration` t0, logging the
    load cell once per control period.  Returns the rows (t, x, vx, fx, fy,
    torque, drag = -fx); written to csv_path when given."""
    k = rig.steps_for(period)
    rows = []
    s = rig.step(velocity(v), k)
    t_end = s.sim_time + duration
    rows.append((s.sim_time, s.x, s.vx, s.fx, s.fy, s.torque, s.drag))
    while s.sim_time < t_end - 1e-9:
        s = rig.step(None, k)
        rows.append((s.sim_time, s.x, s.vx, s.fx, s.fy, s.torque, s.drag))
    if csv_path:
        text = io.StringIO()
        w = csv.writer(text)
        w.writerow(["t", "x", "vx", "fx", "fy", "torque", "drag"])
        w.writerows(rows)
        checks.write_whole(csv_path, text.getvalue(), "velocity_drag")
    return rows


def mean(xs):
    xs = list(xs)
    return sum(xs) / len(xs) if xs else math.nan


def advance_commands(ns="", node="granular_drag", timeout=10.0):
    """The rig's "advance commands applied" counter from the next /diagnostics
    message (None if none comes within `timeout` wall s)."""
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    try:
        m = rospy.wait_for_message("/diagnostics", DiagnosticArray, timeout=timeout)
    except rospy.ROSException:
        return None
    want = ((ns.strip("/") + "/") if ns.strip("/") else "") + node + ": rig"  # diagnostic_updater's name
    for st in m.status:
        if st.name.lstrip("/") == want or (not ns and st.name.endswith(": rig")):
            for kv in st.values:
                if kv.key == "advance commands applied":
                    return int(kv.value)
    return None
