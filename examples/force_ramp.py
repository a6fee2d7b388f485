#!/usr/bin/python3
"""Quasi-static force ramp in lockstep: raises the drag force in steps of
--f-step, holds each for --hold t0, and reports the yield force: the first
force whose mean speed (second half of the hold) exceeds --v-yield.

    rosrun granular_drag force_ramp.py --f-step 0.001 --hold 20 --summary ramp.json"""
import argparse
import json
import sys

import rospy

from granular_drag import checks, controllers
from granular_drag.rig_client import RigClient


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ns", default="")
    ap.add_argument("--f-start", type=float, default=0.0, help="first force [kn d] (default 0)")
    ap.add_argument("--f-step", type=float, default=0.001, help="force step [kn d] (default 0.001)")
    ap.add_argument("--f-max", type=float, default=0.1,
                    help="last force tried [kn d] (default 0.1, the rig's ~max_drag_force)")
    ap.add_argument("--hold", type=float, default=20.0, help="hold per force [t0] (default 20)")
    ap.add_argument("--v-yield", type=float, default=0.002, help="speed that counts as flowing [d/t0] (default 0.002)")
    ap.add_argument("--seed", type=int, default=0, help="reset to this seed first (0: no reset)")
    ap.add_argument("--summary", help="write the result as JSON")
    a = ap.parse_args(rospy.myargv(argv if argv is not None else sys.argv)[1:])
    for opt, v in (("--f-step", a.f_step), ("--f-max", a.f_max), ("--hold", a.hold), ("--v-yield", a.v_yield)):
        checks.positive(ap, v, opt)
    checks.at_least(ap, a.f_start, 0, "--f-start")
    checks.seed(ap, a.seed, "--seed")
    if a.f_max < a.f_start:
        ap.error("--f-max = %g is below --f-start = %g" % (a.f_max, a.f_start))
    if a.summary:
        checks.file_out(ap, a.summary, "--summary")
    controllers.init_node("force_ramp")
    rig = RigClient(a.ns)
    rig.pause()
    if a.seed:
        rig.reset(a.seed)
    fy, table = controllers.force_ramp(rig, a.f_start, a.f_step, a.f_max, a.hold, a.v_yield,
                                       log=lambda F, v: print("F = %.5g kn d: mean speed %.3g d/t0" % (F, v)))
    s = {"yield_force": fy, "v_yield": a.v_yield, "hold": a.hold, "table": table}
    print("yield force: %s kn d" % ("not reached" if fy is None else "%.5g" % fy))
    if a.summary:
        checks.write_whole(a.summary, json.dumps(s, indent=1) + "\n", "force_ramp")
    return 0 if fy is not None else 1


if __name__ == "__main__":
    sys.exit(controllers.run_example(main, "force_ramp"))
