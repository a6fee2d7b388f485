"""RigClient: a controls engineer's handle on the rig, through ROS only.

    rospy.init_node("my_controller")
    rig = RigClient()                       # the rig in this node's namespace
    rig.pause()
    s = rig.step(force(0.03), k=6)          # one control period: command, 6 steps, state
    s.sim_time, s.vx, s.drag                # [t0], [d/t0], [kn d] (drag = -fx)
    rig.reset(seed=7); rig.save("/tmp/run.ckpt")

Every `step` is one atomic control period on the rig's sim thread (the
granular_drag/Step service): the command is applied at the step boundary
before the first of the k steps, and the reply is the state after the last.
Commands: force(F) [kn d], velocity(v) [d/t0], held(), or None (keep the drive)."""
import collections
import math
import threading
import time

import actionlib
import rosgraph
import rospy
from std_srvs.srv import Trigger

from granular_drag.msg import AdvanceAction, AdvanceGoal, DriveCommand
from granular_drag.srv import Reset, SaveCheckpoint, Step



def wait_for_action(client, timeout=None):
    """Waits for a SimpleActionClient's goal to finish, in wall seconds (None: forever).

    actionlib's own wait_for_result counts ROS time, and under /use_sim_time
    that is the rig's sim time, which an advance races through far faster
    than the wall clock: a 180 s timeout there can be 0.3 s of wall time.
    Returns True when the goal is done."""
    end = None if timeout is None else time.time() + timeout
    while client.simple_state != actionlib.SimpleGoalState.DONE:
        if rospy.is_shutdown() or (end is not None and time.time() > end):
            return False
        time.sleep(0.01)
    return True


def wait_for_server(client, timeout=60.0):
    """Waits up to `timeout` wall seconds for an action client's server; True once connected.

    actionlib's own wait_for_server(timeout) counts ROS time as well: its
    deadline is taken at the ROS time of the call, which is 0 before the
    first /clock arrives, so the first /clock (thousands of t0 on a rig
    that has run) ended the wait at once, before the connection was made;
    and on a paused rig, whose /clock stands still, the deadline never
    comes.  Its wait without a timeout ends only on a connection or at
    shutdown: it runs in a thread here, timed by the wall clock."""
    done = []
    t = threading.Thread(target=lambda: done.append(client.wait_for_server()), daemon=True)
    t.start()
    t.join(timeout)
    return bool(done and done[0])


class RigError(RuntimeError):
    """The rig refused a call (its message says why)."""


RigState = collections.namedtuple(
    "RigState", "sim_time step steps_done x y theta vx vy w fx fy torque mode command drag")


def force(f):
    """Force mode with F_drag = f along +x [kn d]."""
    return DriveCommand(mode=DriveCommand.FORCE, value=float(f))


def velocity(v):
    """Velocity mode: v_x held at v [d/t0]."""
    return DriveCommand(mode=DriveCommand.VELOCITY, value=float(v))


def held():
    """The intruder held in place."""
    return DriveCommand(mode=DriveCommand.HELD, value=0.0)


def _state(r):
    i = r.intruder
    return RigState(r.sim_time, r.step, r.steps_done, i.x, i.y, i.theta, i.vx, i.vy, i.w,
                    i.fx, i.fy, i.torque, i.mode, i.command, -i.fx)


def _provider(service):
    """The name of the node that offers `service` (a resolved name), from the master."""
    _, _, services = rosgraph.Master(rospy.get_name()).getSystemState()
    for name, nodes in services:
        if name == service and nodes:
            return nodes[0]
    raise RigError("no node offers %s" % service)


