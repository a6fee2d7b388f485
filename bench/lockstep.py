#!/usr/bin/python3
"""Lockstep control rate of the rig (not a test): control periods per wall
second through RigClient.step (the granular_drag/Step service, one call per
period, a force command in each), and its ratio to the engine running free
(resume at real_time_factor 0, sim time per wall second); then how soon a
long call answers when it is interrupted: wall seconds from the interrupt
to the reply of a `step` of 10^9 steps stopped by `pause` and by `reset`,
and to the result of an `advance` goal of 10^9 steps stopped by a cancel
and by `pause` (the bound is 0.5 s; tests/rostest/test_lockstep.py checks
that each interrupt stops the call, this measures how soon, since a test
of a wall-clock duration flakes on a loaded machine).

    source build/devel/setup.bash
    bench/lockstep.py                        # the paper scene, periods of 1, 6 and 56 steps
    bench/lockstep.py --scene-overrides tests/rostest/small_scene.yaml --periods 3000
    bench/lockstep.py --periods 1 --steps 1 --free-wall 1 --interrupts 20   # mostly the latencies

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


HUGE = 1000000000  # steps of an interrupted call: days of stepping unless interrupted
SETTLE_S = 0.5     # wall s the long call runs before it is interrupted
BOUND_S = 0.5      # the rig's bound on an answer to an interrupt (README, the `advance` row)
HANG_S = 180.0     # wall s after which an interrupt that was not answered stops the bench


def interrupt_latencies(tries):
    """Prints, for each interrupt of a long call, the wall s from the
    interrupt to the call's answer over `tries` tries (median, largest, and
    how many within BOUND_S).  A try whose answer does not name the
    interrupt stops the bench (RigError)."""
    import threading
    import actionlib
    import rospy
    from std_srvs.srv import Trigger
    from granular_drag.msg import AdvanceAction, AdvanceGoal, DriveCommand
    from granular_drag.rig_client import RigError, wait_for_action, wait_for_server
    from granular_drag.srv import Reset, Step
    keep = DriveCommand(mode=DriveCommand.KEEP)
    pause = rospy.ServiceProxy("pause", Trigger)
    reset = rospy.ServiceProxy("reset", Reset)
    ac = actionlib.SimpleActionClient("advance", AdvanceAction)
    if not wait_for_server(ac, 60.0):
        raise RigError("no advance action server")

    def step_then(interrupt):
        out = {}

        def call():
            out["r"] = rospy.ServiceProxy("step", Step)(steps=HUGE, command=keep)
            out["t"] = time.perf_counter()
        th = threading.Thread(target=call, daemon=True)
        th.start()
        time.sleep(SETTLE_S)
        t0 = time.perf_counter()
        interrupt()
        th.join(HANG_S)
        if "r" not in out:
            raise RigError("the step did not answer within %g s of the interrupt" % HANG_S)
        return out["t"] - t0, out["r"].message

    def advance_then(interrupt):
        ac.send_goal(AdvanceGoal(steps=HUGE, command=keep))
        time.sleep(SETTLE_S)
        t0 = time.perf_counter()
        interrupt()
        if not wait_for_action(ac, HANG_S):
            raise RigError("the advance did not end within %g s of the interrupt" % HANG_S)
        return time.perf_counter() - t0, ac.get_result().message

    kinds = [("step, by pause", lambda: step_then(pause), "cancelled by pause"),
             ("step, by reset", lambda: step_then(lambda: reset(seed=0)), "cancelled by reset"),
             ("advance, by its cancel", lambda: advance_then(ac.cancel_goal), "cancelled by its caller"),
             ("advance, by pause", lambda: advance_then(pause), "cancelled by pause")]
    print("interrupts: the wall s from the interrupt to the answer of a call of %d steps, "
          "interrupted %.1f s after it began, %d tries each" % (HUGE, SETTLE_S, tries))
    print("| interrupted | median [s] | largest [s] | within %.1f s |" % BOUND_S)
    print("|---|---|---|---|")
    for name, run, expect in kinds:
        lat = []
        for _ in range(tries):
            w, message = run()
            if expect not in message:
                raise RigError("%s: the answer says '%s', not '%s'" % (name, message, expect))
            lat.append(w)
        lat.sort()
        print("| %s | %.3f | %.3f | %d of %d |" % (name, lat[len(lat) // 2], lat[-1],
                                                 sum(x <= BOUND_S for x in lat), tries))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene-overrides", default="", help="a YAML over config/paper_phi080.yaml")
    ap.add_argument("--steps", default="1,6,56", help="steps per control period (comma list; default 1,6,56)")
    ap.add_argument("--periods", type=int, default=2000, help="control periods per measurement (default 2000)")
    ap.add_argument("--free-wall", type=float, default=5.0, help="wall s of the free run (default 5)")
    ap.add_argument("--interrupts", type=int, default=5,
                    help="tries of each interrupt (pause, reset, cancel; default 5, 0: none)")
    a = ap.parse_args()
    if a.scene_overrides:
        checks.file_in(ap, a.scene_overrides, "--scene-overrides")
    checks.at_least(ap, a.periods, 1, "--periods")
    checks.positive(ap, a.free_wall, "--free-wall")
    checks.at_least(ap, a.interrupts, 0, "--interrupts")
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
            "real_time_factor:=0", "max_step_count:=%d" % HUGE]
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
        if a.interrupts:
            interrupt_latencies(a.interrupts)
    finally:
        stop(launch, grace=20)
    return 0


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "lockstep", "nothing kept: the table is printed at the end; roslaunch "
                                  "is stopped"))
