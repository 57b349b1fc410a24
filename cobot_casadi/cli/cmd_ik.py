"""Commands ``ik`` (track a section-4 path with eq. 19, or its bounded QP, through the generated C;
Fig. 4) and ``ik-campaign`` (single-pose IK over seeded random reachable targets)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..analysis.files import SUMMARY_KEYS, write_ik_csv, write_summary
from ..analysis.plots import ik_figures
from ..ik.campaign import run_campaign as campaign
from ..ik.solver import SolveSettings
from ..integrations.run_folder import export_ik_run
from ..loops import ik_loop, paths
from ..robot.task import TF_DEFAULT
from ..runtime import Model
from ..symbolic.ik import IKParams
from ..symbolic.ik_qp import GAMMA_DEFAULT, QPParams
from .common import (robot_of, UsageError, check_path, add_path_option, add_robot_argument, add_task_option, parse_vector, path_of, positive_number,
                     task_of)
from .common import add_export_options


def _vec(text: str, n: int, flag: str) -> np.ndarray:
    return parse_vector(text, n, flag)


def run_ik(args) -> int:
    robot = robot_of(args)
    task = task_of(robot, args)
    args.path = path_of(args, task, "circle")
    check_path(robot, task, args.path)
    dt = positive_number("--dt", args.dt)
    tf = positive_number("--tf", args.tf) if args.tf is not None else task.path(args.path).tf
    steps = round(tf / dt)
    if steps < 1 or abs(steps * dt - tf) > 1e-9 * tf:
        raise UsageError(f"--tf {tf:g} is not a whole number of steps --dt {dt:g}")
    if args.method == "pinv":
        if args.alpha not in (None, 0.0):
            raise UsageError(f"--method pinv is eq. (19) with alpha = 0; got --alpha {args.alpha:g}")
        args.alpha = 0.0
    elif args.alpha is None:
        args.alpha = ik_loop.ALPHA_DEFAULT
    if args.alpha < 0 or not np.isfinite(args.alpha):
        raise UsageError(f"--alpha: must be >= 0, got {args.alpha!r}")
    K = positive_number("--K", args.K)
    gamma = positive_number("--gamma", args.gamma)
    if args.method == "qp":
        if robot.qd_max is None:
            raise UsageError(f"{args.robot}: --method qp bounds |q̇| by qd_max, which the robot file does not give for every joint")
        if args.obstacle is not None:
            raise UsageError("--obstacle applies to --method pinv or nullspace (the QP step has no obstacle objective)")
        if gamma * dt > 1.0:
            raise UsageError(f"--method qp keeps the joints inside only for gamma * dt <= 1, got {gamma:g} * {dt:g}")
    kw = {}
    if args.eta2_start is not None:
        kw["eta2_start"] = _vec(args.eta2_start, 3, "--eta2-start")
    if args.eta2_end is not None:
        kw["eta2_end"] = _vec(args.eta2_end, 3, "--eta2-end")
    if args.shift is not None:
        kw["shift"] = _vec(args.shift, 3, "--shift")
    if args.bulge is not None:
        if args.path != "circle":
            raise UsageError("--bulge applies to --path circle only")
        kw["bulge"] = tuple(_vec(args.bulge, 3, "--bulge"))
    try:
        path = paths.paper_path(args.path, task, tf=tf, **kw)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    seed_q = _vec(args.seed_q, robot.n, "--seed-q") if args.seed_q is not None else task.seed_q
    obstacle = None
    if args.obstacle is not None:
        obstacle = (_vec(args.obstacle, 3, "--obstacle"), args.alpha_obstacle)
    params = IKParams(K=K, alpha=args.alpha, mode=args.orientation)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = Model(robot, "c")
    try:
        q0, start_info = ik_loop.path_start(robot, path, params, model, seed_q=seed_q, relax=args.relax_start)
    except ValueError as exc:
        print(f"error: {exc}; choose other --eta2-start/--eta2-end, --shift or --seed-q", file=sys.stderr)
        return 1
    print(f"{robot.name}: start q = {np.round(q0, 6).tolist()} (IK of η_d(0) from seed "
          f"{np.round(start_info['seed_q'], 4).tolist()}, {start_info['ik_iterations']} iterations)", file=sys.stderr)
    step_params = QPParams(params, gamma=gamma) if args.method == "qp" else params
    run = ik_loop.run_path(robot, path, step_params, dt=dt, integrator=args.integrator, q0=q0, model=model,
                           progress=True, obstacle=obstacle)
    summary = run.summary()
    summary["start"] = start_info
    summary["task"] = task.as_dict()
    if args.alpha > 0 and not args.no_compare:
        ref = ik_loop.run_path(robot, path, params.with_(alpha=0.0), dt=dt, integrator=args.integrator, q0=q0,
                               model=model, obstacle=obstacle)
        summary["alpha0_min_joint_margin"] = float(np.min(ref.margin))
        summary["alpha0_limit_violations"] = ref.limit_violations()
        print(f"min joint margin: alpha = {args.alpha:g}: {summary['min_joint_margin']:.4f}, "
              f"alpha = 0: {summary['alpha0_min_joint_margin']:.4f} (same path, same start)", file=sys.stderr)
    write_ik_csv(run, out / "ik.csv")
    write_summary(summary, out / "summary.json")
    export_ik_run(robot, run, out, args.path, bag_format=args.bag_format, html=args.html, model=model)  # bag, run.json, robot.urdf
    files = [] if args.no_figures else ik_figures(run, out, model)
    print(json.dumps({k: summary[k] for k in SUMMARY_KEYS + ("qp_iterations_max", "task_infeasible_samples", "status")},
                     indent=2))
    print(f"wrote {out / 'ik.csv'}, {out / 'summary.json'}" + (f" and {len(files)} figures" if files else ""), file=sys.stderr)
    return 0 if summary["status"] in ("ok", "damped") else 1


def run_campaign(args) -> int:
    robot = robot_of(args)
    if args.n < 1:
        raise UsageError(f"--n: must be >= 1, got {args.n}")
    if args.max_restarts < 0:
        raise UsageError(f"--max-restarts: must be >= 0, got {args.max_restarts}")
    settings = SolveSettings(seed=args.seed + 1, max_restarts=args.max_restarts)
    res = campaign(robot, n=args.n, seed=args.seed, settings=settings, progress=not args.quiet, method=args.method)
    print(json.dumps(res, indent=2))
    return 0


def register(sub) -> None:
    p = sub.add_parser("ik", help="track the paper's circle or line with eq. (19) in the generated C (Fig. 4)",
                       description="Velocity-level IK with null-space joint-limit avoidance along a section-4 path: "
                                   "fixed-step loop through the generated <robot>_ik_step (--method qp: <robot>_ik_step_qp, hard joint "
                                   "bounds); writes ik.csv, summary.json "
                                   "and the Fig. 4 (a)-(f) PNGs into --out.")
    add_robot_argument(p)
    add_task_option(p)
    add_path_option(p, "circle")
    p.add_argument("--dt", type=float, default=ik_loop.DT_DEFAULT, help="fixed step (s), default %(default)g")
    p.add_argument("--tf", type=float, help=f"duration t_f (s), default: the task's (task files default to {TF_DEFAULT:g})")
    p.add_argument("--method", choices=ik_loop.METHODS, default=ik_loop.METHOD_DEFAULT,
                   help="the step: pinv = eq. (19) with alpha 0, nullspace = eq. (19) (the paper's), qp = the bounded "
                        "QP <robot>_ik_step_qp with the robot's position and speed limits; default %(default)s")
    p.add_argument("--alpha", type=float, default=None,
                   help=f"α of eq. (15), default {ik_loop.ALPHA_DEFAULT:g} (0 with --method pinv)")
    p.add_argument("--gamma", type=float, default=GAMMA_DEFAULT,
                   help="--method qp: gain (1/s) turning the position limits into velocity bounds, gamma * dt <= 1; "
                        "default %(default)g")
    p.add_argument("--K", type=float, default=ik_loop.K_DEFAULT, help="feedback gain (1/s) on all task rows, default %(default)g")
    p.add_argument("--integrator", choices=ik_loop.INTEGRATORS, default=ik_loop.INTEGRATOR_DEFAULT,
                   help="eq. (18) integration, default %(default)s (euler = the paper's)")
    p.add_argument("--orientation", choices=("rpy", "rotation"), default="rpy",
                   help="orientation error: RPY difference (paper) or rotation matrix (singularity-free)")
    p.add_argument("--eta2-start", metavar="PSI,THETA,PHI", help="RPY at t = 0 (rad), default: the task's")
    p.add_argument("--eta2-end", metavar="PSI,THETA,PHI", help="RPY at t = t_f (rad), default: the task's")
    p.add_argument("--shift", metavar="DX,DY,DZ", help="translate the path's end points (m)")
    p.add_argument("--bulge", metavar="X,Y,Z", help="circle: direction the half circle bulges to (default: the task's)")
    p.add_argument("--seed-q", metavar="Q1,...", help="seed of the start IK (default: the task's seed_q, else the robot file's home, else mid-range)")
    p.add_argument("--relax-start", action="store_true", help="move the start along its self-motion to the eq. (16) optimum")
    p.add_argument("--obstacle", metavar="X,Y,Z", help="also climb eq. (17), the distance to this point obstacle")
    p.add_argument("--alpha-obstacle", type=float, default=2.0, help="α of the obstacle objective, default %(default)g")
    p.add_argument("--no-compare", action="store_true", help="skip the α = 0 reference run")
    p.add_argument("--no-figures", action="store_true", help="write only ik.csv and summary.json")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    add_export_options(p)
    p.set_defaults(run=run_ik)

    c = sub.add_parser("ik-campaign", help="single-pose IK over seeded random reachable targets; prints JSON",
                       description="Solve N targets (FK of seeded random in-limit q) with the single-pose IK from the "
                                   "stated start, with seeded random restarts; success = 1e-8 m and 1e-8 rad inside limits.")
    add_robot_argument(c)
    c.add_argument("--n", type=int, default=10000, help="number of targets, default %(default)d")
    c.add_argument("--seed", type=int, default=0, help="seed of targets and restarts, default %(default)d")
    c.add_argument("--max-restarts", type=int, default=20, help="restarts per target, default %(default)d")
    c.add_argument("--method", choices=ik_loop.METHODS, default=ik_loop.METHOD_DEFAULT,
                   help="the solve's step: pinv = eq. (19) with alpha 0, nullspace = eq. (19) with the solve's alpha "
                        "(the generated <robot>_ik_solve, steps clamped to the limits), qp = Gauss-Newton steps "
                        "q <- q + qdot of <robot>_ik_step_qp (dt = 1, gamma = 1: never outside the limits); "
                        "default %(default)s")
    c.add_argument("--quiet", action="store_true", help="no progress on stderr")
    c.set_defaults(run=run_campaign)
