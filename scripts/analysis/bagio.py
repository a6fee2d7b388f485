"""Read granular_drag bags and run summaries into numpy arrays.

The bag is read with python3-rosbag, which rebuilds every message class from
the definition stored in the bag itself, so this module never imports the
generated ``granular_drag.msg`` package (nor geometry_msgs): a bag recorded
from the live node or written by the headless tool reads the same.

Topics (sim-time stamps in header.stamp, 1 t0 = 1 s):
    intruder/velocity  geometry_msgs/TwistStamped   twist.linear.x = v_x
    intruder/pose      geometry_msgs/PoseStamped    pose.position.x (unwrapped)
    intruder/wrench    geometry_msgs/WrenchStamped  force of the grains on the intruder
    stress_grid        granular_drag/StressGrid     (compression positive)
    surface_stress     granular_drag/SurfaceStress  (compression positive)
    scene              std_msgs/String              resolved scene YAML
Topic names are matched with or without a leading namespace ("/rig/stress_grid"
matches "stress_grid").
"""
import json
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from . import checks

# A summary the tool writes is a few kB; what is larger is not one (and is
# not read into memory).
MAX_SUMMARY_BYTES = 16 * 1024 * 1024


def regular_file_problem(path: str) -> Optional[str]:
    """Why path is not a regular file to read (a FIFO would block the read,
    /dev/zero never end it), or None where it is one."""
    try:
        os.stat(path)
    except OSError as e:
        return "cannot be read (%s)" % e.strerror
    kind = checks.kind_of(path)  # the commands' own test (python/granular_drag/checks.py)
    return "is " + kind if kind else None


TOPICS = ("intruder/velocity", "intruder/pose", "intruder/wrench",
          "stress_grid", "surface_stress", "scene")


@dataclass
class StressGridFrame:
    """One StressGrid message as arrays of shape (ny, nx), compression positive."""
    t: float
    origin_x: float
    origin_y: float
    cell_size: float
    nx: int
    ny: int
    kernel_width: float
    averaging_window: float
    samples: int
    intruder_frame: bool
    frame_id: str
    contact: Dict[str, np.ndarray]   # keys 'xx', 'xy', 'yx', 'yy'
    kinetic: Dict[str, np.ndarray]

    def total(self, comp: str) -> np.ndarray:
        """Contact + kinetic part of component comp ('xx', 'xy', 'yx', 'yy')."""
        return self.contact[comp] + self.kinetic[comp]

    def cell_centres(self):
        """(X, Y) arrays of shape (ny, nx): cell centres in the message's frame."""
        xs = self.origin_x + (np.arange(self.nx) + 0.5) * self.cell_size
        ys = self.origin_y + (np.arange(self.ny) + 0.5) * self.cell_size
        return np.meshgrid(xs, ys)


@dataclass
class SurfaceFrame:
    """One SurfaceStress message."""
    t: float
    theta: np.ndarray
    sigma_rr: np.ndarray
    intruder_diameter: float
    samples: int
    averaging_window: float


@dataclass
class RunData:
    """Everything a bag holds, as arrays (empty arrays when a topic is absent)."""
    path: str
    vel_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    vel_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pose_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pose_x: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pose_y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wrench_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wrench_fx: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wrench_fy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    stress_grids: List[StressGridFrame] = field(default_factory=list)
    surface: List[SurfaceFrame] = field(default_factory=list)
    scene_yaml: Optional[str] = None

    def scene(self) -> dict:
        """The resolved scene as a nested dict ({} when the bag has none)."""
        if not self.scene_yaml:
            return {}
        import yaml
        return yaml.safe_load(self.scene_yaml) or {}


def _topic_key(topic: str) -> Optional[str]:
    t = topic.lstrip("/")
    for k in TOPICS:
        if t == k or t.endswith("/" + k):
            return k
    return None


def _stamp(msg, fallback) -> float:
    h = getattr(msg, "header", None)
    if h is not None:
        s = h.stamp.to_sec()
        if s != 0.0:
            return s
    return fallback.to_sec()


