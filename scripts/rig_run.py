#!/usr/bin/python3
"""The main job: the rig (the ROS node) on a scene, driven through its
interface, recorded with rosbag, watched by headless rviz.

    scripts/rig_run.py [--out results/default] [--time 2000] [--scene config/paper_phi080.yaml]
                       [--controller pi --target 0.02]

1. starts `roslaunch granular_drag drag.launch` on a free port (its own
   master) with start_paused, record:=true (OUT/run.bag), rviz:=true
   headless:=true and a screenshot (OUT/rviz.png);
2. lets the rig run free for --time of sim time at --real-time-factor (with
   --controller pi: the example PI speed controller in lockstep instead,
   python/granular_drag/controllers.py), printing progress; the node itself
   starts only once rosbag is connected to it (~wait_for_subscribers);
3. stops the launch with SIGINT so rosbag closes the bag;
4. reads the bag (scripts/analysis/bagio.py) and writes OUT/summary.json
   (mean speed by the summary's one steady-state definition, last-half
   speed, message counts and rates) and OUT/speed_force.png.
Ctrl-C cancels the advance and still closes the bag and writes the summary
(exit status 130); while the rig starts it stops the launch: nothing was run.
Needs the package built and build/devel/setup.bash sourced (the quick start
does both).
"""
import argparse
import fcntl
import json
import math
import os
import re
import socket
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)


def ended_early(launch, log_path):
    """What to say when roslaunch stopped by itself: its FATAL and ERROR lines
    (a refused scene or parameter names itself there), then the log."""
    try:
        with open(log_path, errors="replace") as f:
            why = [re.sub(r"\x1b\[[0-9;]*m", "", ln).strip() for ln in f if "FATAL" in ln or "ERROR" in ln]
    except OSError:
        why = []
    return "roslaunch ended early (exit %s)%s\nsee %s" % (
        launch.returncode, "".join("\n  " + w for w in why[-5:]), log_path)


