"""Velocity-level inverse kinematics with null-space joint-limit avoidance (eqs. 11-19).

The SX builders generated as C (``<robot>_ik_step``, ``_ik_step_obstacle``, ``_ik_solve``,
``_ik_step_rate``) and the packing of their parameter vector (:class:`IKParams`); the solver that
iterates ``_ik_solve`` from Python is :mod:`cobot_casadi.ik.solver`.

One IK step, eq. (19) with the weighted pseudoinverse of eq. (12)::

    q̇ = J_W⁺ (η̇_d + K (η_d − η(q))) + (I − J_W⁺ J) z0,   J_W⁺ = W⁻¹Jᵀ (J W⁻¹ Jᵀ + λ² I)⁻¹,
    z0 = α (∂Φ/∂q)ᵀ (eq. 15),  Φ = −½ Σ c_i ((q_i − q̄_i)/(q_iM − q_im))²  (eq. 16).

How it is computed (see docs/ik.md for the reasons):

* **Geometric form.** J(η2, q) = [J_T; Q⁻¹(η2) J_R] of eq. (10) equals T⁻¹ J_G with J_G the
  geometric Jacobian and T = blockdiag(I, Q(η2)). The constraint J q̇ = u is the same as
  J_G q̇ = T u, so the minimum-W-norm solution (eqs. 11-12) is unchanged when the step is solved
  with J_G and the RPY-rate command is mapped to an angular velocity, ω = Q(η2(q)) u2. Q is
  bounded everywhere, so nothing in the step divides by cos θ: at θ → ±π/2 q̇ stays bounded and
  the step reports the RPY singularity in its status instead.
* **One 6x6 solve, no inverse.** q̇ = z0 + W⁻¹J_Gᵀ y with (J_G W⁻¹ J_Gᵀ + λ²I) y = v − J_G z0,
  which is eq. (19) rearranged; y comes from a Cholesky factorisation written out in SX.
* **Damping law.** w = √det(J_G W⁻¹ J_Gᵀ) (the weighted Yoshikawa manipulability, from the
  Cholesky factor's diagonal) and λ² = λ0² (1 − w/w0)² for w < w0, else exactly 0: away from
  singularities the step is the exact pseudoinverse of eq. (12).
* **Orientation error mode** (parameter ``mode``): 0 = the paper's RPY error η2_d − η2(q)
  (wrapped to (−π, π]); 1 = the rotation-matrix error e_R = log(R_d Rᵀ)∨ (world axes) with the
  feed-forward ω_d = Q(η2_d) η̇2_d, singularity-free.

Parameter vector ``p`` of ``<robot>_ik_step`` (n joints; layout also in :data:`PARAM_FIELDS`)::

    p[0:6]          K       feedback gain per task row [x, y, z, ψ, θ, φ]  (1/s)
    p[6:6+n]        W       diagonal of the joint weighting matrix W of eq. (12)  (> 0)
    p[6+n:6+2n]     c       weights c_i of eq. (16)
    p[6+2n]         alpha   α of eq. (15)
    p[6+2n+1]       lambda0 largest damping λ0 of the damped least squares (m or rad)
    p[6+2n+2]       w0      manipulability below which damping starts
    p[6+2n+3]       mode    0 = RPY error (paper), 1 = rotation-matrix error
    p[6+2n+4]       cos_theta_min  |cos θ| below which the RPY singularity is reported

``<robot>_ik_step_obstacle`` appends ``o`` (3, obstacle point) and ``alpha_obstacle`` and adds
α_o ∂Φ_o/∂q of eq. (17), Φ_o = min distance from o to the link segments, to z0.

Status bits (output ``status``): 1 damping active, 2 RPY singularity (mode 0 and |cos θ| <
cos_theta_min), 4 invalid parameters (some W_i <= 0: q̇ is then 0).

>>> from cobot_casadi.robot import load_robot
>>> f = build_ik_step(load_robot("cobot7"))
>>> f.name(), f.name_in(), f.size_in(3)
('cobot7_ik_step', ['q', 'eta_d', 'eta_d_dot', 'p'], (25, 1))
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..robot import Robot
from .kinematics import (chain, dense_function, geometric_jacobian, rotation_from_yaw_pitch_roll, rpy_rate_matrix,
                         yaw_pitch_roll_from_rotation)
from .linalg import cholesky, cholesky_solve_factored

TWO_PI = 2.0 * math.pi

# Floor of a Cholesky pivot of the *undamped* J W⁻¹ Jᵀ (only used for the manipulability w): at an
# exact singularity the pivot is 0 or -1e-17 from rounding, and the floor keeps w finite (≈ 0).
PIVOT_FLOOR = 1e-30
# Below this |sin θ_e| the rotation-error factor θ_e/sin θ_e uses its series 1 + θ_e²/6 (error
# of the series < 1e-17 there, and θ_e/sin θ_e itself would lose digits).
ROT_SERIES_BELOW = 1e-5
# A joint whose range is at most this is wrapped by 2π into the window around its mid-range in
# the single-pose solve (a revolute joint: q and q ± 2π are the same pose).
WRAP_RANGE_MAX = TWO_PI + 1e-9

MODES = {"rpy": 0.0, "rotation": 1.0}
STATUS_DAMPED, STATUS_RPY_SINGULAR, STATUS_BAD_PARAMS = 1, 2, 4

# Iterations of the single-pose solve done by one call of the generated ``<robot>_ik_solve``.
SOLVE_BLOCK = 4


def param_fields(n: int) -> list[tuple[str, int]]:
    """(name, size) of the ``p`` vector of ``<robot>_ik_step``, in order."""
    return [("K", 6), ("W", n), ("c", n), ("alpha", 1), ("lambda0", 1), ("w0", 1), ("mode", 1), ("cos_theta_min", 1)]


OBSTACLE_FIELDS = [("o", 3), ("alpha_obstacle", 1)]
SOLVE_FIELDS = [("tol_pos", 1), ("tol_rot", 1), ("max_step", 1), ("e_ref", 1)]


def param_slices(fields: list[tuple[str, int]]) -> dict[str, slice]:
    out, k = {}, 0
    for name, size in fields:
        out[name] = slice(k, k + size)
        k += size
    return out


def n_params(n: int, obstacle: bool = False) -> int:
    return sum(s for _, s in param_fields(n)) + (4 if obstacle else 0)


# ---------------------------------------------------------------------------------------------
# Symbolic pieces
# ---------------------------------------------------------------------------------------------


def _lt(a, b):
    """min(a, b) as a comparison (fmin would call libm's fmin in the generated C)."""
    return ca.if_else(a < b, a, b)


def _gt(a, b):
    return ca.if_else(a > b, a, b)


def wrap_angle(x):
    """x wrapped to (−π, π] for x in (−3π, 3π], with comparisons only (no floor in the C)."""
    return x - TWO_PI * (x > math.pi) + TWO_PI * (x <= -math.pi)


def rotation_error(R_d, R) -> tuple[ca.SX, ca.SX]:
    """e_R = θ_e·axis of R_d Rᵀ in world axes (log map) and θ_e = its angle in [0, π]."""
    Re = R_d @ R.T
    v = 0.5 * ca.vertcat(Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1])  # sin θ_e · axis
    s = ca.sqrt(ca.dot(v, v))
    c = 0.5 * (Re[0, 0] + Re[1, 1] + Re[2, 2] - 1.0)
    theta = ca.atan2(s, c)
    series = (s < ROT_SERIES_BELOW) * (c > 0)
    ratio = ca.if_else(series, 1.0 + theta * theta / 6.0, theta / _gt(s, PIVOT_FLOOR))
    return ratio * v, theta


