"""Trajectory export for ROS 1: a bag of ``sensor_msgs/JointState`` and a
``trajectory_msgs/JointTrajectory`` as YAML. Needs PyPI ``rosbags`` only, not ROS.

The one call the ``ik`` and ``control`` commands make::

    from cobot_casadi.integrations.ros_bags import export_trajectory
    files = export_trajectory(robot, t, q, qd, out_dir, "circle")   # -> files.bag, files.yaml

* ``<stem>.bag`` — topic ``/joint_states``, one ``sensor_msgs/JointState`` per sample: ``name`` =
  the robot file's joint names (the URDF's revolute joints, see :mod:`cobot_casadi.integrations.urdf_export`),
  ``position`` = q, ``velocity`` = q̇ (empty if not given), ``effort`` = τ (empty if not given),
  ``header.stamp`` = ``start_stamp`` + t (also the bag's record time), ``header.seq`` = sample index.
  ``rosbag play <stem>.bag`` with ``robot_state_publisher`` running moves the URDF in RViz.
  robot_state_publisher ignores a JointState stamped less than 1/``publish_frequency`` (default
  50 Hz, i.e. 20 ms) after the last one it used: set its ``publish_frequency`` to at least
  1/dt, or pass ``max_rate_hz=50`` to thin the bag.
* ``<stem>.yaml`` — one ``trajectory_msgs/JointTrajectory`` in the YAML form ``rostopic pub -f``
  and genpy read: ``header`` (stamp 0 = "start now", ``frame_id`` = the URDF's root link), ``joint_names``,
  and one point per sample with ``positions``, ``velocities``, ``accelerations`` (empty unless
  given), ``effort`` (empty unless given) and ``time_from_start`` = t - t[0].

Floats are written with 17 significant digits, so both files carry the computed values exactly.

>>> import numpy as np, tempfile
>>> from cobot_casadi.robot import load_robot
>>> robot = load_robot("cobot7")
>>> t = np.linspace(0.0, 1.0, 51); q = np.outer(np.cos(t), robot.q_mid)
>>> files = export_trajectory(robot, t, q, None, tempfile.mkdtemp(), "demo")
>>> files.samples, files.bag.name, files.yaml.name
(51, 'demo.bag', 'demo.yaml')
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_typestore

from ..robot import Robot
from .urdf_export import joint_names, urdf_root

JOINT_STATES_TOPIC = "/joint_states"
# Header stamp of sample t = 0 in the bag (s). Not 0: a zero stamp means "unset" in ROS, and
# robot_state_publisher only uses a JointState stamped >= 1/publish_frequency after the previous
# one (its first "previous" is time 0).
START_STAMP = 1.0


@dataclass(frozen=True)
class ExportedTrajectory:
    bag: Path
    yaml: Path
    samples: int  # JointState messages in the bag (= points in the YAML)
    stamps_ns: tuple[int, ...]  # header stamps of the bag's messages, ns


def _as_2d(name: str, a, m: int, n: int) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.shape != (m, n):
        raise ValueError(f"{name}: expected shape ({m}, {n}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains non-finite values")
    return arr


def thin(t: np.ndarray, max_rate_hz: float | None) -> np.ndarray:
    """Indices of the samples kept at most `max_rate_hz` apart in time (first and last kept)."""
    if max_rate_hz is None:
        return np.arange(len(t))
    if max_rate_hz <= 0:
        raise ValueError(f"max_rate_hz: must be > 0, got {max_rate_hz}")
    spacing = 1.0 / max_rate_hz
    keep = [0]
    for k in range(1, len(t)):
        if t[k] - t[keep[-1]] >= spacing - 1e-9:
            keep.append(k)
    if keep[-1] != len(t) - 1:
        if len(keep) > 1 and t[-1] - t[keep[-1]] < spacing - 1e-9:
            keep[-1] = len(t) - 1  # replace, so no two kept samples are closer than the spacing
        else:
            keep.append(len(t) - 1)
    return np.array(keep)


def stamp_ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


def export_trajectory(
    robot: Robot,
    t,
    q,
    qd=None,
    out_dir: str | Path = ".",
    stem: str = "trajectory",
    *,
    qdd=None,
    effort=None,
    start_stamp: float = START_STAMP,
    max_rate_hz: float | None = None,
) -> ExportedTrajectory:
    """Write ``<out_dir>/<stem>.bag`` and ``<out_dir>/<stem>.yaml`` (see the module docstring).

    Args:
        robot: the robot the joint names come from.
        t: (m,) sample times in s, strictly increasing.
        q: (m, n) joint positions (rad); qd, qdd: (m, n) velocities, accelerations or None;
        effort: (m, n) joint torques (N·m) or None.
        start_stamp: header stamp (s) of t = 0 in the bag.
        max_rate_hz: if given, keep only samples at least 1/max_rate_hz apart (first and last kept).
    Returns:
        the paths written, the number of samples and their bag stamps.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    m, n = len(t), robot.n
    if m == 0:
        raise ValueError("t: no samples")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t: must be finite and strictly increasing")
    q = _as_2d("q", q, m, n)
    qd = None if qd is None else _as_2d("qd", qd, m, n)
    qdd = None if qdd is None else _as_2d("qdd", qdd, m, n)
    effort = None if effort is None else _as_2d("effort", effort, m, n)
    if start_stamp + t[0] <= 0:
        raise ValueError(f"start_stamp + t[0] must be > 0 (a zero stamp means unset), got {start_stamp + t[0]}")
    keep = thin(t, max_rate_hz)
    pick = lambda a: None if a is None else a[keep]  # noqa: E731
    t, q, qd, qdd, effort = t[keep], q[keep], pick(qd), pick(qdd), pick(effort)

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = joint_names(robot)
    bag = out / f"{stem}.bag"
    stamps = write_joint_state_bag(bag, names, [stamp_ns(start_stamp + tk) for tk in t], q, qd, effort)
    yaml = out / f"{stem}.yaml"
    yaml.write_text(joint_trajectory_yaml(names, t - t[0], q, qd, qdd, effort, frame_id=urdf_root(robot)), encoding="utf-8")
    return ExportedTrajectory(bag=bag, yaml=yaml, samples=len(t), stamps_ns=tuple(stamps))


