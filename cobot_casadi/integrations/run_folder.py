"""What a run folder of ``ik``/``control`` holds besides its CSV and figures, so that
``cobot-casadi view RUN_DIR`` (and anything else) can use the folder alone.

Files written by :func:`export_ik_run` / :func:`export_control_run`:

* ``robot.urdf`` — the URDF of the robot that moved (:func:`~cobot_casadi.integrations.urdf_export.urdf_text`;
  for ``control`` the plant), the same text as the bag's ``/robot_description``;
* ``run.json`` — the folder's index (format ``cobot-casadi-run/1``)::

      {"format": "cobot-casadi-run/1", "command": "ik", "title": "cobot7 ik: circle",
       "robot": "cobot7", "robot_file": "cobot7.toml", "robot_sha256": "…", "model_sha256": "…",
       "urdf": "robot.urdf", "urdf_root": "link0", "tool_link": "tool",
       "joint_names": ["joint1", …],
       "samples": {"file": "ik.csv", "t": "t", "q": ["q1", …], "desired_position": ["eta_d_x", …],
                   "errors": [{"column": "e_pos", "label": "position error", "unit": "m"}, …]},
       "bag": {"format": "ros2", "path": "ik_ros2"}, "html": "ik.html"}

  It names the CSV columns that carry time, q (in ``joint_names`` order, the URDF's moving
  joints), the desired tool position and the error curves, so a reader needs no knowledge of
  which command wrote the CSV;
* the bag: ``--bag-format ros2`` (default) the rosbag2 folder ``<stem>_ros2/`` (MCAP),
  ``ros1`` the ROS 1 ``<stem>.bag`` and ``<stem>.yaml`` (:mod:`cobot_casadi.integrations.ros_bags`);
* with ``--html``: ``<stem>.html``, the viewer page (the same bytes ``view RUN_DIR`` writes).

Paths in run.json are relative to the folder, so a copied or moved folder still works.
"""
from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..loops.control import ControlRun
from ..loops.ik_loop import PathRun
from ..robot import Robot
from ..runtime import Model
from .ros_bags import export_ros2_bag, export_trajectory
from .run_viewer import render_html, viewer_data
from .urdf_export import joint_names, tool_link, urdf_root, urdf_text

RUN_JSON = "run.json"
URDF_FILE = "robot.urdf"
FORMAT = "cobot-casadi-run/1"
BAG_FORMATS = ("ros1", "ros2")
BAG_FORMAT_DEFAULT = "ros2"


class RunFolderError(ValueError):
    """A folder that is not a readable run folder (no or a bad run.json, missing files or columns)."""


# ---- writing ---------------------------------------------------------------------------------


def _write_index(out: Path, robot: Robot, command: str, title: str, samples: dict, bag: dict, html: str | None) -> Path:
    (out / URDF_FILE).write_text(urdf_text(robot), encoding="utf-8")
    index = {
        "format": FORMAT, "command": command, "title": title,
        "robot": robot.name, "robot_file": Path(robot.source).name, "robot_sha256": robot.source_sha256,
        "model_sha256": robot.model_sha256,
        "urdf": URDF_FILE, "urdf_root": urdf_root(robot), "tool_link": tool_link(robot), "joint_names": joint_names(robot),
        "samples": samples, "bag": bag, "html": html,
    }
    path = out / RUN_JSON
    path.write_text(json.dumps(index, indent=2) + "\n", encoding="utf-8")
    return path


def _bag(bag_format: str, robot: Robot, out: Path, stem: str, t, q, qd, effort, desired, model) -> tuple[dict, list[Path]]:
    if bag_format == "ros2":
        b = export_ros2_bag(robot, t, q, qd, out, stem, effort=effort, desired=desired, model=model)
        return {"format": "ros2", "path": b.path.name}, [b.path]
    if bag_format == "ros1":  # as before the ROS 2 bag: joint states q, q̇ only
        files = export_trajectory(robot, t, q, qd, out, stem)
        return {"format": "ros1", "path": files.bag.name, "yaml": files.yaml.name}, [files.bag, files.yaml]
    raise ValueError(f"bag format must be one of {BAG_FORMATS}, got {bag_format!r}")


def export_ik_run(robot: Robot, run: PathRun, out, path_name: str, *, bag_format: str = BAG_FORMAT_DEFAULT,
                  html: bool = False, model: Model | None = None, csv_name: str = "ik.csv") -> list[Path]:
    """The bag (joint states q, q̇; /tf with the desired tool pose), robot.urdf, run.json and, with
    `html`, ik.html of an ``ik`` run whose samples are in ``<out>/<csv_name>``
    (:func:`cobot_casadi.analysis.files.write_ik_csv`). Returns the paths written."""
    out = Path(out)
    n = robot.n
    samples = {"file": csv_name, "t": "t", "q": [f"q{i}" for i in range(1, n + 1)],
               "desired_position": ["eta_d_x", "eta_d_y", "eta_d_z"],
               "errors": [{"column": "e_pos", "label": "position error", "unit": "m"},
                          {"column": "e_rot", "label": "orientation error", "unit": "rad"}]}
    bag, written = _bag(bag_format, robot, out, "ik", run.t, run.q, run.qdot, None, run.eta_d, model)
    page = "ik.html" if html else None
    written.append(_write_index(out, robot, "ik", f"{robot.name} ik: {path_name}", samples, bag, page))
    written.append(out / URDF_FILE)
    if html:
        written.append(write_view(out))
    return written