def joint_limit_gradient(robot: Robot, q, c) -> ca.SX:
    """(∂Φ/∂q)ᵀ of eq. (16): −c_i (q_i − q̄_i)/(q_iM − q_im)²; 0 for a continuous joint, which has
    no limits to stay away from (its term is left out of Φ)."""
    lo, hi = robot.q_range
    span2 = (hi - lo) ** 2
    grad = -c * (q - ca.DM(robot.q_mid)) / ca.DM(span2)
    return ca.vertcat(*[0.0 if cont else grad[i] for i, cont in enumerate(robot.continuous)])


def link_segments(robot: Robot, ch, q) -> list[tuple[ca.SX, ca.SX]]:
    """Segments between consecutive frames of the arm's skeleton (:attr:`Robot.skeleton`: DH frames
    0..n or the link frames, then the tool), those of zero length dropped (measured at two
    configurations: a segment between frames on neighbouring links has a constant length unless a
    prismatic joint lies between them)."""
    frames = list(ch.frames) + [ch.tool]
    pts = [frames[k][:3, 3] for k in robot.skeleton]
    length = ca.Function("lengths", [q], [ca.vertcat(*[ca.norm_2(b - a) for a, b in zip(pts[:-1], pts[1:])])])
    at = [np.array(length(x)).ravel() for x in (robot.q_mid, robot.q_mid + 0.1)]
    return [(pts[i], pts[i + 1]) for i in range(len(pts) - 1) if max(at[0][i], at[1][i]) > 1e-9]


