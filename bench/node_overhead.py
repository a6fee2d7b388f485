#!/usr/bin/python3
"""The node's publishing overhead: particle-steps per second of
granular_drag_node running as fast as possible (real_time_factor 0) on the
default scene (config/paper_phi080.yaml, drag_force 0.05) with rviz-rate
markers and the stress grid subscribed, against the headless tool on the same
scene, alternating, several times.

    bench/node_overhead.py [--build build] [--reps 3] [--seconds 30] [--time 3000]
                           [--marker-rate 5] [--no-pin] [--echo] [--idle] [--bag]
                           [--topics all|stress]

Needs a built tree (--build DIR, default build/: the tool in
DIR/devel/lib/granular_drag, the node found by roslaunch, so source
DIR/devel/setup.bash first).  Prints one line per repetition and the median
ratio node/tool; publishing should cost under 10 %.

What is compared, and why:

* Baseline: the headless tool with no outputs at all (no --bag: the
  observer's sink wants no stress, only the intruder velocity is kept in
  memory).  The issue asks for the publishing cost relative to simulation
  throughput, so the baseline is the pure simulation, not the tool writing a
  bag (which is itself output work).  The node therefore pays here for
  everything it does beyond stepping: the stress grid and surface stress
  (sampled every 1/stress_sample_rate, sent every 1/stress_rate), the
  intruder topics and tf, /clock, the marker snapshots and MarkerArrays,
  the heat map, serialisation and socket writes, diagnostics.

* Subscribers: one light process (rospy with rospy.AnyMsg: the bytes are
  read off the socket and counted, never deserialised) on `particles`,
  `stress_grid`, `stress_markers`, `intruder/velocity`, and `/diagnostics`
  (the only one it deserialises, once a wall second, for the step counter).
  Their own cost is a subscriber's, not the node's, so by default (--pin)
  the node (all its threads: sim, publish, spinner) and the tool each run on
  CPU 0 alone, and roslaunch, the master, rosout and the subscriber on CPU 1.
  The node's publish thread thus shares CPU 0 with its sim thread: every
  cycle spent building, serialising or writing a message is charged to the
  node's throughput.  --no-pin leaves scheduling to the kernel (the node
  can then use the second core for publishing).  --echo uses four
  `rostopic echo --noarr` processes instead (the earlier measurement: it
  deserialises every message in Python on the same cores).

* Rate: the node's steps are read from /diagnostics at the start and the
  end of a --seconds window (wall time of receipt) and converted to
  particle-steps/s with n_grains + 1 particles, as the tool counts them.
  The counts of messages received per topic are printed, so one can see
  that the node really did the publishing work.

* --topics stress subscribes only `stress_grid`, `surface_stress` and
  `stress_markers` (the topics that make the node compute the stress grid);
  with --idle the script then prints the time per step subscribed / none,
  i.e. what the stress topics cost the node.

* Markers: `particles` goes out at most every 1/marker_rate t0 of sim time
  and a snapshot is skipped while the previous one is still being sent.  At
  real_time_factor 0 the default 5/t0 asks for ~1000 MarkerArrays a wall
  second, so the marker stream is limited by how fast the node can send
  them; --marker-rate sets it (e.g. 0.1/t0 gives ~25 per wall second, what
  rviz draws).

* --time must be at least 100 t0: the tool's set-up (packing) is removed by
  subtracting a 10 t0 run, so a --time near 10 leaves a difference of noise
  (--time 5 made it negative).  --seconds is at most 86400 (a day).

Ctrl-C stops the running tool or roslaunch (its master and node with it) and
the subscribers, and ends with one line and exit status 130.
"""
import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "scripts"))
sys.path.insert(0, HERE)
from analysis import checks  # noqa: E402
import children  # noqa: E402
SCENE = os.path.join(ROOT, "config", "paper_phi080.yaml")
TOPICS = ("particles", "stress_grid", "stress_markers", "intruder/velocity")
# --topics stress: only the topics that make the node compute the stress grid
# (issue 12: the node with the stress topics subscribed against none)
STRESS_TOPICS = ("stress_grid", "surface_stress", "stress_markers")

