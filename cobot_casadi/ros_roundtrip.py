"""The ROS 1 round trip: real ROS programs compute the tool pose from our URDF and our bag, and we
compare it with our own forward kinematics (the paper's Fig. 6, checked instead of looked at).

What :func:`round_trip` runs, all on 127.0.0.1 with ``ROS_HOME``/``ROS_LOG_DIR``/``HOME`` in a
temporary folder, every process started in its own session and stopped by its PID:

1. ``rosmaster --core`` on a free port (plus ``rosout``: what ``roscore`` starts);
2. ``/robot_description`` = :func:`cobot_casadi.urdf.urdf_text`, and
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
import math
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import xmlrpc.client
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .ik import rotation_angle
from .robot import Robot
from .urdf import BASE_LINK, TOOL_LINK, link_in_dh_frame, link_name, urdf_text

ROS_PYTHON = os.environ.get("COBOT_CASADI_ROS_PYTHON", "/usr/bin/python3")
RSP_BINARY = "/usr/lib/robot_state_publisher/robot_state_publisher"
ROSOUT_BINARY = "/usr/lib/rosout/rosout"
HOST = "127.0.0.1"
# Debian packages of the headless round trip (docs/ros.md); RViz adds RVIZ_PACKAGES.
ROS_PACKAGES = (
    "python3-rosmaster python3-rospy python3-rosbag ros-robot-state-publisher python3-tf2-msgs "
    "python3-sensor-msgs python3-trajectory-msgs python3-roslaunch python3-rosparam python3-rostopic rosout"
)
RVIZ_PACKAGES = "rviz xvfb xauth imagemagick python3-visualization-msgs"


class RosNotInstalled(RuntimeError):
    """A program or module of Debian's ROS 1 that the round trip needs is missing."""


class RosError(RuntimeError):
    """A ROS process failed or timed out; the message names it and quotes its log."""


def ros_missing(rviz: bool = False) -> str | None:
    """None if the round trip (and RViz rendering, if `rviz`) can run here, else what is missing."""
    missing = []
    for exe in ("rosmaster", "rosbag"):
        if shutil.which(exe, path="/usr/bin:/bin") is None:
            missing.append(exe)
    if not os.access(RSP_BINARY, os.X_OK):
        missing.append(RSP_BINARY)
    if not os.access(ROS_PYTHON, os.X_OK):
        missing.append(ROS_PYTHON)
    else:
        mods = "rospy, tf2_msgs.msg, sensor_msgs.msg" + (", visualization_msgs.msg" if rviz else "")
        res = subprocess.run([ROS_PYTHON, "-c", f"import {mods}"], capture_output=True, text=True, env=_clean_env())
        if res.returncode != 0:
            missing.append(f"{ROS_PYTHON} modules ({res.stderr.strip().splitlines()[-1] if res.stderr.strip() else mods})")
    if rviz:
        for exe in ("rviz", "Xvfb"):
            if shutil.which(exe, path="/usr/bin:/bin") is None:
                missing.append(exe)
        if not os.access("/usr/bin/import", os.X_OK):
            missing.append("/usr/bin/import (imagemagick)")
    if not missing:
        return None
    pkgs = ROS_PACKAGES + (" " + RVIZ_PACKAGES if rviz else "")
    return f"ROS 1 not installed ({', '.join(missing)} missing): apt-get install -y --no-install-recommends {pkgs}"


def _clean_env() -> dict:
    """An environment with no trace of the venv (Debian's Python must not see its site-packages)."""
    keep = ("LANG", "LC_ALL", "TERM", "USER", "LOGNAME", "TZ")
    env = {k: os.environ[k] for k in keep if k in os.environ}
    env.update(PATH="/usr/bin:/bin", PYTHONNOUSERSITE="1", PYTHONDONTWRITEBYTECODE="1")
    return env


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------------------------------------
# Processes
# ---------------------------------------------------------------------------------------------


