#!/usr/bin/python3
"""Velocity-controlled drag in lockstep: the intruder at v_x = --v [d/t0]
for --duration t0, the load cell logged once per control period to --csv.

    rosrun granular_drag velocity_drag.py --v 0.1 --duration 100 --csv drag.csv"""
import argparse
import json
import sys

import rospy

from granular_drag import checks, controllers
from granular_drag.rig_client import RigClient


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ns", default="")
    ap.add_argument("--v", type=float, default=0.1, help="speed [d/t0] (default 0.1)")
    ap.add_argument("--duration", type=float, default=100.0, help="sim time [t0] (default 100)")
    ap.add_argument("--period", type=float, default=0.5, help="logging period [t0] (default 0.5)")
    ap.add_argument("--csv", default="velocity_drag.csv", help="load-cell log (default velocity_drag.csv)")
    ap.add_argument("--summary", help="write a summary as JSON")
    a = ap.parse_args(rospy.myargv(argv if argv is not None else sys.argv)[1:])
    for opt, v in (("--duration", a.duration), ("--period", a.period)):
        checks.positive(ap, v, opt)
    checks.finite(ap, a.v, "--v")  # signed; the rig refuses a speed past its ~max_drag_velocity
    for opt, path in (("--csv", a.csv), ("--summary", a.summary)):
        if path:
            checks.file_out(ap, path, opt)
    controllers.init_node("velocity_drag")
    rig = RigClient(a.ns)
    rig.pause()
    rows = controllers.velocity_drag(rig, a.v, a.duration, a.period, a.csv)
    late = rows[len(rows) // 5:]
    s = {"v": a.v, "rows": len(rows), "csv": a.csv,
         "mean_drag": controllers.mean(r[6] for r in late),
         "speed_min": min(r[2] for r in rows), "speed_max": max(r[2] for r in rows)}
    print(json.dumps(s, indent=1))
    if a.summary:
        checks.write_whole(a.summary, json.dumps(s, indent=1) + "\n", "velocity_drag")
    return 0


if __name__ == "__main__":
    sys.exit(controllers.run_example(main, "velocity_drag"))
