"""Command ``compare``: pseudoinverse vs the paper's null-space method vs the bounded QP step vs
Ipopt with hard bounds on one paper path, optionally with every joint range shrunk by F about its middle."""
from __future__ import annotations

import json
import math
from pathlib import Path

from ..analysis.compare import METHODS, compare, write_outputs
from ..analysis.trajopt import KNOTS_DEFAULT, W_MARGIN_DEFAULT
from ..loops.paths import paper_path
from .common import UsageError, add_path_option, check_path, add_robot_argument, add_task_option, path_of, task_of, robot_of


def triple(text: str, option: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        v = ()
    if len(v) != 3 or not all(map(math.isfinite, v)):
        raise UsageError(f"{option} expects three comma-separated numbers psi,theta,phi (rad), got {text!r}")
    return v


def run_cmd(args) -> int:
    robot = robot_of(args)
    task = task_of(robot, args)
    args.path = path_of(args, task, "circle")
    check_path(robot, task, args.path)
    if robot.qd_max is None:
        raise UsageError(f"{args.robot}: the QP step and the optimisation bound |q̇| by qd_max, which the file does not give for every joint")
    if not (0.0 < args.shrink_limits <= 1.0):
        raise UsageError(f"--shrink-limits must be in (0, 1], got {args.shrink_limits:g}")
    if args.knots < 1:
        raise UsageError(f"--knots must be >= 1, got {args.knots}")
    if args.w_margin < 0:
        raise UsageError(f"--w-margin must be >= 0, got {args.w_margin}")
    try:
        orient = {}
        if args.eta2_start:
            orient["eta2_start"] = triple(args.eta2_start, "--eta2-start")
        if args.eta2_end:
            orient["eta2_end"] = triple(args.eta2_end, "--eta2-end")
        path = paper_path(args.path, task, **orient)
        cmp = compare(robot, path, shrink=args.shrink_limits, knots=args.knots, w_margin=args.w_margin,
                      relax_start=args.relax_start, progress=True, seed_q=task.seed_q)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    cmp.scenario["task"] = task.as_dict()
    files = write_outputs(cmp, Path(args.out))
    sc = cmp.scenario
    print(f"\n{sc['robot']}, {sc['path']}, joint ranges x {sc['shrink']:g}; start: {sc['start']} "
          f"(smallest margin {sc['min_margin']:.4f})\n")
    print(cmp.table())
    extra = {k: cmp.results["ipopt"][k] for k in ("build_time_s", "max_position_error_between_knots_m",
                                                  "max_orientation_error_between_knots_rad")}
    print("\nipopt: " + json.dumps(extra))
    print(f"wrote {', '.join(str(f) for f in files[:3])}, q_{{{','.join(METHODS)}}}.csv and {files[-1]}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("compare", help="pseudoinverse vs null-space IK vs the QP step vs Ipopt with hard joint bounds on a paper path")
    add_robot_argument(p)
    add_task_option(p)
    add_path_option(p, "circle")
    p.add_argument("--shrink-limits", type=float, default=1.0, metavar="F",
                   help="scale every joint range by F about its middle, 0 < F <= 1 (default 1)")
    p.add_argument("--knots", type=int, default=KNOTS_DEFAULT,
                   help=f"intervals of the optimisation's time grid (default {KNOTS_DEFAULT})")
    p.add_argument("--w-margin", type=float, default=W_MARGIN_DEFAULT,
                   help=f"weight of the optimisation's joint-margin term (default {W_MARGIN_DEFAULT:g})")
    p.add_argument("--eta2-start", metavar="PSI,THETA,PHI",
                   help="RPY of the tool at the path start, rad (default: the task's)")
    p.add_argument("--eta2-end", metavar="PSI,THETA,PHI", help="RPY at the path end, rad (default: the task's)")
    p.add_argument("--relax-start", action="store_true",
                   help="start from the IK loop's start moved along its self-motion to the eq. (16) optimum (as ik --relax-start)")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(run=run_cmd)
