#!/usr/bin/python3
"""Lockstep control rate of the rig (not a test): control periods per wall
second through RigClient.step (the granular_drag/Step service, one call per
period, a force command in each), and its ratio to the engine running free
(resume at real_time_factor 0, sim time per wall second).

    source build/devel/setup.bash
    python3 bench/lockstep.py                        # the paper scene, periods of 1, 6 and 56 steps
    python3 bench/lockstep.py --scene-overrides tests/rostest/small_scene.yaml --periods 3000

It starts its own roslaunch (drag.launch, start_paused, real_time_factor 0)
on a free port and stops it at the end; Ctrl-C stops it too and ends with
one line and exit status 130."""
import argparse
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "scripts"))
sys.path.insert(0, HERE)
from analysis import checks  # noqa: E402
import children  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene-overrides", default="", help="a YAML over config/paper_phi080.yaml")
    ap.add_argument("--steps", default="1,6,56", help="steps per control period (comma list; default 1,6,56)")
    ap.add_argument("--periods", type=int, default=2000, help="control periods per measurement (default 2000)")
    ap.add_argument("--free-wall", type=float, default=5.0, help="wall s of the free run (default 5)")
    a = ap.parse_args()
    if a.scene_overrides:
        checks.file_in(ap, a.scene_overrides, "--scene-overrides")
    checks.at_least(ap, a.periods, 1, "--periods")
    checks.positive(ap, a.free_wall, "--free-wall")
    try:
        if min(int(k) for k in a.steps.split(",")) < 1:
            raise ValueError
    except ValueError:
        ap.error("--steps '%s' must be a comma list of whole numbers >= 1" % a.steps)

    try:  # the devel space's (source build/devel/setup.bash): said now, not after roslaunch started
        import rospy
        from granular_drag.rig_client import RigClient, force
    except ImportError as e:
        ap.error("%s: source build/devel/setup.bash first" % e)
    free_port, stop = children.processes.free_port, children.processes.stop
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
    env.setdefault("ROS_HOSTNAME", "localhost")
    os.environ.update(ROS_MASTER_URI=env["ROS_MASTER_URI"], ROS_HOSTNAME=env["ROS_HOSTNAME"])
    args = ["roslaunch", "-p", str(port), "granular_drag", "drag.launch", "start_paused:=true",
            "real_time_factor:=0"]
    if a.scene_overrides:
        args.append("scene_overrides:=" + os.path.abspath(a.scene_overrides))
    launch = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(2.0)
        # disable_signals: Ctrl-C is a KeyboardInterrupt here (one line, exit
        # 130, roslaunch stopped below), not rospy's shutdown, which had ended
        # the pending /step call with a ServiceException traceback and rc 1
        rospy.init_node("bench_lockstep", anonymous=True, disable_signals=True)
        rig = RigClient(timeout=120.0)
        n = rospy.get_param("granular_drag/n_particles")
        print("scene: %s, %d particles, dt = %.6g t0" % (a.scene_overrides or "paper (config/paper_phi080.yaml)",
                                                         n, rig.dt))
        rig.step(force(0.0), 20)  # warm-up
        rows = []
        for k in (int(x) for x in a.steps.split(",")):
            for _ in range(50):
                rig.step(force(0.0), k)
            t0 = time.perf_counter()
            for i in range(a.periods):
                rig.step(force(0.001 * (i % 3)), k)
            w = time.perf_counter() - t0
            rows.append((k, a.periods / w, a.periods * k * rig.dt / w))
        # the engine free: resume, wait, pause (sim time from the replies)
        from std_srvs.srv import Trigger
        pause, resume = rospy.ServiceProxy("pause", Trigger), rospy.ServiceProxy("resume", Trigger)

        def sim_time(msg):
            return float(dict(l.split(":", 1) for l in msg.splitlines() if ":" in l)["sim_time"])
        t_a = sim_time(pause().message)
        w0 = time.perf_counter()
        resume()
        time.sleep(a.free_wall)
        t_b = sim_time(pause().message)
        free = (t_b - t_a) / (time.perf_counter() - w0)
        print("free run (real_time_factor 0): %.1f t0 of sim time per wall s (%.0f steps/s)" % (free, free / rig.dt))
        print("| steps per period | periods per wall s | sim t0 per wall s | ratio to free |")
        print("|---|---|---|---|")
        for k, per_s, sim_s in rows:
            print("| %d | %.0f | %.1f | %.2f |" % (k, per_s, sim_s, sim_s / free))
    finally:
        stop(launch, grace=20)
    return 0


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "lockstep", "nothing kept: the table is printed at the end; roslaunch "
                                  "is stopped"))
