"""Trajectory bags without ROS (PyPI ``rosbags`` only): a ROS 2 bag (rosbag2, storage MCAP) of a
run's joint states, link frames and robot description, and the ROS 1 pair of a bag of
``sensor_msgs/JointState`` and a ``trajectory_msgs/JointTrajectory`` as YAML.

ROS 2: :func:`export_ros2_bag`
------------------------------
``<stem>_ros2/`` is a rosbag2 folder (``metadata.yaml`` version 9, Jazzy and later, and
``<stem>_ros2.mcap``, profile ``ros2``, CDR messages, ``ros2msg`` schemas), laid out as a live
graph of a joint-state source plus ``robot_state_publisher`` would record it:

* ``/robot_description`` — ``std_msgs/msg/String``, once at the first stamp: the URDF of
  :mod:`cobot_casadi.integrations.urdf_export`; offered QoS keep-last 1, reliable,
  **transient local** (robot_state_publisher's latched topic, so a late subscriber still gets it).
* ``/tf_static`` — ``tf2_msgs/msg/TFMessage``, once: every fixed URDF joint's parent -> child
  (the named frames on their links, the tool, ``world -> root`` when the robot has a base
  transform), at the joint's constant origin; transient local like tf2's static broadcaster.
* ``/joint_states`` — ``sensor_msgs/msg/JointState``, one per sample: ``name`` = the joint names,
  ``position`` = q, ``velocity`` = q̇ (empty if not given), ``effort`` = τ (empty if not given or
  at a sample whose row is NaN: the control run's last sample, after which no torque is applied).
* ``/tf`` — ``tf2_msgs/msg/TFMessage``, one per sample: every moving URDF joint's
  parent -> child, computed from the generated ``<robot>_fk_frames``
  (:class:`~cobot_casadi.integrations.urdf_export.TfTree`), and, when the desired pose is
  given, ``<root> -> tool_desired`` (the path's η_d: position, and R = Rz(ψ) Ry(θ) Rx(φ)).
  Chaining /tf and /tf_static from the root gives every link of the URDF, the tool included, as
  this toolchain's forward kinematics computes it (tests/test_ros2_outputs.py: ≤ 1e-12).

Every header stamp equals the message's MCAP log and publish time, ``start_stamp`` + t (the
same stamps as the ROS 1 bag). Open the folder with ``ros2 bag play``/``ros2 bag info``, or the
``.mcap`` in Foxglove (docs/viewer.md).

ROS 1: :func:`export_trajectory`
--------------------------------
The one call the ``ik`` and ``control`` commands make for ``--bag-format ros1``::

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

Floats are written with 17 significant digits, so both files carry the computed values exactly
(the bags hold float64 as is).

>>> import numpy as np, tempfile
>>> from cobot_casadi.robot import load_robot
>>> robot = load_robot("cobot7")
>>> t = np.linspace(0.0, 1.0, 51); q = np.outer(np.cos(t), robot.q_mid)
>>> files = export_trajectory(robot, t, q, None, tempfile.mkdtemp(), "demo")
>>> files.samples, files.bag.name, files.yaml.name
(51, 'demo.bag', 'demo.yaml')
>>> bag = export_ros2_bag(robot, t, q, None, tempfile.mkdtemp(), "demo")
>>> bag.path.name, bag.mcap.name, bag.messages
('demo_ros2', 'demo_ros2.mcap', {'/robot_description': 1, '/tf_static': 1, '/joint_states': 51, '/tf': 51})
"""
from __future__ import annotations

import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag1 import Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from .. import __version__
from ..robot import Robot
from ..runtime import Model
from ..spatial.rotations import homogeneous, quaternion_from_rotation, rotation_from_yaw_pitch_roll
from .urdf_export import TfTree, joint_names, urdf_root, urdf_text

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


# ---- ROS 2: rosbag2 in MCAP ------------------------------------------------------------------

