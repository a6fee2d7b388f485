"""Starting and stopping the ROS processes a script or test runs itself
(roscore, roslaunch): a free master port, and a stop that loses nothing.

Why SIGINT first: roslaunch starts its master and each node in a session
of its own, so a SIGKILL to roslaunch (or to its process group) leaves
them running, orphaned, with their registrations on the master; SIGINT
lets roslaunch stop what it started, and rosbag close its bag.  SIGKILL
comes only when the process has not ended after ``grace`` seconds.
Plain Python, no ROS import.
"""
import os
import signal
import socket
import subprocess


def free_port():
    """A TCP port nobody listens on now (for a master of one's own:
    ``roslaunch -p PORT``, ``roscore -p PORT``)."""
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def stop(p, group=False, grace=60.0, sig=signal.SIGINT):
    """Ends the subprocess.Popen ``p`` if it still runs: ``sig`` (SIGINT by
    default) to it, or with ``group`` to its process group (a process
    started with ``start_new_session=True``), then SIGKILL the same way if
    it has not ended within ``grace`` seconds.  A piped stdout is drained
    while waiting (a full pipe would block the shutdown).  Returns the
    exit status, or None for a process that had ended already."""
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

    send(sig)
    try:
        try:
            if p.stdout is not None or p.stderr is not None:
                p.communicate(timeout=grace)
            else:
                p.wait(timeout=grace)
        except ValueError:  # its pipe closed by the caller already: nothing to drain
            p.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        send(signal.SIGKILL)
        p.wait()
    return p.returncode
