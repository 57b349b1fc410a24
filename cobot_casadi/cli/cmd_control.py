"""Command ``control``: computed-torque tracking of a paper path on a simulated plant (Fig. 5)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..analysis.files import write_control_csv, write_summary
from ..analysis.plots import control_figures
from ..integrations.run_folder import export_control_run
from ..loops.control import DT_DEFAULT, KD_DEFAULT, KP_DEFAULT, run_control
from ..loops.paths import paper_path
from ..robot import load_robot
from .common import UsageError, add_path_option, check_path, add_robot_argument, add_task_option, path_of, positive_number, task_of, robot_of
from .common import add_export_options


def run_cmd(args) -> int:
    robot = robot_of(args)
    task = task_of(robot, args)
    args.path = path_of(args, task, "line")
    check_path(robot, task, args.path)
    plant = load_robot(args.plant) if args.plant else robot
    if plant.n != robot.n:
        raise UsageError(f"--plant {args.plant}: {plant.n} joints, but {args.robot} has {robot.n}")
    for flag, value in (("--dt", args.dt), ("--kp", args.kp), ("--kd", args.kd), ("--tf", args.tf)):
        if value is not None:
            positive_number(flag, value)
    if args.saturate and robot.tau_max is None:
        raise UsageError(f"--saturate: {args.robot} does not give tau_max for every joint")
    try:
        path = paper_path(args.path, task, tf=args.tf)
        run = run_control(robot, path, plant=plant, dt=args.dt, Kp=args.kp, Kd=args.kd, saturate=args.saturate, progress=True)
    except FloatingPointError as exc:  # numerical trouble: reported, nothing written
        print(f"error: {robot.name} controller on the {plant.name} plant: {exc}; nothing written to {args.out} "
              f"(an unstable loop: the plant too far from the controller's model, or the period too long for the gains)",
              file=sys.stderr)
        return 1
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_control_csv(run, out / "control.csv")
    summary = run.summary()
    summary["task"] = task.as_dict()
    write_summary(summary, out / "summary.json")
    figs = control_figures(run, out)
    written = export_control_run(plant, run, out, args.path, bag_format=args.bag_format, html=args.html)  # bag, run.json, robot.urdf
    print(json.dumps({k: summary[k] for k in ("max_position_error_m", "max_orientation_error_rad", "max_joint_error_rad",
                                                "limit_violations", "saturated_steps", "steps")}, indent=2))
    print(f"wrote {out}/control.csv, summary.json, {', '.join(p.name for p in written)} and {len(figs)} figures")
    return 0


def register(sub) -> None:
    p = sub.add_parser("control", help="computed-torque tracking of a paper path on a simulated plant (Fig. 5)")
    add_robot_argument(p, "the controller's model: a robot file, or the name of a shipped robot")
    add_task_option(p)
    add_path_option(p, "line")
    p.add_argument("--plant", metavar="OTHER", help="robot file of the simulated plant (default: ROBOT.toml, the exact model)")
    p.add_argument("--dt", type=float, default=DT_DEFAULT, help=f"control period and plant RK4 step, s (default {DT_DEFAULT})")
    p.add_argument("--tf", type=float, help="duration of the path, s (default: the task's)")
    p.add_argument("--kp", type=float, default=KP_DEFAULT, help=f"K_p of eq. (25), 1/s² (default {KP_DEFAULT:g})")
    p.add_argument("--kd", type=float, default=KD_DEFAULT, help=f"K_d of eq. (25), 1/s (default {KD_DEFAULT:g})")
    p.add_argument("--saturate", action="store_true", help="clip the torque to ±tau_max of the robot file")
    p.add_argument("--out", required=True, metavar="DIR")
    add_export_options(p)
    p.set_defaults(run=run_cmd)