class RosSession:
    """A private ROS master on 127.0.0.1 and the processes started against it.

    A context manager: leaving it stops every process it started (SIGINT, then SIGTERM, then
    SIGKILL, each to the process group of a PID it created) and removes its temporary folder
    unless ``keep`` is set.
    """

    def __init__(self, work_dir: str | Path | None = None, keep: bool = False):
        self._own_dir = work_dir is None
        self.dir = Path(tempfile.mkdtemp(prefix="cobot-casadi-ros-")) if work_dir is None else Path(work_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.keep = keep or not self._own_dir
        self.port = _free_port()
        self.uri = f"http://{HOST}:{self.port}"
        for sub in ("home", "ros_home", "log"):
            (self.dir / sub).mkdir(exist_ok=True)
        self.env = _clean_env()
        self.env.update(
            HOME=str(self.dir / "home"),
            XDG_CACHE_HOME=str(self.dir / "home" / ".cache"),
            ROS_MASTER_URI=self.uri,
            ROS_IP=HOST,
            ROS_HOME=str(self.dir / "ros_home"),
            ROS_LOG_DIR=str(self.dir / "log"),
        )
        self.procs: list[tuple[str, subprocess.Popen]] = []
        self._stopped: set[int] = set()
        self.timings: dict[str, float] = {}

    # -- lifetime --

    def __enter__(self) -> "RosSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        for name, p in reversed(self.procs):
            self.stop(p)
        self.procs.clear()
        if not self.keep:
            shutil.rmtree(self.dir, ignore_errors=True)

    def start(self, name: str, argv: list[str], env: dict | None = None, pass_fds=()) -> subprocess.Popen:
        log = open(self.dir / f"{name}.log", "ab")
        p = subprocess.Popen(argv, env=env or self.env, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                             start_new_session=True, cwd=self.dir, pass_fds=pass_fds)
        log.close()
        self.procs.append((name, p))
        return p

    def stop(self, p: subprocess.Popen, grace: float = 3.0) -> None:
        """Stop a process we started, and what it spawned in its own session, by its PID.

        SIGINT (ROS nodes shut down cleanly on it), then SIGTERM, then SIGKILL, each sent to the
        process group whose id is the PID we started (``start_new_session=True``); a final SIGKILL
        to that group catches children that outlived their leader (rosbag's player). Done once per
        process, right after it ends, so a group id is never signalled after it could be reused.
        """
        if p.pid in self._stopped:
            return
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if p.poll() is not None:
                break
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                break
            try:
                p.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                continue
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        self._stopped.add(p.pid)

    def log_tail(self, name: str, lines: int = 15) -> str:
        path = self.dir / f"{name}.log"
        if not path.exists():
            return "(no log)"
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])

    def _check_alive(self, name: str, p: subprocess.Popen) -> None:
        if p.poll() is not None:
            raise RosError(f"{name} exited with code {p.returncode}:\n{self.log_tail(name)}")

    # -- master --

    @property
    def master(self) -> xmlrpc.client.ServerProxy:
        return xmlrpc.client.ServerProxy(self.uri)

    def start_master(self, timeout: float = 15.0) -> None:
        t0 = time.monotonic()
        p = self.start("rosmaster", ["rosmaster", "--core", "-p", str(self.port), "-w", "3"])
        while True:
            self._check_alive("rosmaster", p)
            try:
                code, _, _ = self.master.getPid("/cobot_casadi")
                if code == 1:
                    break
            except (ConnectionError, OSError, xmlrpc.client.Error):
                pass
            if time.monotonic() - t0 > timeout:
                raise RosError(f"rosmaster did not answer on {self.uri} within {timeout} s:\n{self.log_tail('rosmaster')}")
            time.sleep(0.05)
        if os.access(ROSOUT_BINARY, os.X_OK):
            self.start("rosout", [ROSOUT_BINARY, "__name:=rosout"])
        self.timings["master"] = time.monotonic() - t0

    def set_param(self, key: str, value) -> None:
        code, msg, _ = self.master.setParam("/cobot_casadi", key, value)
        if code != 1:
            raise RosError(f"setParam {key}: {msg}")

    def wait_for(self, what: str, predicate, timeout: float, procs=()) -> None:
        t0 = time.monotonic()
        while not predicate():
            for name, p in procs:
                self._check_alive(name, p)
            if time.monotonic() - t0 > timeout:
                raise RosError(f"timed out after {timeout} s waiting for {what}")
            time.sleep(0.02)

    def subscribers(self, topic: str) -> list[str]:
        code, _, (pubs, subs, _) = self.master.getSystemState("/cobot_casadi")
        return next((nodes for t, nodes in subs if t == topic), [])

    def publishers(self, topic: str) -> list[str]:
        code, _, (pubs, subs, _) = self.master.getSystemState("/cobot_casadi")
        return next((nodes for t, nodes in pubs if t == topic), [])

    # -- nodes --

    def start_robot_state_publisher(self, urdf: str, publish_frequency: float, name: str = "robot_state_publisher",
                                    timeout: float = 15.0) -> subprocess.Popen:
        """robot_state_publisher with `urdf` as /robot_description, subscribed to /joint_states."""
        self.set_param("/robot_description", urdf)
        self.set_param(f"/{name}/publish_frequency", float(publish_frequency))
        p = self.start(name, [RSP_BINARY, f"__name:={name}"])
        self.wait_for(f"{name} to subscribe to /joint_states",
                      lambda: f"/{name}" in self.subscribers("/joint_states") and f"/{name}" in self.publishers("/tf_static"),
                      timeout, [(name, p)])
        return p

    def run_ros_python(self, name: str, script: str, args: list[str], env: dict | None = None) -> subprocess.Popen:
        """Start a script on Debian's Python (rospy) as a node of this session."""
        path = self.dir / f"{name}.py"
        path.write_text(script)
        return self.start(name, [ROS_PYTHON, str(path), *args], env=env)

    def start_xvfb(self, width: int, height: int, timeout: float = 15.0) -> str:
        """An X server of our own (Xvfb picks a free display, no TCP); returns its DISPLAY."""
        r, w = os.pipe()
        try:
            self.start("xvfb", ["Xvfb", "-displayfd", str(w), "-screen", "0", f"{width}x{height}x24", "-nolisten", "tcp"],
                       pass_fds=(w,))
            os.close(w)
            w = -1
            buf = b""
            t0 = time.monotonic()
            os.set_blocking(r, False)
            while not buf.endswith(b"\n"):
                try:
                    chunk = os.read(r, 64)
                except BlockingIOError:
                    chunk = None
                if chunk == b"":
                    raise RosError(f"Xvfb exited before giving a display:\n{self.log_tail('xvfb')}")
                if chunk:
                    buf += chunk
                elif time.monotonic() - t0 > timeout:
                    raise RosError(f"Xvfb gave no display within {timeout} s:\n{self.log_tail('xvfb')}")
                else:
                    time.sleep(0.02)
        finally:
            os.close(r)
            if w >= 0:
                os.close(w)
        return f":{int(buf.strip())}"


