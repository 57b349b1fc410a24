"""Debian's ROS 1 as subprocesses: what is installed (:func:`ros_missing`), a private ROS master on
127.0.0.1 and the processes started against it (:class:`RosSession`), and a private network
namespace with loopback only for all of them (:func:`run_in_private_network`).

Every process runs in its own session with ``ROS_HOME``/``ROS_LOG_DIR``/``HOME`` in a temporary
folder and is stopped by its PID. ROS nodes of this package (``nodes/``) run on Debian's Python 3
(``/usr/bin/python3`` with ``python3-rospy``), so the project's venv stays free of ROS.
"""
from __future__ import annotations

import importlib
import pickle
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xmlrpc.client
from pathlib import Path

NODES_DIR = Path(__file__).resolve().parent / "nodes"  # the ROS node programs (run by ROS_PYTHON)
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

    def run_node(self, name: str, node: str, args: list[str], env: dict | None = None) -> subprocess.Popen:
        """Start the node program ``nodes/<node>.py`` on Debian's Python (rospy) as a process of this session."""
        return self.start(name, [ROS_PYTHON, str(NODES_DIR / f"{node}.py"), *args], env=env)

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


def inside_private_network() -> bool:
    return os.environ.get(_NETNS_ENV) == "1"


def run_in_private_network(target: str, **kwargs):
    """Call `target` ("module:function") with `kwargs` in a child Python inside a fresh network namespace."""

    with tempfile.TemporaryDirectory(prefix="cobot-casadi-netns-") as tmp:
        req, res = Path(tmp) / "request.pickle", Path(tmp) / "result.pickle"
        req.write_bytes(pickle.dumps(kwargs))
        env = dict(os.environ, **{_NETNS_ENV: "1"})
        proc = subprocess.run([*_netns_prefix(), sys.executable, "-m", __name__, target, str(req), str(res)], env=env)
        if not res.exists():
            raise RosError(f"the private-network child exited with {proc.returncode} and no result")
        status, value = pickle.loads(res.read_bytes())  # our own file, written by our own child
    if status == "error":
        kind, message = value
        raise {"RosNotInstalled": RosNotInstalled, "ValueError": ValueError}.get(kind, RosError)(message)
    return value


def _child_main(argv: list[str]) -> int:
    target, req, res = argv
    module, func = target.split(":")
    kwargs = pickle.loads(Path(req).read_bytes())  # our own file, written by our own parent
    try:  # the target module by name, not __main__, so that its results unpickle in the parent
        value = ("ok", getattr(importlib.import_module(module), func)(**kwargs))
    except Exception as exc:  # handed back to the parent, which raises it again
        value = ("error", (type(exc).__name__, f"{exc}"))
    Path(res).write_bytes(pickle.dumps(value))
    return 0


if __name__ == "__main__":  # the child of run_in_private_network
    sys.exit(_child_main(sys.argv[1:]))
