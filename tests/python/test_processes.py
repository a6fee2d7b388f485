"""granular_drag.processes (python/granular_drag/processes.py), which the
main job, the rostests and the bench scripts use to stop the roscore and
roslaunch they start: SIGINT first and the process's own shutdown waited
for, SIGKILL only after the grace time, the whole group when asked, and a
piped output drained.  Loaded from its file (the analysis tests run without
a ROS environment).  Waits are hang guards only; no duration is asserted."""
import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

import _paths

_spec = importlib.util.spec_from_file_location(
    "granular_drag_processes", os.path.join(_paths.ROOT, "python", "granular_drag", "processes.py"))
processes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(processes)

# A child that says it is ready, then, on SIGINT, writes what it saw and
# exits 3 (or, with "ignore", ignores SIGINT: only SIGKILL ends it).
# "swallow": the first SIGINT is swallowed (as roslaunch does in its log-disk
# check), the second ends it; "spawn": ignores SIGINT and starts an "ignore"
# grandchild in a session of its own (as roslaunch starts its nodes), whose
# pid it writes to mark.pid; "orphan": starts an "int" grandchild in a
# session of its own and, on SIGINT, exits at once without stopping it (as
# roslaunch interrupted while it starts can leave its master).
CHILD = r'''
import signal, subprocess, sys, time
mode, mark = sys.argv[1], sys.argv[2]
seen = []
def on_int(*_):
    seen.append(1)
    if mode == "swallow" and len(seen) == 1:
        return
    open(mark, "w").write("sigint")
    sys.exit(3)
signal.signal(signal.SIGINT, signal.SIG_IGN if mode in ("ignore", "spawn") else on_int)
if mode in ("spawn", "orphan"):
    g = subprocess.Popen([sys.executable, "-c", sys.argv[3], "ignore" if mode == "spawn" else "int", mark + ".g",
                          sys.argv[3]], start_new_session=True)
    open(mark + ".pid", "w").write(str(g.pid))
if mode == "chatty":
    sys.stdout.write("x" * (1 << 20))  # more than a pipe holds: blocks until read
    sys.stdout.flush()
print("ready", flush=True)
while True:
    time.sleep(0.05)
'''


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie (ended, not reaped) counts as ended
    with open("/proc/%d/stat" % pid) as f:
        return f.read().rsplit(")", 1)[1].split()[0] != "Z"


class Processes(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="gd_proc_")
        self.mark = os.path.join(self.tmp, "mark")

    def tearDown(self):
        for f in os.listdir(self.tmp):
            os.remove(os.path.join(self.tmp, f))
        os.rmdir(self.tmp)

    def child(self, mode, **kw):
        p = subprocess.Popen([sys.executable, "-c", CHILD, mode, self.mark, CHILD], text=True, **kw)
        self.addCleanup(lambda: p.stdout and p.stdout.close())
        self.addCleanup(lambda: p.poll() is None and p.kill())
        return p

    def wait_file(self, path):
        for _ in range(600):
            if os.path.exists(path):
                return
            time.sleep(0.05)
        self.fail("no %s" % path)

    def test_free_port_is_free(self):
        import socket
        port = processes.free_port()
        self.assertGreater(port, 0)
        with socket.socket() as s:
            s.bind(("localhost", port))  # nobody holds it

    def test_sigint_first_and_its_shutdown_waited_for(self):
        p = self.child("int", stdout=subprocess.PIPE)
        self.assertEqual(p.stdout.readline().strip(), "ready")
        self.assertEqual(processes.stop(p, grace=60), 3)
        with open(self.mark) as f:
            self.assertEqual(f.read(), "sigint")

    def test_sigkill_after_the_grace_time(self):
        p = self.child("ignore", stdout=subprocess.PIPE)
        self.assertEqual(p.stdout.readline().strip(), "ready")
        self.assertEqual(processes.stop(p, grace=0.5), -signal.SIGKILL)
        self.assertFalse(os.path.exists(self.mark))

    def test_a_swallowed_sigint_is_sent_again(self):
        # roslaunch swallows a SIGINT in its log-disk check and launches on: the stop repeats it
        p = self.child("swallow", stdout=subprocess.PIPE)
        self.assertEqual(p.stdout.readline().strip(), "ready")
        self.assertEqual(processes.stop(p, grace=60, again=0.2), 3)  # its own shutdown, not SIGKILL
        with open(self.mark) as f:
            self.assertEqual(f.read(), "sigint")

    def test_sigkill_reaches_what_it_started_in_other_sessions(self):
        p = self.child("spawn", stdout=subprocess.PIPE)
        self.assertEqual(p.stdout.readline().strip(), "ready")
        with open(self.mark + ".pid") as f:
            grandchild = int(f.read())
        self.addCleanup(lambda: alive(grandchild) and os.kill(grandchild, signal.SIGKILL))
        self.assertEqual(processes.stop(p, grace=0.5), -signal.SIGKILL)
        for _ in range(600):  # hang guard: SIGKILL is delivered at once
            if not alive(grandchild):
                break
            time.sleep(0.05)
        self.assertFalse(alive(grandchild), "the grandchild in its own session was left running")

    def test_what_it_leaves_running_when_it_ends_is_stopped_too(self):
        # roslaunch Ctrl-C'd while it starts: "ProcessMonitor shutdown failed", and its master ran on
        p = self.child("orphan", stdout=subprocess.PIPE)
        self.assertEqual(p.stdout.readline().strip(), "ready")
        with open(self.mark + ".pid") as f:
            grandchild = int(f.read())
        self.addCleanup(lambda: alive(grandchild) and os.kill(grandchild, signal.SIGKILL))
        self.wait_file(self.mark + ".pid")
        time.sleep(0.5)  # the grandchild's own SIGINT handler is in place
        self.assertEqual(processes.stop(p, grace=60), 3)  # its own exit, not SIGKILL
        for _ in range(600):  # hang guard
            if not alive(grandchild):
                break
            time.sleep(0.05)
        self.assertFalse(alive(grandchild), "the grandchild it left in its own session was left running")
        with open(self.mark + ".g") as f:
            self.assertEqual(f.read(), "sigint")  # SIGINT first, as to everything stop() ends

    def test_a_full_pipe_is_drained(self):
        # unread, the child blocks in its write and never reaches its handler
        p = self.child("chatty", stdout=subprocess.PIPE)
        time.sleep(0.5)
        self.assertEqual(processes.stop(p, grace=60), 3)

    def test_group_reaches_a_grandchild(self):
        # a shell in a session of its own starts the child and waits for it:
        # SIGINT to the group reaches the grandchild too
        pidfile = os.path.join(self.tmp, "pid")
        script = '%s -c "$1" int "$2" & echo $! > "$3"; wait' % sys.executable
        p = subprocess.Popen(["bash", "-c", script, "sh", CHILD, self.mark, pidfile], start_new_session=True,
                             stdout=subprocess.DEVNULL)
        self.addCleanup(lambda: p.poll() is None and os.killpg(p.pid, signal.SIGKILL))
        self.wait_file(pidfile)
        time.sleep(0.5)
        with open(pidfile) as f:
            grandchild = int(f.read())
        processes.stop(p, group=True, grace=60)
        self.wait_file(self.mark)
        for _ in range(600):
            if not alive(grandchild):
                break
            time.sleep(0.05)
        self.assertFalse(alive(grandchild))

    def test_an_ended_process_is_left_alone(self):
        p = subprocess.Popen([sys.executable, "-c", "pass"])
        p.wait()
        self.assertIsNone(processes.stop(p))


if __name__ == "__main__":
    unittest.main()
