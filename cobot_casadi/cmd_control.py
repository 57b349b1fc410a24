"""Command ``control``: computed-torque tracking of a paper path on a simulated plant (Fig. 5)."""
from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

from .robot import load_robot


def write_csv(run, path: Path) -> None:
    n = run.robot.n
    cols = ["t"] + [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]
    cols += [f"q_d{i + 1}" for i in range(n)] + [f"qd_d{i + 1}" for i in range(n)] + [f"qdd_d{i + 1}" for i in range(n)]
    cols += [f"u{i + 1}" for i in range(n)] + ["saturated"]
    cols += [f"eta_d_{c}" for c in ("x", "y", "z", "psi", "theta", "phi")] + [f"eta_{c}" for c in ("x", "y", "z", "psi", "theta", "phi")]
    cols += ["e_pos_m", "e_rot_rad"] + [f"e_q{i + 1}" for i in range(n)]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for k in range(len(run.t)):
            u = run.u[k] if k < len(run.u) else np.full(n, np.nan)
            sat = int(run.saturated[k]) if k < len(run.saturated) else 0
            w.writerow([f"{run.t[k]:.6f}", *(f"{x:.17g}" for x in np.concatenate([
                run.q[k], run.qd[k], run.q_d[k], run.qd_d[k], run.qdd_d[k], u])), sat,
                *(f"{x:.17g}" for x in np.concatenate([run.eta_d[k], run.eta[k], [run.e_pos[k], run.e_rot[k]], run.q_d[k] - run.q[k]]))])


def run_cmd(args) -> int:
    from .cli import UsageError
    from .cmd_core import positive_number
    from .control import run_control
    from .paths import paper_path
    from .plots import control_figures
    from .ros_export import export_trajectory

    robot = load_robot(args.robot)
    plant = load_robot(args.plant) if args.plant else robot
    if plant.n != robot.n:
        raise UsageError(f"--plant {args.plant}: {plant.n} joints, but {args.robot} has {robot.n}")
    for flag, value in (("--dt", args.dt), ("--kp", args.kp), ("--kd", args.kd), ("--tf", args.tf)):
        if value is not None:
            positive_number(flag, value)
    if args.saturate and robot.tau_max is None:
        raise UsageError(f"--saturate: {args.robot} does not give tau_max for every joint")
    try:
        path = paper_path(args.path, robot.name, **({"tf": args.tf} if args.tf else {}))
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
    write_csv(run, out / "control.csv")
    summary = run.summary()
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    figs = control_figures(run, out)
    export_trajectory(plant, run.t, run.q, run.qd, out, "control")  # control.bag (JointState), control.yaml
    print(json.dumps({k: summary[k] for k in ("max_position_error_m", "max_orientation_error_rad", "max_joint_error_rad",
                                                "limit_violations", "saturated_steps", "steps")}, indent=2))
    print(f"wrote {out}/control.csv, summary.json, control.bag, control.yaml and {len(figs)} figures")
    return 0


def register(sub) -> None:
    from .control import DT_DEFAULT, KD_DEFAULT, KP_DEFAULT

    p = sub.add_parser("control", help="computed-torque tracking of a paper path on a simulated plant (Fig. 5)")
    p.add_argument("robot", metavar="ROBOT.toml", help="the controller's model")
    p.add_argument("--path", required=True, choices=("line", "circle"))
    p.add_argument("--plant", metavar="OTHER.toml", help="robot file of the simulated plant (default: ROBOT.toml, the exact model)")
    p.add_argument("--dt", type=float, default=DT_DEFAULT, help=f"control period and plant RK4 step, s (default {DT_DEFAULT})")
    p.add_argument("--tf", type=float, help="duration of the path, s (default: the path's)")
    p.add_argument("--kp", type=float, default=KP_DEFAULT, help=f"K_p of eq. (25), 1/s² (default {KP_DEFAULT:g})")
    p.add_argument("--kd", type=float, default=KD_DEFAULT, help=f"K_d of eq. (25), 1/s (default {KD_DEFAULT:g})")
    p.add_argument("--saturate", action="store_true", help="clip the torque to ±tau_max of the robot file")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(run=run_cmd)
