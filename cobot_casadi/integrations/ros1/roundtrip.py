"""The ROS 1 round trip: real ROS programs compute the tool pose from our URDF and our bag, and we
compare it with our own forward kinematics (the paper's Fig. 6, checked instead of looked at).

What :func:`round_trip` runs, all on 127.0.0.1 with ``ROS_HOME``/``ROS_LOG_DIR``/``HOME`` in a
temporary folder, every process started in its own session and stopped by its PID:

1. ``rosmaster --core`` on a free port (plus ``rosout``: what ``roscore`` starts);
2. ``/robot_description`` = :func:`cobot_casadi.integrations.urdf_export.urdf_text`, and
   ``/robot_state_publisher/publish_frequency`` high enough that no sample of the bag is dropped
   (robot_state_publisher ignores a JointState stamped closer than 1/publish_frequency to the last);
3. Debian's ``robot_state_publisher`` (C++, KDL), which turns each ``/joint_states`` message into
   ``/tf`` (moving joints, stamped with the JointState's stamp) and ``/tf_static`` (fixed joints);
4. a reader on Debian's Python 3 (``/usr/bin/python3`` with ``python3-rospy``, so the project's
   venv stays free of ROS) that records every ``/tf``, ``/tf_static`` and ``/joint_states`` message
   as ``tf2_msgs/TFMessage`` / ``sensor_msgs/JointState``;
5. ``rosbag play`` of the exported bag.

Then, for every JointState in the bag, the transforms ROS published with that exact stamp are
chained base -> link0 -> ... -> tool and compared with ``Model(robot, "c")`` at the bag's q:
position error (m), rotation angle error (rad), and the same for every link frame.

:func:`render_path` uses the same session with RViz under Xvfb to take PNG screenshots of poses
along a path (``cobot-casadi rviz``).
"""
from __future__ import annotations

import json
import os
import subprocess
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Reader, Writer
from rosbags.typesys import Stores, get_typestore

from ...loops.ik_loop import run_path
from ...loops.paths import paper_path
from ...loops.tasks import robot_task
from ...robot import Robot
from ...runtime import Model
from ..ros_bags import export_trajectory
from ..urdf_export import urdf_text
from .processes import (RosError, RosNotInstalled, RosSession, inside_private_network, private_network_available,
                        ros_missing, run_in_private_network)
from .tf_check import PathResult, compare, read_bag

# ---------------------------------------------------------------------------------------------
# The round trip
# ---------------------------------------------------------------------------------------------


# Plays of the samples robot_state_publisher dropped, after the first play of a bag; replay k runs
# at 1/2^k of the play rate, so samples that were close in time arrive further apart.
REPLAYS = 5


def write_sub_bag(bag: Path, stamps_ns: set, out: Path) -> Path:
    """A copy of `bag` with only the /joint_states messages stamped in `stamps_ns` (bytes unchanged)."""

    ts = get_typestore(Stores.ROS1_NOETIC)
    if out.exists():
        out.unlink()
    with Reader(bag) as reader, Writer(out) as writer:
        conns = [c for c in reader.connections if c.topic == "/joint_states"]
        wconn = writer.add_connection("/joint_states", conns[0].msgtype, typestore=ts)
        for conn, t, raw in reader.messages(connections=conns):
            msg = ts.deserialize_ros1(raw, conn.msgtype)
            if msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec in stamps_ns:
                writer.write(wconn, t, raw)
    return out


def min_spacing_s(stamps_ns: list[int]) -> float:
    d = np.diff(np.asarray(stamps_ns, dtype=np.int64))
    return float(d.min()) * 1e-9 if len(d) else 1.0


