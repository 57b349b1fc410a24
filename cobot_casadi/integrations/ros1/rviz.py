"""RViz under Xvfb (software GL): PNG screenshots of poses along a path (the paper's Fig. 6,
``cobot-casadi rviz``), in the same kind of private ROS session as the round trip."""
from __future__ import annotations

import json
import math
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...robot import Robot
from ...runtime import Model
from ..ros_bags import export_trajectory
from ..urdf_export import joint_names, urdf_root, urdf_text
from .processes import RosError, RosNotInstalled, RosSession, inside_private_network, private_network_available, ros_missing, run_in_private_network
from .roundtrip import path_trajectory

MARKER_TOPIC = "/cobot_casadi/markers"
IMPORT = "/usr/bin/import"  # ImageMagick's (a /usr/local/bin/convert may be a stand-in)
CONVERT = "/usr/bin/convert"
# RViz 1.14 under Xvfb occasionally aborts at start-up (std::length_error in a deque, about 1 run
# in 10 here); it is started again, at most this many times in all.
RVIZ_ATTEMPTS = 3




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
                settle: float = 1.5, warmup: float = 3.0, private_network: bool | None = None, task_file=None) -> Rendering:
    """Run the IK loop on `path`, export URDF/bag/YAML into `out_dir`, and shoot `poses` PNGs of
    RViz (under Xvfb, software GL) at poses evenly spaced along the tool path, plus an overlay of
    them all. private_network: as for :func:`round_trip`."""
    reason = ros_missing(rviz=True)
    if reason:
        raise RosNotInstalled(reason)
    if private_network is None:
        private_network = private_network_available()
    if private_network and not inside_private_network():
        return run_in_private_network(f"{__name__}:render_path", robot=robot, path=path, out_dir=Path(out_dir).resolve(), poses=poses,
                                       size=size, settle=settle, warmup=warmup, task_file=task_file)

    try:
        width, height = (int(v) for v in size.lower().split("x"))
    except ValueError:
        raise ValueError(f"size: expected WxH such as 800x600, got {size!r}") from None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    t0 = time.monotonic()
    run = path_trajectory(robot, path, task_file)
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
        "names": joint_names(robot), "poses": [run.q[k].tolist() for k in idx], "pngs": pngs,
        "title": f"{robot.name}, {path}: {len(idx)} poses of the IK loop ({len(run.t) - 1} steps)",
        "labels": [f"t = {run.t[k]:.2f} s" for k in idx], "label_lift": 0.1 * distance,
        "path_points": tool_path.tolist(), "pose_points": [F[:3, -1].tolist() for F in frames],
        "text_point": (focal + np.array([0.0, 0.0, 0.55 * distance * 0.6])).tolist(), "text_height": 0.035 * distance,
        "line_width": 0.004 * distance, "frame": urdf_root(robot), "marker_topic": MARKER_TOPIC, "import": IMPORT,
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
            shooter = session.run_node(f"rviz_poses{tag}", "pose_shooter", [str(spec_path)], env=env)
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
                     files=files, timings=timings, rviz_restarts=restarts, private_network=inside_private_network())