def obstacle_distance(robot: Robot, ch, q, o) -> ca.SX:
    """Φ of eq. (17): the smallest distance from the point o to the arm's link segments."""
    d = None
    for a, b in link_segments(robot, ch, q):
        ab = b - a
        t = ca.dot(o - a, ab) / ca.dot(ab, ab)
        t = _gt(_lt(t, 1.0), 0.0)
        r = a + t * ab - o
        dist = ca.sqrt(ca.dot(r, r) + PIVOT_FLOOR)
        d = dist if d is None else _lt(d, dist)
    return d


@dataclass(frozen=True)
class StepExpr:
    """The outputs of one IK step at symbolic inputs (see :func:`step_expressions`), and the data
    of eq. (19) it is formed from (used by the bounded QP step, :mod:`.ik_qp`): J the 6 x n
    geometric Jacobian, W the weights it uses (all ones when some W_i <= 0), W_inv = W⁻¹ (the
    diagonal, n), JW = J W⁻¹ (formed as J_ri / W_i), A = J W⁻¹ Jᵀ, v = [v; ω] the
    commanded task velocity, z0 the null-space vector, y the task multiplier with
    q̇ = z0 + W⁻¹Jᵀ y, and valid = 1 unless some W_i <= 0."""

    qdot: ca.SX
    eta: ca.SX
    e: ca.SX
    e_pos: ca.SX
    e_rot: ca.SX
    w: ca.SX
    lambda2: ca.SX
    cos_theta: ca.SX
    status: ca.SX
    J: ca.SX
    W: ca.SX
    W_inv: ca.SX
    JW: ca.SX
    A: ca.SX
    v: ca.SX
    z0: ca.SX
    y: ca.SX
    valid: ca.SX


def weighted_jacobian(J, W_inv) -> ca.SX:
    """J W⁻¹ for the diagonal W⁻¹ (n): column i of J times W_inv[i] (CasADi forms J_ri / W_i from
    W_inv = 1 / W), the one formation eq. (12)'s solve and the QP step share, to the bit."""
    return J * ca.repmat(W_inv.T, J.size1(), 1)


