"""Offline analysis of granular_drag runs (issue 4).

Everything here reads bags and JSON summaries written by the headless tool
``granular_drag_sim`` or recorded from the live node; nothing imports the
simulator or the generated ``granular_drag.msg`` module (rosbag rebuilds the
message classes from the definitions stored in the bag).

Modules:
    bagio           reading bags and summaries into numpy arrays
    drag_law        steady speed, F = F_Y + a V^2 fit, bootstrap, Eq. 3
    surface_stress  sigma_rr(theta) averaging, Gaussian fit (Eq. 5), Eq. 7
    stress_field    StressGrid averaging, Airy stress function (Eq. 10, 11), ratios
    velocity_drops  drop detection, scaled log-binned histogram, peak location
    resample        the bootstrap over runs the three above share
    report          figures + docs/validation/results.json

Units are the paper's reduced units (d = 1, m = 1, kn = 1); stresses are
compression positive, as in the messages.
"""
