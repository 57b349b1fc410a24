"""The comparison of the round trip: ROS's ``/tf`` at each bag stamp chained base -> tool (and each
link) and compared with this toolchain's forward kinematics."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Reader
from rosbags.typesys import Stores, get_typestore

from ...spatial.rotations import rotation_angle
from ...robot import Robot
from ...runtime import Model
from ..urdf_export import frame_links, joint_names, urdf_root
from .processes import RosError

def quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """Rotation matrix of a unit quaternion (normalised first)."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _transform(row) -> tuple[str, str, np.ndarray]:
    T = np.eye(4)
    T[:3, :3] = quat_matrix(*row[7:11])
    T[:3, 3] = row[4:7]
    return row[2].lstrip("/"), row[3].lstrip("/"), T


def chain_to_base(frame: str, dynamic: dict, static: dict, base: str) -> np.ndarray:
    """base -> frame from child -> (parent, T_parent_child) tables (a stamp's /tf, then /tf_static)."""
    T = np.eye(4)
    seen = set()
    while frame != base:
        if frame in seen:
            raise RosError(f"/tf has a loop at {frame!r}")
        seen.add(frame)
        if frame in dynamic:
            parent, Tpc = dynamic[frame]
        elif frame in static:
            parent, Tpc = static[frame]
        else:
            raise RosError(f"no transform to frame {frame!r} in /tf or /tf_static")
        T = Tpc @ T
        frame = parent
    return T


@dataclass
class PathResult:
    """The round trip of one bag: every sample's tool pose from /tf vs FK."""

    label: str
    samples: int  # JointState messages in the bag
    joint_states_received: int  # of them, seen on /joint_states by the reader
    tf_samples: int  # bag stamps with a /tf message from robot_state_publisher
    compared: int  # samples compared (every bag sample with its /tf)
    max_position_error_m: float
    max_rotation_error_rad: float
    max_link_frame_error: float  # worst |T_ros - T_fk| entry over every link frame and sample
    play_seconds: float
    missing_stamps: list = field(default_factory=list)  # bag stamps (ns) still without /tf
    lost_first_play: int = 0  # samples robot_state_publisher dropped in the first play
    replays: int = 0  # extra plays of the dropped samples (a fresh robot_state_publisher each)

    @property
    def every_sample(self) -> bool:
        return self.compared == self.samples and self.samples > 0


def read_bag(path: Path) -> tuple[list[int], list[list[str]], np.ndarray]:
    """(stamps_ns, names, q) of every /joint_states message in a ROS 1 bag (PyPI rosbags)."""

    ts = get_typestore(Stores.ROS1_NOETIC)
    stamps, names, qs = [], [], []
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == "/joint_states"]
        for conn, _, raw in reader.messages(connections=conns):
            msg = ts.deserialize_ros1(raw, conn.msgtype)
            stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            names.append(list(msg.name))
            qs.append(np.array(msg.position, dtype=float))
    return stamps, names, np.array(qs)


def compare(robot: Robot, label: str, bag: Path, recorded: dict, model=None, play_seconds: float = 0.0) -> PathResult:
    """Every sample of `bag`: chain ROS's /tf at its stamp base -> tool (and each link) vs our FK."""

    m = model or Model(robot, "c")
    stamps, names, q = read_bag(bag)
    want = joint_names(robot)
    base, links = urdf_root(robot), frame_links(robot)
    static: dict = {}
    for msg in recorded["tf_static"]:
        for row in msg:
            parent, child, T = _transform(row)
            static[child] = (parent, T)
    by_stamp: dict = {}
    for msg in recorded["tf"]:
        for row in msg:
            parent, child, T = _transform(row)
            by_stamp.setdefault(row[0] * 1_000_000_000 + row[1], {})[child] = (parent, T)
    js_stamps = {r[0] * 1_000_000_000 + r[1] for r in recorded["joint_states"]}
    worst_p = worst_r = worst_f = 0.0
    compared, missing = 0, []
    for k, ns in enumerate(stamps):
        if names[k] != want:
            raise RosError(f"{bag}: sample {k} names {names[k]}, the URDF's joints are {want}")
        dyn = by_stamp.get(ns)
        if dyn is None:
            missing.append(ns)
            continue
        F = m.fk_frames(q[k])
        T_fk = F[:, -4:]  # the tool, the last column block
        T_ros = chain_to_base(links[-1], dyn, static, base)
        worst_p = max(worst_p, float(np.linalg.norm(T_ros[:3, 3] - T_fk[:3, 3])))
        worst_r = max(worst_r, float(rotation_angle(T_fk[:3, :3].T @ T_ros[:3, :3])))
        for i, name in enumerate(links):  # every named frame is the URDF link of that name
            Ti = chain_to_base(name, dyn, static, base)
            worst_f = max(worst_f, float(np.max(np.abs(Ti - F[:, 4 * i : 4 * i + 4]))))
        compared += 1
    return PathResult(
        label=label, samples=len(stamps), joint_states_received=len(js_stamps & set(stamps)),
        tf_samples=len(set(by_stamp) & set(stamps)), compared=compared,
        max_position_error_m=worst_p, max_rotation_error_rad=worst_r, max_link_frame_error=worst_f,
        play_seconds=play_seconds, missing_stamps=missing,
    )

