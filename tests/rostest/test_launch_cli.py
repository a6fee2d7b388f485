#!/usr/bin/python3
"""drag.launch from the command line, as a user runs it: a bad scene
parameter stops the node with a ROS_FATAL naming it; an unknown private parameter
is ignored with a WARN naming what was meant; Ctrl-C while packing stops
the packing, SIGTERM is a clean shutdown; record:=true writes a
bag that rosbag info and the Python rosbag API read after SIGINT, with the
rig's topics, types and message counts.  Waits are on the rig's sim time
(read from /clock); wall-clock timeouts are hang guards only."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import rosbag
import rospkg
import rostest
# kill_launch(p), for a launch a failed or hung test leaves: SIGINT first, so
# that roslaunch stops its master and nodes (it starts each in a session of
# its own), SIGKILL only if it does not end in 60 s
from granular_drag.processes import free_port, stop as kill_launch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rig  # noqa: E402,F401  (GD_TEST_ORDER=reverse runs the methods backwards)

PKG = rospkg.RosPack().get_path("granular_drag")
SMALL = os.path.join(PKG, "tests", "rostest", "small_scene.yaml")


def roslaunch(*args, port=None, launch=("granular_drag", "drag.launch")):
    port = port or free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
    return subprocess.Popen(["roslaunch", "-p", str(port)] + list(launch) + list(args),
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def run_to_exit(*args, timeout=60, launch=("granular_drag", "drag.launch")):
    """roslaunch that is expected to stop by itself (a refused start-up): its output."""
    p = roslaunch(*args, launch=launch)
    try:
        return p.communicate(timeout=timeout)[0]
    finally:
        if p.poll() is None:
            kill_launch(p)


def ros_cmd(port, *cmd, timeout=30):
    env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
    return subprocess.run(list(cmd), env=env, capture_output=True, text=True, timeout=timeout)


def wait_service(port, name, timeout=60):
    t0 = time.time()
    while time.time() - t0 < timeout:
        r = ros_cmd(port, "rosservice", "list")
        if name in r.stdout.split():
            return True
        time.sleep(0.5)
    return False


HANG_S = 180.0


def wait_sim_time(port, t, timeout=HANG_S):
    """Wait until the rig's /clock reads at least t (sim time, t0); False on a hang."""
    t_end = time.time() + timeout
    while time.time() < t_end:
        r = ros_cmd(port, "rostopic", "echo", "-n", "1", "/clock/clock/secs")
        try:
            if r.returncode == 0 and int(r.stdout.split()[0]) >= t:
                return True
        except (ValueError, IndexError):
            pass
        time.sleep(0.5)
    return False


def stop(p):
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            return p.communicate(timeout=60)[0]
        except subprocess.TimeoutExpired:
            kill_launch(p)
    return p.communicate()[0] if p.stdout else ""


class Lines:
    """A process's output, read by a thread as it comes (for waits on a line)."""

    def __init__(self, p):
        self.lines = []
        self.thread = threading.Thread(target=lambda: self.lines.extend(iter(p.stdout.readline, "")), daemon=True)
        self.thread.start()

    def wait_for(self, text, timeout=HANG_S):
        t_end = time.time() + timeout
        while time.time() < t_end:
            if any(text in line for line in list(self.lines)):
                return True
            time.sleep(0.2)
        return False

    def text(self):
        self.thread.join(60)
        return "".join(self.lines)


class LaunchCliTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="gd_rostest_")
        self.addCleanup(shutil.rmtree, self.tmp, ignore_errors=True)

    def small_launch(self, name, **params):
        """A launch file of drag.launch on the small bed with the node's private `params` set."""
        path = os.path.join(self.tmp, name)
        with open(path, "w") as f:
            f.write('<launch>\n  <include file="$(find granular_drag)/launch/drag.launch">\n'
                    '    <arg name="scene_overrides" value="%s"/>\n  </include>\n' % SMALL)
            for k, v in params.items():
                f.write('  <param name="/granular_drag/%s" value="%s"/>\n' % (k, v))
            f.write('</launch>\n')
        return path

    def sigint_after(self, p, line, before=None):
        """Ctrl-C to p once `line` is in its output (and `before()` has run): its whole output."""
        out = Lines(p)
        try:
            self.assertTrue(out.wait_for(line), "no line '%s'" % line)
            if before:
                before()
            p.send_signal(signal.SIGINT)
            p.wait(timeout=HANG_S)
        finally:
            if p.poll() is None:
                kill_launch(p)
        return out.text()

    def bad_scene(self, text, must_contain):
        path = os.path.join(self.tmp, "bad.yaml")
        with open(path, "w") as f:
            f.write(text)
        self.assertRefused(run_to_exit("scene_overrides:=" + path), must_contain)

    def assertRefused(self, out, must_contain, msg=None):
        self.assertIn("FATAL", out, msg)
        for s in must_contain:
            self.assertIn(s, out, msg)
        self.assertIn("process has died", out, msg)

    def test_bad_scene_range(self):
        self.bad_scene("phi: 0.95\n", ["phi = 0.95 is out of range", "(0.05, 0.835]"])

    def test_bad_scene_type(self):
        self.bad_scene("grains:\n  n: many\n", ["~scene/grains/n", "grains.n"])

    def test_bad_node_parameter(self):
        # a node parameter out of its range stops start-up, naming it, its value and the range
        for arg, must in (("clock_max_wall_rate:=-1", "invalid parameter ~clock_max_wall_rate = -1: valid (0, 1e6]"),
                          ("marker_max_wall_rate:=0", "invalid parameter ~marker_max_wall_rate = 0: valid (0, 1e3]"),
                          # an output is checked at start-up, not at the first save_checkpoint
                          ("checkpoint_path:=/dev/null", "invalid parameter ~checkpoint_path = '/dev/null': "
                                                         "checkpoint '/dev/null' exists and is a character device"),
                          # frames are names: one with a space and a '!' made 'bad name!/bed'
                          ("frame_prefix:=bad name!", "invalid parameter ~frame_prefix = 'bad name!': "
                                                      "not a valid ROS name"),
                          # long values are cut in the message (a 1 MB one was echoed whole), and a
                          # frame prefix, which goes into every message, is bounded
                          ("frame_prefix:=" + "f" * 300, "invalid parameter ~frame_prefix = '" + "f" * 80 +
                           "... (300 characters)': 300 characters, at most 256"),
                          ("marker_color:=" + "c" * 300, "invalid parameter ~marker_color = '" + "c" * 80 +
                           "... (300 characters)': valid speed, pressure")):
            self.assertRefused(run_to_exit(arg), [must], arg)
        # a control period shorter than one step (dt = 0.0891 t0 in the paper scene)
        self.assertRefused(run_to_exit("sync_mode:=true", "sync_period:=0.01"),
                           ["invalid parameter ~sync_period = 0.01: below one step: at least dt = 0.0891043 t0"])

    def test_an_earlier_launchs_parameters_do_not_carry_over(self):
        # drag.launch clears the node's private parameters: on a long-lived master, what a launch before
        # left there (here a bad ~frame_prefix and a record:=true run's ~wait_for_subscribers) had stopped
        # the next launch with a FATAL, or held its rig for the subscribers of a recorder it no longer starts
        port = free_port()
        env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
        core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        try:
            t_end = time.time() + HANG_S
            while ros_cmd(port, "rosparam", "set", "/granular_drag/frame_prefix", "a%b").returncode != 0:
                self.assertLess(time.time(), t_end, "no master")
                time.sleep(0.5)
            self.assertEqual(ros_cmd(port, "rosparam", "set", "/granular_drag/wait_for_subscribers",
                                     "[intruder/velocity]").returncode, 0)
            p = roslaunch("scene_overrides:=" + SMALL, port=port)
            try:
                self.assertTrue(wait_sim_time(port, 5), "the rig did not run")
            finally:
                out = stop(p)
            self.assertNotIn("frame_prefix", out)
            self.assertNotIn("waiting for the subscribers", out)
        finally:
            kill_launch(core)

    def test_record_to_a_bad_path_ends_the_launch(self):
        # a recording that cannot start does not leave the rig running unrecorded
        out = run_to_exit("scene_overrides:=" + SMALL, "record:=true",
                          "bag:=" + os.path.join(self.tmp, "no_such_dir", "run.bag"))
        self.assertIn("record_bag: cannot write the bag " + os.path.join(self.tmp, "no_such_dir", "run.bag.active"),
                      out)
        self.assertRegex(out, r"REQUIRED process \[record-\d+\] has died")

    def test_rigs_in_namespaces_record_bags_of_their_own(self):
        # two rigs with record:=true in other namespaces, one master and one ROS_HOME: each bag is
        # named by its rig's namespace (they had both written granular_drag.bag, interleaved into a
        # bag neither could read), and a third launch naming a bag being recorded ends, saying whose
        port = free_port()
        env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port, ROS_HOME=self.tmp)
        core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        rigs, logs = [], []
        try:
            t_end = time.time() + HANG_S
            while ros_cmd(port, "rosparam", "list").returncode != 0:  # one master for all, up first
                self.assertLess(time.time(), t_end, "no master")
                time.sleep(0.5)
            for ns, clock in (("rigA", "true"), ("rigB", "false")):
                rigs.append(subprocess.Popen(
                    ["roslaunch", "-p", str(port), "granular_drag", "drag.launch", "scene_overrides:=" + SMALL,
                     "record:=true", "real_time_factor:=20", "publish_clock:=" + clock],
                    env=dict(env, ROS_NAMESPACE=ns), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
                logs.append(Lines(rigs[-1]))
            self.assertTrue(wait_sim_time(port, 20), "the rigs did not run")
            third = subprocess.run(
                ["roslaunch", "-p", str(port), "granular_drag", "drag.launch", "scene_overrides:=" + SMALL,
                 "record:=true", "bag:=rigA.granular_drag.bag", "node_name:=other", "publish_clock:=false"],
                env=dict(env, ROS_NAMESPACE="rigC"), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                timeout=HANG_S)
            self.assertIn("record_bag: rigA.granular_drag.bag is being recorded by another rig's launch", third.stdout)
            self.assertRegex(third.stdout, r"REQUIRED process \[rigC/record-\d+\] has died")
            for r in rigs:
                r.send_signal(signal.SIGINT)
            for r in rigs:
                r.wait(timeout=60)
            outs = [log.text() for log in logs]
        finally:
            for r in rigs:
                if r.poll() is None:
                    kill_launch(r)
            kill_launch(core)
        for ns, out in zip(("rigA", "rigB"), outs):
            with rosbag.Bag(os.path.join(self.tmp, ns + ".granular_drag.bag")) as b:
                frames = set()
                for _, m, _ in b.read_messages(topics=["/tf"]):
                    frames.update(t.child_frame_id for t in m.transforms)
                n = b.get_message_count(topic_filters=["intruder/velocity"])
            self.assertGreater(n, 0, out)
            self.assertIn(ns + "/intruder", frames, out)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "granular_drag.bag")))

    def test_main_job_with_a_refused_scene_says_why(self):
        # scripts/rig_run.py (the quick start's main job): the node's FATAL, in one message, exit 1
        bad = os.path.join(self.tmp, "bad.yaml")
        with open(bad, "w") as f:
            f.write("phi: 0.95\n")
        r = subprocess.run([sys.executable, os.path.join(PKG, "scripts", "rig_run.py"), "--scene", bad, "--no-rviz",
                            "--out", os.path.join(self.tmp, "out")], capture_output=True, text=True, timeout=HANG_S,
                           env=dict(os.environ, ROS_HOME=self.tmp))
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        self.assertIn("rig_run: roslaunch ended early", r.stderr)
        self.assertIn("phi = 0.95 is out of range: valid (0.05, 0.835]", r.stderr)
        self.assertNotIn("Traceback", r.stderr)

    def test_record_misses_nothing_at_full_speed(self):
        # record:=true: the rig starts only once rosbag is connected on every recorded topic
        # (~wait_for_subscribers), so a rig running as fast as possible loses nothing at the start
        # (a recorder that had only registered with the master lost the first ~3500 t0 here)
        bag = os.path.join(self.tmp, "fast.bag")
        port = free_port()
        p = roslaunch("scene_overrides:=" + SMALL, "record:=true", "bag:=" + bag, "real_time_factor:=0", port=port)
        try:
            self.assertTrue(wait_sim_time(port, 100), "sim time did not reach 100 t0")
            p.send_signal(signal.SIGINT)
            out, _ = p.communicate(timeout=60)
        finally:
            if p.poll() is None:
                kill_launch(p)
        with rosbag.Bag(bag) as b:
            first = {t: next(iter(b.read_messages(topics=[t])), None)
                     for t in ("intruder/velocity", "intruder/pose", "intruder/wrench", "stress_grid", "scene", "/tf")}
        for t, m in first.items():
            self.assertIsNotNone(m, t)
        # samples every 0.5 t0 (velocity_rate 2) and a stress window every 2 t0 from t = 0: the first of each
        self.assertLess(first["intruder/velocity"].message.header.stamp.to_sec(), 0.5 + 0.2)
        self.assertLess(first["intruder/wrench"].message.header.stamp.to_sec(), 0.5 + 0.2)
        self.assertLess(first["stress_grid"].message.header.stamp.to_sec(), 2.0 + 0.2)
        self.assertLess(first["/tf"].message.transforms[0].header.stamp.to_sec(), 0.5 + 0.2)
        self.assertIn("every subscriber connected after", out)

    def test_main_job_records_from_the_first_step(self):
        # scripts/rig_run.py (the quick start's main job) on the rig at 50 t0 per wall second: the bag
        # holds the whole run, from the first velocity sample on (the recorder that had only registered
        # with the master lost its first 4-8 t0)
        out = os.path.join(self.tmp, "out")
        r = subprocess.run([sys.executable, os.path.join(PKG, "scripts", "rig_run.py"), "--scene", SMALL, "--no-rviz",
                            "--time", "10", "--out", out], capture_output=True, text=True, timeout=HANG_S,
                           env=dict(os.environ, ROS_HOME=self.tmp))
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        m = re.search(r"running free 10 t0 at 50 t0 per wall second \(from t = (\S+) t0\)", r.stdout)
        self.assertIsNotNone(m, r.stdout)
        t_start = float(m.group(1))
        # it ends where asked, within one step (dt = 0.089 t0 on this bed): free at the pace, the last
        # ~10 t0 in lockstep (it had paused up to ~5 t0 late)
        done = re.search(r"== done: t = (\S+) t0", r.stdout)
        self.assertIsNotNone(done, r.stdout)
        self.assertLessEqual(abs(float(done.group(1)) - (t_start + 10.0)), 0.09, r.stdout)
        with rosbag.Bag(os.path.join(out, "run.bag")) as b:
            v = [msg.header.stamp.to_sec() for _, msg, _ in b.read_messages(topics=["intruder/velocity"])]
        self.assertLessEqual(v[0], t_start + 0.5 + 1e-9, v[:3])  # the first sample: one period after the start
        self.assertGreaterEqual(len(v), 20)
        # a run folder as a sweep's: the offline analysis (scripts/analysis/report.py) takes complete runs
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        self.assertIs(summary["complete"], True)
        self.assertIs(summary["interrupted"], False)

    def test_main_job_interrupted_while_the_rig_starts(self):
        # Ctrl-C before the rig runs: one line saying nothing was run, the launch stopped, status 130
        p = subprocess.Popen([sys.executable, os.path.join(PKG, "scripts", "rig_run.py"), "--scene", SMALL,
                              "--no-rviz", "--out", os.path.join(self.tmp, "out")], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, env=dict(os.environ, ROS_HOME=self.tmp),
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        text = self.sigint_after(p, "== rig: roslaunch granular_drag drag.launch")
        self.assertEqual(p.returncode, 130, text)
        self.assertIn("== interrupted while the rig started: nothing was run; stopping the launch", text)
        self.assertNotIn("Traceback", text)

    def test_bad_topic_to_wait_for_is_named(self):
        launch = self.small_launch("wait.launch", wait_for_subscribers="intruder/velocity 9lives")
        out = run_to_exit(launch=(launch,))
        self.assertIn("invalid parameter ~wait_for_subscribers = 'intruder/velocity 9lives': '9lives' is not a "
                      "topic name", out)
        self.assertNotIn("packing of", out)  # refused before the packing

    def test_unknown_parameter_is_named(self):
        # private parameters the node does not know are ignored, each with a
        # WARN saying what was meant; the node runs on
        launch = self.small_launch("extra.launch", drag_force="0.05", real_time_factr="2.0")
        port = free_port()
        p = roslaunch(port=port, launch=(launch,))
        try:
            self.assertTrue(wait_service(port, "/save_checkpoint"), "the node did not come up")
        finally:
            out = stop(p)
        self.assertIn("unknown parameter ~drag_force ignored: scene keys go under ~scene/, as ~scene/drag_force",
                      out)
        self.assertIn("unknown parameter ~real_time_factr ignored: did you mean ~real_time_factor?", out)
        self.assertNotIn("FATAL", out)
        # the parameters drag.launch sets are all known: no such WARN
        self.assertEqual(out.count("unknown parameter"), 2, out[-3000:])

    def test_sigint_while_packing(self):
        # Ctrl-C while a large bed packs (5e5 grains: ~17 s here) stops the
        # packing at its next poll: the node says so and exits cleanly, and
        # roslaunch has no reason to escalate to SIGTERM
        big = os.path.join(self.tmp, "big.yaml")
        with open(big, "w") as f:
            f.write("grains:\n  n: 500000\n")
        bag = os.path.join(self.tmp, "packing.bag")
        text = self.sigint_after(roslaunch("scene_overrides:=" + big, "record:=true", "bag:=" + bag), "packing: ")
        self.assertIn("shut down while packing: nothing was simulated", text)
        self.assertNotIn("grains ready", text)
        self.assertNotIn("escalating", text)
        # the recorder leaves a bag rosbag reads, or none: never an unreadable .active (its lock had
        # left an empty one when rosbag had not written yet)
        self.assertFalse(os.path.exists(bag + ".active"), os.listdir(self.tmp))
        if os.path.exists(bag):
            with rosbag.Bag(bag) as b:
                self.assertEqual(b.get_message_count(), 0)

    def test_sigint_while_waiting_for_subscribers(self):
        # a topic nobody subscribes to: the rig waits (saying so) and Ctrl-C ends the wait at its
        # next 50 ms poll, a clean shutdown with the rig never started
        launch = self.small_launch("nobody.launch", wait_for_subscribers="nobody_listens")
        port = free_port()

        def diagnostics_say_waiting():
            diag = ros_cmd(port, "rostopic", "echo", "-n", "1", "/diagnostics/status[0]/message", timeout=HANG_S)
            self.assertIn("waiting for subscribers (~wait_for_subscribers)", diag.stdout)

        text = self.sigint_after(roslaunch(launch=(launch,), port=port),
                                 "waiting for the subscribers of /nobody_listens before the rig starts",
                                 before=diagnostics_say_waiting)
        self.assertNotIn("every subscriber connected", text)
        self.assertNotIn("starts anyway", text)
        self.assertNotIn("escalating", text)

    def test_sigterm_stops_the_node_cleanly(self):
        # SIGTERM (kill, systemd, docker stop) is a shutdown like Ctrl-C: the
        # node exits 0 instead of dying by the signal (exit code -15)
        port = free_port()
        p = roslaunch("scene_overrides:=" + SMALL, port=port)
        try:
            self.assertTrue(wait_service(port, "/save_checkpoint"), "the node did not come up")
            info = ros_cmd(port, "rosnode", "info", "/granular_drag")
            pid = int(info.stdout.split("Pid:")[1].split()[0])
            os.kill(pid, signal.SIGTERM)
            out = p.communicate(timeout=HANG_S)[0]  # a required node ended: so does the launch
        finally:
            if p.poll() is None:
                kill_launch(p)
        self.assertRegex(out, r"process \[granular_drag-\d+\] has died!\s*process has finished cleanly")
        self.assertNotIn("exit code -15", out)

    def test_a_stop_answers_the_pending_call(self):
        # a step call that runs when the node is told to stop (SIGTERM here, Ctrl-C alike) gets
        # its reply, "rig shutting down", before ROS goes down; it used to get a transport error
        # ("unable to receive data from sender") because roscpp shut down before the rig stopped
        port = free_port()
        p = roslaunch("scene_overrides:=" + SMALL, "start_paused:=true", "real_time_factor:=1", port=port)
        call = None
        try:
            self.assertTrue(wait_service(port, "/step"), "the node did not come up")
            env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
            call = subprocess.Popen(["rosservice", "call", "/step", "{steps: 9000000}"], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            self.assertTrue(wait_sim_time(port, 2), "the step call did not run")
            info = ros_cmd(port, "rosnode", "info", "/granular_drag")
            pid = int(info.stdout.split("Pid:")[1].split()[0])
            os.kill(pid, signal.SIGTERM)
            reply = call.communicate(timeout=HANG_S)[0]
            out = p.communicate(timeout=HANG_S)[0]
        finally:
            if call is not None and call.poll() is None:
                call.kill()
            if p.poll() is None:
                kill_launch(p)
        self.assertEqual(call.returncode, 0, reply)
        self.assertIn("success: False", reply)
        self.assertIn("rig shutting down", reply)
        self.assertNotIn("transport error", reply)
        self.assertRegex(out, r"process \[granular_drag-\d+\] has died!\s*process has finished cleanly")

    def test_checkpoint_and_resume(self):
        # save_checkpoint while running, then a new launch with resume_from
        # starts at the saved sim time instead of a new packing at t = 0
        ckpt = os.path.join(self.tmp, "rig.ckpt")
        port = free_port()
        p = roslaunch("scene_overrides:=" + SMALL, "real_time_factor:=20", "checkpoint_path:=" + ckpt, port=port)
        try:
            self.assertTrue(wait_service(port, "/save_checkpoint"), "no save_checkpoint service")
            self.assertTrue(wait_sim_time(port, 11), "sim time did not reach 11 t0")
            r = ros_cmd(port, "rosservice", "call", "/save_checkpoint", "{}")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("success: True", r.stdout)
            saved = float(r.stdout.split("at sim time ")[1].split()[0])
        finally:
            stop(p)
        self.assertTrue(os.path.exists(ckpt))
        self.assertGreater(saved, 10.0)
        port = free_port()
        p = roslaunch("scene_overrides:=" + SMALL, "real_time_factor:=1", "resume_from:=" + ckpt, port=port)
        try:
            self.assertTrue(wait_service(port, "/save_checkpoint"), "resumed node did not come up")
            r = ros_cmd(port, "rostopic", "echo", "-n", "1", "/clock")
            self.assertEqual(r.returncode, 0, r.stderr)
            secs = int(r.stdout.split("secs:")[1].split()[0])
            self.assertGreaterEqual(secs, int(saved) - 1)
            self.assertLess(secs, saved + 60)
        finally:
            out = stop(p)
        self.assertIn("resumed from checkpoint", out)
        # a damaged checkpoint stops the node with a FATAL naming the parameter
        with open(ckpt, "r+b") as f:
            f.seek(64)
            f.write(b"garbage")
        out = run_to_exit("scene_overrides:=" + SMALL, "resume_from:=" + ckpt)
        self.assertIn("FATAL", out)
        self.assertIn("~resume_from", out)

    def test_record_bag_after_sigint(self):
        bag = os.path.join(self.tmp, "run.bag")
        port = free_port()
        p = roslaunch("scene_overrides:=" + SMALL, "record:=true", "bag:=" + bag, "real_time_factor:=20", port=port)
        try:
            t0 = time.time()
            while time.time() - t0 < HANG_S and not os.path.exists(bag + ".active"):
                time.sleep(0.2)
            self.assertTrue(os.path.exists(bag + ".active"), "rosbag record did not start")
            # record 160 t0 of sim time past the start of the recording
            r = ros_cmd(port, "rostopic", "echo", "-n", "1", "/clock/clock/secs")
            start = int(r.stdout.split()[0]) if r.returncode == 0 and r.stdout.split() else 0
            self.assertTrue(wait_sim_time(port, start + 160), "sim time did not advance 160 t0")
            p.send_signal(signal.SIGINT)
            out, _ = p.communicate(timeout=60)
        finally:
            if p.poll() is None:
                kill_launch(p)
        self.assertTrue(os.path.exists(bag), "no closed bag after SIGINT:\n" + out[-2000:])
        self.assertFalse(os.path.exists(bag + ".active"))

        info = subprocess.run(["rosbag", "info", "--yaml", bag], capture_output=True, text=True, timeout=60)
        self.assertEqual(info.returncode, 0, info.stderr)
        self.assertIn("intruder/velocity", info.stdout)

        # rosbag record stores the rig's relative names as given, like the headless tool's bags
        expected = {
            "/intruder/velocity": "geometry_msgs/TwistStamped", "/intruder/pose": "geometry_msgs/PoseStamped",
            "/intruder/wrench": "geometry_msgs/WrenchStamped", "/stress_grid": "granular_drag/StressGrid",
            "/surface_stress": "granular_drag/SurfaceStress", "/scene": "std_msgs/String",
            "/tf": "tf2_msgs/TFMessage",
            "/diagnostics": "diagnostic_msgs/DiagnosticArray",
        }
        with rosbag.Bag(bag) as b:
            topics = b.get_type_and_topic_info().topics
            expected = {t if t in ("/tf", "/diagnostics") else t[1:]: ty for t, ty in expected.items()}
            # not /clock: `rosbag play --clock` makes it from the record times (test_clock.py)
            self.assertNotIn("/clock", topics)
            for t, ty in expected.items():
                self.assertIn(t, topics)
                self.assertEqual(topics[t].msg_type, ty, t)
            stamps = {t: [m.header.stamp.to_sec() for _, m, _ in b.read_messages(topics=[t])]
                      for t in ("intruder/velocity", "intruder/pose", "intruder/wrench", "stress_grid")}
            # record times are ROS time, i.e. sim time
            clock = [t.to_sec() for _, _, t in b.read_messages(topics=["intruder/velocity"])]
        # message counts match the run: the three intruder topics come together, at 2 per t0 of sim time
        n = len(stamps["intruder/velocity"])
        self.assertGreater(n, 100)
        for t in ("intruder/pose", "intruder/wrench"):
            self.assertLessEqual(abs(len(stamps[t]) - n), 1, t)
        self.assertEqual(topics["intruder/velocity"].message_count, n)
        v = stamps["intruder/velocity"]
        self.assertAlmostEqual((n - 1) / (v[-1] - v[0]), 2.0, delta=0.1)
        # stress grids: recorded, hence computed, one per 2 t0
        g = stamps["stress_grid"]
        self.assertGreater(len(g), 20)
        self.assertAlmostEqual((len(g) - 1) / (g[-1] - g[0]), 0.5, delta=0.05)
        # the bag's record times (sim time) cover the run
        self.assertGreater(clock[-1] - clock[0], 100.0)
        self.assertEqual(topics["scene"].message_count, 1)


if __name__ == "__main__":
    rostest.rosrun("granular_drag", "rig_launch_cli", LaunchCliTest)
