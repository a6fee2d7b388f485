#!/usr/bin/python3
"""Live plot of the intruder's speed v_x [d/t0] and drag -F_x [kn d] against
sim time, from intruder/velocity and intruder/wrench (matplotlib; Debian
ships neither rqt_plot nor PlotJuggler).

    rosrun granular_drag live_plot.py                      # a window, last --window t0
    rosrun granular_drag live_plot.py --save plot.png --duration 50   # headless

--save: no window (Agg); collects --duration t0 of sim time of messages,
writes the PNG and exits (a wall-clock --timeout guards a silent rig)."""
import argparse
import os
import sys
import threading
import time

import rospy
from geometry_msgs.msg import TwistStamped, WrenchStamped

from granular_drag import checks, controllers


class Series:
    def __init__(self):
        self.lock = threading.Lock()
        self.tv, self.v, self.tf, self.f = [], [], [], []

    def on_vel(self, m):
        with self.lock:
            self.tv.append(m.header.stamp.to_sec())
            self.v.append(m.twist.linear.x)

    def on_wrench(self, m):
        with self.lock:
            self.tf.append(m.header.stamp.to_sec())
            self.f.append(-m.wrench.force.x)

    def copy(self, window=None):
        with self.lock:
            tv, v, tf, f = list(self.tv), list(self.v), list(self.tf), list(self.f)
        if window and tv:
            lo = tv[-1] - window
            i = next((k for k, t in enumerate(tv) if t >= lo), 0)
            j = next((k for k, t in enumerate(tf) if t >= lo), 0)
            tv, v, tf, f = tv[i:], v[i:], tf[j:], f[j:]
        return tv, v, tf, f

    def span(self):
        with self.lock:
            return (self.tv[-1] - self.tv[0]) if len(self.tv) > 1 else 0.0


def draw(fig, axes, s, window):
    tv, v, tf, f = s.copy(window)
    for ax in axes:
        ax.cla()
    axes[0].plot(tv, v, lw=0.8)
    axes[0].set_ylabel("v_x [d/t0]")
    axes[1].plot(tf, f, lw=0.8, color="tab:red")
    axes[1].set_ylabel("drag -F_x [kn d]")
    axes[1].set_xlabel("sim time [t0]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ns", default="", help="the rig's namespace")
    ap.add_argument("--window", type=float, default=200.0, help="sim time shown [t0] (default 200)")
    ap.add_argument("--save", metavar="PNG", help="headless: write this PNG and exit")
    ap.add_argument("--duration", type=float, default=50.0, help="with --save: sim time of data [t0] (default 50)")
    ap.add_argument("--timeout", type=float, default=300.0, help="with --save: wall s before giving up (default 300)")
    a = ap.parse_args(rospy.myargv(argv if argv is not None else sys.argv)[1:])
    for opt, v in (("--window", a.window), ("--duration", a.duration), ("--timeout", a.timeout)):
        checks.positive(ap, v, opt)
    if a.save:
        checks.file_out(ap, a.save, "--save")
    import matplotlib
    if a.save:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import rcsetup
    from matplotlib.backend_bases import FigureCanvasBase
    if a.save:  # the format is the extension's: one matplotlib cannot write failed after the data was taken
        ext = os.path.splitext(a.save)[1].lower().lstrip(".")
        if ext not in FigureCanvasBase.get_supported_filetypes():
            ap.error("--save '%s': '.%s' is no image format matplotlib writes (%s)" % (
                a.save, ext, ", ".join(sorted(FigureCanvasBase.get_supported_filetypes()))))
    if not a.save and matplotlib.get_backend().lower() not in {b.lower() for b in rcsetup.interactive_bk}:
        # plt.show() would return at once with a warning, having shown nothing
        ap.error("no window can be shown (matplotlib backend '%s': DISPLAY unset or no GUI toolkit): "
                 "use --save PNG" % matplotlib.get_backend())

    controllers.init_node("live_plot")
    ns = (a.ns.rstrip("/") + "/") if a.ns else ""
    s = Series()
    rospy.Subscriber(ns + "intruder/velocity", TwistStamped, s.on_vel, queue_size=1000)
    rospy.Subscriber(ns + "intruder/wrench", WrenchStamped, s.on_wrench, queue_size=1000)
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    if a.save:
        end = time.time() + a.timeout
        while s.span() < a.duration and time.time() < end and not rospy.is_shutdown():
            time.sleep(0.1)
        draw(fig, axes, s, None)
        checks.savefig_whole(fig, a.save, dpi=100)  # whole or not at all
        n = len(s.copy()[0])
        print("wrote %s (%d samples, %.3g t0)" % (a.save, n, s.span()))
        return 0 if n > 1 else 1
    from matplotlib.animation import FuncAnimation
    anim = FuncAnimation(fig, lambda _: draw(fig, axes, s, a.window), interval=500, cache_frame_data=False)
    plt.show()
    del anim
    return 0


if __name__ == "__main__":
    sys.exit(controllers.run_example(main, "live_plot"))
