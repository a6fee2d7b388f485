"""Runs an example script of examples/ as a user would (its own process, the
test's ROS_MASTER_URI) and returns its JSON summary."""
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLES = os.path.join(HERE, "..", "..", "examples")


def run_example(name, *args, timeout=540, summary=True):
    fd, path = tempfile.mkstemp(suffix=".json")
    os.close(fd)
    cmd = [sys.executable, os.path.join(EXAMPLES, name)] + list(args) + (["--summary", path] if summary else [])
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        out = p.stdout + p.stderr
        if p.returncode != 0:
            raise AssertionError("%s failed (%d):\n%s" % (name, p.returncode, out))
        if not summary:
            return out
        with open(path) as f:
            return json.load(f)
    finally:
        os.remove(path)  # on failure and without --summary too: a test run leaves nothing in /tmp
