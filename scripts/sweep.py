#!/usr/bin/python3
"""Run the headless tool over a grid of (phi, F_drag, D, seed).

Layout: <results>/<sweep>/<phi>_<F>_<D>_<seed>/{run.bag, summary.json, run.log}
plus <results>/<sweep>/sweep.json (the grid and the command used).

Resumes: a run whose summary.json exists with "complete": true is skipped;
any other run (no summary, or an interrupted one) is redone from scratch.
Runs go in parallel over a bounded pool of --jobs processes (default: the
number of cores), under `nice` unless --no-nice; a progress bar with ETA goes
to stderr.

Many machines: --print-commands writes one shell command per pending run
(absolute paths), one a line, for GNU parallel or a Slurm job array:
    scripts/sweep.py --name full ... --print-commands > runs.txt
    parallel --sshlogin 8/host1,8/host2 --workdir $PWD < runs.txt
    sbatch --array=1-$(wc -l < runs.txt) --wrap 'sed -n "${SLURM_ARRAY_TASK_ID}p" runs.txt | bash'
(the results folder must be on a shared filesystem; rerunning sweep.py later
skips what is complete).

Examples:
    scripts/sweep.py --name reduced --phi 0.75 0.80 --force 0.005 0.01 0.02 0.03 0.04 --seeds 3
    scripts/sweep.py --name smoke --phi 0.8 --force 0.03 --D 4 --seeds 2 --time 5 --set grains.n=300
"""
import argparse
import itertools
import json
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from analysis import bagio, checks  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_SIM = os.path.join(ROOT, "build", "devel", "lib", "granular_drag", "granular_drag_sim")


def run_name(phi, F, D, seed):
    """Folder name of one run: <phi>_<F>_<D>_<seed>, e.g. 0.80_0.016_10_3."""
    return "%s_%s_%s_%d" % (phi_text(phi), _num(F), _num(D), seed)


def phi_text(phi):
    """phi in a folder name: two decimals where they are exact (0.80, as the
    earlier sweeps named it), else as F and D (0.751)."""
    two = "%.2f" % phi
    return two if float(two) == phi else _num(phi)


def parse_run_name(name):
    """Inverse of run_name: (phi, F, D, seed), or None."""
    parts = name.split("_")
    if len(parts) != 4:
        return None
    try:
        return float(parts[0]), float(parts[1]), float(parts[2]), int(parts[3])
    except ValueError:
        return None


def _num(x):
    return ("%.6g" % x)


def schedule_text(template, F):
    """drive.schedule for force F: the template with {F} replaced, e.g.
    '0:0.06, 500:{F}' (step-down) or '0:0, 3000:{F}' (a ramp to F)."""
    if "{F}" not in template:  # an option error: the usage's status 2
        sys.stderr.write("sweep.py: error: --schedule needs {F} in it (the grid's force), e.g. '0:0.06, 500:{F}'\n")
        raise SystemExit(2)
    return template.replace("{F}", _num(F))


# a regular file only, size-capped (a FIFO there had blocked the sweep)
summary_complete = bagio.summary_complete


def run_complete(d):
    """A run folder holds a finished run: its summary says complete and its
    bag is whole (a truncated or missing bag under a complete summary was
    skipped for good, and report.py then left the run out)."""
    return summary_complete(os.path.join(d, "summary.json")) and bagio.bag_problem(os.path.join(d, "run.bag")) is None


# what sets the grid itself: --set may not change it (the tool takes the
# later value, so every folder held another run than its name says)
GRID_KEYS = {"phi": "--phi", "drag_force": "--force", "seed": "--seeds / --seed-list",
             "intruder.diameter": "--D"}
# the options every run of a sweep folder was made with (sweep.json): a
# resume with others would skip the complete runs and label them wrongly
RUN_OPTIONS = ("time", "set", "schedule", "schedule_shape", "scene_sha256")


def file_sha256(path):
    import hashlib
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def changed_options(sweep_dir, manifest):
    """The run options that differ from the sweep.json already in sweep_dir
    (only those it records: older manifests have fewer)."""
    old = bagio.load_summary(os.path.join(sweep_dir, "sweep.json"))  # the same guarded JSON read
    if not old:
        return []
    return ["%s %s -> %s" % (k, json.dumps(old[k]), json.dumps(manifest[k]))
            for k in RUN_OPTIONS if k in old and old[k] != manifest[k]]