def summarise(bag, out_dir, wall):
    import numpy as np
    from analysis import bagio, checks, drag_law
    d = bagio.read_bag(bag, stress_grids=False)
    s = {"bag": bag, "wall_seconds": wall}
    scene = d.scene()  # what was run, from the bag's own record of the resolved scene
    if scene:
        s["scene"] = {k: bagio.scene_value(scene, k) for k in (
            "phi", "drag_force", "grains.n", "intruder.diameter", "seed", "drive.mode")}
    if d.vel_t.size:
        # the scene's run.transient (auto or absent: MSER-5), as report.py's Run
        V, err, tr = drag_law.steady_speed(d.vel_t, d.vel_x, bagio.transient_setting(scene))
        # speed_samples: those the mean is over, after the transient, as the tool's summary
        # (VALIDATION_METHODS.md: m = n - i0); it was every sample of the bag
        after = int(d.vel_t.size) if not math.isfinite(tr) else int(sum(1 for ti in d.vel_t if ti >= tr))
        s.update(mean_speed=V, speed_stderr=err, transient=tr, speed_samples=after,
                 sim_time=float(d.vel_t[-1] - d.vel_t[0]))
        # one sample every 1/output.velocity_rate of sim time: those missing between the first and the
        # last are what the node's publish queue or rosbag dropped (a pace they could not keep up with)
        rate = bagio.number(bagio.scene_value(scene, "output.velocity_rate")) if scene else None
        if rate is not None and rate > 0:
            expected = int(round((d.vel_t[-1] - d.vel_t[0]) * rate)) + 1
            s["speed_samples_missing"] = max(0, expected - int(d.vel_t.size))
        if d.wrench_t.size and tr is not None and math.isfinite(tr):
            # the load cell after the transient: the grains' mean force on the intruder, which in
            # a steady drag balances the applied force less the intruder's own bottom friction
            late = d.wrench_t >= tr
            if late.any():
                s["mean_load_cell_fx"] = float(np.mean(d.wrench_fx[late]))
        if d.pose_t.size >= 2:
            mid = 0.5 * (d.pose_t[0] + d.pose_t[-1])
            k = int(np.searchsorted(d.pose_t, mid))
            if d.pose_t[-1] > d.pose_t[k]:
                s["last_half_speed"] = float((d.pose_x[-1] - d.pose_x[k]) / (d.pose_t[-1] - d.pose_t[k]))
            s["intruder_x"] = float(d.pose_x[-1])
    import rosbag
    with rosbag.Bag(bag) as b:
        info = b.get_type_and_topic_info()
        span = b.get_end_time() - b.get_start_time()  # bag times are sim time [t0]
        s["messages"] = {t: v.message_count for t, v in info.topics.items()}
        # null for a bag shorter than a message period: no rate to give (a span clamped to 1e-9 said 1e9)
        s["rates_per_t0"] = {t: v.message_count / span if span > 0 else None for t, v in info.topics.items()}
    if d.vel_t.size:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
        ax[0].plot(d.vel_t, d.vel_x, lw=0.6)
        ax[0].set_ylabel("v_x [d/t0]")
        if d.wrench_t.size:
            ax[1].plot(d.wrench_t, d.wrench_fx, lw=0.6)
        ax[1].set_ylabel("F_x on the intruder [kn d]")
        ax[1].set_xlabel("sim time [t0]")
        ax[0].set_title("intruder speed and load cell (%s)" % os.path.basename(bag))
        fig.tight_layout()
        png = os.path.join(out_dir, "speed_force.png")
        try:
            checks.savefig_whole(fig, png, dpi=90)  # whole or not at all
        finally:
            plt.close(fig)
        s["plot"] = png
    return s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "default"))
    ap.add_argument("--scene", default=os.path.join(ROOT, "config", "paper_phi080.yaml"))
    ap.add_argument("--time", type=float, default=2000.0, help="sim time to advance [t0] (default 2000)")
    ap.add_argument("--controller", choices=["none", "pi"], default="none",
                    help="pi: the example PI speed controller drives the rig in lockstep")
    ap.add_argument("--target", type=float, default=0.02, help="with --controller pi: speed [d/t0]")
    ap.add_argument("--no-rviz", action="store_true", help="no headless rviz and screenshot")
    ap.add_argument("--real-time-factor", type=float, default=50.0,
                    help="t0 of sim time per wall second while the rig runs free (default 50: rosbag keeps up)")
    a = ap.parse_args(argv)
    # before any work (python/granular_drag/checks.py; the node checks the scene's values itself)
    from analysis import checks
    checks.file_in(ap, a.scene, "--scene")
    checks.positive(ap, a.time, "--time")
    checks.positive(ap, a.target, "--target")
    if not 0 <= a.real_time_factor <= 1e6:  # NaN too
        ap.error("--real-time-factor = %g is out of range: valid 0 (as fast as possible) or (0, 1e6]"
                 % a.real_time_factor)
    out = checks.folder_out(ap, os.path.abspath(a.out), "--out")
    # one run a folder: a second rig_run on the same --out (another terminal,
    # a second quick start) removed this one's bag below and recorded over it
    # (both bags unreadable).  The lock is the kernel's: a killed run holds
    # none, so nothing is left to clean up.
    checks.file_out(ap, os.path.join(out, ".rig_run.lock"), "lock file")  # a FIFO there blocked the open
    lock = open(os.path.join(out, ".rig_run.lock"), "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        ap.error("--out '%s' is in use by another rig_run (it holds %s): wait for it to end, or choose "
                 "another --out" % (out, lock.name))
    bag = os.path.join(out, "run.bag")
    shot = os.path.join(out, "rviz.png")
    for f in (bag, bag + ".active", shot, os.path.join(out, "summary.json")):
        checks.file_out(ap, f, "output")  # a folder or device of that name: refused before the work

    try:
        from granular_drag.processes import free_port, stop  # the devel space's package (quickstart sources it)
    except ImportError:
        sys.exit("rig_run: the granular_drag Python package is not on the path: build the package and source "
                 "build/devel/setup.bash first (bash scripts/quickstart.sh run does both)")
    for f in (bag, bag + ".active", shot, os.path.join(out, "summary.json")):
        if os.path.exists(f):
            os.remove(f)  # a stale output of an earlier run is never taken for this one's (only now: a
            # run that cannot start, as above, leaves the earlier one's results as they were)
    env = dict(os.environ)
    port = free_port()
    env["ROS_MASTER_URI"] = "http://localhost:%d" % port
    env.setdefault("ROS_HOSTNAME", "localhost")
    env.setdefault("ROS_HOME", os.path.join(out, "ros_home"))
    env.setdefault("ROS_LOG_DIR", os.path.join(env["ROS_HOME"], "log"))
    os.makedirs(env["ROS_LOG_DIR"], exist_ok=True)
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_HOSTNAME", "ROS_HOME", "ROS_LOG_DIR")})
    args = ["roslaunch", "-p", str(port), "granular_drag", "drag.launch", "scene:=" + os.path.abspath(a.scene),
            "start_paused:=true", "record:=true", "bag:=" + bag, "real_time_factor:=%g" % a.real_time_factor,
            # the node's save_checkpoint default: in this run's folder, not the ROS_HOME all main jobs share
            "checkpoint_path:=" + os.path.join(out, "granular_drag.ckpt")]
    if not a.no_rviz:
        args += ["rviz:=true", "headless:=true", "screenshot:=" + shot, "screenshot_delay:=8"]
    # one log per launch (its master's port): two main jobs into two --out folders share ROS_HOME
    log_path = os.path.join(env["ROS_LOG_DIR"], "rig_run_launch.%d.log" % port)
    log = open(log_path, "w")
    launch = subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    print("== rig: roslaunch granular_drag drag.launch (log: %s)" % log_path, flush=True)
    t0 = time.time()
    interrupted = False  # by Ctrl-C: the run (its summary says so, complete false) or only the screenshot
    run_cut = False
    started = False  # the rig has been let run (a Ctrl-C before: nothing was run)
    try:
        import rospy
        from granular_drag import controllers
        from granular_drag.rig_client import RigClient, RigError
        # the master comes up with the launch
        for _ in range(600):
            if launch.poll() is not None:
                raise RuntimeError(ended_early(launch, log_path))
            try:
                socket.create_connection(("localhost", port), timeout=0.5).close()
                break
            except OSError:
                time.sleep(0.2)
        rospy.init_node("rig_run", anonymous=True, disable_signals=True)
        rig = None
        for _ in range(150):  # the packing takes seconds; a refused start-up ends the launch at once
            if launch.poll() is not None:
                raise RuntimeError(ended_early(launch, log_path))
            try:
                rig = RigClient("", timeout=2.0)
                break
            except RigError:
                pass
        if rig is None:
            raise RuntimeError("the rig's services did not appear within 300 s (see %s)" % log_path)
        # nothing is lost at the start: with record:=true the rig starts only once rosbag is
        # connected to it on every recorded topic (drag.launch sets its ~wait_for_subscribers)
        started = True
        try:
            if a.controller == "pi":
                print("== PI speed controller in lockstep, target %g d/t0, %g t0" % (a.target, a.time), flush=True)
                # the example's gains (examples/pi_speed.py)
                rows, sent = controllers.pi_speed(rig, target=a.target, duration=a.time, kp=2.0, ki=0.2)
                late = [v for t, v, _ in rows if t >= rows[0][0] + 0.2 * a.time]
                print("== PI controller: %d periods, %d commands sent; mean speed %.4g d/t0 after the first "
                      "20 %% (target %g), final force %.4g kn d" % (len(rows), sent, controllers.mean(late),
                                                                   a.target, rows[-1][2]), flush=True)
            else:
                from geometry_msgs.msg import TwistStamped
                now = {"t": None, "v": 0.0}

                def on_vel(m):
                    now["t"], now["v"] = m.header.stamp.to_sec(), m.twist.linear.x

                rospy.Subscriber("intruder/velocity", TwistStamped, on_vel, queue_size=10)
                t_start = rig.state().sim_time
                t_end = t_start + a.time
                pace = "%g t0 per wall second" % a.real_time_factor if a.real_time_factor > 0 else "full speed"
                print("== running free %g t0 at %s (from t = %.1f t0)" % (a.time, pace, t_start), flush=True)
                last = [0.0]

                def progress(t, v):
                    if time.time() - last[0] > 2.0:
                        last[0] = time.time()
                        print("   %5.1f %%  t = %.0f t0  v = %.4f d/t0" % (100.0 * (t - t_start) / a.time, t, v),
                              flush=True)

                # free at the set pace until ~0.2 wall s before the end (the pause lands within a
                # poll of this loop), then exactly the steps left through the advance action: the
                # run ends at t_start + --time within one step (it had overshot by up to 0.1 wall s
                # of sim time, 5 t0 at the default pace)
                margin = 0.2 * a.real_time_factor if a.real_time_factor > 0 else math.inf
                if a.time > margin:
                    rig.resume()
                    while now["t"] is None or now["t"] < t_end - margin:
                        if launch.poll() is not None:
                            raise RuntimeError(ended_early(launch, log_path))
                        if now["t"] is not None:
                            progress(now["t"], now["v"])
                        time.sleep(0.05)
                    rig.pause()
                    state = rig.step(None, 1)  # where the pause left it
                else:
                    state = rig.state()
                if t_end - state.sim_time > 0.5 * rig.dt:
                    state = rig.advance(rig.steps_for(t_end - state.sim_time),
                                        feedback=lambda fb: progress(fb.sim_time, fb.speed))
                print("== done: t = %.2f t0" % state.sim_time, flush=True)
        except KeyboardInterrupt:
            interrupted = run_cut = True
            print("== interrupted: pausing the rig, closing the bag", flush=True)
            try:
                rig.pause()
            except Exception:  # noqa: BLE001 - the bag is closed below in any case
                pass
        if not a.no_rviz and not run_cut:  # a Ctrl-C'd run does not wait for its screenshot
            try:
                for _ in range(300):  # the screenshot comes screenshot_delay s after rviz starts
                    if os.path.exists(shot) or launch.poll() is not None:
                        break
                    time.sleep(0.2)
            except KeyboardInterrupt:  # no screenshot then; the run is whole, its bag and summary still come
                interrupted = True
                print("== interrupted: no screenshot; closing the bag", flush=True)
    except KeyboardInterrupt:  # outside the run's own handling: while the rig started (or a second Ctrl-C)
        # roslaunch interrupted while it starts its master waits up to 10 s for the master it has just
        # stopped (its _launch_master loop), sometimes twice: the line comes at once, the end after that
        print("== interrupted %s; stopping the launch (up to ~20 s while roslaunch starts its master)"
              % ("again: the run is cut short" if started else "while the rig started: nothing was run"),
              flush=True)
        return 130
    finally:
        stop(launch, group=True, grace=60)  # and what it left running (processes.stop)
        log.close()
        # a screenshot rviz took after a Ctrl-C while the rig started shows no run: not left as if it did
        if not started and os.path.exists(shot) and os.path.getmtime(shot) >= t0:
            os.remove(shot)
    wall = time.time() - t0
    for _ in range(50):  # rosbag renames run.bag.active when it has closed it
        if os.path.exists(bag):
            break
        time.sleep(0.2)
    if not os.path.exists(bag):
        sys.exit("rig_run: no bag at %s (see %s)" % (bag, log_path))
    try:
        s = summarise(bag, out, wall)
    except KeyboardInterrupt:
        print("rig_run: interrupted while the bag was read: the bag %s is complete, no summary was written" % bag,
              file=sys.stderr)
        return 130
    s["interrupted"] = run_cut
    s["complete"] = not run_cut  # as the tool's summaries: scripts/analysis/report.py reads complete runs
    s["screenshot"] = shot if os.path.exists(shot) else None
    print("== bag: %s\n== screenshot: %s\n== plot: %s\n== summary: %s" % (
        bag, s["screenshot"], s.get("plot"), os.path.join(out, "summary.json")))
    text = json.dumps(s, indent=1)
    print(text, flush=True)  # on stdout first: a summary that cannot be written is not lost
    if s.get("speed_samples_missing"):
        print("== WARNING: %d of %d intruder samples are missing from the bag: the node or rosbag did not keep up "
              "at this pace (lower --real-time-factor; the default 50 keeps up)"
              % (s["speed_samples_missing"], s["speed_samples"] + s["speed_samples_missing"]), flush=True)
    checks.write_whole(os.path.join(out, "summary.json"), text + "\n", "rig_run")
    return 130 if interrupted else 0


if __name__ == "__main__":
    from analysis import checks as _checks
    _checks.stop_on_sigterm()  # kill / systemd: the launch stopped as on Ctrl-C (it was left running)
    try:
        sys.exit(main())
    except RuntimeError as e:  # the rig or rosbag did not come up: say why, no traceback
        sys.exit("rig_run: %s" % e)
    except KeyboardInterrupt:  # before the launch started (main handles every later one)
        print("rig_run: interrupted before the rig started: nothing was run", file=sys.stderr)
        sys.exit(130)