def step_expressions(robot: Robot, q, eta_d, eta_d_dot, p, obstacle_p=None, fade=None) -> StepExpr:
    """Eq. (19) at symbolic q, η_d, η̇_d and parameters p (layout in the module docstring).

    `fade(e_pos, e_rot)` may scale α and λ² (the single-pose solve fades the null-space term and
    the damping out as the error vanishes, so that it ends as undamped Newton); `obstacle_p` =
    [o (3), α_o] adds the eq. (17) objective.
    """
    n = robot.n
    sl = param_slices(param_fields(n))
    K, W, c = p[sl["K"]], p[sl["W"]], p[sl["c"]]
    alpha, lambda0, w0 = p[sl["alpha"]], p[sl["lambda0"]], p[sl["w0"]]
    mode, cos_min = p[sl["mode"]], p[sl["cos_theta_min"]]

    valid = 1
    for i in range(n):
        valid = valid * (W[i] > 0)
    W = ca.if_else(valid, W, ca.DM.ones(n))  # invalid weights: compute with W = I, return q̇ = 0
    W_inv = 1.0 / W

    ch = chain(robot, q)
    T = ch.tool
    R, pos = T[:3, :3], T[:3, 3]
    eta2 = yaw_pitch_roll_from_rotation(R)
    eta = ca.vertcat(pos, eta2)
    cos_theta = ca.sqrt(R[2, 1] ** 2 + R[2, 2] ** 2)  # cos of the current pitch, >= 0

    # task errors: position, RPY (mode 0), rotation matrix (mode 1)
    e1 = eta_d[:3] - pos
    e_rpy = wrap_angle(eta_d[3:] - eta2)
    eta2_d = eta_d[3:]
    e_log, e_rot = rotation_error(rotation_from_yaw_pitch_roll(eta2_d), R)
    use_rot = mode > 0.5
    e2 = ca.if_else(use_rot, e_log, e_rpy)
    e_pos = ca.sqrt(ca.dot(e1, e1))

    # commanded task velocity in geometric coordinates [v; ω]
    v1 = eta_d_dot[:3] + K[:3] * e1
    omega_rpy = rpy_rate_matrix(eta2) @ (eta_d_dot[3:] + K[3:] * e_rpy)  # ω = Q(η2) η̇2, eqs. (8)/(10)
    omega_rot = rpy_rate_matrix(eta2_d) @ eta_d_dot[3:] + K[3:] * e_log
    v = ca.vertcat(v1, ca.if_else(use_rot, omega_rot, omega_rpy))

    # null-space vector z0, eqs. (15)-(17)
    f = None if fade is None else fade(e_pos, e_rot)
    z0 = (alpha if f is None else alpha * f) * joint_limit_gradient(robot, q, c)
    if obstacle_p is not None:
        o, alpha_o = obstacle_p[:3], obstacle_p[3]
        z0 = z0 + alpha_o * ca.gradient(obstacle_distance(robot, ch, q, o), q)

    # damped weighted pseudoinverse, eq. (12), in the one-solve form
    J = geometric_jacobian(ch)
    JW = weighted_jacobian(J, W_inv)
    A = JW @ J.T
    L0 = cholesky(A, floor=PIVOT_FLOOR)
    w = L0[0][0]
    for i in range(1, 6):
        w = w * L0[i][i]  # √det(A) = Π L_ii
    lambda2 = ca.if_else(w < w0, lambda0 ** 2 * (1.0 - w / w0) ** 2, 0.0)
    if f is not None:
        lambda2 = lambda2 * f
    L = cholesky(A + lambda2 * ca.SX.eye(6))
    y = cholesky_solve_factored(L, v - J @ z0)
    qdot = z0 + JW.T @ y
    qdot = ca.if_else(valid, qdot, ca.DM.zeros(n))

    status = (lambda2 > 0) * STATUS_DAMPED + (1 - use_rot) * (cos_theta < cos_min) * STATUS_RPY_SINGULAR
    status = status + (1 - valid) * STATUS_BAD_PARAMS
    return StepExpr(qdot=qdot, eta=eta, e=ca.vertcat(e1, e2), e_pos=e_pos, e_rot=e_rot, w=w, lambda2=lambda2,
                    cos_theta=cos_theta, status=status, J=J, W=W, W_inv=W_inv, JW=JW, A=A, v=v, z0=z0, y=y,
                    valid=ca.SX(valid))


def _step_outputs(s: StepExpr) -> dict:
    return {"qdot": s.qdot, "eta": s.eta, "e": s.e, "e_pos": s.e_pos, "e_rot": s.e_rot, "w": s.w,
            "lambda2": s.lambda2, "cos_theta": s.cos_theta, "status": s.status}


def build_ik_step(robot: Robot) -> ca.Function:
    """``<robot>_ik_step``: (q, eta_d, eta_d_dot, p) -> qdot of eq. (19), q̇ = J_W⁺(η̇_d + K(η_d − η(q)))
    + (I − J_W⁺J) z0, J_W⁺ of eq. (12) damped by λ² = λ0²(1 − w/w0)² when w < w0, z0 = α ∂Φ/∂q of eqs.
    (15)-(16); with eta = η(q), task error e, e_pos = |e1|, e_rot = angle of R_d Rᵀ, manipulability w,
    lambda2, cos_theta = cos(pitch), status (1 damped, 2 RPY singular, 4 bad W). p = [K (6, 1/s), W (n),
    c (n), alpha, lambda0, w0, mode (0 RPY error, 1 rotation-matrix error), cos_theta_min].
    """
    q = ca.SX.sym("q", robot.n)
    eta_d, eta_d_dot = ca.SX.sym("eta_d", 6), ca.SX.sym("eta_d_dot", 6)
    p = ca.SX.sym("p", n_params(robot.n))
    s = step_expressions(robot, q, eta_d, eta_d_dot, p)
    return dense_function(f"{robot.name}_ik_step", {"q": q, "eta_d": eta_d, "eta_d_dot": eta_d_dot, "p": p}, _step_outputs(s))


