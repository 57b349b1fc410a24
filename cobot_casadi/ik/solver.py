"""The single-pose IK: the generated ``<robot>_ik_solve`` (damped Newton iterations of eq. 19)
iterated to convergence from a start q, with seeded random restarts and a stated reason when it fails.

Methods (``IKSolver(method=...)``): ``nullspace`` (default) the solve's α of :data:`SOLVE_PARAMS`,
``pinv`` the same with α = 0, both through ``<robot>_ik_solve`` (each step clamped to the limits);
``qp`` Gauss-Newton steps q ← q + s q̇ with q̇ from the bounded QP ``<robot>_ik_step_qp`` at dt = 1,
γ = :data:`QP_SOLVE_GAMMA` (= 1 to within 4 ulp) on the position limits and s = min(1, max_step/|q̇|∞),
so every iterate lies inside the limits by construction (docs/ik.md); α and λ0² are faded by
min(1, (e_pos + e_rot)/e_ref) of the previous iterate.

>>> from cobot_casadi.robot import load_robot
>>> solver = IKSolver(load_robot("cobot7"))
>>> res = solver.solve([0.35, -0.45, 0.30, -1.2, 0.3, 2.6])
>>> res.success, res.reason, res.position_error < 1e-10
(True, 'converged', True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..spatial.rotations import eta_from_transform
from ..robot import Robot
from ..runtime import Model
from ..symbolic.ik import SOLVE_FIELDS, IKParams, param_fields, param_slices, wrap_angle
from ..symbolic.ik_qp import GAMMA_DT_MAX, STATUS_TASK_INFEASIBLE, QPParams

METHODS = ("pinv", "nullspace", "qp")
# γ of the QP solve (dt = 1): the largest with which a step keeps q inside in floating point (γ = 0.5
# or 0.8 converge no better: a joint then only approaches a limit it has to reach).
QP_SOLVE_GAMMA = GAMMA_DT_MAX
# The QP solve's speed bound, per iteration (rad or m): in effect none. The step is capped at max_step
# by scaling it afterwards, as <robot>_ik_solve caps it (the scaled step stays in the box, which is
# convex and holds 0); a box of max_step itself gives bang-bang steps that wander (64 % of 300
# cobot7 targets solved without a restart, against 83 %).
QP_SOLVE_SPEED_BOUND = 100.0

@dataclass(frozen=True)
class SolveSettings:
    """Settings of the single-pose IK (:class:`IKSolver`).

    tol_pos, tol_rot: convergence (m, rad); max_step: largest joint step per iteration (rad);
    e_ref: α and λ² are faded by min(1, (e_pos + e_rot)/e_ref) (undamped Newton at the end, no
    null-space drift once the target is near); max_iterations: per
    attempt; max_restarts: extra attempts from seeded random in-limit starts; seed: their seed.
    """

    tol_pos: float = 1e-12
    tol_rot: float = 1e-12
    max_step: float = 1.0
    e_ref: float = 0.1
    max_iterations: int = 32
    max_restarts: int = 20
    seed: int = 0

    def vector(self) -> np.ndarray:
        """The ``s`` input of ``<robot>_ik_solve`` (layout :data:`~cobot_casadi.symbolic.ik.SOLVE_FIELDS`)."""
        values = {"tol_pos": self.tol_pos, "tol_rot": self.tol_rot, "max_step": self.max_step, "e_ref": self.e_ref}
        return np.array([values[name] for name, _ in SOLVE_FIELDS])


# The single-pose IK defaults: Gauss-Newton (K = 1), singularity-free orientation error, a little
# null-space pull to mid-range while far from the target.
SOLVE_PARAMS = IKParams(K=1.0, alpha=3.0, mode="rotation")

REASONS = ("converged", "unreachable", "limit", "singular", "max_iterations", "nan")


@dataclass(frozen=True)
class IKResult:
    """Outcome of a single-pose IK. ``reason`` is "converged" on success, else one of
    "unreachable" (beyond the reach bound), "limit" (stalled with a joint on its limit),
    "singular" (stalled at a damped, near-singular configuration), "max_iterations" (also an
    out-of-reach target that is neither provably so nor stalled at a singularity), "nan"."""

    q: np.ndarray
    success: bool
    iterations: int
    restarts: int
    position_error: float
    orientation_error: float
    reason: str
    qp_iterations_max: int = 0  # method qp: the most Newton iterations of one QP call
    task_infeasible_calls: int = 0  # method qp: QP calls whose step was the stage-2 compromise


class IKSolver:
    """Single-pose IK: the generated ``<robot>_ik_solve`` (4 damped Newton iterations of eq. (19)
    per C call) iterated to convergence from a start q, with seeded random restarts.

    >>> from cobot_casadi.robot import load_robot
    >>> solver = IKSolver(load_robot("cobot7"))
    >>> solver.solve([2.0, 0.0, 0.5, 0.0, 0.0, 0.0]).reason
    'unreachable'
    """

    def __init__(self, robot: Robot, model=None, params: IKParams = SOLVE_PARAMS, settings: SolveSettings = SolveSettings(),
                 method: str = "nullspace"):
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        self.robot = robot
        self.model = model if model is not None else Model(robot, "c")
        self.method = method
        self.params = params.with_(alpha=0.0) if method == "pinv" else params
        self.settings = settings
        self._p = self.params.vector(robot.n)
        self._s = settings.vector()
        self._bound = robot.reach_bound
        self._o0 = np.asarray(robot.base.xyz, dtype=float)
        self.rng = np.random.default_rng(settings.seed)
        self._qp_stats = [0, 0]  # of the current solve: max QP iterations, task-infeasible calls
        if method == "qp":
            box = QPParams(self.params, qd_max=QP_SOLVE_SPEED_BOUND, gamma=QP_SOLVE_GAMMA, warm=True)
            self._p_qp = box.vector(robot)
            self._qp = self.model.raw("ik_step_qp")
            outs = self.model.functions["ik_step_qp"].out_names
            self._qp_at = {k: outs.index(k) for k in ("qdot", "e_pos", "e_rot", "w", "status", "iterations", "y")}
            sl = param_slices(param_fields(robot.n))
            self._i_alpha, self._i_lambda0 = sl["alpha"].start, sl["lambda0"].start

    def _attempt(self, q: np.ndarray, eta_d: np.ndarray):
        """One attempt from q: (q, iterations, e_pos, e_rot, w, converged)."""
        if self.method == "qp":
            return self._attempt_qp(q, eta_d)
        st, total = self.settings, 0
        e_pos = e_rot = w = math.inf
        while total < st.max_iterations:
            q, it, e_pos, e_rot, w, _status = self.model.ik_solve(q, eta_d, self._p, self._s)
            total += int(round(float(it)))
            if not (np.all(np.isfinite(q)) and math.isfinite(e_pos) and math.isfinite(e_rot)):
                return q, total, math.nan, math.nan, w, False
            if e_pos <= st.tol_pos and e_rot <= st.tol_rot:
                return q, total, float(e_pos), float(e_rot), float(w), True
        return q, total, float(e_pos), float(e_rot), float(w), False

    def _attempt_qp(self, q: np.ndarray, eta_d: np.ndarray):
        """One attempt of the QP solve from q (inside the limits): at most max_iterations steps
        q ← q + s q̇ of ``<robot>_ik_step_qp`` (η̇_d = 0, q_ref = q, s = min(1, max_step/|q̇|∞)),
        continuous joints wrapped to (−π, π]."""
        st, at, f = self.settings, self._qp_at, self._qp
        p = self._p_qp.copy()
        alpha, lambda0 = p[self._i_alpha], p[self._i_lambda0]
        zero, y = np.zeros(6), np.zeros(6)
        cont = self.robot.continuous
        q = np.asarray(q, dtype=float).copy()
        fade = 1.0
        for k in range(st.max_iterations + 1):
            p[self._i_alpha], p[self._i_lambda0] = alpha * fade, lambda0 * math.sqrt(fade)
            out = f(q, eta_d, zero, p, q, y)
            e_pos, e_rot, w = out[at["e_pos"]][0], out[at["e_rot"]][0], out[at["w"]][0]
            if not (np.all(np.isfinite(out[at["qdot"]])) and math.isfinite(e_pos) and math.isfinite(e_rot)):
                return q, k, math.nan, math.nan, w, False
            if e_pos <= st.tol_pos and e_rot <= st.tol_rot:
                return q, k, float(e_pos), float(e_rot), float(w), True
            if k == st.max_iterations:
                break
            self._qp_stats[0] = max(self._qp_stats[0], int(out[at["iterations"]][0]))
            self._qp_stats[1] += bool(int(out[at["status"]][0]) & STATUS_TASK_INFEASIBLE)
            y[:] = out[at["y"]]
            dq = out[at["qdot"]]
            big = float(np.max(np.abs(dq)))
            q = q + (dq if big <= st.max_step else (st.max_step / big) * dq)
            if cont.any():
                q[cont] = wrap_angle(q[cont])
            fade = min(1.0, (e_pos + e_rot) / st.e_ref)
        return q, st.max_iterations, float(e_pos), float(e_rot), float(w), False

    def target_eta(self, target) -> np.ndarray:
        t = np.asarray(target, dtype=float)
        if t.shape == (4, 4):
            return eta_from_transform(t)
        if t.shape != (6,):
            raise ValueError(f"target must be η = [x, y, z, ψ, θ, φ] or a 4x4 transform, got shape {t.shape}")
        return t

    def solve(self, target, q0=None) -> IKResult:
        """IK for one pose: η_d = [x, y, z, ψ, θ, φ] (RPY, R = Rz Ry Rx) or a 4x4 world transform."""
        eta_d = self.target_eta(target)
        q0 = self.robot.start_configuration() if q0 is None else np.asarray(q0, dtype=float)
        if not np.all(np.isfinite(eta_d)):
            return IKResult(q0.copy(), False, 0, 0, math.nan, math.nan, "nan")
        if np.linalg.norm(eta_d[:3] - self._o0) > self._bound:
            return IKResult(q0.copy(), False, 0, 0, math.inf, math.inf, "unreachable")
        best, total, restarts = None, 0, 0
        self._qp_stats = [0, 0]
        q_start = q0
        for attempt in range(self.settings.max_restarts + 1):
            if attempt > 0:
                restarts += 1
                q_start = self.robot.random_q(self.rng)
            q, it, e_pos, e_rot, w, ok = self._attempt(q_start, eta_d)
            total += it
            score = e_pos + e_rot if math.isfinite(e_pos + e_rot) else math.inf
            if best is None or score < best[0]:
                best = (score, q, e_pos, e_rot, w)
            if ok:
                return IKResult(q, True, total, restarts, e_pos, e_rot, "converged", *self._qp_stats)
        _, q, e_pos, e_rot, w = best
        return IKResult(q, False, total, restarts, e_pos, e_rot, self._reason(q, e_pos, e_rot, w), *self._qp_stats)

    def _reason(self, q, e_pos, e_rot, w) -> str:
        if not (np.all(np.isfinite(q)) and math.isfinite(e_pos) and math.isfinite(e_rot)):
            return "nan"
        if np.any(self.robot.joint_margins(q) <= 1e-9):  # continuous joints: +inf, never at a limit
            return "limit"
        if w < self.params.w0:
            return "singular"
        return "max_iterations"


def solve_ik(robot: Robot, target, q0=None, **kw) -> IKResult:
    """One-shot :class:`IKSolver` (compiles/loads the generated C on first use)."""
    return IKSolver(robot, **kw).solve(target, q0)