def _grid(msg, t) -> StressGridFrame:
    nx, ny = int(msg.nx), int(msg.ny)

    def arr(name):
        a = np.asarray(getattr(msg, name), dtype=float)
        if a.size != nx * ny:
            raise ValueError("stress_grid field %s has %d values, expected nx*ny = %d"
                             % (name, a.size, nx * ny))
        return a.reshape(ny, nx)   # row-major iy*nx + ix

    comps = ("xx", "xy", "yx", "yy")
    return StressGridFrame(
        t=t, origin_x=float(msg.origin_x), origin_y=float(msg.origin_y),
        cell_size=float(msg.cell_size), nx=nx, ny=ny,
        kernel_width=float(msg.kernel_width), averaging_window=float(msg.averaging_window),
        samples=int(msg.samples), intruder_frame=bool(msg.intruder_frame),
        frame_id=msg.header.frame_id,
        contact={c: arr("contact_" + c) for c in comps},
        kinetic={c: arr("kinetic_" + c) for c in comps})


def _damage_errors():
    """What python3-rosbag raises on a file that is not a bag, or on a damaged
    record (it decodes the version line as UTF-8 and trusts every length
    field): rosbag's own format errors, genpy's deserialisation errors, and
    the struct, decoding and EOF errors that come through unwrapped."""
    import struct
    import genpy
    import rosbag
    return (rosbag.ROSBagException, genpy.DeserializationError, struct.error,
            UnicodeDecodeError, EOFError)


def read_bag(path: str, topics=None, stress_grids: bool = True) -> RunData:
    """Read one bag.  topics: subset of TOPICS (default all); stress_grids=False
    skips the (large) stress_grid messages."""
    import rosbag
    problem = regular_file_problem(path)
    if problem:
        raise IOError("%s %s" % (path, problem))
    want = set(topics or TOPICS)
    if not stress_grids:
        want.discard("stress_grid")
    out = RunData(path=path)
    damage = _damage_errors()
    try:
        bag = rosbag.Bag(path, "r")
    except rosbag.ROSBagUnindexedException as e:
        raise IOError("%s is unindexed (the run was interrupted?): run `rosbag reindex %s` "
                      "or redo the run (%s)" % (path, path, e))
    except damage as e:  # rosbag decodes its version line and headers without a check of its own
        raise IOError("%s is not a readable rosbag (%s: %s)" % (path, type(e).__name__, e))
    try:
        _read_into(out, bag, want)
    except damage as e:
        raise IOError("%s is damaged: one of its records cannot be read (%s: %s), so none of it "
                      "is used; copy the bag again or redo the run" % (path, type(e).__name__, e))
    finally:
        bag.close()
    return out


def _read_into(out: RunData, bag, want) -> None:
    """The messages of the wanted topics of an open bag, into out (sorted by stamp)."""
    vel, pose, wr = [], [], []
    info = bag.get_type_and_topic_info()
    names = [tp for tp in info.topics if _topic_key(tp) in want]
    for topic, msg, bag_t in bag.read_messages(topics=names):
        key = _topic_key(topic)
        if key == "scene":
            if out.scene_yaml is None:
                out.scene_yaml = msg.data
            continue
        t = _stamp(msg, bag_t)
        if key == "intruder/velocity":
            vel.append((t, msg.twist.linear.x))
        elif key == "intruder/pose":
            pose.append((t, msg.pose.position.x, msg.pose.position.y))
        elif key == "intruder/wrench":
            wr.append((t, msg.wrench.force.x, msg.wrench.force.y))
        elif key == "stress_grid":
            out.stress_grids.append(_grid(msg, t))
        elif key == "surface_stress":
            out.surface.append(SurfaceFrame(
                t=t, theta=np.asarray(msg.theta, float), sigma_rr=np.asarray(msg.sigma_rr, float),
                intruder_diameter=float(msg.intruder_diameter), samples=int(msg.samples),
                averaging_window=float(msg.averaging_window)))
    if vel:
        a = np.array(sorted(vel))
        out.vel_t, out.vel_x = a[:, 0], a[:, 1]
    if pose:
        a = np.array(sorted(pose))
        out.pose_t, out.pose_x, out.pose_y = a[:, 0], a[:, 1], a[:, 2]
    if wr:
        a = np.array(sorted(wr))
        out.wrench_t, out.wrench_fx, out.wrench_fy = a[:, 0], a[:, 1], a[:, 2]
    out.stress_grids.sort(key=lambda g: g.t)
    out.surface.sort(key=lambda s: s.t)


