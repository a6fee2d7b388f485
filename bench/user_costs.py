#!/usr/bin/python3
"""What users feel: the cost of the runs users actually make, each as a
ratio of two variants measured side by side (alternating) in one run.

    bench/user_costs.py [--build build] [--reps 3] [--quick] [--skip stress,node,threads,sleep]
                        [--out docs/perf_user_costs.md [--append]]

Rows (each one ratio; the variants of a row alternate, rep by rep):

  stress   the default bag run (`granular_drag_sim --scene
           config/paper_phi080.yaml --drag-force 0.05 --time 1000 --bag B`)
           with the stress grid on against `--set output.stress_rate=0`:
           user CPU on / off (bench/stress_cost.sh, which this calls).
  node     the node at real_time_factor 0 with every topic subscribed
           (particles, stress_grid, stress_markers, intruder/velocity)
           against the same node with no subscribers, and against the pure
           headless tool (bench/node_overhead.py, which this calls; needs
           `source build/devel/setup.bash`).
  threads  `granular_drag_bench --n N --threads 2` against `--threads 1`,
           N = 2e4 and 2e5: particle-steps/s, with OMP_WAIT_POLICY=passive
           (idle threads sleep at once) and with libgomp's default policy.
  node     also: only the stress topics subscribed against none
           (`bench/node_overhead.py --topics stress`).
  sleep    `granular_drag_bench --n N --drag-force 0.05 --time T --sleep`
           against the same without --sleep (N = 2e4: 400 t0; 2e5: 200 t0):
           run seconds off / on, the fraction asleep and both V.

Nothing is asserted (speeds are never tested); the figures go to
docs/PERFORMANCE.md ("What users feel").  Run it on an idle machine: the
table records the load average before and after each row.  --quick cuts
every run (reps 1, shorter times) to check the script itself.

Ctrl-C stops the row's command (its own session: bench/node_overhead.py
stops its roslaunch, master and node; stress_cost.sh its sim) and ends with
one line and exit status 130; --out is written whole at the end, or not at
all.  With --append the new table goes after what --out holds, as a section
of its own (docs/perf_user_costs.md keeps every earlier run that way).  A
relative --build is taken from the folder the command is run in.
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
sys.path.insert(0, os.path.join(ROOT, "bench"))
from analysis import checks  # noqa: E402
import children  # noqa: E402


def load():
    return os.getloadavg()[0]


def sh(cmd, env=None):
    # its own session: on Ctrl-C the command gets SIGINT and up to 90 s to
    # stop what it started (node_overhead.py: roslaunch, grace 30 s each)
    p = children.run(cmd, grace=90.0, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd=ROOT)
    if p.returncode != 0:
        sys.stderr.write(p.stdout[-3000:])
        sys.exit(f"user_costs: command failed ({p.returncode}): {' '.join(cmd)}")
    return p.stdout


def bench_line(out):
    """The data line of granular_drag_bench (one N): a dict of its columns."""
    head = None
    for line in out.splitlines():
        if line.strip().startswith("N "):
            head = line.split()
        elif head and line.strip() and not line.startswith("#"):
            vals = line.split()
            if len(vals) == len(head):
                return dict(zip(head, vals))
    sys.exit("user_costs: no data line in the bench output:\n" + out[-2000:])


def shown(path):
    """A path as the table's command column shows it: from the checkout's
    root where it lies inside it (the commands run there), else whole."""
    rel = os.path.relpath(path, ROOT)
    return path if rel.startswith("..") else rel


def stress_row(a):
    t = 200 if a.quick else 1000
    out = sh(["bash", "bench/stress_cost.sh", "--sim", a.sim, "--reps", str(a.reps), "--time", str(t)])
    m = re.search(r"median on/off (\S+) \(range (\S+)-(\S+)\)", out)
    rounds = re.findall(r"stress on (\S+) s, off (\S+) s", out)
    on = statistics.median(float(x) for x, _ in rounds)
    off = statistics.median(float(y) for _, y in rounds)
    return [("default bag run, stress grid on / off (user CPU)", f"{m.group(1)} (range {m.group(2)}-{m.group(3)})",
             f"on {on:.2f} s, off {off:.2f} s, {t} t0, {a.reps} rounds",
             f"bench/stress_cost.sh --sim {shown(a.sim)} --reps {a.reps} --time {t}")]


def node_row(a):
    secs = 5 if a.quick else 20
    t = "300" if a.quick else "2000"
    out = sh(["/usr/bin/python3", "bench/node_overhead.py", "--build", a.build, "--reps", str(a.reps), "--seconds",
              str(secs), "--time", t, "--idle", "--bag"])
    num = r"([0-9][0-9.eE+-]*[0-9])"
    sub = re.search(r"^node/tool median " + num, out, re.M)
    idle = re.search(r"^without subscribers: node/tool median " + num, out, re.M)
    bag = re.search(r"^against the tool writing a bag: node/tool median " + num, out, re.M)
    sys.stderr.write(out)  # the per-rep lines, for the record
    if not (sub and idle and bag):
        sys.exit("user_costs: node_overhead.py printed no medians:\n" + out[-2000:])
    s, i, b = float(sub.group(1)), float(idle.group(1)), float(bag.group(1))
    common = f"bench/node_overhead.py --build {shown(a.build)} --reps {a.reps} --seconds {secs} --time {t} --idle"
    cmd = common + " --bag"
    rows = [("node, every topic subscribed / no subscribers (time per step)", f"{i / s:.3f}",
             f"node rate subscribed {s:.3f}, idle {i:.3f} of the pure tool", cmd),
            ("node subscribed / the tool writing a bag with the same observables (time per step)", f"{1 / b:.3f}",
             "publishing's own cost", cmd)]
    # the issue's own row: only the topics that make the node compute the stress grid
    out = sh(["/usr/bin/python3", "bench/node_overhead.py", "--build", a.build, "--reps", str(a.reps), "--seconds",
              str(secs), "--time", t, "--idle", "--topics", "stress"])
    sys.stderr.write(out)
    m = re.search(r"^time per step, subscribed \(stress\) / none: median " + num + r" \(range " + num + "-" + num,
                  out, re.M)
    if not m:
        sys.exit("user_costs: node_overhead.py --topics stress printed no median:\n" + out[-2000:])
    rows.append(("node, stress topics (stress_grid, surface_stress, stress_markers) subscribed / none (time per step)",
                 f"{float(m.group(1)):.3f}", f"range {m.group(2)}-{m.group(3)}",
                 common + " --topics stress"))
    return rows


def bench(a, args, env=None):
    return bench_line(sh([a.bench] + args, env=env))


def threads_row(a):
    rows = []
    for policy in ("passive", "default"):
        rows += threads_rows(a, policy)
    return rows


def threads_rows(a, policy):
    # passive: idle threads sleep at once (the measurement); default:
    # libgomp's own wait policy (spin a while, then sleep), what a user gets
    rows = []
    env = dict(os.environ)
    env.pop("OMP_WAIT_POLICY", None)
    if policy == "passive":
        env["OMP_WAIT_POLICY"] = "passive"
    for n in (20000, 200000):
        budget = "2e7" if a.quick else "1e8"
        r1, r2 = [], []
        for _ in range(a.reps):
            r1.append(float(bench(a, ["--n", str(n), "--particle-steps", budget, "--threads", "1"], env)["pstep_per_s"]))
            r2.append(float(bench(a, ["--n", str(n), "--particle-steps", budget, "--threads", "2"], env)["pstep_per_s"]))
        ratios = [y / x for x, y in zip(r1, r2)]
        pre = "OMP_WAIT_POLICY=passive " if policy == "passive" else ""
        rows.append((f"threads 2 / 1 at N = {n:g}, {policy} wait policy (particle-steps/s)",
                     f"{statistics.median(ratios):.2f}",
                     f"1 thread {statistics.median(r1):.3g}, 2 threads {statistics.median(r2):.3g}; "
                     f"range {min(ratios):.2f}-{max(ratios):.2f}",
                     f"{pre}granular_drag_bench --n {n} --particle-steps {budget} --threads T"))
    return rows


def sleep_row(a):
    rows = []
    for n, t, tr in ((20000, 400, 100), (200000, 200, 50)):
        if a.quick:
            t, tr = t // 8, tr // 8
        base = ["--n", str(n), "--drag-force", "0.05", "--time", str(t), "--transient", str(tr), "--seed", "1"]
        off, on = [], []
        for _ in range(a.reps):
            off.append(bench(a, base))
            on.append(bench(a, base + ["--sleep"]))
        ratios = [float(x["run_s"]) / float(y["run_s"]) for x, y in zip(off, on)]
        v_off, v_on = float(off[0]["V"]), float(on[0]["V"])
        rows.append((f"sleeping off / on at N = {n:g} (run time)", f"{statistics.median(ratios):.2f}",
                     f"asleep {float(on[0]['asleep']):.2f}; V off {v_off:.4g}, on {v_on:.4g} "
                     f"({100 * (v_on / v_off - 1):+.1f} %, one seed)",
                     f"granular_drag_bench {' '.join(base)} [--sleep]"))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build"),
                    help="build tree (default build/ of this checkout; a relative path is from the current folder)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="short runs, 1 rep: checks the script, not the speeds")
    ap.add_argument("--skip", default="", help="comma list of rows to skip: stress,node,threads,sleep")
    ap.add_argument("--out", help="also write the table (markdown) here")
    ap.add_argument("--append", action="store_true",
                    help="add the table to --out's end as a new section instead of replacing the file "
                         "(how docs/perf_user_costs.md keeps its earlier runs)")
    a = ap.parse_args()
    if a.quick:
        a.reps = 1
    checks.at_least(ap, a.reps, 1, "--reps")
    if a.out:
        checks.file_out(ap, a.out, "--out")
    elif a.append:
        ap.error("--append needs --out")
    before = ""
    if a.append and os.path.exists(a.out):
        # read before the rows run: a file that cannot be read is refused
        # now, not after half an hour of measurements
        with open(checks.file_in(ap, a.out, "--out (with --append)"), encoding="utf-8", errors="replace") as f:
            before = f.read()
    unknown = set(s for s in a.skip.split(",") if s) - {"stress", "node", "threads", "sleep"}
    if unknown:
        ap.error("--skip: unknown row(s) %s: valid stress, node, threads, sleep" % ", ".join(sorted(unknown)))
    # the rows run with cwd=ROOT: a relative --build is the caller's, made absolute here
    a.build = os.path.abspath(checks.folder_in(ap, a.build, "--build"))
    lib = os.path.join(a.build, "devel/lib/granular_drag")
    a.sim, a.bench = os.path.join(lib, "granular_drag_sim"), os.path.join(lib, "granular_drag_bench")
    for exe in (a.sim, a.bench):
        checks.executable(ap, exe, "--build's tool")
    skip = set(s for s in a.skip.split(",") if s)
    head = (f"bench/user_costs.py --reps {a.reps}{' --quick' if a.quick else ''}: "
            f"{time.strftime('%Y-%m-%d %H:%M %Z')}, host {os.uname().nodename}, {os.cpu_count()} cpus")
    lines = [f"{'##' if before else '#'} {head}", "", "| what | ratio | detail | load before, after | command |",
             "|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    for name, fn in (("stress", stress_row), ("node", node_row), ("threads", threads_row), ("sleep", sleep_row)):
        if name in skip:
            continue
        l0 = load()
        rows = fn(a)
        l1 = load()
        for what, ratio, detail, cmd in rows:
            line = f"| {what} | **{ratio}** | {detail} | {l0:.2f}, {l1:.2f} | `{cmd}` |"
            lines.append(line)
            print(line, flush=True)
    if a.out:
        checks.write_whole(a.out, (before.rstrip("\n") + "\n\n" if before else "") + "\n".join(lines) + "\n",
                           "user_costs")
    return 0


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "user_costs", "nothing written: --out is written at the end; the rows "
                                  "printed so far are above"))
