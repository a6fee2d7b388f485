#!/usr/bin/python3
"""Lockstep through ROS: one `step` call is one control period (the command is
applied once, before the first of exactly K steps, and the reply is the state
at the end); the bound on K and bad commands are refused by name; a huge step
or advance is cancelled by pause, reset or a cancel while /diagnostics keeps
publishing; typed reset and save_checkpoint.  Each method pauses the rig
itself (any order).  No wall-clock duration is asserted (a loaded CI machine
makes any bound flaky): how soon a cancel answers (the bound is 0.5 s) is
printed here for the log and measured by bench/lockstep.py; the wall-clock
limits here are hang guards only."""
import os
import stat
import subprocess
import sys
import threading
import time
import unittest

import actionlib
import rospy
import rostest
from std_srvs.srv import Trigger

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from rig import HANG_S, Rig, wait_until  # noqa: E402

from granular_drag.msg import AdvanceAction, AdvanceGoal, DriveCommand  # noqa: E402
from granular_drag.rig_client import (RigClient, RigError, force, velocity, wait_for_action,  # noqa: E402
                                      wait_for_server)
from granular_drag.srv import Step  # noqa: E402

HUGE = 1000000000  # ~max_step_count in lockstep.test: days of stepping
TRIES = 3          # each interrupt is tried this many times, every try checked


class LockstepTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("test_lockstep")
        cls.rig = Rig()
        cls.client = RigClient()
        cls.dt = cls.client.dt

    def setUp(self):
        self.assertTrue(self.rig.call("pause")[0])

    def test_1_one_call_one_control_period(self):
        d0 = int(self.rig.diagnostics()["advance commands applied"])
        s = self.client.step(None, 1)
        n = 200
        for i in range(n):
            cmd = velocity(0.01 + 0.0001 * i) if i % 2 else force(0.0005 * (i % 7))
            k = 1 + i % 5
            r = self.client.step(cmd, k)
            self.assertEqual(r.steps_done, k)
            self.assertEqual(r.step, s.step + k)
            self.assertAlmostEqual(r.sim_time - s.sim_time, k * self.dt, delta=1e-9 * max(1.0, r.sim_time))
            # the call's command is the drive it ran with
            self.assertEqual(r.mode, "velocity" if i % 2 else "force")
            self.assertAlmostEqual(r.command, cmd.value, places=12)
            if i % 2:
                self.assertAlmostEqual(r.vx, cmd.value, places=12)  # held from its first step
            s = r
        # no command: the drive stays
        r = self.client.step(None, 3)
        self.assertEqual(r.mode, s.mode)
        self.assertEqual(r.command, s.command)
        # every command applied exactly once: the rig counted n (wait for a diagnostics message after the calls)
        d = wait_until(lambda: (lambda d: int(d["advance commands applied"]) >= d0 + n and d)(self.rig.diagnostics()),
                       60, "the diagnostics to count the commands")
        self.assertEqual(int(d["advance commands applied"]), d0 + n)

    def test_2_refusals_name_the_reason(self):
        t = self.client.step(None, 1).sim_time
        step = rospy.ServiceProxy("step", Step)
        r = step(steps=HUGE + 1, command=DriveCommand(mode=DriveCommand.KEEP))
        self.assertFalse(r.success)
        self.assertIn("valid 1 .. %d (~max_step_count)" % HUGE, r.message)
        r = step(steps=0, command=DriveCommand(mode=DriveCommand.KEEP))
        self.assertFalse(r.success)
        r = step(steps=1, command=DriveCommand(mode=9, value=0.0))
        self.assertFalse(r.success)
        self.assertIn("command.mode = 9 is invalid", r.message)
        # ... and its reply carries the rig's state as it is, as every refusal does (it was zeroed)
        self.assertEqual(r.sim_time, t)
        self.assertGreater(r.step, 0)
        self.assertIn("sim_time", r.message)
        r = step(steps=1, command=DriveCommand(mode=DriveCommand.FORCE, value=float("nan")))
        self.assertFalse(r.success)
        self.assertIn("rejected", r.message)
        r = step(steps=1, command=DriveCommand(mode=DriveCommand.VELOCITY, value=11.0))
        self.assertFalse(r.success)
        self.assertEqual(self.client.step(None, 1).sim_time, t + self.dt)  # nothing ran
        # refused while running
        self.assertTrue(self.rig.call("resume")[0])
        r = step(steps=1, command=DriveCommand(mode=DriveCommand.KEEP))
        self.assertFalse(r.success)
        self.assertIn("not paused", r.message)

    def huge_step_then(self, interrupt, expect):
        """A huge step, interrupted: TRIES tries (the latencies printed for the log only)."""
        lat = [self.huge_step_once(interrupt, expect) for _ in range(TRIES)]
        print("%s: the step came back %s s after the interrupt" % (expect, ", ".join("%.3f" % x for x in lat)))

    def huge_step_once(self, interrupt, expect):
        """A huge step in a thread; once it runs, interrupt(); the wall s until its reply."""
        out = {}

        def call():
            out["r"] = rospy.ServiceProxy("step", Step)(steps=HUGE, command=DriveCommand(mode=DriveCommand.KEEP))
            out["t"] = time.time()
        th = threading.Thread(target=call)
        n_diag = len(self.rig.diag.snapshot())
        t_start = self.client.step(None, 1).sim_time
        th.start()
        wait_until(lambda: self.rig.diagnostics()["advance running"] == "True", HANG_S, "the step to run")
        self.rig.wait_sim(t_start + 20.0)  # /clock moves during a step (sim time)
        # /diagnostics keeps publishing while it runs (two more messages, the last one still "running")
        wait_until(lambda: len(self.rig.diag.snapshot()) - n_diag >= 2, HANG_S, "/diagnostics during the step")
        self.assertEqual(self.rig.diagnostics()["advance running"], "True")
        self.assertTrue(th.is_alive())
        t0 = time.time()
        interrupt()
        th.join(HANG_S)
        self.assertFalse(th.is_alive())
        r = out["r"]
        self.assertFalse(r.success)
        self.assertIn(expect, r.message)
        self.assertGreater(r.steps_done, 0)
        self.assertLess(r.steps_done, HUGE)
        # (a message published while the step still ran may arrive after its reply:
        # the next ones must say it ended)
        wait_until(lambda: self.rig.diagnostics()["advance running"] == "False", HANG_S,
                   "the diagnostics to show the step ended")
        return out["t"] - t0

    def test_3_huge_step_cancelled_by_pause(self):
        self.huge_step_then(lambda: self.assertTrue(self.rig.call("pause")[0]), "cancelled by pause")

    def test_4_huge_step_cancelled_by_reset(self):
        self.huge_step_then(lambda: self.assertTrue(self.rig.call("reset")[0]), "cancelled by reset")

    def test_5_advance_action_feedback_and_cancel(self):
        ac = actionlib.SimpleActionClient("advance", AdvanceAction)
        self.assertTrue(wait_for_server(ac, 60.0))
        fb = []
        ac.send_goal(AdvanceGoal(steps=HUGE, command=DriveCommand(mode=DriveCommand.FORCE, value=0.0)),
                     feedback_cb=lambda f: fb.append((f.steps_done, f.sim_time, f.speed)))
        wait_until(lambda: len(fb) >= 3, HANG_S, "three feedback messages")
        done = [f[0] for f in fb]
        self.assertEqual(done, sorted(done))
        self.assertGreater(done[-1], done[0])
        # a second advance while it runs is refused: a step call, and a goal from another client
        # (which actionlib's SimpleActionServer took as preempting the running one)
        with self.assertRaises(RigError):
            self.client.step(None, 1)
        other = actionlib.SimpleActionClient("advance", AdvanceAction)
        self.assertTrue(wait_for_server(other, 60.0))
        other.send_goal(AdvanceGoal(steps=5, command=DriveCommand(mode=DriveCommand.KEEP)))
        self.assertTrue(wait_for_action(other, HANG_S))
        self.assertEqual(other.get_state(), actionlib.GoalStatus.REJECTED)
        self.assertIn("another advance is running", other.get_result().message)
        n = len(fb)
        wait_until(lambda: len(fb) > n + 1, HANG_S, "the first advance to go on")
        self.assertEqual(ac.get_state(), actionlib.GoalStatus.ACTIVE)
        lat = []
        for i in range(TRIES):  # cancel
            if i:
                fb.clear()
                ac.send_goal(AdvanceGoal(steps=HUGE, command=DriveCommand(mode=DriveCommand.KEEP)),
                             feedback_cb=lambda f: fb.append((f.steps_done, f.sim_time, f.speed)))
                wait_until(lambda: len(fb) >= 1, HANG_S, "feedback")
            t0 = time.time()
            ac.cancel_goal()
            self.assertTrue(wait_for_action(ac, HANG_S))  # a hang guard in wall s (sim time races)
            lat.append(time.time() - t0)
            self.assertEqual(ac.get_state(), actionlib.GoalStatus.PREEMPTED)
            r = ac.get_result()
            self.assertTrue(r.cancelled)
            self.assertIn("cancelled by its caller", r.message)
            self.assertLess(r.steps_done, HUGE)  # stopped by the cancel, not run out
        print("advance cancelled: result %s s after the cancel (for the log only)"
              % ", ".join("%.3f" % x for x in lat))
        lat = []
        pause = rospy.ServiceProxy("pause", Trigger)
        for i in range(TRIES):  # by pause too
            fb.clear()
            ac.send_goal(AdvanceGoal(steps=HUGE, command=DriveCommand(mode=DriveCommand.KEEP)),
                         feedback_cb=lambda f: fb.append(f.steps_done))
            wait_until(lambda: len(fb) >= 1, HANG_S, "feedback")
            t0 = time.time()
            self.assertTrue(pause().success)
            self.assertTrue(wait_for_action(ac, HANG_S))  # a hang guard in wall s (sim time races)
            lat.append(time.time() - t0)
            self.assertEqual(ac.get_state(), actionlib.GoalStatus.ABORTED)
            self.assertIn("cancelled by pause", ac.get_result().message)
            self.assertLess(ac.get_result().steps_done, HUGE)
        print("advance paused: result %s s after the pause call (for the log only)"
              % ", ".join("%.3f" % x for x in lat))
        # a short one succeeds with the state at its end
        s = self.client.step(None, 1)
        r = self.client.advance(50, velocity(0.02))
        self.assertEqual(r.steps_done, 50)
        self.assertEqual(r.step, s.step + 50)
        self.assertAlmostEqual(r.vx, 0.02, places=12)

    def test_6_typed_reset_and_checkpoint(self):
        seed, t = self.client.reset(7)
        self.assertEqual(seed, 7)
        seed, t2 = self.client.reset(0)  # 0: the current seed
        self.assertEqual(seed, 7)
        self.assertGreaterEqual(t2, t)
        path = os.path.join(os.environ.get("ROS_HOME", "/tmp"), "lockstep_named.ckpt")
        if os.path.exists(path):
            os.remove(path)
        self.assertEqual(self.client.save(path), path)
        self.assertTrue(os.path.getsize(path) > 0)
        default = self.client.save("")
        self.assertTrue(default.endswith("lockstep_default.ckpt"), default)
        self.assertTrue(os.path.isabs(default), default)  # the node's cwd is not the caller's
        self.assertTrue(os.path.exists(default))
        rel = self.client.save("lockstep_relative.ckpt")  # a relative name: the node's cwd, named absolutely
        self.assertTrue(os.path.isabs(rel), rel)
        self.assertEqual(os.path.basename(rel), "lockstep_relative.ckpt")
        self.assertTrue(os.path.isfile(rel), rel)
        with self.assertRaises(RigError):
            self.client.save("/nonexistent-dir/x.ckpt")
        # a FIFO (or a device: /dev/null as root) is refused and left as it is
        fifo = os.path.join(os.environ.get("ROS_HOME", "/tmp"), "lockstep.fifo")
        if os.path.exists(fifo):
            os.remove(fifo)
        os.mkfifo(fifo)
        try:
            with self.assertRaises(RigError) as c:
                self.client.save(fifo)
            self.assertIn("checkpoint '%s' exists and is a FIFO" % fifo, str(c.exception))
            self.assertTrue(stat.S_ISFIFO(os.stat(fifo).st_mode))
        finally:
            os.remove(fifo)

    def test_7_goals_from_two_clients_back_to_back_all_end(self):
        # two clients send short advances as fast as each gets its result: every goal ends
        # (SUCCEEDED, or REJECTED while the other's runs) and the rig's count grows by exactly the
        # successes; the server's lock and the goals' own never hold each other up (a hang here)
        d0 = int(self.rig.diagnostics()["advances"])
        ends = {"ok": 0, "rejected": 0, "other": []}
        lock = threading.Lock()

        def client(k):
            ac = actionlib.SimpleActionClient("advance", AdvanceAction)
            if not wait_for_server(ac, 60.0):
                with lock:
                    ends["other"].append("no server")
                return
            for _ in range(25):
                ac.send_goal(AdvanceGoal(steps=5, command=DriveCommand(mode=DriveCommand.KEEP)))
                if not wait_for_action(ac, HANG_S):
                    with lock:
                        ends["other"].append("client %d: a goal never ended" % k)
                    return
                st = ac.get_state()
                with lock:
                    if st == actionlib.GoalStatus.SUCCEEDED:
                        ends["ok"] += 1
                    elif st == actionlib.GoalStatus.REJECTED:
                        ends["rejected"] += 1
                    else:
                        ends["other"].append(st)

        threads = [threading.Thread(target=client, args=(k,)) for k in (1, 2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(2 * HANG_S)
        self.assertEqual(ends["other"], [])
        self.assertEqual(ends["ok"] + ends["rejected"], 50)
        self.assertGreaterEqual(ends["ok"], 1)  # a rejection only ever meets a goal that runs (and succeeds)
        d = wait_until(lambda: (lambda d: int(d["advances"]) >= d0 + ends["ok"] and d)(self.rig.diagnostics()),
                       HANG_S, "the diagnostics to count the advances")
        self.assertEqual(int(d["advances"]), d0 + ends["ok"])

    def test_9_goals_the_rig_would_refuse_are_rejected(self):
        # every goal the rig cannot run is REJECTED at once with the reason, nothing run: an unknown
        # mode was, while 0 steps, too many steps and NaN or out-of-range values were accepted and
        # then ABORTED
        t = self.client.step(None, 1).sim_time
        ac = actionlib.SimpleActionClient("advance", AdvanceAction)
        self.assertTrue(wait_for_server(ac, 60.0))
        for goal, why in ((AdvanceGoal(steps=0, command=DriveCommand(mode=DriveCommand.KEEP)),
                           "steps = 0 is out of range"),
                          (AdvanceGoal(steps=HUGE + 1, command=DriveCommand(mode=DriveCommand.KEEP)),
                           "is above the bound of one call"),
                          (AdvanceGoal(steps=5, command=DriveCommand(mode=DriveCommand.FORCE, value=float("nan"))),
                           "force command nan rejected"),
                          (AdvanceGoal(steps=5, command=DriveCommand(mode=DriveCommand.FORCE, value=0.1000001)),
                           "force command 0.1000001 rejected: valid finite values in [-0.1, 0.1] kn d"),
                          (AdvanceGoal(steps=5, command=DriveCommand(mode=9, value=0.0)), "mode")):
            ac.send_goal(goal)
            self.assertTrue(wait_for_action(ac, HANG_S))
            self.assertEqual(ac.get_state(), actionlib.GoalStatus.REJECTED, why)
            self.assertIn(why, ac.get_result().message)
        self.assertAlmostEqual(self.client.step(None, 1).sim_time, t + self.dt, delta=1e-9 * max(1.0, t))  # nothing ran

    def test_8_a_fresh_client_advances_at_once_and_a_timed_out_advance_is_cancelled(self):
        # RigClient.advance straight after init_node: actionlib's own wait_for_server took its deadline
        # at ROS time 0 (no /clock yet), so the first /clock, here past 60 t0, ended the wait before the
        # connection and advance raised "no advance action server" (4 of 4 tries of the audit); and an
        # advance that timed out left its goal running, so every step after it was refused
        s = self.client.step(None, self.client.steps_for(70.0))
        self.assertGreater(s.sim_time, 60.0)
        child = (
            "import rospy\n"
            "from granular_drag.rig_client import RigClient, RigError, velocity\n"
            "rospy.init_node('fresh_client', anonymous=True)\n"
            "rig = RigClient()\n"
            "print('steps_done', rig.advance(20, velocity(0.01)).steps_done)\n"
            "try:\n"
            "    rig.advance(%d, None, timeout=0.5)\n"
            "except RigError as e:\n"
            "    print('refused:', e)\n"
            "print('then', rig.step(None, 3).steps_done)\n" % HUGE)
        r = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=HANG_S)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("steps_done 20\n", r.stdout)
        self.assertIn("refused: advance: no result within 0.5 s (wall time); the goal was cancelled", r.stdout)
        self.assertIn("then 3\n", r.stdout)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_lockstep", LockstepTest)