# ---------------------------------------------------------------------------------------------
# The /tf reader (runs on Debian's Python 3 with rospy)
# ---------------------------------------------------------------------------------------------

TF_READER = r'''
"""Record /tf, /tf_static and /joint_states until every expected stamp has its /tf (or quiet)."""
import json, os, sys, threading, time
import rospy
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage

out, ready_file, played_file, expected, quiet, timeout = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
lock = threading.Lock()
tf, tf_static, js = [], [], []
tf_stamps = set()
last = [time.monotonic()]

def rows(msg):
    return [[tr.header.stamp.secs, tr.header.stamp.nsecs, tr.header.frame_id, tr.child_frame_id,
             tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z,
             tr.transform.rotation.x, tr.transform.rotation.y, tr.transform.rotation.z, tr.transform.rotation.w]
            for tr in msg.transforms]

def on_tf(msg, static):
    r = rows(msg)
    with lock:
        (tf_static if static else tf).append(r)
        if not static:
            tf_stamps.update((x[0], x[1]) for x in r)
        last[0] = time.monotonic()

def on_js(msg):
    with lock:
        js.append([msg.header.stamp.secs, msg.header.stamp.nsecs, list(msg.name), list(msg.position)])
        last[0] = time.monotonic()

rospy.init_node("cobot_casadi_tf_reader", anonymous=True, disable_signals=True)
sub_tf = rospy.Subscriber("/tf", TFMessage, on_tf, callback_args=False, queue_size=None, tcp_nodelay=True)
sub_static = rospy.Subscriber("/tf_static", TFMessage, on_tf, callback_args=True, queue_size=None)
sub_js = rospy.Subscriber("/joint_states", JointState, on_js, queue_size=None, tcp_nodelay=True)
t0 = time.monotonic()
while not (tf_static and sub_tf.get_num_connections() > 0):
    if time.monotonic() - t0 > timeout:
        sys.exit("no /tf_static or /tf publisher within %g s" % timeout)
    time.sleep(0.01)
open(ready_file, "w").close()
while True:
    time.sleep(0.01)
    with lock:
        done = len(tf_stamps) >= expected and len(js) >= expected
        idle = time.monotonic() - last[0]
    if done or (os.path.exists(played_file) and idle > quiet) or time.monotonic() - t0 > timeout:
        break
with lock:
    json.dump({"tf": tf, "tf_static": tf_static, "joint_states": js}, open(out + ".tmp", "w"))
os.replace(out + ".tmp", out)
rospy.signal_shutdown("done")
'''


