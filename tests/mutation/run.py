#!/usr/bin/python3
"""Mutation check: can the unit tests fail?

Each mutant of mutants.py (a plausible one-line bug in the contact law, the
bottom friction, the integrator, the list, sleeping, the observables, the
rig's bounds or the steady-state estimator) is put into a scratch clone of
this repository's HEAD, the unit tests are rebuilt and run, and the mutant
is reverted.  A mutant is

  KILLED     some test other than a pinned state hash failed (or the binary
             crashed or hung: a timeout counts);
  HASH-ONLY  only the pinned hashes (Golden.*, Sleep.PinnedStateHash) failed:
             a weak guard, since they are re-pinned whenever the physics is
             changed on purpose;
  SURVIVED   every test passed;
  STALE      its text no longer occurs exactly once (the code moved: update
             mutants.py).

Exit status 0 when every mutant outside mutants.EQUIVALENT is KILLED.  Not
part of CI (about 40 rebuilds: ~45 min on two cores); run it after changing
the physics or its tests:

    tests/mutation/run.py                    # every mutant, scratch in /tmp/gd_mutation
    tests/mutation/run.py M10 M31            # some of them
    tests/mutation/run.py --list

The working tree is never touched: the clone is of HEAD (commit first).
"""

import argparse
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from mutants import EQUIVALENT, MUTANTS  # noqa: E402

HASH_TESTS = re.compile(r"^(Golden\.|Sleep\.PinnedStateHash)")
TEST_BIN = "build/devel/lib/granular_drag/granular_drag_unit_tests"


def sh(cmd, cwd, timeout=None):
    return subprocess.run(cmd, shell=True, cwd=cwd, capture_output=True, text=True, timeout=timeout)


def prepare(work, jobs):
    src = sh("git rev-parse --show-toplevel", HERE).stdout.strip()
    if not os.path.isdir(os.path.join(work, ".git")):
        r = sh(f"git clone -q {src} {work}", "/")
        if r.returncode:
            sys.exit(f"run.py: cannot clone {src} into {work}: {r.stderr.strip()}")
    head = sh("git rev-parse HEAD", src).stdout.strip()
    for c in (f"git fetch -q {src} HEAD", f"git checkout -q --force {head}", "git clean -qfd -e build"):
        r = sh(c, work)
        if r.returncode:
            sys.exit(f"run.py: '{c}' failed in {work}: {r.stderr.strip()}")
    os.makedirs(os.path.join(work, "build/devel/lib/python3/dist-packages"), exist_ok=True)
    r = sh("cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 "
           "-DPython3_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=ON", work)
    if r.returncode:
        sys.exit("run.py: cmake failed:\n" + r.stdout[-2000:] + r.stderr[-2000:])
    err = build(work, jobs)
    if err:
        sys.exit("run.py: the unmutated HEAD does not build:\n" + err)
    r = sh(TEST_BIN, work, timeout=1800)
    if r.returncode:
        sys.exit("run.py: the unit tests fail on the unmutated HEAD; fix that first:\n" + r.stdout[-3000:])
    return head


def build(work, jobs):
    """None when the unit tests built, else the end of the build's output."""
    r = sh(f"cmake --build build -j{jobs} --target granular_drag_unit_tests", work)
    return r.stdout[-2000:] + r.stderr[-2000:] if r.returncode else None


def run_one(work, jobs, mid, path, reps, timeout):
    full = os.path.join(work, path)
    text = original = open(full).read()
    for old, new in reps:
        n = text.count(old)
        if n != 1:
            return "STALE", f"pattern found {n} times in {path}"
        text = text.replace(old, new)
    try:
        open(full, "w").write(text)
        err = build(work, jobs)
        if err:
            return "STALE", "does not compile: " + err.strip().splitlines()[-1]
        try:
            r = sh(TEST_BIN, work, timeout=timeout)
        except subprocess.TimeoutExpired:
            return "KILLED", f"hung (> {timeout} s)"
        failed = sorted(set(re.findall(r"^\[  FAILED  \] (\w+\.\w+)", r.stdout, re.M)))
        if r.returncode == 0 and not failed:
            return "SURVIVED", ""
        if not failed:
            return "KILLED", f"exit status {r.returncode} (a crash)"
        strong = [t for t in failed if not HASH_TESTS.match(t)]
        if not strong:
            return "HASH-ONLY", " ".join(failed)
        more = f" (+{len(strong) - 3} more)" if len(strong) > 3 else ""
        return "KILLED", " ".join(strong[:3]) + more
    finally:
        open(full, "w").write(original)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("ids", nargs="*", help="mutant ids (default: all)")
    ap.add_argument("--work", default="/tmp/gd_mutation", help="scratch clone and build (default %(default)s)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=int, default=600, help="seconds a mutated test run may take")
    ap.add_argument("--list", action="store_true", help="print the mutants and exit")
    a = ap.parse_args()
    known = {m[0] for m in MUTANTS}
    bad = [i for i in a.ids if i not in known]
    if bad:
        sys.exit(f"run.py: unknown mutant(s) {', '.join(bad)}; --list shows them")
    chosen = [m for m in MUTANTS if not a.ids or m[0] in a.ids]
    if a.list:
        for mid, path, _, desc in chosen:
            print(f"{mid}  {path}: {desc}" + ("  [equivalent]" if mid in EQUIVALENT else ""))
        return 0
    work = os.path.abspath(a.work)
    head = prepare(work, a.jobs)
    print(f"mutation check of {head[:10]} in {work}: {len(chosen)} mutants", flush=True)
    bad = []
    for mid, path, reps, desc in chosen:
        t0 = time.time()
        status, detail = run_one(work, a.jobs, mid, path, reps, a.timeout)
        if mid in EQUIVALENT and status == "SURVIVED":
            status, detail = "equivalent", EQUIVALENT[mid]
        elif status != "KILLED":
            bad.append(mid)
        print(f"{mid}  {status:10s} {desc}: {detail}  ({time.time() - t0:.0f} s)", flush=True)
    if bad:
        print(f"not killed by a test of the physics: {' '.join(bad)}")
        return 1
    print("every mutant outside EQUIVALENT killed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