def write_joint_state_bag(path: Path, names, stamps_ns, q, qd=None, effort=None, topic: str = JOINT_STATES_TOPIC) -> list[int]:
    """A ROS 1 bag with one sensor_msgs/JointState per row of q, stamped (and recorded) at stamps_ns."""
    ts = get_typestore(Stores.ROS1_NOETIC)
    JointState = ts.types["sensor_msgs/msg/JointState"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    path = Path(path)
    if path.exists():
        path.unlink()  # rosbags refuses to overwrite
    empty = np.zeros(0)
    with Writer(path) as writer:
        conn = writer.add_connection(topic, JointState.__msgtype__, typestore=ts)
        for k, ns in enumerate(stamps_ns):
            msg = JointState(
                header=Header(seq=k, stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=""),
                name=list(names),
                position=np.array(q[k], dtype=np.float64),
                velocity=empty if qd is None else np.array(qd[k], dtype=np.float64),
                effort=empty if effort is None else np.array(effort[k], dtype=np.float64),
            )
            writer.write(conn, ns, ts.serialize_ros1(msg, JointState.__msgtype__))
    return list(stamps_ns)


# ---- YAML ------------------------------------------------------------------------------------


def yaml_float(x: float) -> str:
    """A float YAML 1.1 (PyYAML, genpy) reads back as the same float: 17 digits, always a '.'."""
    x = float(x)
    if math.isnan(x):
        return ".nan"
    if math.isinf(x):
        return ".inf" if x > 0 else "-.inf"
    s = repr(x)
    if "e" in s and "." not in s.split("e")[0]:
        mant, exp = s.split("e")
        s = f"{mant}.0e{exp}"
    return s


def _flow(v) -> str:
    return "[" + ", ".join(yaml_float(x) for x in v) + "]"


def joint_trajectory_yaml(names, t_from_start, q, qd=None, qdd=None, effort=None, frame_id: str = "") -> str:
    """The YAML text of one trajectory_msgs/JointTrajectory (see the module docstring)."""
    lines = [
        "# trajectory_msgs/JointTrajectory written by cobot-casadi",
        "header:",
        "  seq: 0",
        "  stamp: {secs: 0, nsecs: 0}",
        f"  frame_id: \"{frame_id}\"",
        "joint_names: [" + ", ".join(f'"{n}"' for n in names) + "]",
        "points:",
    ]
    for k, tk in enumerate(t_from_start):
        ns = stamp_ns(tk)
        lines += [
            f"  - positions: {_flow(q[k])}",
            f"    velocities: {_flow(qd[k]) if qd is not None else '[]'}",
            f"    accelerations: {_flow(qdd[k]) if qdd is not None else '[]'}",
            f"    effort: {_flow(effort[k]) if effort is not None else '[]'}",
            f"    time_from_start: {{secs: {ns // 1_000_000_000}, nsecs: {ns % 1_000_000_000}}}",
        ]
    return "\n".join(lines) + "\n"