def play_bag(session: RosSession, robot: Robot, urdf: str, label: str, bag: Path, rate: float = 1.0,
             timeout_margin: float = 20.0) -> dict:
    """robot_state_publisher + /tf reader + ``rosbag play`` of one bag; returns what the reader recorded."""
    stamps, _, _ = read_bag(bag)
    if not stamps:
        raise RosError(f"{bag}: no /joint_states messages")
    # robot_state_publisher uses a JointState only if stamped >= last + 1/publish_frequency
    frequency = max(50.0, 2.0 / min_spacing_s(stamps))
    duration = (stamps[-1] - stamps[0]) * 1e-9 / rate
    tag = label.replace("/", "_").replace(" ", "_")
    t0 = time.monotonic()
    rsp = session.start_robot_state_publisher(urdf, frequency, name=f"rsp_{tag}")
    out, ready, played = (session.dir / f"tf_{tag}{ext}" for ext in (".json", ".ready", ".played"))
    reader = session.run_node(
        f"tf_reader_{tag}", "tf_reader",
        [str(out), str(ready), str(played), str(len(stamps)), "1.0", str(duration + timeout_margin)],
    )
    session.wait_for("the /tf reader to connect", ready.exists, 20.0, [(f"tf_reader_{tag}", reader)])
    t_ready = time.monotonic()
    sockets = listening_sockets([p.pid for _, p in session.procs if p.poll() is None])
    player = session.start(f"rosbag_{tag}", ["rosbag", "play", "-q", "-d", "1", "-r", repr(float(rate)), str(bag)])
    try:
        player.wait(timeout=duration + timeout_margin)
    except subprocess.TimeoutExpired:
        raise RosError(f"rosbag play {bag} did not finish within {duration + timeout_margin:.0f} s") from None
    if player.returncode != 0:
        raise RosError(f"rosbag play {bag} exited with {player.returncode}:\n{session.log_tail(f'rosbag_{tag}')}")
    t_played = time.monotonic()
    session.stop(player)  # it has exited: reap any child left in its group
    played.touch()
    try:
        reader.wait(timeout=timeout_margin)
    except subprocess.TimeoutExpired:
        raise RosError(f"the /tf reader did not finish:\n{session.log_tail(f'tf_reader_{tag}')}") from None
    if reader.returncode != 0 or not out.exists():
        raise RosError(f"the /tf reader failed ({reader.returncode}):\n{session.log_tail(f'tf_reader_{tag}')}")
    session.stop(reader)
    session.stop(rsp)
    recorded = json.loads(out.read_text())
    session.timings[f"{label}: nodes up"] = t_ready - t0
    session.timings[f"{label}: rosbag play"] = t_played - t_ready
    session.timings[f"{label}: total"] = time.monotonic() - t0
    recorded["play_seconds"] = t_played - t_ready
    recorded["listening"] = sockets
    return recorded


@dataclass
class RoundTrip:
    robot: str
    results: list[PathResult]
    timings: dict[str, float]
    listening: list[str]  # TCP sockets the master, rosout, robot_state_publisher and reader listen on
    master_uri: str
    pids: list[int]  # every process the session started (all stopped when it returns)
    private_network: bool = False  # ran in a network namespace with loopback only

    def to_json(self) -> dict:
        d = asdict(self)
        for r, res in zip(d["results"], self.results):
            r["every_sample"] = res.every_sample
        return d


def listening_sockets(pids: list[int]) -> list[str]:
    """Local addresses on which the given processes listen (from /proc; empty if unreadable)."""
    inodes = {}
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                try:
                    link = os.readlink(f"/proc/{pid}/fd/{fd}")
                except OSError:
                    continue
                if link.startswith("socket:["):
                    inodes[link[8:-1]] = pid
        except OSError:
            continue
    out = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            if parts[3] != "0A" or parts[9] not in inodes:  # 0A = LISTEN
                continue
            addr, port = parts[1].split(":")
            if v6:
                ip = "::1" if addr == "0" * 31 + "1" else ("::" if set(addr) == {"0"} else addr)
            else:
                ip = ".".join(str(int(addr[i : i + 2], 16)) for i in (6, 4, 2, 0))
            out.append(f"{ip}:{int(port, 16)}")
    return sorted(set(out))


