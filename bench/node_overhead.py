#!/usr/bin/python3
"""The node's publishing overhead: particle-steps per second of
granular_drag_node running as fast as possible (real_time_factor 0) on the
default scene with rviz-rate markers and the stress grid subscribed, against
the headless tool on the same scene, alternating, several times.

    bench/node_overhead.py [--reps 3] [--seconds 40] [--time 600]

Needs a built tree (build/) with the environment of build/devel/setup.bash
(roslaunch finds the package).  Prints one line per repetition and the
median ratio node/tool; publishing should cost under 10 %.
"""
import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SIM = os.path.join(ROOT, "build", "devel", "lib", "granular_drag", "granular_drag_sim")
SCENE = os.path.join(ROOT, "config", "paper_phi080.yaml")


def free_port():
    s = socket.socket()
    s.bind(("", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def tool_rate(T):
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    # the same outputs the node computes: intruder topics, stress grid
    subprocess.run([SIM, "--scene", SCENE, "--time", str(T), "--drag-force", "0.05", "--bag", out + ".bag",
                    "--summary", out, "--quiet"], check=True)
    with open(out) as f:
        s = json.load(f)
    os.unlink(out)
    os.unlink(out + ".bag")
    return s["particle_steps_per_second"]


def node_rate(seconds):
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
    launch = subprocess.Popen(["roslaunch", "-p", str(port), "granular_drag", "drag.launch", "real_time_factor:=0",
                               "drag_force:=0.05"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    subs = []
    try:
        time.sleep(8)  # master, packing
        for topic in ("/particles", "/stress_grid", "/stress_markers", "/intruder/velocity"):
            subs.append(subprocess.Popen(["rostopic", "echo", "--noarr", topic], env=env, stdout=subprocess.DEVNULL,
                                         stderr=subprocess.DEVNULL))
        time.sleep(seconds)
        r = subprocess.run(["rostopic", "echo", "-n", "3", "/diagnostics"], env=env, capture_output=True, text=True,
                           timeout=60)
        vals = []
        lines = r.stdout.splitlines()
        for i, line in enumerate(lines):
            if "particle-steps per second" in line and i + 1 < len(lines):
                vals.append(float(lines[i + 1].split(":", 1)[1].strip().strip('"')))
        return max(vals) if vals else float("nan")
    finally:
        for p in subs:
            p.terminate()
        launch.send_signal(2)
        try:
            launch.wait(timeout=30)
        except subprocess.TimeoutExpired:
            launch.kill()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=40.0, help="wall seconds the node runs with subscribers")
    ap.add_argument("--time", type=float, default=600.0, help="sim time of each tool run [t0]")
    a = ap.parse_args()
    ratios = []
    for k in range(a.reps):
        t = tool_rate(a.time)
        n = node_rate(a.seconds)
        ratios.append(n / t)
        print("rep %d: tool %.4g, node %.4g particle-steps/s, node/tool %.3f" % (k + 1, t, n, n / t), flush=True)
    print("node/tool median %.3f (overhead %.1f %%)" % (statistics.median(ratios), 100 * (1 - statistics.median(ratios))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