def build_ik_step_obstacle(robot: Robot) -> ca.Function:
    """``<robot>_ik_step_obstacle``: as ``<robot>_ik_step`` with p extended by o (3, the obstacle point,
    m) and alpha_obstacle: z0 also climbs Φ of eq. (17), the distance from o to the closest point of
    the link segments (DH-frame origins 0..n and the tool).
    """
    q = ca.SX.sym("q", robot.n)
    eta_d, eta_d_dot = ca.SX.sym("eta_d", 6), ca.SX.sym("eta_d_dot", 6)
    p = ca.SX.sym("p", n_params(robot.n, obstacle=True))
    n0 = n_params(robot.n)
    s = step_expressions(robot, q, eta_d, eta_d_dot, p[:n0], obstacle_p=p[n0:])
    return dense_function(f"{robot.name}_ik_step_obstacle", {"q": q, "eta_d": eta_d, "eta_d_dot": eta_d_dot, "p": p},
                     _step_outputs(s))


def _solve_iteration(robot: Robot) -> ca.Function:
    """One iteration of the single-pose solve on x = [q; iterations] (see build_ik_solve)."""
    n = robot.n
    x = ca.SX.sym("x", n + 1)
    eta_d, p, s = ca.SX.sym("eta_d", 6), ca.SX.sym("p", n_params(n)), ca.SX.sym("s", len(SOLVE_FIELDS))
    tol_pos, tol_rot, max_step, e_ref = s[0], s[1], s[2], s[3]
    q, it = x[:n], x[n]

    def fade(e_pos, e_rot):  # null-space term and damping fade out as the error vanishes: Newton ends quadratic
        return _lt(1.0, (e_pos + e_rot) / e_ref)

    st = step_expressions(robot, q, eta_d, ca.SX.zeros(6), p, fade=fade)
    done = (st.e_pos <= tol_pos) * (st.e_rot <= tol_rot)
    dq = st.qdot
    big = ca.fabs(dq[0])
    for i in range(1, n):
        big = _gt(big, ca.fabs(dq[i]))
    scale = ca.if_else(big > max_step, max_step / big, 1.0)
    q_new = q + scale * dq
    lo, hi = robot.q_range
    mid = robot.q_mid
    out = []
    for i, joint in enumerate(robot.joints):
        qi = q_new[i]
        if joint.continuous:  # no limits: the angle wrapped into (−π, π]
            out.append(wrap_angle(qi))
            continue
        if not joint.prismatic and hi[i] - lo[i] <= WRAP_RANGE_MAX:
            qi = mid[i] + wrap_angle(qi - mid[i])
        out.append(_gt(_lt(qi, hi[i]), lo[i]))
    q_next = ca.if_else(done, q, ca.vertcat(*out))
    return ca.Function(f"{robot.name}_ik_iteration", [x, eta_d, p, s], [ca.vertcat(q_next, it + 1 - done)],
                       ["x", "eta_d", "p", "s"], ["x_next"], {"cse": True})


def build_ik_solve(robot: Robot) -> ca.Function:
    """``<robot>_ik_solve``: (q0, eta_d, p, s) -> q, iterations, e_pos, e_rot, w, status after up to
    4 (ik.SOLVE_BLOCK) damped Newton iterations q <- clamp(q + q̇) of eq. (19) with η̇_d = 0 (K = 1: Gauss-Newton),
    α and λ² faded as the error vanishes, steps capped at max_step, q wrapped by 2π and clamped to the
    limits; stops once e_pos <= tol_pos and e_rot <= tol_rot (s = [tol_pos, tol_rot, max_step, e_ref])."""
    n = robot.n
    it_f = _solve_iteration(robot)
    q0 = ca.SX.sym("q0", n)
    eta_d, p, s = ca.SX.sym("eta_d", 6), ca.SX.sym("p", n_params(n)), ca.SX.sym("s", len(SOLVE_FIELDS))
    x = ca.vertcat(q0, 0)
    for _ in range(SOLVE_BLOCK):  # unrolled in SX: the generated C has no loop and no helper calls
        x = it_f(x, eta_d, p, s)
    q = x[:n]
    st = step_expressions(robot, q, eta_d, ca.SX.zeros(6), p)
    outs = {"q": q, "iterations": x[n], "e_pos": st.e_pos, "e_rot": st.e_rot, "w": st.w, "status": st.status}
    return dense_function(f"{robot.name}_ik_solve", {"q0": q0, "eta_d": eta_d, "p": p, "s": s}, outs)


