"""The bench scripts' child processes, stopped with them on Ctrl-C.

subprocess.run answers a KeyboardInterrupt with a SIGKILL to its child
alone: a child script (bench/node_overhead.py under user_costs.py, the
sim under stress_cost.sh) then never runs its own clean-up, and what it
started (roslaunch, the master, the node at real_time_factor 0, a sim) is
left running, orphaned.  Here every child starts in a session (and process
group) of its own, so that a terminal's Ctrl-C reaches this script alone,
and on an interrupt (or any other exception) the script forwards SIGINT to
the child's whole group and waits for it, at most ``grace`` seconds, before
a SIGKILL to the group and to everything below it
(python/granular_drag/processes.py's stop).  Plain Python, no ROS import:
processes.py is loaded from its file, as scripts/analysis/checks.py loads
checks.py.
"""
import importlib.util
import os
import signal
import subprocess
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_spec = importlib.util.spec_from_file_location("granular_drag_processes",
                                               os.path.join(ROOT, "python", "granular_drag", "processes.py"))
processes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(processes)


def popen_args(kw):
    """subprocess.run's capture_output as Popen's pipes."""
    kw = dict(kw)
    if kw.pop("capture_output", False):
        kw["stdout"] = kw["stderr"] = subprocess.PIPE
    return kw


def run(cmd, grace=60.0, timeout=None, **kw):
    """subprocess.run(cmd, **kw) (no check), the child in a session of its
    own; an exception while it runs (KeyboardInterrupt, or
    subprocess.TimeoutExpired after ``timeout`` seconds) stops it, its group
    and all below it (SIGINT, then after ``grace`` seconds SIGKILL) before it
    goes on."""
    p = subprocess.Popen(cmd, start_new_session=True, **popen_args(kw))
    try:
        out, err = p.communicate(timeout=timeout)
    except BaseException:
        processes.stop(p, group=True, grace=grace)
        raise
    return subprocess.CompletedProcess(cmd, p.returncode, out, err)


class Pool:
    """Children run from several threads (a ThreadPoolExecutor's workers):
    ``stop_all`` (from the main thread, on Ctrl-C) ends the ones in flight
    and makes ``run`` refuse new ones, so that the executor's shutdown does
    not wait for runs that take minutes."""

    def __init__(self):
        self.lock = threading.Lock()
        self.live = set()
        self.stopping = False

    def run(self, cmd, **kw):
        with self.lock:
            if self.stopping:
                raise RuntimeError("stopping: no new run")
            p = subprocess.Popen(cmd, start_new_session=True, **popen_args(kw))
            self.live.add(p)
        try:
            out, err = p.communicate()
        except BaseException:  # Ctrl-C while the main thread runs it (a worker thread gets no signal)
            processes.stop(p, group=True, grace=10.0)
            raise
        finally:
            with self.lock:
                self.live.discard(p)
        return subprocess.CompletedProcess(cmd, p.returncode, out, err)

    def stop_all(self, grace=10.0):
        """SIGINT to every group in flight, SIGKILL to what is left after
        ``grace`` seconds; returns once they have all ended (the worker
        threads reap them)."""
        with self.lock:
            self.stopping = True
            ps = list(self.live)

        # its worker thread reaps each one: this thread reads /proc, never waits
        def running(p):
            return p.returncode is None and processes.alive(p.pid)

        for p in ps:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline and any(running(p) for p in ps):
            time.sleep(0.05)
        for p in ps:
            if running(p):
                processes.kill_tree(p.pid, group=True)