def distinct(ap, values, what):
    """values once each, as the tool gets them (_num: 6 significant digits);
    two that differ only beyond those would be one run in one folder."""
    out = {}
    for v in values:
        k = float(_num(v))
        if k in out and out[k] != v:
            ap.error("%s %r and %r are one run to the tool and one folder (%s): give them apart in the first "
                     "6 significant digits" % (what, out[k], v, _num(v)))
        out.setdefault(k, v)
    return list(out)


def build_runs(args):
    seeds = args.seed_list if args.seed_list else list(range(args.first_seed, args.first_seed + args.seeds))
    seeds = list(dict.fromkeys(seeds))  # a seed given twice is one run
    sweep_dir = os.path.abspath(os.path.join(args.results, args.name))
    runs = []
    for phi, F, D, seed in itertools.product(args.phi, args.force, args.D, seeds):
        d = os.path.join(sweep_dir, run_name(phi, F, D, seed))
        cmd = [os.path.abspath(args.sim), "--scene", os.path.abspath(args.scene),
               "--set", "phi=%s" % _num(phi), "--set", "intruder.diameter=%s" % _num(D),
               "--drag-force", _num(F), "--seed", str(seed)]
        if args.time is not None:
            cmd += ["--time", _num(args.time)]
        for s in args.set:
            cmd += ["--set", s]
        if args.schedule:
            # the protocols of docs/VALIDATION_METHODS.md, "Yield force: three protocols"
            cmd += ["--set", "drive.schedule=" + schedule_text(args.schedule, F),
                    "--set", "drive.schedule_shape=" + args.schedule_shape]
        cmd += ["--bag", os.path.join(d, "run.bag"), "--summary", os.path.join(d, "summary.json"), "--quiet"]
        runs.append(dict(phi=phi, F=F, D=D, seed=seed, dir=d, cmd=cmd))
    return sweep_dir, runs


def preflight(ap, runs):
    """The tool checks one run of each (phi, F, D) of the grid (--print-scene:
    the scene resolved and validated, nothing run); the first refusal stops
    the sweep with the tool's own message (a force out of range, a bad --set)."""
    seen = set()
    for r in runs:
        key = (r["phi"], r["F"], r["D"])
        if key in seen:
            continue
        seen.add(key)
        cmd = r["cmd"][:r["cmd"].index("--bag")] + ["--print-scene"]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except subprocess.TimeoutExpired:
            ap.error("run %s: the tool did not answer --print-scene within 120 s" % os.path.basename(r["dir"]))
        if res.returncode != 0:
            ap.error("run %s is refused by the tool: %s" % (os.path.basename(r["dir"]),
                                                             res.stderr.strip() or "exit status %d" % res.returncode))


def shell_line(run, nice):
    d = shlex.quote(run["dir"])
    cmd = " ".join(shlex.quote(c) for c in run["cmd"])
    pre = "nice " if nice else ""
    return "mkdir -p %s && rm -f %s/run.bag %s/summary.json && %s%s > %s/run.log 2>&1" % (d, d, d, pre, cmd, d)