# ---------------------------------------------------------------------------------------------
# The parameter vector p of the generated steps, packed from Python
# ---------------------------------------------------------------------------------------------


# Damping law λ² = λ0² (1 − w/w0)² for w < w0: w0 is about the 1st percentile of w over uniformly
# random in-limit q of cobot7 and panda (1e-3 and 8e-4), so ~99 % of configurations are undamped;
# λ0 bounds |q̇| by |v|/(2 λ0) at a singularity.
W0 = 1e-3
LAMBDA0 = 0.05
# |cos θ| below this reports the RPY singularity (Q⁻¹ entries above 1/COS_THETA_MIN = 1000).
COS_THETA_MIN = 1e-3


@dataclass(frozen=True)
class IKParams:
    """The parameters of eq. (19), packed by :meth:`vector` into ``p`` of ``<robot>_ik_step``.

    K: feedback gain (1/s), one value or six (rows x, y, z, ψ, θ, φ); W, c: per-joint weights of
    eq. (12) and eq. (16) (None = all ones); alpha: α of eq. (15); lambda0, w0: the damping law;
    mode: "rpy" (paper) or "rotation"; obstacle: point o of eq. (17) or None; alpha_obstacle: its α.

    >>> IKParams(K=10.0, alpha=2.0).vector(7)[[0, 5, 6, 20, 23]].tolist()
    [10.0, 10.0, 1.0, 2.0, 0.0]
    """

    K: float | tuple = 1.0
    W: tuple | None = None
    c: tuple | None = None
    alpha: float = 0.0
    lambda0: float = LAMBDA0
    w0: float = W0
    mode: str = "rpy"
    cos_theta_min: float = COS_THETA_MIN
    obstacle: tuple | None = None
    alpha_obstacle: float = 0.0

    def vector(self, n: int) -> np.ndarray:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {sorted(MODES)}, got {self.mode!r}")
        K = np.broadcast_to(np.asarray(self.K, dtype=float), (6,))
        W = np.ones(n) if self.W is None else np.broadcast_to(np.asarray(self.W, dtype=float), (n,))
        c = np.ones(n) if self.c is None else np.broadcast_to(np.asarray(self.c, dtype=float), (n,))
        v = np.concatenate([K, W, c, [self.alpha, self.lambda0, self.w0, MODES[self.mode], self.cos_theta_min]])
        if self.obstacle is not None:
            v = np.concatenate([v, np.asarray(self.obstacle, dtype=float).reshape(3), [self.alpha_obstacle]])
        return v

    def with_(self, **kw) -> "IKParams":
        return replace(self, **kw)


def build_ik_step_rate(robot: Robot) -> ca.Function:
    """``<robot>_ik_step_rate``: q, eta_d, eta_d_dot, eta_d_ddot, p -> qdot (eq. 19), its time
    derivative qddot along q̇ = qdot (the q̈_d feed-forward of eq. 25), then the other outputs of
    ``<robot>_ik_step`` (eta, e, e_pos, e_rot, w, lambda2, cos_theta, status), so that a control
    tick needs one call at q_d, not an IK step and a rate. qdot is the same expression graph as
    ``<robot>_ik_step``'s and equal to it bit for bit (tested)."""
    step = build_ik_step(robot)
    q = ca.SX.sym("q", robot.n)
    eta_d, eta_d_dot, eta_d_ddot = (ca.SX.sym(s, 6) for s in ("eta_d", "eta_d_dot", "eta_d_ddot"))
    p = ca.SX.sym("p", step.size_in(3)[0])
    out = step(q=q, eta_d=eta_d, eta_d_dot=eta_d_dot, p=p)
    qdot = out["qdot"]
    x = ca.vertcat(q, eta_d, eta_d_dot)
    xdot = ca.vertcat(qdot, eta_d_dot, eta_d_ddot)
    qddot = ca.jtimes(qdot, x, xdot)
    inputs = {"q": q, "eta_d": eta_d, "eta_d_dot": eta_d_dot, "eta_d_ddot": eta_d_ddot, "p": p}
    outputs = {"qdot": qdot, "qddot": qddot} | {k: out[k] for k in step.name_out()[1:]}
    return dense_function(f"{robot.name}_ik_step_rate", inputs, outputs)