ROS2_TYPESTORE = Stores.ROS2_JAZZY  # metadata.yaml version 9 is Jazzy's (and later) format
ROS2_BAG_VERSION = 9
TF_TOPIC, TF_STATIC_TOPIC, ROBOT_DESCRIPTION_TOPIC = "/tf", "/tf_static", "/robot_description"
ROS2_TOPICS = {  # topic -> message type, in the order the connections are added
    ROBOT_DESCRIPTION_TOPIC: "std_msgs/msg/String",
    TF_STATIC_TOPIC: "tf2_msgs/msg/TFMessage",
    JOINT_STATES_TOPIC: "sensor_msgs/msg/JointState",
    TF_TOPIC: "tf2_msgs/msg/TFMessage",
}
DESIRED_FRAME = "tool_desired"  # child frame of the desired tool pose on /tf (parent: the URDF's root)
# rmw's "not set" duration (RMW_DURATION_INFINITE), what a live recording stores for deadline etc.
_QOS_INFINITE = QosTime(sec=9223372036, nsec=854775807)


def _qos(depth: int, latched: bool) -> list[Qos]:
    return [Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
                durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
                deadline=_QOS_INFINITE, lifespan=_QOS_INFINITE, liveliness=QosLiveliness.AUTOMATIC,
                liveliness_lease_duration=_QOS_INFINITE, avoid_ros_namespace_conventions=False)]


# Offered QoS per topic, as the real publishers offer them: robot_state_publisher
# (rclcpp::QoS(1).transient_local()) for /robot_description, tf2_ros' static broadcaster (depth 1,
# transient local) and broadcaster (depth 100), a joint-state publisher (rclcpp's default depth 10).
ROS2_QOS = {ROBOT_DESCRIPTION_TOPIC: _qos(1, True), TF_STATIC_TOPIC: _qos(1, True),
            JOINT_STATES_TOPIC: _qos(10, False), TF_TOPIC: _qos(100, False)}


@dataclass(frozen=True)
class ExportedRos2Bag:
    path: Path  # the rosbag2 folder (metadata.yaml and the .mcap)
    mcap: Path
    samples: int  # JointState (= /tf) messages
    stamps_ns: tuple[int, ...]  # their stamps, ns
    messages: dict  # topic -> messages written


def desired_pose(eta_d) -> np.ndarray:
    """The 4x4 pose of η_d = [x, y, z, ψ, θ, φ]: R = Rz(ψ) Ry(θ) Rx(φ) (the paper's, as the IK uses it)."""
    eta_d = np.asarray(eta_d, dtype=float)
    return homogeneous(rotation_from_yaw_pitch_roll(eta_d[3:]), eta_d[:3])


