"""Write synthetic bags with the rig's topics, without geometry_msgs or the
generated granular_drag.msg module: message classes are built with
genpy.dynamic from the definition texts (the standard ones are spelled out
here; ours are read from msg/*.msg)."""
import os

import genpy.dynamic
import rospy  # noqa: F401  (rosbag needs rospy.Time via genpy; imported for clarity)

from _paths import ROOT

HEADER = """uint32 seq
time stamp
string frame_id
"""
VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
POINT = "float64 x\nfloat64 y\nfloat64 z\n"
QUAT = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
SEP = "\n" + "=" * 80 + "\n"


def _cat(main, deps):
    return main + "".join(SEP + "MSG: %s\n%s" % (n, t) for n, t in deps)


DEFS = {
    "geometry_msgs/TwistStamped": _cat("std_msgs/Header header\ngeometry_msgs/Twist twist\n",
                                       [("std_msgs/Header", HEADER),
                                        ("geometry_msgs/Twist", "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"),
                                        ("geometry_msgs/Vector3", VECTOR3)]),
    "geometry_msgs/PoseStamped": _cat("std_msgs/Header header\ngeometry_msgs/Pose pose\n",
                                      [("std_msgs/Header", HEADER),
                                       ("geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"),
                                       ("geometry_msgs/Point", POINT), ("geometry_msgs/Quaternion", QUAT)]),
    "geometry_msgs/WrenchStamped": _cat("std_msgs/Header header\ngeometry_msgs/Wrench wrench\n",
                                        [("std_msgs/Header", HEADER),
                                         ("geometry_msgs/Wrench", "geometry_msgs/Vector3 force\ngeometry_msgs/Vector3 torque\n"),
                                         ("geometry_msgs/Vector3", VECTOR3)]),
    "std_msgs/String": "string data\n",
}
for name in ("StressGrid", "SurfaceStress"):
    with open(os.path.join(ROOT, "msg", name + ".msg")) as f:
        DEFS["granular_drag/" + name] = _cat(f.read(), [("std_msgs/Header", HEADER)])


def msg_class(type_name):
    return genpy.dynamic.generate_dynamic(type_name, DEFS[type_name])[type_name]


def write_bag(path, velocity=(), pose=(), wrench=(), grids=(), surfaces=(), scene_yaml=None, ns=""):
    """velocity: [(t, vx)], pose: [(t, x, y)], wrench: [(t, fx, fy)],
    grids: [dict of StressGrid fields incl. 't'], surfaces: [dict incl. 't']."""
    import rosbag
    from genpy import Time
    Tw, Po, Wr = (msg_class("geometry_msgs/" + n) for n in ("TwistStamped", "PoseStamped", "WrenchStamped"))
    SG, SS, St = msg_class("granular_drag/StressGrid"), msg_class("granular_drag/SurfaceStress"), msg_class("std_msgs/String")
    with rosbag.Bag(path, "w") as bag:
        if scene_yaml is not None:
            bag.write(ns + "scene", St(data=scene_yaml), Time.from_sec(1e-9))
        for t, vx in velocity:
            m = Tw()
            m.header.stamp = Time.from_sec(t)
            m.twist.linear.x = vx
            bag.write(ns + "intruder/velocity", m, m.header.stamp)
        for t, x, y in pose:
            m = Po()
            m.header.stamp = Time.from_sec(t)
            m.pose.position.x, m.pose.position.y = x, y
            bag.write(ns + "intruder/pose", m, m.header.stamp)
        for t, fx, fy in wrench:
            m = Wr()
            m.header.stamp = Time.from_sec(t)
            m.wrench.force.x, m.wrench.force.y = fx, fy
            bag.write(ns + "intruder/wrench", m, m.header.stamp)
        for g in grids:
            m = SG()
            m.header.stamp = Time.from_sec(g["t"])
            m.header.frame_id = "bed"
            for k, v in g.items():
                if k != "t":
                    setattr(m, k, list(v) if hasattr(v, "__len__") else v)
            bag.write(ns + "stress_grid", m, m.header.stamp)
        for s in surfaces:
            m = SS()
            m.header.stamp = Time.from_sec(s["t"])
            for k, v in s.items():
                if k != "t":
                    setattr(m, k, list(v) if hasattr(v, "__len__") else v)
            bag.write(ns + "surface_stress", m, m.header.stamp)


def damage_record(path, which=-1):
    """Damage one message record of a bag written above, as a bad disk block
    would, leaving its index whole: the length field of the record header's
    op field (the 4 bytes before b"op=\\x02") set to 2^32 - 1, so rosbag
    opens the bag and fails only when it reads that record.  which: the
    record's position among the message records (-1: the last)."""
    with open(path, "r+b") as f:
        data = f.read()
        at, k = [], data.find(b"op=\x02")
        while k >= 0:
            at.append(k)
            k = data.find(b"op=\x02", k + 1)
        f.seek(at[which] - 4)
        f.write(b"\xff\xff\xff\xff")