# ---------------------------------------------------------------------------------------------
# Comparison
# ---------------------------------------------------------------------------------------------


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


def chain_to_base(frame: str, dynamic: dict, static: dict, base: str = BASE_LINK) -> np.ndarray:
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
    from rosbags.rosbag1 import Reader
    from rosbags.typesys import Stores, get_typestore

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
    from .model import Model
    from .urdf import revolute_joint_names

    m = model or Model(robot, "c")
    stamps, names, q = read_bag(bag)
    want = revolute_joint_names(robot)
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
        T_fk = F[:, 4 * (robot.n + 1) : 4 * (robot.n + 2)]
        T_ros = chain_to_base(TOOL_LINK, dyn, static)
        worst_p = max(worst_p, float(np.linalg.norm(T_ros[:3, 3] - T_fk[:3, 3])))
        worst_r = max(worst_r, float(rotation_angle(T_fk[:3, :3].T @ T_ros[:3, :3])))
        for i in range(robot.n + 1):
            Ti = chain_to_base(link_name(i), dyn, static)
            worst_f = max(worst_f, float(np.max(np.abs(Ti - F[:, 4 * i : 4 * i + 4] @ link_in_dh_frame(robot, i)))))
        compared += 1
    return PathResult(
        label=label, samples=len(stamps), joint_states_received=len(js_stamps & set(stamps)),
        tf_samples=len(set(by_stamp) & set(stamps)), compared=compared,
        max_position_error_m=worst_p, max_rotation_error_rad=worst_r, max_link_frame_error=worst_f,
        play_seconds=play_seconds, missing_stamps=missing,
    )


# ---------------------------------------------------------------------------------------------
# The round trip
# ---------------------------------------------------------------------------------------------


# Plays of the samples robot_state_publisher dropped, after the first play of a bag; replay k runs
# at 1/2^k of the play rate, so samples that were close in time arrive further apart.
REPLAYS = 5


def write_sub_bag(bag: Path, stamps_ns: set, out: Path) -> Path:
    """A copy of `bag` with only the /joint_states messages stamped in `stamps_ns` (bytes unchanged)."""
    from rosbags.rosbag1 import Reader, Writer
    from rosbags.typesys import Stores, get_typestore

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
    reader = session.run_ros_python(
        f"tf_reader_{tag}", TF_READER,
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
    if private_network and not _inside_private_network():
        return _run_in_private_network("round_trip", robot=robot, bags=bags, rate=rate, work_dir=work_dir)
    from .model import Model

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
                     private_network=_inside_private_network())


# ---------------------------------------------------------------------------------------------
# A private network: every ROS process in a network namespace with loopback only
# ---------------------------------------------------------------------------------------------
#
# rosmaster and rospy nodes bind 127.0.0.1 when ROS_IP is 127.0.0.1, but roscpp's XML-RPC server
# (robot_state_publisher, rosout, rosbag play, rviz) always binds 0.0.0.0. Where the kernel lets
# us (``unshare --net --map-root-user``: unprivileged user namespaces, on by default in Debian),
# the whole session runs in a network namespace of its own whose only interface is loopback, so
# nothing it opens is reachable from outside and no port can clash with another ROS on the host.
# Elsewhere it runs as is (``RoundTrip.private_network`` says which).

_NETNS_ENV = "COBOT_CASADI_PRIVATE_NETWORK"
_IP = shutil.which("ip", path="/usr/sbin:/sbin:/usr/bin:/bin")
_UNSHARE = shutil.which("unshare", path="/usr/bin:/bin")
_netns_ok: bool | None = None


def _netns_prefix() -> list[str]:
    return [_UNSHARE, "--net", "--map-root-user", "--", "/bin/sh", "-c", f'{_IP} link set lo up && exec "$0" "$@"']


def private_network_available() -> bool:
    """True if ``unshare --net --map-root-user`` and ``ip`` work here (checked once)."""
    global _netns_ok
    if _netns_ok is None:
        _netns_ok = False
        if _IP and _UNSHARE and os.environ.get("COBOT_CASADI_NO_PRIVATE_NETWORK") != "1":
            try:
                res = subprocess.run([*_netns_prefix(), "/bin/true"], capture_output=True, timeout=10)
                _netns_ok = res.returncode == 0
            except (OSError, subprocess.TimeoutExpired):
                pass
    return _netns_ok