class _Ros2Messages:
    """The message classes of the typestore and the builders of the bag's messages."""

    def __init__(self):
        self.ts = get_typestore(ROS2_TYPESTORE)
        T = self.ts.types
        self.Time, self.Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
        self.Vector3, self.Quaternion = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
        self.Transform, self.TransformStamped = T["geometry_msgs/msg/Transform"], T["geometry_msgs/msg/TransformStamped"]
        self.TFMessage, self.JointState, self.String = (T["tf2_msgs/msg/TFMessage"], T["sensor_msgs/msg/JointState"],
                                                        T["std_msgs/msg/String"])

    def header(self, ns: int, frame_id: str = ""):
        return self.Header(stamp=self.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame_id)

    def transform(self, ns: int, parent: str, child: str, T: np.ndarray):
        x, y, z, w = quaternion_from_rotation(T[:3, :3])
        return self.TransformStamped(
            header=self.header(ns, parent), child_frame_id=child,
            transform=self.Transform(translation=self.Vector3(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                                     rotation=self.Quaternion(x=x, y=y, z=z, w=w)))

    def serialize(self, msg, topic: str) -> bytes:
        return self.ts.serialize_cdr(msg, ROS2_TOPICS[topic])


def export_ros2_bag(
    robot: Robot,
    t,
    q,
    qd=None,
    out_dir: str | Path = ".",
    stem: str = "trajectory",
    *,
    effort=None,
    desired=None,
    model: Model | None = None,
    start_stamp: float = START_STAMP,
    max_rate_hz: float | None = None,
) -> ExportedRos2Bag:
    """Write the rosbag2 folder ``<out_dir>/<stem>_ros2/`` (see the module docstring), replacing it.

    Args:
        robot: the robot that moves (its joint names, URDF and generated fk_frames).
        t: (m,) sample times in s, strictly increasing; q, qd: (m, n) positions and velocities (qd may be None).
        effort: (m, n) joint torques or None; a row of NaN writes an empty effort for that sample.
        desired: (m, 6) desired tool pose η_d = [x, y, z, ψ, θ, φ] per sample, or None (no ``tool_desired`` frame).
        model: a compiled ``Model(robot, "c")`` to reuse (default: made here; the C is cached).
        start_stamp: stamp (s) of t = 0; max_rate_hz: keep only samples at least 1/max_rate_hz apart.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    m, n = len(t), robot.n
    if m == 0:
        raise ValueError("t: no samples")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t: must be finite and strictly increasing")
    q = _as_2d("q", q, m, n)
    qd = None if qd is None else _as_2d("qd", qd, m, n)
    if effort is not None:
        effort = np.asarray(effort, dtype=float)
        if effort.shape != (m, n):
            raise ValueError(f"effort: expected shape ({m}, {n}), got {effort.shape}")
        rows_nan = np.all(np.isnan(effort), axis=1)
        if not np.all(np.isfinite(effort[~rows_nan])):
            raise ValueError("effort: contains non-finite values outside all-NaN rows")
    desired = None if desired is None else _as_2d("desired", desired, m, 6)
    if start_stamp + t[0] <= 0:
        raise ValueError(f"start_stamp + t[0] must be > 0 (a zero stamp means unset), got {start_stamp + t[0]}")
    keep = thin(t, max_rate_hz)
    t, q = t[keep], q[keep]
    qd, effort, desired = (None if a is None else a[keep] for a in (qd, effort, desired))

    model = model if model is not None else Model(robot, "c")
    fk_frames = model.raw("fk_frames")
    tree = TfTree(robot)
    msgs = _Ros2Messages()
    names, empty = joint_names(robot), np.zeros(0)
    stamps = [stamp_ns(start_stamp + tk) for tk in t]

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    bag_dir = out / f"{stem}_ros2"
    if bag_dir.exists():
        shutil.rmtree(bag_dir)  # rosbags refuses to overwrite a bag
    counts = dict.fromkeys(ROS2_TOPICS, 0)
    writer = Writer2(bag_dir, version=ROS2_BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data("generator", f"cobot-casadi {__version__}")
    writer.set_custom_data("robot", robot.name)
    with writer:
        conns = {topic: writer.add_connection(topic, msgtype, typestore=msgs.ts, offered_qos_profiles=ROS2_QOS[topic])
                 for topic, msgtype in ROS2_TOPICS.items()}

        def put(topic: str, ns: int, msg) -> None:
            writer.write(conns[topic], ns, msgs.serialize(msg, topic))
            counts[topic] += 1

        put(ROBOT_DESCRIPTION_TOPIC, stamps[0], msgs.String(data=urdf_text(robot)))
        put(TF_STATIC_TOPIC, stamps[0], msgs.TFMessage(transforms=[
            msgs.transform(stamps[0], parent, child, T) for parent, child, T in tree.static()]))
        for k, ns in enumerate(stamps):
            e = None if effort is None or np.isnan(effort[k, 0]) else effort[k]
            put(JOINT_STATES_TOPIC, ns, msgs.JointState(
                header=msgs.header(ns), name=list(names), position=np.array(q[k], dtype=np.float64),
                velocity=empty if qd is None else np.array(qd[k], dtype=np.float64),
                effort=empty if e is None else np.array(e, dtype=np.float64)))
            frames = fk_frames(q[k])[0].reshape(4, -1, order="F")
            moving = [msgs.transform(ns, parent, child, T) for parent, child, T in tree.moving(frames, q[k])]
            if desired is not None:
                moving.append(msgs.transform(ns, tree.root, DESIRED_FRAME, desired_pose(desired[k])))
            put(TF_TOPIC, ns, msgs.TFMessage(transforms=moving))
    return ExportedRos2Bag(path=bag_dir, mcap=bag_dir / f"{bag_dir.name}.mcap", samples=len(t), stamps_ns=tuple(stamps),
                           messages=counts)