class Progress:
    """One-line progress bar with ETA on stderr (plain lines when not a tty)."""

    def __init__(self, total, skipped, jobs, stream=sys.stderr):
        self.total, self.done, self.failed = total, skipped, 0
        self.skipped, self.jobs = skipped, jobs
        self.t0 = time.time()
        self.stream = stream
        self.tty = stream.isatty()
        self.lock = threading.Lock()
        self.durations = []

    def update(self, ok, seconds, label=""):
        with self.lock:
            self.done += 1
            self.failed += 0 if ok else 1
            self.durations.append(seconds)
            self.draw(label)

    def eta(self):
        ran = self.done - self.skipped
        left = self.total - self.done
        if ran <= 0:
            return None
        return (time.time() - self.t0) / ran * left

    def draw(self, label=""):
        width = 30
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        eta = self.eta()
        line = "[%s] %d/%d %3.0f%%  elapsed %s  ETA %s%s%s" % (
            bar, self.done, self.total, 100 * frac, _hms(time.time() - self.t0),
            _hms(eta) if eta is not None else "--:--:--",
            "  failed %d" % self.failed if self.failed else "", ("  " + label) if label else "")
        if self.tty:
            self.stream.write("\r" + line[:160] + "\033[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()


def _hms(s):
    s = int(max(0, s))
    return "%02d:%02d:%02d" % (s // 3600, s // 60 % 60, s % 60)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--name", required=True, help="sweep name: results/<name>/")
    p.add_argument("--results", default=os.path.join(ROOT, "results"), help="results root (default: results/)")
    p.add_argument("--phi", type=float, nargs="+", default=[0.75, 0.80])
    p.add_argument("--force", type=float, nargs="+", required=True, help="drag forces [kn d]")
    p.add_argument("--D", type=float, nargs="+", default=[10.0], help="intruder diameters [d]")
    p.add_argument("--seeds", type=int, default=10, help="seeds first_seed .. first_seed+seeds-1 (default 10)")
    p.add_argument("--first-seed", type=int, default=1)
    p.add_argument("--seed-list", type=int, nargs="+", help="explicit seeds (overrides --seeds)")
    p.add_argument("--time", type=float, help="run.time [t0] (default: the scene's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="extra scene override")
    p.add_argument("--schedule", metavar="TEMPLATE",
                   help="drive.schedule with {F} for the grid's force: '0:0.06, 500:{F}' steps the force down "
                        "from a moving start (stopping protocol); with --schedule-shape linear, '0:0, T:{F}' ramps")
    p.add_argument("--schedule-shape", choices=["steps", "linear"], default="steps")
    p.add_argument("--scene", default=os.path.join(ROOT, "config", "paper_phi080.yaml"),
                   help="base scene (phi and D are set per run)")
    p.add_argument("--sim", default=os.environ.get("GD_SIM", DEFAULT_SIM), help="headless tool (env GD_SIM)")
    p.add_argument("--jobs", "-j", type=int, default=os.cpu_count() or 1, help="parallel runs (default: cores)")
    p.add_argument("--no-nice", action="store_true", help="do not run under nice")
    p.add_argument("--print-commands", action="store_true",
                   help="print one shell command per pending run and exit (GNU parallel / Slurm)")
    p.add_argument("--all", action="store_true", help="with --print-commands: complete runs too")
    p.add_argument("--dry-run", action="store_true", help="list what would run and exit")
    args = p.parse_args(argv)
    # before any work (analysis/checks.py): a bad option costs a message,
    # not a folder of failed runs
    checks.plain_name(p, args.name, "--name")
    checks.file_in(p, args.scene, "--scene")
    if not args.seed_list:
        checks.at_least(p, args.seeds, 1, "--seeds")
        checks.at_least(p, args.first_seed, 0, "--first-seed")  # the tool's seed: [0, 2^64 - 1]
    for s in args.seed_list or []:
        checks.at_least(p, s, 0, "--seed-list")
    checks.at_least(p, args.jobs, 1, "--jobs")
    seeds = args.seed_list or [args.first_seed + args.seeds - 1]
    if max(seeds) > 2 ** 64 - 1:
        p.error("seed %d is above the tool's largest, 2^64 - 1" % max(seeds))
    for s in args.set:
        key = s.split("=", 1)[0].strip()
        if key in GRID_KEYS:
            p.error("--set %s: %s is the grid's own (%s), one value per run folder: set it there" %
                    (s, key, GRID_KEYS[key]))
        if key == "run.time" and args.time is not None:
            p.error("--set %s and --time: give run.time once" % s)
        if key in ("drive.schedule", "drive.schedule_shape") and args.schedule:
            p.error("--set %s and --schedule: give the schedule once" % s)
    checks.positive(p, args.time, "--time")
    for opt, vs in (("--phi", args.phi), ("--force", args.force), ("--D", args.D)):
        for v in vs:
            checks.finite(p, v, opt)  # their ranges: the tool's, in preflight
    if os.path.exists(args.results) and not os.path.isdir(args.results):
        p.error("--results '%s' exists and is not a folder" % args.results)
    # the grid as the tool gets it: a value given twice (0.80 and 0.8) is one
    args.phi, args.force, args.D = (distinct(p, vs, opt) for opt, vs in (
        ("--phi", args.phi), ("--force", args.force), ("--D", args.D)))

    sweep_dir, runs = build_runs(args)
    have_sim = os.path.isfile(args.sim) and os.access(args.sim, os.X_OK)  # a folder is X_OK too
    if have_sim:
        preflight(p, runs)
    elif args.dry_run or args.print_commands:  # no tool to check the grid with: said, not hidden
        sys.stderr.write("sweep.py: --sim '%s' is not an executable: the grid and --set were not checked\n"
                         % args.sim)
    pending = [r for r in runs if not run_complete(r["dir"])]
    nice = not args.no_nice

    if args.print_commands:
        for r in (runs if args.all else pending):
            print(shell_line(r, nice))
        return 0
    if args.dry_run:
        print("%d runs, %d complete, %d to run in %s" % (len(runs), len(runs) - len(pending), len(pending), sweep_dir))
        for r in pending:
            print("  " + os.path.basename(r["dir"]))
        return 0
    if pending:
        checks.executable(p, args.sim, "--sim", "build first, or --sim / GD_SIM")

    checks.folder_out(p, sweep_dir, "sweep folder")
    manifest = dict(name=args.name, phi=args.phi, force=args.force, D=args.D,
                    seeds=sorted({r["seed"] for r in runs}), time=args.time, set=args.set,
                    schedule=args.schedule, schedule_shape=args.schedule_shape if args.schedule else None,
                    scene=os.path.abspath(args.scene), scene_sha256=file_sha256(args.scene),
                    sim=os.path.abspath(args.sim),
                    argv=sys.argv if argv is None else ["sweep.py"] + list(argv))
    changed = changed_options(sweep_dir, manifest)
    if changed and len(pending) < len(runs):
        p.error("%s holds runs made with other options (%s): a resume would skip them as if made with these; "
                "give another --name, or remove the folder to redo them" % (sweep_dir, "; ".join(changed)))
    checks.write_whole(os.path.join(sweep_dir, "sweep.json"), json.dumps(manifest, indent=1), "sweep")

    prog = Progress(len(runs), len(runs) - len(pending), args.jobs)
    prog.draw("resuming: %d complete" % (len(runs) - len(pending)) if len(pending) < len(runs) else "")
    stop = threading.Event()
    procs = {}
    lock = threading.Lock()
    failures = []

    def one(r):
        if stop.is_set():
            return
        name = os.path.basename(r["dir"])
        t = time.time()
        try:  # a run's folder: its earlier outputs go, its log is opened (a folder in their place: one failed run)
            os.makedirs(r["dir"], exist_ok=True)
            for f in ("run.bag", "summary.json", "run.bag.active"):
                try:
                    os.remove(os.path.join(r["dir"], f))
                except FileNotFoundError:
                    pass
            log_path = os.path.join(r["dir"], "run.log")
            kind = checks.kind_of(log_path) if os.path.lexists(log_path) else None
            if kind:  # a FIFO there blocked the open, and the sweep with it, for good
                raise OSError("%s is %s, not a regular file" % (log_path, kind))
            log = open(log_path, "w")
        except OSError as e:
            failures.append((name, "its folder cannot be prepared: %s" % e))
            prog.update(False, time.time() - t, name + " FAILED")
            return
        cmd = (["nice"] if nice else []) + r["cmd"]
        with log:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
            with lock:
                procs[proc.pid] = proc
                if stop.is_set():  # started as on_signal went over procs: it gets the signal here
                    try:
                        os.killpg(proc.pid, signal.SIGINT)
                    except ProcessLookupError:
                        pass
            rc = proc.wait()
            with lock:
                procs.pop(proc.pid, None)
        ok = rc == 0 and run_complete(r["dir"])
        if not ok and not stop.is_set():
            failures.append((name, "rc %d: see %s" % (rc, os.path.join(r["dir"], "run.log"))))
        cut = not ok and stop.is_set()  # interrupted, not failed: redone on the rerun
        prog.update(ok or cut, time.time() - t, name + ("" if ok else " interrupted" if cut else " FAILED rc=%d" % rc))

    def on_signal(signum, frame):
        stop.set()
        with lock:
            for proc in procs.values():
                try:
                    os.killpg(proc.pid, signal.SIGINT)   # the tool writes an interrupted summary
                except ProcessLookupError:
                    pass

    old = signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            list(pool.map(one, pending))
    finally:
        signal.signal(signal.SIGINT, old)
    if prog.tty:
        sys.stderr.write("\n")
    if stop.is_set():
        sys.stderr.write("sweep: interrupted; rerun the same command to resume\n")
        return 130
    for name, why in failures:
        sys.stderr.write("sweep: %s failed (%s)\n" % (name, why))
    sys.stderr.write("sweep: %d runs complete in %s\n" % (len(runs) - len(failures), sweep_dir))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(checks.interruptible(main, "sweep", "complete runs are kept; a run cut short says complete: false "
                                                 "in its summary and is redone: rerun the same command to resume"))