def _inside_private_network() -> bool:
    return os.environ.get(_NETNS_ENV) == "1"


def _run_in_private_network(func: str, **kwargs):
    """Call `func` of this module with `kwargs` in a child Python inside a fresh network namespace."""
    import pickle
    import sys

    with tempfile.TemporaryDirectory(prefix="cobot-casadi-netns-") as tmp:
        req, res = Path(tmp) / "request.pickle", Path(tmp) / "result.pickle"
        req.write_bytes(pickle.dumps((func, kwargs)))
        env = dict(os.environ, **{_NETNS_ENV: "1"})
        proc = subprocess.run([*_netns_prefix(), sys.executable, "-m", "cobot_casadi.ros_roundtrip", str(req), str(res)], env=env)
        if not res.exists():
            raise RosError(f"the private-network child exited with {proc.returncode} and no result")
        status, value = pickle.loads(res.read_bytes())  # our own file, written by our own child
    if status == "error":
        kind, message = value
        raise {"RosNotInstalled": RosNotInstalled, "ValueError": ValueError}.get(kind, RosError)(message)
    return value


def _child_main(argv: list[str]) -> int:
    import pickle

    from cobot_casadi import ros_roundtrip  # by name, not __main__, so results unpickle in the parent

    req, res = argv
    func, kwargs = pickle.loads(Path(req).read_bytes())
    try:
        value = ("ok", getattr(ros_roundtrip, func)(**kwargs))
    except Exception as exc:  # handed back to the parent, which raises it again
        value = ("error", (type(exc).__name__, f"{exc}"))
    Path(res).write_bytes(pickle.dumps(value))
    return 0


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


def path_trajectory(robot: Robot, path: str, **run_kw):
    """The IK loop's run (:func:`cobot_casadi.ik_loop.run_path`, default settings) on the paper's
    path ``"circle"`` or ``"line"``: the trajectory the ``ik`` command exports."""
    from .ik_loop import run_path
    from .paths import paper_path

    return run_path(robot, paper_path(path, robot.name), **run_kw)


def export_path_bags(robot: Robot, paths, out_dir: Path, max_rate_hz: float | None = ROUND_TRIP_RATE_HZ) -> dict:
    """Run the IK loop on each path and export it (bag + YAML); returns {path: (run, ExportedTrajectory)}."""
    from .ros_export import export_trajectory

    out = {}
    for name in paths:
        run = path_trajectory(robot, name)
        out[name] = (run, export_trajectory(robot, run.t, run.q, run.qdot, out_dir, f"{robot.name}_{name}", max_rate_hz=max_rate_hz))
    return out


# ---------------------------------------------------------------------------------------------
# RViz under Xvfb: poses along a path as PNGs (the paper's Fig. 6)
# ---------------------------------------------------------------------------------------------

MARKER_TOPIC = "/cobot_casadi/markers"
IMPORT = "/usr/bin/import"  # ImageMagick's (a /usr/local/bin/convert may be a stand-in)
CONVERT = "/usr/bin/convert"
# RViz 1.14 under Xvfb occasionally aborts at start-up (std::length_error in a deque, about 1 run
# in 10 here); it is started again, at most this many times in all.
RVIZ_ATTEMPTS = 3