def export_control_run(plant: Robot, run: ControlRun, out, path_name: str, *, bag_format: str = BAG_FORMAT_DEFAULT,
                       html: bool = False, model: Model | None = None, csv_name: str = "control.csv") -> list[Path]:
    """The same for a ``control`` run of the plant `plant`: JointState effort = the applied torque
    u_k (none on the last sample: no torque follows it), the desired tool pose on /tf."""
    out = Path(out)
    n = plant.n
    samples = {"file": csv_name, "t": "t", "q": [f"q{i}" for i in range(1, n + 1)],
               "desired_position": ["eta_d_x", "eta_d_y", "eta_d_z"],
               "errors": [{"column": "e_pos_m", "label": "position error", "unit": "m"},
                          {"column": "e_rot_rad", "label": "orientation error", "unit": "rad"}]}
    effort = np.vstack([run.u, np.full((1, n), np.nan)])
    bag, written = _bag(bag_format, plant, out, "control", run.t, run.q, run.qd, effort, run.eta_d, model)
    page = "control.html" if html else None
    written.append(_write_index(out, plant, "control", f"{plant.name} control: {path_name}", samples, bag, page))
    written.append(out / URDF_FILE)
    if html:
        written.append(write_view(out))
    return written


# ---- reading ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class RunFolder:
    path: Path
    index: dict  # run.json
    urdf: str
    t: np.ndarray  # (m,)
    q: np.ndarray  # (m, n), columns in index["joint_names"] order
    desired: np.ndarray  # (m, 3)
    errors: list  # [(label, unit, values (m,))]

    @property
    def html_name(self) -> str:
        return self.index.get("html") or f"{self.index.get('command', 'run')}.html"


def read_run_folder(run_dir) -> RunFolder:
    """The run folder `run_dir` (its run.json, URDF and CSV columns), or RunFolderError."""
    run_dir = Path(run_dir)
    index_path = run_dir / RUN_JSON
    try:
        index = json.loads(index_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RunFolderError(f"{run_dir}: no {RUN_JSON} (not a folder written by `cobot-casadi ik` or `control`, "
                             f"or by a version before run.json)") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise RunFolderError(f"{index_path}: cannot read: {exc}") from None
    if index.get("format") != FORMAT:
        raise RunFolderError(f"{index_path}: format {index.get('format')!r}, expected {FORMAT!r}")
    try:
        urdf = (run_dir / index["urdf"]).read_text(encoding="utf-8")
        s = index["samples"]
        with open(run_dir / s["file"], newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader)
            rows = list(reader)
    except (KeyError, OSError, StopIteration) as exc:
        raise RunFolderError(f"{run_dir}: incomplete run folder: {exc!r}") from None
    col = {name: k for k, name in enumerate(header)}

    def columns(names) -> np.ndarray:
        missing = [c for c in names if c not in col]
        if missing:
            raise RunFolderError(f"{run_dir / s['file']}: no column {', '.join(missing)}")
        return np.array([[float(r[col[c]]) for c in names] for r in rows], dtype=float).reshape(len(rows), len(names))

    errors = [(e["label"], e["unit"], columns([e["column"]])[:, 0]) for e in s.get("errors", [])]
    return RunFolder(path=run_dir, index=index, urdf=urdf, t=columns([s["t"]])[:, 0], q=columns(s["q"]),
                     desired=columns(s["desired_position"]), errors=errors)


def run_page(run: RunFolder) -> str:
    """The viewer page of a run folder (:mod:`cobot_casadi.integrations.run_viewer`)."""
    ix = run.index
    data = viewer_data(run.urdf, ix["joint_names"], ix["tool_link"], run.t, run.q, run.desired, run.errors)
    dt = float(np.median(np.diff(run.t))) if len(run.t) > 1 else 0.0
    subtitle = (f"{len(run.t)} samples, t = {run.t[0]:g} … {run.t[-1]:g} s (dt {dt:g} s); "
                f"robot file {ix.get('robot_file', '?')} (sha256 {str(ix.get('robot_sha256', ''))[:12]})")
    return render_html(data, ix.get("title", ix.get("robot", "run")), subtitle)


def write_view(run, out=None) -> Path:
    """Write the viewer page of `run` (a :class:`RunFolder` or a run folder's path) to `out`
    (default: the folder's ``<command>.html``)."""
    run = run if isinstance(run, RunFolder) else read_run_folder(run)
    path = Path(out) if out is not None else run.path / run.html_name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(run_page(run), encoding="utf-8")
    return path
