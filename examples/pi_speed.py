#!/usr/bin/python3
"""PI speed controller in lockstep: holds the intruder's speed at --target
[d/t0] with the drag force, one Step call per control period.

    roslaunch granular_drag drag.launch start_paused:=true real_time_factor:=0 &
    rosrun granular_drag pi_speed.py --target 0.03 --duration 1000

Prints (and with --summary writes as JSON) the mean speed after the
transient, its error, the commands sent and applied, and the wall time."""
import argparse
import json
import sys
import time

import rospy

from granular_drag import checks, controllers
from granular_drag.rig_client import RigClient


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ns", default="", help="the rig's namespace (default: this node's)")
    ap.add_argument("--target", type=float, default=0.03, help="speed [d/t0] (default 0.03)")
    ap.add_argument("--duration", type=float, default=1000.0, help="sim time [t0] (default 1000)")
    ap.add_argument("--period", type=float, default=0.5, help="control period [t0] (default 0.5)")
    ap.add_argument("--kp", type=float, default=2.0, help="proportional gain [kn d per d/t0] (default 2)")
    ap.add_argument("--ki", type=float, default=0.2, help="integral gain [kn d per d] (default 0.2)")
    ap.add_argument("--f-max", type=float, default=0.1,
                    help="force clamp [kn d] (default 0.1, the rig's ~max_drag_force)")
    ap.add_argument("--transient", type=float, default=200.0, help="left out of the mean [t0] (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="reset to this seed first (0: no reset)")
    ap.add_argument("--csv", help="write t, v (period mean), F per period")
    ap.add_argument("--summary", help="write the summary as JSON")
    a = ap.parse_args(rospy.myargv(argv if argv is not None else sys.argv)[1:])
    # before the run (python/granular_drag/checks.py): nothing is lost at its end
    for opt, v in (("--duration", a.duration), ("--period", a.period), ("--target", a.target),
                   ("--f-max", a.f_max)):
        checks.positive(ap, v, opt)
    for opt, v in (("--kp", a.kp), ("--ki", a.ki)):
        checks.at_least(ap, v, 0, opt)
    if not a.period <= a.duration:
        ap.error("--duration = %g is shorter than one --period = %g" % (a.duration, a.period))
    if not 0 <= a.transient <= a.duration - a.period:  # at least one period left for the mean
        ap.error("--transient = %g must lie in [0, --duration - --period = %g]" % (a.transient, a.duration - a.period))
    checks.seed(ap, a.seed, "--seed")
    for opt, path in (("--csv", a.csv), ("--summary", a.summary)):
        if path:
            checks.file_out(ap, path, opt)

    controllers.init_node("pi_speed")
    rig = RigClient(a.ns)
    rig.pause()
    if a.seed:
        rig.reset(a.seed)
    diag0 = controllers.advance_commands(a.ns)
    w0 = time.time()
    rows, sent = controllers.pi_speed(rig, a.target, a.duration, a.period, a.kp, a.ki, f0=0.0, f_max=a.f_max)
    wall = time.time() - w0
    applied = controllers.advance_commands(a.ns) - diag0 if diag0 is not None else None
    t0 = rows[0][0]
    x0 = [r for r in rows if r[0] - t0 >= a.transient]
    v_mean = controllers.mean(r[1] for r in x0)
    s = {
        "target": a.target, "mean_speed": v_mean, "relative_error": (v_mean - a.target) / a.target,
        "transient": a.transient, "periods": len(rows), "commands_sent": sent, "commands_applied": applied,
        "sim_time": rows[-1][0] - t0 + a.period, "wall_s": wall, "periods_per_wall_s": len(rows) / wall,
        "max_force": max(r[2] for r in rows), "mean_force": controllers.mean(r[2] for r in x0),
    }
    print(json.dumps(s, indent=1))
    if a.csv:
        checks.write_whole(a.csv, "t,v,F\n" + "".join("%.9g,%.9g,%.9g\n" % r for r in rows), "pi_speed")
    if a.summary:
        checks.write_whole(a.summary, json.dumps(s, indent=1) + "\n", "pi_speed")
    return 0


if __name__ == "__main__":
    sys.exit(controllers.run_example(main, "pi_speed"))