POSE_SHOOTER = r'''
"""Publish each pose on /joint_states (and the path as markers), let RViz draw it, take a screenshot."""
import json, subprocess, sys, time
import rospy
from geometry_msgs.msg import Point
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

spec = json.load(open(sys.argv[1]))
rospy.init_node("cobot_casadi_rviz_poses", disable_signals=True)
js_pub = rospy.Publisher("/joint_states", JointState, queue_size=10)
mk_pub = rospy.Publisher(spec["marker_topic"], MarkerArray, queue_size=1, latch=True)
t0 = time.monotonic()
while mk_pub.get_num_connections() < 1 or js_pub.get_num_connections() < 1:
    if time.monotonic() - t0 > spec["timeout"]:
        sys.exit("RViz or robot_state_publisher did not subscribe within %g s" % spec["timeout"])
    time.sleep(0.05)
print("subscribed %.2f" % (time.monotonic() - t0), flush=True)

def marker(mid, kind, rgba, scale):
    m = Marker()
    m.header.frame_id = spec["frame"]
    m.ns, m.id, m.type, m.action = "cobot_casadi", mid, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = scale
    m.color = ColorRGBA(*rgba)
    return m

def markers(k):
    path = marker(0, Marker.LINE_STRIP, (0.95, 0.45, 0.1, 1.0), spec["line_width"])
    path.points = [Point(*p) for p in spec["path_points"]]
    shots = marker(1, Marker.SPHERE_LIST, (0.1, 0.1, 0.1, 1.0), 2.5 * spec["line_width"])
    shots.points = [Point(*p) for p in spec["pose_points"][: k + 1]]
    title = marker(2, Marker.TEXT_VIEW_FACING, (0.0, 0.0, 0.0, 1.0), spec["text_height"])
    title.pose.position = Point(*spec["text_point"])
    title.text = spec["title"]
    out = [path, shots, title]
    for j in range(k + 1):  # the time of every pose so far, next to its tool point
        label = marker(3 + j, Marker.TEXT_VIEW_FACING, (0.1, 0.1, 0.1, 1.0), 0.7 * spec["text_height"])
        x, y, z = spec["pose_points"][j]
        label.pose.position = Point(x, y, z - spec["label_lift"])
        label.text = spec["labels"][j]
        out.append(label)
    return MarkerArray(markers=out)

for k, (q, png) in enumerate(zip(spec["poses"], spec["pngs"])):
    mk_pub.publish(markers(k))
    t_end = time.monotonic() + (spec["warmup"] if k == 0 else 0.0) + spec["settle"]
    while time.monotonic() < t_end:
        msg = JointState()
        msg.header.stamp = rospy.Time.now()
        msg.name, msg.position = spec["names"], q
        js_pub.publish(msg)
        time.sleep(0.05)
    subprocess.run([spec["import"], "-display", spec["display"], "-window", "root", png], check=True)
    print("shot %d %.2f" % (k, time.monotonic() - t0), flush=True)
rospy.signal_shutdown("done")
'''


def rviz_config(fixed_frame: str, focal, distance: float, yaw: float, pitch: float, width: int, height: int) -> str:
    """An RViz 1 config: white background, grid, RobotModel, tool/base axes, our markers, no panels."""
    fx, fy, fz = (float(v) for v in focal)
    return f"""Panels: []
Visualization Manager:
  Class: ""
  Displays:
    - Class: rviz/Grid
      Enabled: true
      Name: Grid
      Cell Size: 0.1
      Plane Cell Count: 20
      Color: 190; 190; 190
      Reference Frame: {fixed_frame}
      Value: true
    - Class: rviz/RobotModel
      Enabled: true
      Name: RobotModel
      Robot Description: robot_description
      Visual Enabled: true
      Collision Enabled: false
      Alpha: 1
      Value: true
    - Class: rviz/Axes
      Enabled: true
      Name: Tool axes
      Reference Frame: tool
      Length: {0.06 * distance!r}
      Radius: {0.004 * distance!r}
      Value: true
    - Class: rviz/MarkerArray
      Enabled: true
      Name: Path
      Marker Topic: {MARKER_TOPIC}
      Value: true
  Enabled: true
  Global Options:
    Background Color: 255; 255; 255
    Fixed Frame: {fixed_frame}
    Frame Rate: 10
  Name: root
  Tools: []
  Value: true
  Views:
    Current:
      Class: rviz/Orbit
      Name: Current View
      Distance: {distance!r}
      Focal Point:
        X: {fx!r}
        Y: {fy!r}
        Z: {fz!r}
      Focal Shape Fixed Size: true
      Focal Shape Size: 0.0
      Near Clip Distance: 0.01
      Pitch: {pitch!r}
      Yaw: {yaw!r}
      Target Frame: <Fixed Frame>
      Value: Orbit (rviz)
    Saved: ~
Window Geometry:
  Displays:
    collapsed: true
  Height: {height}
  Width: {width}
  X: 0
  Y: 0
  Hide Left Dock: true
  Hide Right Dock: true
  Selection:
    collapsed: true
  Time:
    collapsed: true
  Tool Properties:
    collapsed: true
  Views:
    collapsed: true
"""