def load_summary(path: str) -> Optional[dict]:
    """The run's JSON summary, or None when it is missing or unreadable (not
    a regular file, over MAX_SUMMARY_BYTES, not JSON, not a JSON object)."""
    if regular_file_problem(path) or os.path.getsize(path) > MAX_SUMMARY_BYTES:
        return None
    try:
        with open(path) as f:
            s = json.load(f)
    except (OSError, ValueError, RecursionError):  # RecursionError: nested too deep ('[' x 200000)
        return None
    return s if isinstance(s, dict) else None


def bag_problem(path: str) -> Optional[str]:
    """Why the bag at path is not a whole, indexed rosbag 2.0, from its first
    bytes alone (no rosbag import): missing, not a regular file, no version
    line, no index (an interrupted run: index_pos 0) or one beyond the end
    (cut short); None where it looks whole."""
    problem = regular_file_problem(path)
    if problem:
        return problem
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
        size = os.path.getsize(path)
    except OSError as e:
        return "cannot be read (%s)" % e.strerror
    version = b"#ROSBAG V2.0\n"
    if not head.startswith(version) or len(head) < len(version) + 4:
        return "is not a rosbag 2.0 file"
    hlen = int.from_bytes(head[len(version):len(version) + 4], "little")
    fields, i = head[len(version) + 4:len(version) + 4 + hlen], 0
    index_pos = None
    while i + 4 <= len(fields):
        flen = int.from_bytes(fields[i:i + 4], "little")
        name, _, value = fields[i + 4:i + 4 + flen].partition(b"=")
        if name == b"index_pos" and len(value) == 8:
            index_pos = int.from_bytes(value, "little")
        i += 4 + flen
    if index_pos is None:
        return "has no file header (not a rosbag 2.0 file)"
    if index_pos == 0:
        return "is unindexed (an interrupted run)"
    if index_pos >= size:
        return "is cut short (its index lies beyond its %d bytes)" % size
    return None


def summary_complete(path: str) -> bool:
    """True when the summary exists and says "complete": true (a finished run)."""
    s = load_summary(path)
    return bool(s) and s.get("complete") is True


def number(x, default: Optional[float] = None) -> Optional[float]:
    """x as a float where it is a JSON number (a bool is not one), else
    default: what every reader of a summary or scene applies to a value it
    did not write itself."""
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else default


def transient_setting(scene: Optional[dict]) -> Optional[float]:
    """The scene's run.transient [t0] for drag_law.steady_speed: a number, or
    None for auto, absent or no scene (MSER-5 then finds the transient)."""
    return number(scene_value(scene, "run.transient")) if scene else None


def scene_value(scene: dict, dotted: str, default=None):
    """scene_value(scene, 'intruder.diameter') with a default for absent or 'auto'."""
    cur = scene
    for part in dotted.split("."):
        if not isinstance(cur, dict) or part not in cur:
            return default
        cur = cur[part]
    if cur is None or cur == "auto":
        return default
    return cur


def grain_intruder_en(summary: dict) -> Optional[float]:
    """The grain-intruder restitution from a run summary.

    Accepted layouts: "e_n": {pair type: value} or
    "pair_types": {pair type: {"e_n": value, ...}} (what the tool writes), or
    a plain number.  Eq. 3 needs the small-grain/intruder pair (the paper's m_r
    uses m, the small mass): the key naming both "small" and "intruder" is
    taken, else the mean over keys naming the intruder."""
    summary = summary or {}
    table = {}
    en = summary.get("e_n")
    if number(en) is not None:
        return float(en)
    if isinstance(en, dict):
        table.update({k: v for k, v in en.items() if isinstance(v, (int, float))})
    pt = summary.get("pair_types")
    if isinstance(pt, dict):
        for k, v in pt.items():
            if isinstance(v, dict) and isinstance(v.get("e_n"), (int, float)):
                table.setdefault(k, v["e_n"])
    intr = {k: float(v) for k, v in table.items() if "intruder" in k.lower()}
    if not intr:
        return None
    small = [v for k, v in intr.items() if "small" in k.lower()]
    return float(np.mean(small or list(intr.values())))


def run_dirs(results_dir: str) -> List[str]:
    """Run folders under a sweep folder: those holding a summary.json."""
    out = []
    for name in sorted(os.listdir(results_dir)):
        p = os.path.join(results_dir, name)
        if os.path.isdir(p) and os.path.exists(os.path.join(p, "summary.json")):
            out.append(p)
    return out
