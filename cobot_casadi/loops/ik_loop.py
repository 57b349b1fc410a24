"""The fixed-step IK loop of eq. (18) through the compiled generated C (its files and figures:
:mod:`cobot_casadi.analysis.files`, :mod:`cobot_casadi.analysis.plots`).

q(t) = q(t0) + ∫ q̇ dt (eq. 18) with q̇ from ``<robot>_ik_step`` (eq. 19), integrated at a fixed
step by explicit Euler (as in the paper) or classical RK4 (stages at t, t + dt/2, t + dt/2, t + dt
with η_d, η̇_d of the path at those times). Each sample k records q_k, q̇(q_k, t_k), η_d(t_k),
η(q_k) and the errors at (q_k, t_k).

Methods (:data:`METHODS`): ``pinv`` is eq. (19) with α = 0, ``nullspace`` eq. (19) with α > 0 (the
paper's), ``qp`` the bounded QP step ``<robot>_ik_step_qp`` (pass a
:class:`~cobot_casadi.symbolic.ik_qp.QPParams` as `params`). The QP's position bounds are
evaluated at the tick's q_k for every stage (the "frozen box": q_ref = q_k), and each call starts
from the previous call's task multiplier y; with γ·dt ≤ 1 this keeps q_{k+1} and every RK4 stage
state inside the limits (docs/ik.md).

>>> from cobot_casadi.robot import load_robot
>>> from cobot_casadi.robot.shipped import TASKS_DIR
>>> from cobot_casadi.robot.task import load_task
>>> from cobot_casadi.loops.paths import paper_path
>>> robot = load_robot("cobot7")
>>> run = run_path(robot, paper_path("line", load_task(TASKS_DIR / "cobot7.toml"), tf=1.0), dt=1e-2)  # coarse, fast
>>> run.steps, bool(run.summary()["max_position_error_m"] < 1e-6)
(100, True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..ik.solver import IKSolver, SolveSettings
from ..robot import Robot
from ..runtime import Model, Progress
from ..symbolic.ik import STATUS_DAMPED, STATUS_RPY_SINGULAR, IKParams
from ..symbolic.ik_qp import (GAMMA_DT_MAX, STATUS_BOUND_ACTIVE, STATUS_ITERATION_CAP, STATUS_TASK_INFEASIBLE,
                              QPParams)

# Defaults of the path loop (reasons in docs/ik.md).
DT_DEFAULT = 1e-3  # s
INTEGRATOR_DEFAULT = "rk4"
# Feedback gain K (1/s) on all six task rows: the error of eq. (19) decays as exp(−K t); with RK4
# at dt = 1e-3 the per-step truncation is ~1e-16 and K dt = 0.05 is far inside RK4's stability.
K_DEFAULT = 20.0
# α of eq. (15) with c_i = 1: the null-space speed of joint i is about α (q̄_i − q_i)/range², i.e.
# ~0.3 rad/s for a joint 1 rad from mid-range on cobot7's 6.1 rad ranges.
ALPHA_DEFAULT = 10.0
INTEGRATORS = ("euler", "rk4")
# pinv: eq. (19) with α = 0; nullspace: eq. (19) with α > 0 (the paper's); qp: <robot>_ik_step_qp.
METHODS = ("pinv", "nullspace", "qp")
METHOD_DEFAULT = "nullspace"
# Tolerance of the null-space relaxation of the start configuration: |q̇| (rad/s) below which the
# self-motion towards the eq. (16) optimum is considered settled.
RELAX_QDOT_TOL = 1e-10
RELAX_MAX_STEPS = 20000


def joint_margins(robot: Robot, q: np.ndarray) -> np.ndarray:
    """min(q − q_min, q_max − q)/(q_max − q_min) per joint (negative outside the limits, +inf for
    continuous joints): :meth:`Robot.joint_margins`."""
    return robot.joint_margins(q)


def wrap(x):
    return (np.asarray(x) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class PathRun:
    """Samples k = 0..steps of one run of the loop (arrays have steps + 1 rows)."""

    robot: Robot
    path: object
    params: IKParams
    dt: float
    integrator: str
    q_start: np.ndarray
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    eta_d: np.ndarray
    eta: np.ndarray
    e_pos: np.ndarray
    e_rot: np.ndarray
    e_rpy: np.ndarray
    margin: np.ndarray
    w: np.ndarray
    lambda2: np.ndarray
    cos_theta: np.ndarray
    status: np.ndarray
    seconds: float
    start_info: dict = field(default_factory=dict)
    obstacle_distance: np.ndarray | None = None  # eq. (17) Φ per sample when an obstacle is set
    qp: QPParams | None = None  # the QP step's parameters (method "qp"), else None
    qp_stats: dict | None = None  # the QP calls of the run (all RK4 stages): see run_path

    @property
    def method(self) -> str:
        """"qp" with the QP step, else "pinv" (α = 0) or "nullspace" (eq. 19 with α > 0)."""
        if self.qp is not None:
            return "qp"
        return "pinv" if self.params.alpha == 0 else "nullspace"

    @property
    def steps(self) -> int:
        return len(self.t) - 1

    def limit_violations(self) -> int:
        """Samples at which at least one joint is outside its limits."""
        return int(np.count_nonzero(np.any(self.margin < 0.0, axis=1)))

    def summary(self) -> dict:
        st = self.status.astype(int)
        qs = self.qp_stats or {}
        return {
            "method": self.method,
            "max_position_error_m": float(np.max(self.e_pos)),
            "max_orientation_error_rad": float(np.max(self.e_rot)),
            "min_joint_margin": float(np.min(self.margin)),
            "limit_violations": self.limit_violations(),
            "steps": self.steps,
            "max_rpy_error_rad": float(np.max(np.abs(self.e_rpy))),
            "min_joint_margin_per_joint": np.min(self.margin, axis=0).tolist(),
            "min_manipulability": float(np.min(self.w)),
            "damped_samples": int(np.count_nonzero(st & STATUS_DAMPED)),
            "rpy_singular_samples": int(np.count_nonzero(st & STATUS_RPY_SINGULAR)),
            "min_cos_pitch": float(np.min(self.cos_theta)),
            "max_abs_qdot_rad_s": float(np.max(np.abs(self.qdot))),
            # the QP step (method qp; None otherwise): its Newton iterations and status bits over all calls
            "qp_iterations_max": qs.get("iterations_max"),
            "task_infeasible_samples": None if self.qp is None else int(np.count_nonzero(st & STATUS_TASK_INFEASIBLE)),
            "qp": None if self.qp is None else {
                "gamma": self.qp.gamma, "lambda_task": self.qp.lambda_task, "tol": self.qp.tol, "warm": self.qp.warm,
                "bound_active_samples": int(np.count_nonzero(st & STATUS_BOUND_ACTIVE)),
                "iteration_cap_samples": int(np.count_nonzero(st & STATUS_ITERATION_CAP)), **qs},
            "status": self.status_text(),
            "robot": self.robot.name,
            "path": type(self.path).__name__,
            "tf_s": float(self.path.tf),
            "dt_s": self.dt,
            "integrator": self.integrator,
            "K": np.broadcast_to(np.asarray(self.params.K, dtype=float), (6,)).tolist(),
            "alpha": self.params.alpha,
            "orientation_error_mode": self.params.mode,
            "q_start": self.q_start.tolist(),
            "start": self.start_info,
            "wall_time_s": self.seconds,
            **({} if self.obstacle_distance is None else {
                "obstacle": list(self.params.obstacle), "alpha_obstacle": self.params.alpha_obstacle,
                "min_obstacle_distance_m": float(np.min(self.obstacle_distance))}),
        }

    def status_text(self) -> str:
        st = self.status.astype(int)
        if not (np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.qdot))):
            return "nan"
        if np.any(st & STATUS_RPY_SINGULAR):
            return "rpy_singular"
        if self.limit_violations():
            return "limit_violation"
        if np.any(st & STATUS_TASK_INFEASIBLE):
            return "task_infeasible"
        if np.any(st & STATUS_DAMPED):
            return "damped"
        return "ok"


def relax_null_space(robot: Robot, model, q: np.ndarray, eta_d: np.ndarray, params: IKParams, dt: float,
                     tol: float = RELAX_QDOT_TOL, max_steps: int = RELAX_MAX_STEPS) -> tuple[np.ndarray, int]:
    """Run eq. (19) on the fixed target η_d (η̇_d = 0) until |q̇| < tol: the self-motion carries q to
    the configuration of this pose that locally maximises Φ of eq. (16). Returns (q, steps)."""
    step = model.raw("ik_step")
    p = params.vector(robot.n)
    zero = np.zeros(6)
    q = q.copy()
    for k in range(max_steps):
        qdot = step(q, eta_d, zero, p)[0]
        if not np.all(np.isfinite(qdot)) or np.max(np.abs(qdot)) < tol:
            return q, k
        q = q + dt * qdot
    return q, max_steps


def path_start(robot: Robot, path, params: IKParams, model, seed_q=None, relax: bool = False, dt: float = 0.01):
    """The start configuration for `path`: single-pose IK of η_d(0) from `seed_q` (default
    :meth:`Robot.start_configuration`), then (if `relax` and α > 0) the null-space
    relaxation towards the eq. (16) optimum. Returns (q0, info)."""
    seed = robot.start_configuration() if seed_q is None else np.asarray(seed_q, dtype=float)
    eta0 = path(0.0)[0]
    res = IKSolver(robot, model, settings=SolveSettings(tol_pos=1e-14, tol_rot=1e-14, max_restarts=0,
                                                        max_iterations=200)).solve(eta0, seed)
    if not res.success:
        # 1e-14 may be below the rounding floor of an unlucky pose: accept 1e-13 with restarts
        res = IKSolver(robot, model, settings=SolveSettings(tol_pos=1e-13, tol_rot=1e-13)).solve(eta0, seed)
    info = {"seed_q": seed.tolist(), "ik_success": res.success, "ik_iterations": res.iterations,
            "ik_restarts": res.restarts, "ik_reason": res.reason, "ik_q": res.q.tolist(),
            "ik_position_error_m": res.position_error, "ik_orientation_error_rad": res.orientation_error}
    if not res.success:
        raise ValueError(f"the path start {np.round(eta0, 4).tolist()} is not reachable by {robot.name} "
                         f"from the seed ({res.reason}, error {res.position_error:.3g} m)")
    q0 = res.q
    if relax and params.alpha > 0:
        relax_p = params.with_(K=1.0 / dt)  # the relaxation is a Newton-like fixed-point iteration
        q0, n = relax_null_space(robot, model, q0, eta0, relax_p, dt)
        # remove the O(dt²) drift of the self-motion with a few exact Newton iterations
        fin = IKSolver(robot, model, params=IKParams(K=1.0, alpha=0.0, mode="rotation"),
                       settings=SolveSettings(tol_pos=1e-14, tol_rot=1e-14, max_restarts=0, max_iterations=40))
        r2 = fin.solve(eta0, q0)
        q0 = r2.q
        info.update({"relax_steps": n, "relaxed_q": q0.tolist(), "relaxed_position_error_m": r2.position_error,
                     "relaxed_orientation_error_rad": r2.orientation_error})
    return q0, info


def link_points(robot: Robot, frames: np.ndarray) -> np.ndarray:
    """Origins of DH frames 0..n and the tool from a ``<robot>_fk_frames`` output (4 x 4(n+2))."""
    return np.array([frames[:3, 4 * i + 3] for i in range(robot.n + 2)])


def obstacle_distance(points: np.ndarray, o: np.ndarray) -> float:
    """Φ of eq. (17) in NumPy: the distance from o to the closest point of the polyline `points`."""
    best = math.inf
    for a, b in zip(points[:-1], points[1:]):
        ab = b - a
        L2 = float(ab @ ab)
        t = 0.0 if L2 < 1e-18 else min(1.0, max(0.0, float((o - a) @ ab) / L2))
        best = min(best, float(np.linalg.norm(a + t * ab - o)))
    return best


def run_path(robot: Robot, path, params: IKParams | QPParams | None = None, dt: float = DT_DEFAULT,
             integrator: str = INTEGRATOR_DEFAULT, q0=None, model=None, progress: bool = False,
             obstacle=None) -> PathRun:
    """Track `path` with eq. (19) integrated by `integrator` at the fixed step `dt` (eq. 18).

    params default: K = K_DEFAULT, α = ALPHA_DEFAULT, RPY error (the paper's). A
    :class:`~cobot_casadi.symbolic.ik_qp.QPParams` instead runs the bounded QP step
    ``<robot>_ik_step_qp`` with its box (frozen at q_k over each RK4 step, warm-started from the
    previous call's y; γ·dt ≤ 1 is required); ``run.qp_stats`` then counts its calls, iterations and
    status bits and ``stage_states_outside`` the RK4 stage states outside its position limits.
    q0 default: the :func:`path_start` configuration. `obstacle` = (o, α_o) switches to
    ``<robot>_ik_step_obstacle``.
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    params = params if params is not None else IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT)
    qp = params if isinstance(params, QPParams) else None
    params = qp.ik if qp is not None else params
    model = model if model is not None else Model(robot, "c")
    steps = int(round(path.tf / dt))
    if steps < 1 or abs(steps * dt - path.tf) > 1e-9 * path.tf:
        raise ValueError(f"tf = {path.tf} s is not a whole number of steps dt = {dt} s")
    if qp is not None and obstacle is not None:
        raise ValueError("the QP step has no obstacle objective: run it without an obstacle")
    if qp is not None and not (0.0 < qp.gamma * dt <= GAMMA_DT_MAX):
        raise ValueError(f"the QP bounds keep q inside only for 0 < γ·dt <= 1, got γ = {qp.gamma:g}/s, dt = {dt:g} s")
    start_info = {}
    if q0 is None:
        q0, start_info = path_start(robot, path, params, model)
    q = np.asarray(q0, dtype=float).copy()
    n = robot.n
    if obstacle is not None:
        o, alpha_o = obstacle
        params = params.with_(obstacle=tuple(np.asarray(o, dtype=float).tolist()), alpha_obstacle=float(alpha_o))
        suffix = "ik_step_obstacle"
    else:
        suffix = "ik_step" if qp is None else "ik_step_qp"
    raw = model.raw(suffix)
    at = {name: i for i, name in enumerate(model.functions[suffix].out_names)}
    if qp is None:
        p = params.vector(n)

        def step(qs, eta, eta_dot, _q_ref):
            return raw(qs, eta, eta_dot, p)
    else:
        p = qp.vector(robot)
        y = np.zeros(6)  # the previous call's task multiplier (the first call's is unused unless warm)
        i_y, i_it, i_st = at["y"], at["iterations"], at["status"]
        calls = {"calls": 0, "iterations_max": 0, "iterations_total": 0, "task_infeasible_calls": 0,
                 "iteration_cap_calls": 0, "bound_active_calls": 0}

        def step(qs, eta, eta_dot, q_ref):
            out = raw(qs, eta, eta_dot, p, q_ref, y)
            y[:] = out[i_y]
            it, st = int(out[i_it][0]), int(out[i_st][0])
            calls["calls"] += 1
            calls["iterations_total"] += it
            calls["iterations_max"] = max(calls["iterations_max"], it)
            calls["task_infeasible_calls"] += bool(st & STATUS_TASK_INFEASIBLE)
            calls["iteration_cap_calls"] += bool(st & STATUS_ITERATION_CAP)
            calls["bound_active_calls"] += bool(st & STATUS_BOUND_ACTIVE)
            return out
    i_qd, i_eta = at["qdot"], at["eta"]
    i_scalars = [at[k] for k in ("e_pos", "e_rot", "w", "lambda2", "cos_theta", "status")]
    t = np.arange(steps + 1) * dt
    eta_d, eta_d_dot, _ = path.evaluate(t)
    if integrator == "rk4":
        mid, mid_dot, _ = path.evaluate(t[:-1] + 0.5 * dt)
        STAGES = np.empty((steps, 3, n))  # the states the stages k2, k3, k4 are evaluated at
    Q, QD = np.empty((steps + 1, n)), np.empty((steps + 1, n))
    ETA = np.empty((steps + 1, 6))
    E_POS, E_ROT, W, L2, CT, ST = (np.empty(steps + 1) for _ in range(6))
    prog = Progress(f"{robot.name} {type(path).__name__}", progress)
    for k in range(steps + 1):
        out = step(q, eta_d[k], eta_d_dot[k], q)
        Q[k], QD[k], ETA[k] = q, out[i_qd], out[i_eta]
        E_POS[k], E_ROT[k], W[k], L2[k], CT[k], ST[k] = (out[i][0] for i in i_scalars)
        if k == steps:
            break
        k1 = QD[k].copy()
        if integrator == "euler":
            q = q + dt * k1
        else:  # the same q_ref = q_k for all four stages (the QP's frozen box; unused by eq. 19)
            q2 = q + 0.5 * dt * k1
            k2 = step(q2, mid[k], mid_dot[k], q)[i_qd].copy()
            q3 = q + 0.5 * dt * k2
            k3 = step(q3, mid[k], mid_dot[k], q)[i_qd].copy()
            q4 = q + dt * k3
            k4 = step(q4, eta_d[k + 1], eta_d_dot[k + 1], q)[i_qd]
            STAGES[k] = q2, q3, q4
            q = q + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        prog.update(f"step {k + 1}/{steps} (t = {t[k + 1]:.3f} s), max |e_pos| so far {np.max(E_POS[:k + 1]):.2e} m")
    seconds = prog.elapsed
    prog.done(f"{steps} steps in {seconds:.1f} s")
    e_rpy = wrap(eta_d[:, 3:] - ETA[:, 3:])
    margin = joint_margins(robot, Q)
    dist = None
    if obstacle is not None:
        frames, o = model.raw("fk_frames"), np.asarray(params.obstacle)
        dist = np.array([obstacle_distance(link_points(robot, frames(qk)[0].reshape(4, -1, order="F")), o) for qk in Q])
    qp_stats = None
    if qp is not None:
        lo, hi, _ = qp.bounds(robot)
        outside = 0
        if integrator == "rk4":  # continuous joints: ±inf, never outside
            S = STAGES.reshape(-1, n)
            outside = int(np.count_nonzero(np.any((S < lo) | (S > hi), axis=1)))
        qp_stats = {**calls, "stage_states_outside": outside}
    return PathRun(obstacle_distance=dist, robot=robot, path=path, params=params, dt=dt, integrator=integrator,
                   q_start=np.asarray(q0, float), t=t, q=Q, qdot=QD, eta_d=eta_d, eta=ETA, e_pos=E_POS, e_rot=E_ROT,
                   e_rpy=e_rpy, margin=margin, w=W, lambda2=L2, cos_theta=CT, status=ST, seconds=seconds,
                   start_info=start_info, qp=qp, qp_stats=qp_stats)