@dataclass
class Rendering:
    robot: str
    path: str
    pngs: list[str]
    overlay: str
    times: list[float]  # trajectory time of each pose (s)
    files: dict[str, str]
    timings: dict[str, float]
    rviz_restarts: int = 0
    private_network: bool = False

    def __str__(self) -> str:
        lines = [f"{self.robot} {self.path}: {len(self.pngs)} poses at t = " + ", ".join(f"{t:.2f}" for t in self.times) + " s"
                 + (" (ROS and RViz in a private loopback-only network)" if self.private_network else "")]
        lines += [f"  {p}" for p in self.pngs] + [f"  {self.overlay} (all poses overlaid)"]
        lines += [f"  {k}: {v}" for k, v in self.files.items()]
        lines.append("  timings: " + ", ".join(f"{k} {v:.1f} s" for k, v in self.timings.items())
                     + (f" (RViz restarted {self.rviz_restarts}x after a start-up abort)" if self.rviz_restarts else ""))
        return "\n".join(lines)


def _camera(points: np.ndarray, path_points: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    """Orbit camera (focal point, distance, yaw, pitch) that frames every point and looks at the
    path across its main direction, from the side away from the base, slightly from above."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    focal = 0.5 * (lo + hi)
    extent = float(np.max(hi - lo))
    c = path_points.mean(axis=0)
    _, _, vt = np.linalg.svd(path_points - c)
    normal = np.cross(vt[0], [0.0, 0.0, 1.0])  # horizontal, across the path's main direction
    if np.linalg.norm(normal[:2]) < 1e-9:
        normal = np.array([c[0], c[1], 0.0]) if np.linalg.norm(c[:2]) > 1e-9 else np.array([1.0, 0.0, 0.0])
    if np.dot(normal[:2], c[:2]) < 0:
        normal = -normal
    yaw = math.atan2(normal[1], normal[0]) + 0.5  # a little to the side, for depth
    return focal, 1.5 * extent + 0.2, yaw, 0.35


def pose_indices(points: np.ndarray, poses: int, index: np.ndarray) -> np.ndarray:
    """`poses` sample indices evenly spaced in arc length along the tool path (ends included), so
    that the slow start and end of the time law (eq. 26) do not crowd the pictures."""
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    if s[-1] <= 0.0:
        return np.array([index[0]])
    picks = [int(np.argmin(np.abs(s - f * s[-1]))) for f in np.linspace(0.0, 1.0, poses)]
    return np.unique(index[picks])


def render_path(robot: Robot, path: str, out_dir: Path, poses: int = 4, size: str = "800x600",
                settle: float = 1.5, warmup: float = 3.0, private_network: bool | None = None) -> Rendering:
    """Run the IK loop on `path`, export URDF/bag/YAML into `out_dir`, and shoot `poses` PNGs of
    RViz (under Xvfb, software GL) at poses evenly spaced along the tool path, plus an overlay of
    them all. private_network: as for :func:`round_trip`."""
    reason = ros_missing(rviz=True)
    if reason:
        raise RosNotInstalled(reason)
    if private_network is None:
        private_network = private_network_available()
    if private_network and not _inside_private_network():
        return _run_in_private_network("render_path", robot=robot, path=path, out_dir=Path(out_dir).resolve(), poses=poses,
                                       size=size, settle=settle, warmup=warmup)
    from .model import Model
    from .ros_export import export_trajectory
    from .urdf import revolute_joint_names

    try:
        width, height = (int(v) for v in size.lower().split("x"))
    except ValueError:
        raise ValueError(f"size: expected WxH such as 800x600, got {size!r}") from None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    t0 = time.monotonic()
    run = path_trajectory(robot, path)
    timings["IK loop"] = time.monotonic() - t0
    stem = f"{robot.name}_{path}"
    urdf = urdf_text(robot)
    (out_dir / f"{robot.name}.urdf").write_text(urdf)
    exported = export_trajectory(robot, run.t, run.q, run.qdot, out_dir, stem)
    m = Model(robot, "c")
    every = max(1, len(run.q) // 1000)
    sub = np.r_[np.arange(0, len(run.q), every), len(run.q) - 1] if (len(run.q) - 1) % every else np.arange(0, len(run.q), every)
    tool_path = np.array([m.fk(run.q[k])[:3, 3] for k in sub])
    idx = pose_indices(tool_path, poses, sub)
    frames = [m.fk_frames(run.q[k]) for k in idx]
    origins = np.array([F[:3, 4 * i + 3] for F in frames for i in range(robot.n + 2)])
    focal, distance, yaw, pitch = _camera(np.vstack([origins, tool_path]), tool_path)
    config = out_dir / f"{stem}.rviz"
    config.write_text(rviz_config("base", focal, distance, yaw, pitch, width, height))
    pngs = [str((out_dir / f"{stem}_pose{j + 1}.png").resolve()) for j in range(len(idx))]
    spec = {
        "names": revolute_joint_names(robot), "poses": [run.q[k].tolist() for k in idx], "pngs": pngs,
        "title": f"{robot.name}, {path}: {len(idx)} poses of the IK loop ({len(run.t) - 1} steps)",
        "labels": [f"t = {run.t[k]:.2f} s" for k in idx], "label_lift": 0.1 * distance,
        "path_points": tool_path.tolist(), "pose_points": [F[:3, -1].tolist() for F in frames],
        "text_point": (focal + np.array([0.0, 0.0, 0.55 * distance * 0.6])).tolist(), "text_height": 0.035 * distance,
        "line_width": 0.004 * distance, "frame": BASE_LINK, "marker_topic": MARKER_TOPIC, "import": IMPORT,
        "settle": settle, "warmup": warmup, "timeout": 60.0,
    }
    timings["export"] = time.monotonic() - t0 - timings["IK loop"]
    with RosSession() as session:
        t1 = time.monotonic()
        display = session.start_xvfb(width, height)
        spec["display"] = display
        session.start_master()
        session.start_robot_state_publisher(urdf, 50.0)
        timings["Xvfb + master + robot_state_publisher"] = time.monotonic() - t1
        env = dict(session.env, DISPLAY=display, LIBGL_ALWAYS_SOFTWARE="1", QT_X11_NO_MITSHM="1")
        t2 = time.monotonic()
        spec_path = session.dir / "shots.json"
        spec_path.write_text(json.dumps(spec))
        restarts = 0
        for attempt in range(1, RVIZ_ATTEMPTS + 1):
            tag = f"_{attempt}" if attempt > 1 else ""
            rviz = session.start(f"rviz{tag}", ["rviz", "-d", str(config.resolve())], env=env)
            shooter = session.run_ros_python(f"rviz_poses{tag}", POSE_SHOOTER, [str(spec_path)], env=env)
            deadline = time.monotonic() + spec["timeout"] + warmup + len(idx) * (settle + 10)
            while shooter.poll() is None and rviz.poll() is None:
                if time.monotonic() > deadline:
                    raise RosError(f"RViz screenshots did not finish:\n{session.log_tail('rviz_poses' + tag)}\n{session.log_tail('rviz' + tag)}")
                time.sleep(0.1)
            if shooter.poll() is None or shooter.returncode != 0:  # RViz died (or the shooter failed)
                session.stop(shooter)
                session.stop(rviz)
                if attempt == RVIZ_ATTEMPTS:
                    raise RosError(f"RViz failed {attempt} times; last:\n{session.log_tail('rviz' + tag)}\n{session.log_tail('rviz_poses' + tag)}")
                restarts += 1
                continue
            session.stop(shooter)
            session.stop(rviz)
            break
        log = session.log_tail("rviz_poses" + tag, 100)
        timings["RViz start + warm-up"] = next((float(l.split()[1]) for l in log.splitlines() if l.startswith("subscribed")), float("nan")) + warmup
        timings["RViz total"] = time.monotonic() - t2
    overlay = str((out_dir / f"{stem}_overlay.png").resolve())
    # darken-compose the shots (white background): every pose in one picture, like Fig. 6
    cmd = [CONVERT, pngs[0]]
    for png in pngs[1:]:
        cmd += [png, "-compose", "darken", "-composite"]
    subprocess.run([*cmd, overlay], check=True, capture_output=True, timeout=60)
    timings["total"] = time.monotonic() - t0
    files = {"urdf": str(out_dir / f"{robot.name}.urdf"), "bag": str(exported.bag), "yaml": str(exported.yaml), "rviz config": str(config)}
    return Rendering(robot=robot.name, path=path, pngs=pngs, overlay=overlay, times=[float(run.t[k]) for k in idx],
                     files=files, timings=timings, rviz_restarts=restarts, private_network=_inside_private_network())


if __name__ == "__main__":  # the child of _run_in_private_network
    import sys

    from cobot_casadi.ros_roundtrip import _child_main as main

    sys.exit(main(sys.argv[1:]))
