"""What every command shares: the one-line usage error, argument parsing of vectors and numbers,
the robot argument (a file or a shipped robot's name) and the task option."""
from __future__ import annotations

import math
import sys

import numpy as np

from ..integrations.run_folder import BAG_FORMAT_DEFAULT, BAG_FORMATS
from ..loops.tasks import check_reachable, robot_task
from ..robot import Robot
from ..robot.task import PATH_KINDS, Task
from ..robot.urdf_import import load_any_robot

ROBOT_HELP = ("robot file (TOML), the name of a shipped robot (`cobot-casadi robots` lists them), or a URDF "
              "with --tip LINK [--base LINK] [--lock JOINT=VALUE ...]")
TASK_HELP = ("task file (TOML: the paths' end points, orientations, duration, start seed; format in the README); "
             "default: the shipped task of a shipped robot")


class UsageError(ValueError):
    """A bad command-line value: reported as one line, exit code 2."""


def positive_number(flag: str, value: float) -> float:
    """`value` if it is a finite number > 0, else a UsageError naming the flag and value."""
    if not (value > 0 and np.isfinite(value)):
        raise UsageError(f"{flag}: must be a finite number > 0, got {value!r}")
    return value


def parse_vector(text: str, n: int, flag: str) -> np.ndarray:
    """'v1,...,vn' -> array of n finite floats, or UsageError naming the flag and value."""
    parts = [p for p in text.replace(" ", "").split(",") if p != ""]
    if len(parts) != n:
        raise UsageError(f"{flag}: expected {n} comma-separated numbers, got {len(parts)} in {text!r}")
    try:
        v = np.array([float(p) for p in parts])
    except ValueError:
        raise UsageError(f"{flag}: not a list of numbers: {text!r}") from None
    if not np.all(np.isfinite(v)):
        raise UsageError(f"{flag}: values must be finite, got {text!r}")
    return v


def add_robot_argument(p, help_text: str = ROBOT_HELP) -> None:
    p.add_argument("robot", metavar="ROBOT", help=help_text)
    p.add_argument("--base", metavar="LINK", help="ROBOT.urdf: first link of the chain (default: the URDF's root)")
    p.add_argument("--tip", metavar="LINK", help="ROBOT.urdf: last link of the chain (the tool is its frame)")
    p.add_argument("--lock", action="append", metavar="JOINT=VALUE",
                   help="ROBOT.urdf: hold JOINT at VALUE (default 0 for the joints off the chain); repeatable")


def parse_locks(items) -> dict[str, float]:
    """['JOINT=VALUE', ...] -> {joint: value}, or a UsageError naming the bad item."""
    locks: dict[str, float] = {}
    for item in items or ():
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"--lock: expected JOINT=VALUE, got {item!r}")
        try:
            value = float(text)
        except ValueError:
            raise UsageError(f"--lock {name}: not a number: {text!r}") from None
        if not math.isfinite(value):
            raise UsageError(f"--lock {name}: must be finite, got {text!r}")
        if name in locks:
            raise UsageError(f"--lock {name}: given twice")
        locks[name] = value
    return locks


def robot_of(args, attr: str = "robot") -> Robot:
    """The command's robot: a robot file, a shipped robot's name, or ROBOT.urdf --base/--tip/--lock."""
    return load_any_robot(getattr(args, attr), base=args.base, tip=args.tip, locks=parse_locks(args.lock))


def add_task_option(p) -> None:
    p.add_argument("--task", metavar="FILE", help=TASK_HELP)


def task_of(robot: Robot, args) -> Task:
    """The task the command runs: ``--task`` when given, else the robot's shipped task, else the
    paths placed from the robot (printed on stderr; recorded in summary.json)."""
    task = robot_task(robot, getattr(args, "task", None))
    if task.placement:
        p = task.placement
        print(f"{robot.name}: no task file: paths placed from the robot ({p['start']}; size {p['size_m']:.3f} m = "
              f"{p['size_fraction']:g} x reach bound {p['reach_bound_m']:.3f} m, from {[round(x, 4) for x in task.paths[0].A]} "
              f"along {[round(x, 3) for x in p['direction']]}; pass --task FILE to choose)", file=sys.stderr)
    return task


def check_path(robot: Robot, task: Task, kind: str) -> None:
    """A placed path must be reachable inside the limits (TaskNotReachable: one line, exit 1)."""
    if task.placement:
        check_reachable(robot, task, kind)


def add_path_option(p, default: str) -> None:
    p.add_argument("--path", choices=PATH_KINDS,
                   help=f"section-4 path (default: the task's only path, else {default})")


def path_of(args, task: Task, default: str) -> str:
    """``--path`` when given, else the task's only path, else `default`."""
    if args.path is not None:
        return args.path
    return task.paths[0].kind if len(task.paths) == 1 else default


def add_export_options(p) -> None:
    """``--bag-format`` and ``--html`` of the commands that write a run folder (ik, control)."""
    p.add_argument("--bag-format", choices=BAG_FORMATS, default=BAG_FORMAT_DEFAULT,
                   help="ros2: rosbag2 folder <stem>_ros2/ in MCAP (/joint_states, /tf, /tf_static, /robot_description); "
                        "ros1: <stem>.bag (/joint_states) and <stem>.yaml (JointTrajectory). Default %(default)s")
    p.add_argument("--html", action="store_true",
                   help="also write <stem>.html, the run in a self-contained 3D viewer (as `cobot-casadi view DIR`)")
