"""The IK campaign: the single-pose IK over seeded random reachable targets (FK of random in-limit q),
with success checked independently by the generated FK. ``method`` is the solve's step
(:class:`~cobot_casadi.ik.solver.IKSolver`): ``nullspace`` (default) and ``pinv`` iterate the generated
``<robot>_ik_solve`` (steps clamped to the limits), ``qp`` takes Gauss-Newton steps of the bounded QP
``<robot>_ik_step_qp``, whose iterates never leave the limits."""
from __future__ import annotations

import math

import numpy as np

from ..spatial.rotations import eta_from_transform, pose_errors
from ..robot import Robot
from ..runtime import Model, Progress
from ..symbolic.ik import IKParams
from .solver import SOLVE_PARAMS, IKSolver, SolveSettings

# A campaign success: the returned q reaches the target to these tolerances (checked with the
# generated FK, independently of the solver's own errors) and lies inside the limits.
CAMPAIGN_TOL_POS = 1e-8  # m
CAMPAIGN_TOL_ROT = 1e-8  # rad
# Target configurations: uniform in the limits with this margin (fraction of each range), and
# kept away from q = 0 (every |q_i| >= 0.05 rad), as validate's random states.
CAMPAIGN_MARGIN = 0.05
CAMPAIGN_MIN_ABS_Q = 0.05


def campaign_targets(robot: Robot, n: int, seed: int, model) -> tuple[np.ndarray, np.ndarray]:
    """n seeded reachable targets η_d (FK of random in-limit q) and the q that generated them."""
    rng = np.random.default_rng(seed)
    qs, etas = [], []
    while len(qs) < n:
        q = robot.random_q(rng, CAMPAIGN_MARGIN)
        if np.min(np.abs(q)) < CAMPAIGN_MIN_ABS_Q:
            continue
        qs.append(q)
        etas.append(eta_from_transform(model.fk(q)))
    return np.array(etas), np.array(qs)


def run_campaign(robot: Robot, n: int = 10000, seed: int = 0, model=None, settings: SolveSettings | None = None,
                 params: IKParams = SOLVE_PARAMS, progress: bool = False, method: str = "nullspace") -> dict:
    """Solve n random reachable targets from the stated start (:meth:`Robot.start_configuration`),
    restarting from seeded random starts, with the solve's step `method`; returns the statistics (JSON-ready)."""
    model = model if model is not None else Model(robot, "c")
    settings = settings if settings is not None else SolveSettings(seed=seed + 1)
    solver = IKSolver(robot, model, params=params, settings=settings, method=method)
    q_start = robot.start_configuration()
    etas, _ = campaign_targets(robot, n, seed, model)
    its, restarts, reasons = [], [], {}
    successes = violations = first_ok = infeasible_calls = qp_its_max = 0
    worst_pos = worst_rot = 0.0
    prog = Progress(f"{robot.name} campaign", progress)
    for k, eta in enumerate(etas):
        res = solver.solve(eta, q_start)
        inside = bool(np.all(res.q >= robot.q_min) and np.all(res.q <= robot.q_max))
        violations += not inside
        e_pos, e_rot = pose_errors(model.fk(res.q), eta) if np.all(np.isfinite(res.q)) else (math.nan, math.nan)
        ok = inside and e_pos <= CAMPAIGN_TOL_POS and e_rot <= CAMPAIGN_TOL_ROT
        if ok:
            successes += 1
            first_ok += res.restarts == 0
            worst_pos, worst_rot = max(worst_pos, e_pos), max(worst_rot, e_rot)
        else:
            reason = res.reason if res.reason != "converged" else ("limit" if not inside else "max_iterations")
            reasons[reason] = reasons.get(reason, 0) + 1
        infeasible_calls += res.task_infeasible_calls
        qp_its_max = max(qp_its_max, res.qp_iterations_max)
        its.append(res.iterations)
        restarts.append(res.restarts)
        prog.update(f"{k + 1}/{n} targets, {successes} solved")
    seconds = prog.elapsed
    prog.done(f"{n} targets in {seconds:.1f} s")
    its_a, rs = np.array(its), np.array(restarts)
    qp = method == "qp"
    return {
        "method": method,
        "success_rate": successes / n,
        "limit_violations": violations,
        "median_iterations": float(np.median(its_a)),
        "p99_iterations": float(np.percentile(its_a, 99)),
        "failures_by_reason": reasons,
        "robot": robot.name,
        "targets": n,
        "seed": seed,
        "successes": successes,
        "restarts_total": int(rs.sum()),
        "targets_needing_restarts": int(np.count_nonzero(rs)),
        "first_attempt_success_rate": first_ok / n,
        "max_iterations_any": int(its_a.max()),
        # method qp (None otherwise): the most Newton iterations of one QP call, and the QP calls (solve
        # iterations) whose task was infeasible in the box (the stage-2 least-squares step)
        "qp_iterations_max": qp_its_max if qp else None,
        "task_infeasible_samples": infeasible_calls if qp else None,
        "max_position_error_m": worst_pos,
        "max_orientation_error_rad": worst_rot,
        "success_tolerances": {"position_m": CAMPAIGN_TOL_POS, "orientation_rad": CAMPAIGN_TOL_ROT},
        "start_q": q_start.tolist(),
        "solver": {"method": method, "K": 1.0, "alpha": solver.params.alpha, "mode": params.mode, "lambda0": params.lambda0, "w0": params.w0,
                   "tol_pos": settings.tol_pos, "tol_rot": settings.tol_rot, "max_step": settings.max_step,
                   "e_ref": settings.e_ref, "max_iterations_per_attempt": settings.max_iterations,
                   "max_restarts": settings.max_restarts},
        "wall_time_s": seconds,
        "mean_time_per_target_ms": 1e3 * seconds / n,
    }