def round_trip(robot: Robot, bags: dict[str, Path], rate: float = 1.0, work_dir: Path | None = None,
               private_network: bool | None = None) -> RoundTrip:
    """Play each bag through robot_state_publisher and compare every sample's /tf with our FK.

    private_network: run every ROS process in a network namespace of its own that has nothing but
    loopback (see :func:`private_network_available`); None = when available.
    Raises RosNotInstalled when Debian's ROS 1 is not there, RosError when a process fails.
    """
    reason = ros_missing()
    if reason:
        raise RosNotInstalled(reason)
    if private_network is None:
        private_network = private_network_available()
    if private_network and not inside_private_network():
        return run_in_private_network(f"{__name__}:round_trip", robot=robot, bags=bags, rate=rate, work_dir=work_dir)

    urdf = urdf_text(robot)
    model = Model(robot, "c")
    t0 = time.monotonic()
    results, listening = [], []
    with RosSession(work_dir) as session:
        session.start_master()
        for label, bag in bags.items():
            recorded = play_bag(session, robot, urdf, label, Path(bag), rate=rate)
            listening = sorted(set(listening) | set(recorded["listening"]))
            result = compare(robot, label, Path(bag), recorded, model, recorded["play_seconds"])
            lost, replays = len(result.missing_stamps), 0
            while result.missing_stamps and replays < REPLAYS:
                # robot_state_publisher dropped some (load: see ROUND_TRIP_PLAY_RATE): play them again
                replays += 1
                sub = write_sub_bag(Path(bag), set(result.missing_stamps), session.dir / f"{label}_replay{replays}.bag")
                again = play_bag(session, robot, urdf, f"{label} replay {replays}", sub, rate=rate / 2**replays)
                for key in ("tf", "tf_static", "joint_states"):
                    recorded[key] += again[key]
                result = compare(robot, label, Path(bag), recorded, model, recorded["play_seconds"])
            result.lost_first_play, result.replays = lost, replays
            results.append(result)
        timings = dict(session.timings)
        pids = [p.pid for _, p in session.procs]
        uri = session.uri
    timings["wall"] = time.monotonic() - t0
    return RoundTrip(robot=robot.name, results=results, timings=timings, listening=listening, master_uri=uri, pids=pids,
                     private_network=inside_private_network())


# ---------------------------------------------------------------------------------------------
# Trajectories of the paper's paths
# ---------------------------------------------------------------------------------------------

# The round trip plays the IK trajectory at this sample rate: robot_state_publisher's default
# publish_frequency (a 1 kHz bag is fine for RViz, but ROS's own /joint_states rates are 30-100 Hz
# and robot_state_publisher's subscriber keeps one message, so dense streams lose samples).
ROUND_TRIP_RATE_HZ = 50.0
# rosbag play speed of the round trip: twice real time, 10 ms between messages.
# robot_state_publisher (roscpp, subscriber queue of 1) drops a JointState that arrives while the
# previous one still waits, i.e. whenever it is descheduled longer than the spacing. Measured on
# this 2-core machine: idle, 10 ms apart lost none in 8 runs of 1002 samples, 2 ms apart lost 6 of
# 2001 and 1 ms apart 777 of 5001; under a parallel C++ build (load 3.5), even 20 ms apart lost
# 5 consecutive samples once. Dropped samples are played again (REPLAYS) and counted.
ROUND_TRIP_PLAY_RATE = 2.0


def path_trajectory(robot: Robot, path: str, task_file=None, **run_kw):
    """The IK loop's run (:func:`cobot_casadi.loops.ik_loop.run_path`, default settings) on the
    task's path ``"circle"`` or ``"line"`` (the robot's shipped task unless `task_file`): the
    trajectory the ``ik`` command exports."""

    return run_path(robot, paper_path(path, robot_task(robot, task_file)), **run_kw)


def export_path_bags(robot: Robot, paths, out_dir: Path, max_rate_hz: float | None = ROUND_TRIP_RATE_HZ) -> dict:
    """Run the IK loop on each path and export it (bag + YAML); returns {path: (run, ExportedTrajectory)}."""

    out = {}
    for name in paths:
        run = path_trajectory(robot, name)
        out[name] = (run, export_trajectory(robot, run.t, run.q, run.qdot, out_dir, f"{robot.name}_{name}", max_rate_hz=max_rate_hz))
    return out
