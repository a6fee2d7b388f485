"""Starting and stopping the ROS processes a script or test runs itself
(roscore, roslaunch): a free master port, and a stop that loses nothing.

Why SIGINT first: roslaunch starts its master and each node in a session
of its own, so a SIGKILL to roslaunch (or to its process group) leaves
them running, orphaned, with their registrations on the master; SIGINT
lets roslaunch stop what it started, and rosbag close its bag.  SIGKILL
comes only when the process has not ended after ``grace`` seconds, and then
to everything below it as well.
Plain Python, no ROS import.
"""
import os
import signal
import socket
import subprocess
import time


def free_port():
    """A TCP port nobody listens on now (for a master of one's own:
    ``roslaunch -p PORT``, ``roscore -p PORT``)."""
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def descendants(pid):
    """Every process below ``pid`` (children, theirs, ...), from /proc's
    parent links; [] where /proc cannot be read."""
    children = {}
    try:
        names = os.listdir("/proc")
    except OSError:
        return []
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open("/proc/%s/stat" % name) as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue  # ended meanwhile
        children.setdefault(ppid, []).append(int(name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _start_time(pid):
    """The start time of ``pid`` (clock ticks since boot; /proc's field 22),
    or None: with the pid, it names one process even after its pid is reused."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            return int(f.read().rsplit(")", 1)[1].split()[19])
    except (OSError, ValueError, IndexError):
        return None


def alive(pid):
    """Whether process ``pid`` is there and not a zombie (ended, not yet
    reaped): /proc's state, which a thread that must not reap it can read."""
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def kill_tree(pid, group=False):
    """SIGKILL to ``pid`` (with ``group``, to its process group) and to every
    process below it, found first: roslaunch's master and nodes are in
    sessions of their own, so a kill of roslaunch or its group alone leaves
    them running, orphaned."""
    below = descendants(pid)
    try:
        if group:
            os.killpg(pid, signal.SIGKILL)
        else:
            os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    for c in below:
        try:
            os.kill(c, signal.SIGKILL)
        except ProcessLookupError:
            pass


def stop(p, group=False, grace=60.0, sig=signal.SIGINT, again=2.0):
    """Ends the subprocess.Popen ``p`` if it still runs: ``sig`` (SIGINT by
    default) to it, or with ``group`` to its process group (a process
    started with ``start_new_session=True``), sent again every ``again``
    seconds while it runs (roslaunch swallows a SIGINT that lands in its
    log-disk check, "Press Ctrl-C to interrupt", and goes on launching),
    then, if it has not ended within ``grace`` seconds, SIGKILL to it and to
    every process below it (``kill_tree``).  A piped stdout is drained while waiting (a full pipe would
    block the shutdown).  Every process seen below it while it stopped and
    still running once it has ended is stopped too (SIGINT, then SIGKILL
    after 5 s): roslaunch interrupted while it starts can exit without
    stopping the master it started in a session of its own ("ProcessMonitor
    shutdown failed"), which then ran on, orphaned.  Returns the exit
    status, or None for a process that had ended already."""
    if p.poll() is not None:
        return None

    def send(s):
        try:
            if group:
                os.killpg(p.pid, s)
            else:
                p.send_signal(s)
        except ProcessLookupError:
            pass

    def wait(t):
        try:
            if p.stdout is not None or p.stderr is not None:
                p.communicate(timeout=t)  # may be called again after a timeout: nothing is lost
            else:
                p.wait(timeout=t)
        except ValueError:  # its pipe closed by the caller already: nothing to drain
            p.wait(timeout=t)

    seen = {}  # pid: start time, of everything below p while it stops

    def look():
        for c in descendants(p.pid):
            seen.setdefault(c, _start_time(c))

    def left():
        return [c for c, t0 in seen.items() if t0 is not None and _start_time(c) == t0 and alive(c)]

    deadline = time.monotonic() + grace
    look()
    send(sig)
    next_send = time.monotonic() + again
    while True:
        now = time.monotonic()
        if now >= deadline:
            look()
            kill_tree(p.pid, group)
            p.wait()
            break
        try:  # in short slices, so that what it starts meanwhile is seen (a master that comes up late)
            wait(max(0.01, min(0.2, deadline - now)))
            break
        except subprocess.TimeoutExpired:
            if p.poll() is not None:  # ended; its pipe held open by what it left running
                break
            look()
            if time.monotonic() >= next_send:
                send(sig)
                next_send = time.monotonic() + again
    def signal_all(pids, s):
        for c in pids:
            try:
                os.kill(c, s)
            except ProcessLookupError:
                pass

    orphans = left()
    signal_all(orphans, signal.SIGINT)
    t_end = time.monotonic() + 5.0
    while orphans and time.monotonic() < t_end:
        time.sleep(0.1)
        orphans = left()
    signal_all(orphans, signal.SIGKILL)
    return p.returncode