# The light subscriber: counts messages and bytes, reads the step counter
# from /diagnostics.  argv: seconds warmup pid topics...
COUNTER = r'''
import json, sys, time, threading
import rospy
from diagnostic_msgs.msg import DiagnosticArray
topics = sys.argv[4:]
seconds, warmup, pid = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
def cpu():  # utime + stime of every thread of the node [clock ticks]
    f = open("/proc/%d/stat" % pid).read().rsplit(")", 1)[1].split()
    return int(f[11]) + int(f[12])
rospy.init_node("overhead_counter", anonymous=True, disable_signals=True)
lock = threading.Lock()
counting = [False]
count = {t: 0 for t in topics}
nbytes = {t: 0 for t in topics}
diag = []
def cb(m, t):
    if counting[0]:
        with lock:
            count[t] += 1
            nbytes[t] += len(m._buff)
def dcb(m):
    now = time.monotonic()
    for s in m.status:
        kv = {v.key: v.value for v in s.values}
        if "particle-steps per second" in kv:
            diag.append((now, int(kv["step"]), float(kv["sim time [t0]"]), cpu()))
subs = [rospy.Subscriber(t, rospy.AnyMsg, cb, callback_args=t, queue_size=1, tcp_nodelay=True) for t in topics]
rospy.Subscriber("/diagnostics", DiagnosticArray, dcb, queue_size=10)
time.sleep(warmup)
counting[0] = True
d0 = len(diag)
time.sleep(seconds)
counting[0] = False
w = diag[max(0, d0 - 1):]
out = {"count": count, "bytes": nbytes, "window": w[-1][0] - w[0][0] if len(w) > 1 else 0.0,
       "steps": w[-1][1] - w[0][1] if len(w) > 1 else 0,
       "sim_time": [w[0][2], w[-1][2]] if w else [], "diag_samples": len(w),
       "cpu_s": (w[-1][3] - w[0][3]) / 100.0 if len(w) > 1 else 0.0}
print(json.dumps(out), flush=True)
rospy.signal_shutdown("done")
'''


def tool_run(sim, T, pin, bag=False):
    """(summary, CPU seconds of the process)"""
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    cmd = (["taskset", "-c", "0"] if pin else []) + [sim, "--scene", SCENE, "--time", str(T), "--drag-force", "0.05",
                                                     "--summary", out, "--quiet"] + (["--bag", out + ".bag"] if bag else [])
    try:
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        r = children.run(cmd, grace=10.0, stderr=subprocess.PIPE, text=True)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if r.returncode != 0:
            raise RuntimeError("the tool failed (exit status %d): %s\n%s" % (r.returncode, " ".join(cmd),
                                                                          r.stderr.strip()[-2000:]))
        with open(out) as f:
            s = json.load(f)
    finally:
        for path in (out, out + ".bag"):
            try:
                os.unlink(path)
            except FileNotFoundError:
                pass
    return s, (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)


def tool_rate(sim, T, pin, particles, bag=False):
    """Wall particle-steps/s of the run (the tool's own figure) and per CPU
    second, the set-up (packing) removed by a second, 10 t0 run."""
    s, cpu = tool_run(sim, T, pin, bag)
    s0, cpu0 = tool_run(sim, SETUP_T, pin, bag)
    if not (cpu > cpu0 and s["steps"] > s0["steps"]):
        raise RuntimeError("the %g t0 run took %.3f CPU s, the %g t0 set-up run %.3f: no stepping cost is left "
                           "after the set-up is removed (raise --time)" % (T, cpu, SETUP_T, cpu0))
    return s["particle_steps_per_second"], (s["steps"] - s0["steps"]) * particles / (cpu - cpu0)


SETUP_T = 10.0  # t0 of the run whose CPU time (packing, set-up) tool_rate subtracts
MIN_TIME = 100.0  # --time at least 10 set-up runs: the difference is the stepping, not noise
MAX_SECONDS = 86400.0


def node_pid(launch_pid):
    """The granular_drag_node child of roslaunch (None until it runs)."""
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open("/proc/%s/stat" % d) as f:
                st = f.read()
            exe = os.readlink("/proc/%s/exe" % d)
        except OSError:
            continue
        ppid = int(st.rsplit(")", 1)[1].split()[1])
        if ppid == launch_pid and os.path.basename(exe) == "granular_drag_node":
            return int(d)
    return None