class RigClient:
    """The rig's services in namespace `ns` ("" = this node's namespace).

    node: the rig node's name (for its ~dt parameter); None: the node that
    offers the step service, whatever it is named (drag.launch names it
    granular_drag, a plain rosrun granular_drag_node)."""

    def __init__(self, ns="", node=None, timeout=60.0):
        self.ns = (ns.rstrip("/") + "/") if ns else ""
        for name in ("step", "reset", "save_checkpoint", "pause", "resume"):
            try:
                rospy.wait_for_service(self.ns + name, timeout=timeout)
            except rospy.ROSException:
                raise RigError("no rig in namespace '%s': its service %s did not appear within %g s (start one: "
                               "roslaunch granular_drag drag.launch start_paused:=true real_time_factor:=0)"
                               % (self.ns or "/", rospy.resolve_name(self.ns + name), timeout)) from None
        self._step = rospy.ServiceProxy(self.ns + "step", Step, persistent=True)
        self._reset = rospy.ServiceProxy(self.ns + "reset", Reset)
        self._save = rospy.ServiceProxy(self.ns + "save_checkpoint", SaveCheckpoint)
        self._pause = rospy.ServiceProxy(self.ns + "pause", Trigger)
        self._resume = rospy.ServiceProxy(self.ns + "resume", Trigger)
        if node is None:
            node = _provider(rospy.resolve_name(self.ns + "step"))
            self.dt = rospy.get_param(node + "/dt")
        else:
            self.dt = rospy.get_param(self.ns + node + "/dt")
        self.commands_sent = 0   # step calls that carried a command (and succeeded)
        self.steps_called = 0
        self._last = None
        self._action = None

    # ---- lockstep
    def step(self, command=None, k=1):
        """One control period: `command` (None: keep the drive) then k steps; the state at the end."""
        cmd = command if command is not None else DriveCommand(mode=DriveCommand.KEEP)
        try:
            r = self._step(steps=int(k), command=cmd)
        except rospy.ServiceException:  # a persistent connection lost (e.g. the node restarted): once more
            self._step = rospy.ServiceProxy(self.ns + "step", Step, persistent=True)
            r = self._step(steps=int(k), command=cmd)
        if not r.success:
            raise RigError(r.message)
        self.steps_called += 1
        if command is not None and command.mode != DriveCommand.KEEP:
            self.commands_sent += 1
        self._last = _state(r)
        return self._last

    def steps_for(self, t):
        """Whole steps closest to t of sim time [t0] (>= 1)."""
        return max(1, int(round(t / self.dt)))

    def advance(self, k, command=None, feedback=None, timeout=None):
        """A long advance through the `advance` action; feedback(fb) about 10 times a wall second.
        timeout: wall seconds (None: wait as long as it takes)."""
        if self._action is None:
            self._action = actionlib.SimpleActionClient(self.ns + "advance", AdvanceAction)
            if not wait_for_server(self._action, 60.0):
                self._action = None
                raise RigError("no advance action server within 60 s (wall time)")
        cmd = command if command is not None else DriveCommand(mode=DriveCommand.KEEP)
        self._action.send_goal(AdvanceGoal(steps=int(k), command=cmd), feedback_cb=feedback)
        if not wait_for_action(self._action, timeout):
            # the goal would go on running, and every step after it be refused
            # ("another advance is running"): cancelled, and its end awaited
            self._action.cancel_goal()
            wait_for_action(self._action, 60.0)
            raise RigError("advance: no result within %g s (wall time); the goal was cancelled" % timeout
                           if timeout is not None else "advance: stopped at shutdown")
        r = self._action.get_result()
        if r is None or not r.success:
            raise RigError(r.message if r else "advance: no result")
        self._last = _state(r)
        return self._last

    def state(self):
        """The state after the last step (one 1-step call without a command if none yet)."""
        return self._last if self._last is not None else self.step(None, 1)

    # ---- the rest
    def reset(self, seed=0):
        """A new packing from `seed` (0: the current seed); returns (seed, sim_time)."""
        r = self._reset(seed=int(seed))
        if not r.success:
            raise RigError(r.message)
        self._last = None
        return r.seed, r.sim_time

    def save(self, path=""):
        """A checkpoint to `path` (empty: the node's ~checkpoint_path); returns the file written."""
        r = self._save(path=path)
        if not r.success:
            raise RigError(r.message)
        return r.path

    def pause(self):
        r = self._pause()
        if not r.success:
            raise RigError(r.message)

    def resume(self):
        r = self._resume()
        if not r.success:
            raise RigError(r.message)

    def close(self):
        self._step.close()


def mean(xs):
    xs = list(xs)
    return sum(xs) / len(xs) if xs else math.nan