def node_rate(a, subscribed=True):
    free_port, stop = children.processes.free_port, children.processes.stop
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI="http://localhost:%d" % port)
    pin1 = ["taskset", "-c", "1"] if a.pin else []
    launch = subprocess.Popen(pin1 + ["roslaunch", "-p", str(port), "granular_drag", "drag.launch",
                                      "real_time_factor:=0", "drag_force:=0.05", "marker_rate:=%g" % a.marker_rate],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    subs = []
    try:
        pid = None
        for _ in range(200):
            pid = node_pid(launch.pid)
            if pid:
                break
            time.sleep(0.05)
        if pid is None:
            raise RuntimeError("granular_drag_node did not start")
        if a.pin:  # every thread of the node (sim, publish, spinner, roscpp) on CPU 0
            subprocess.run(["taskset", "-a", "-p", "-c", "0", str(pid)], check=True, stdout=subprocess.DEVNULL)
        time.sleep(6)  # master, packing
        topics = list(a.topic_list) if subscribed else []
        if a.echo and subscribed:
            for topic in a.topic_list:
                subs.append(subprocess.Popen(pin1 + ["rostopic", "echo", "--noarr", topic], env=env,
                                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            topics = []
        try:
            r = children.run(pin1 + [sys.executable, "-c", COUNTER, repr(a.seconds), "4", str(pid)] + topics,
                             grace=10.0, timeout=a.seconds + 90, env=env, capture_output=True, text=True)
        except subprocess.TimeoutExpired:
            raise RuntimeError("the counter subscriber did not end within --seconds + 90 s")
        lines = r.stdout.strip().splitlines()
        if r.returncode != 0 or not lines:  # e.g. no rospy in this interpreter: say so, not an IndexError
            raise RuntimeError("the counter subscriber (%s) failed, rc %d:\n%s" %
                               (sys.executable, r.returncode, r.stderr.strip()[-2000:]))
        res = json.loads(lines[-1])
        if a.pin:  # the affinity must still hold for every thread
            for t in os.listdir("/proc/%d/task" % pid):
                aff = os.sched_getaffinity(int(t))
                if aff != {0}:
                    print("warning: node thread %s affinity %s" % (t, sorted(aff)), file=sys.stderr)
        rate = res["steps"] * a.particles / res["window"] if res["window"] > 0 else float("nan")
        res["cpu_rate"] = res["steps"] * a.particles / res["cpu_s"] if res["cpu_s"] > 0 else float("nan")
        return rate, res
    finally:
        for p in subs:
            p.terminate()
        stop(launch, grace=30)
        for p in subs:
            p.wait()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"), help="build tree (default build/)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=30.0,
                    help="wall seconds the node is measured with subscribers (0, %g]" % MAX_SECONDS)
    ap.add_argument("--time", type=float, default=3000.0,
                    help="sim time of each tool run [t0], at least %g (a %g t0 set-up run is subtracted)" % (
                        MIN_TIME, SETUP_T))
    ap.add_argument("--marker-rate", type=float, default=5.0, help="node ~marker_rate [1/t0] (launch default 5)")
    ap.add_argument("--no-pin", dest="pin", action="store_false", help="do not pin node/tool and subscribers")
    ap.add_argument("--echo", action="store_true", help="four `rostopic echo` subscribers (the old measurement)")
    ap.add_argument("--idle", action="store_true", help="also measure the node with no subscribers")
    ap.add_argument("--bag", action="store_true",
                    help="also measure the tool writing a bag with the intruder topics and stress grids")
    ap.add_argument("--topics", choices=("all", "stress"), default="all",
                    help="subscribe the four default topics (all) or only stress_grid, surface_stress, stress_markers")
    a = ap.parse_args()
    checks.folder_in(ap, a.build, "--build")
    checks.at_least(ap, a.reps, 1, "--reps")
    for opt, v in (("--seconds", a.seconds), ("--time", a.time), ("--marker-rate", a.marker_rate)):
        checks.positive(ap, v, opt)
    if a.seconds > MAX_SECONDS:
        ap.error("--seconds = %s is out of range: valid (0, %g]" % (a.seconds, MAX_SECONDS))
    if a.time < MIN_TIME:
        ap.error("--time = %s is out of range: valid >= %g (the tool's set-up is removed by subtracting a %g t0 "
                 "run; a shorter --time leaves a difference of noise)" % (a.time, MIN_TIME, SETUP_T))
    sim = checks.executable(ap, os.path.join(os.path.abspath(a.build), "devel", "lib", "granular_drag",
                                             "granular_drag_sim"), "--build's tool")
    if not shutil.which("roslaunch"):
        ap.error("roslaunch is not on the PATH: source build/devel/setup.bash first")
    a.topic_list = STRESS_TOPICS if a.topics == "stress" else TOPICS
    a.particles = 2001  # n_grains + intruder, as the tool's particle_steps_per_second counts
    print("tool %s; pin %s; subscribers %s on %s; marker_rate %g/t0" %
          (sim, a.pin, "rostopic echo" if a.echo else "AnyMsg counter", ", ".join(a.topic_list), a.marker_rate),
          flush=True)
    ratios, idles, cratios, bags = [], [], [], []
    for k in range(a.reps):
        t, tc = tool_rate(sim, a.time, a.pin, a.particles)
        if a.bag:
            b, bc = tool_rate(sim, a.time, a.pin, a.particles, bag=True)
        n, res = node_rate(a)
        nc = res["cpu_rate"]
        ratios.append(n / t)
        cratios.append(nc / tc)
        line = "rep %d: tool %.4g, node %.4g particle-steps/s, node/tool %.3f; per CPU s: tool %.4g, node %.4g, %.3f" % (
            k + 1, t, n, n / t, tc, nc, nc / tc)
        if a.idle:
            ni, ri = node_rate(a, subscribed=False)
            idles.append((ni / t, ri["cpu_rate"] / tc))
            line += "; no subscribers: node %.4g (%.3f), per CPU s %.4g (%.3f)" % (ni, ni / t, ri["cpu_rate"],
                                                                                 ri["cpu_rate"] / tc)
        print(line, flush=True)
        if a.bag:
            bags.append((n / b, nc / bc))
            print("   tool writing a bag (intruder topics + stress grids, the same observables): %.4g (node/that %.3f), "
                  "per CPU s %.4g (%.3f)" % (b, n / b, bc, nc / bc), flush=True)
        if res["count"]:
            w = res["window"]
            print("   received in %.1f s (sim t %.0f..%.0f, node CPU %.1f s): %s" % (
                w, res["sim_time"][0], res["sim_time"][1], res["cpu_s"],
                ", ".join("%s %d (%.1f/s, %.2g MB/s)" % (tp, c, c / w, res["bytes"][tp] / w / 1e6)
                          for tp, c in res["count"].items())), flush=True)
    med = statistics.median(ratios)
    print("node/tool median %.3f (overhead %.1f %%)" % (med, 100 * (1 - med)))
    cm = statistics.median(cratios)
    print("per CPU second: node/tool median %.3f (overhead %.1f %%)" % (cm, 100 * (1 - cm)))
    if bags:
        print("against the tool writing a bag: node/tool median %.3f, per CPU second %.3f" % (
            statistics.median([x[0] for x in bags]), statistics.median([x[1] for x in bags])))
    if idles:
        print("without subscribers: node/tool median %.3f, per CPU second %.3f" % (
            statistics.median([x[0] for x in idles]), statistics.median([x[1] for x in idles])))
        # time per step subscribed / none = rate none / rate subscribed, rep by rep
        sub_none = [i[0] / r for i, r in zip(idles, ratios)]
        print("time per step, subscribed (%s) / none: median %.3f (range %.3f-%.3f)" % (
            a.topics, statistics.median(sub_none), min(sub_none), max(sub_none)))
    return 0


def checked_main():
    try:
        return main()
    except RuntimeError as e:  # a run that failed: its message, not a traceback
        sys.stderr.write("node_overhead: %s\n" % e)
        return 1


if __name__ == "__main__":
    sys.exit(checks.interruptible(checked_main, "node_overhead", "nothing kept: the medians are printed at the end; "
                                  "the tool, roslaunch and the subscribers are stopped"))
