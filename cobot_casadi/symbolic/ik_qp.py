"""Eq. (19) with hard joint bounds: ``<robot>_ik_step_qp``, a small bounded QP in q̇ solved in SX
by at most three dual Newton iterations (skipped once converged), and the packing of its parameters (:class:`QPParams`).

The QP of one tick (n joints; J, W = diag(W_i) > 0, v = [ṗ_d + K_{1:3} e_p; ω_cmd] and
z0 = α ∂Φ/∂q exactly as ``<robot>_ik_step`` forms them, :func:`.ik.step_expressions`)::

    QP(μ):  min_q̇  ½ (q̇ − z0)ᵀ W (q̇ − z0) + (1/(2μ)) ‖J q̇ − v‖²     s.t.  lo ≤ q̇ ≤ hi
            (μ = 0: the task is the equality J q̇ = v)

    lo_i = min(max(−q̇max_i, γ (qmin_i − qref_i)), q̇max_i)
    hi_i = max(min( q̇max_i, γ (qmax_i − qref_i)), −q̇max_i)          (lo ≤ hi for any qref)

A continuous joint has no position bound: lo_i = −q̇max_i, hi_i = q̇max_i (its q_min, q_max entries
of p are ignored).

* **Stage 1**, μ = λ², the damping law of eq. (19) (0 away from singularities: the task is a hard
  equality). With no bound active its optimality conditions are eq. (19)'s one-solve form, so the
  returned q̇ *is* ``<robot>_ik_step``'s q̇ (the same expression, bit for bit, when eq. (19)'s own q̇
  lies in the box).
* **Stage 2**, μ = max(λ², λ_task²), only when stage 1 is *proved* infeasible (λ² = 0 and no q̇ in
  the box has J q̇ = v): the task becomes a weighted least-squares compromise inside the bounds.
  Proof by a Farkas certificate: for any u ∈ R⁶, uᵀv > Σ_i max(a_i lo_i, a_i hi_i) with a = Jᵀu
  excludes J q̇ = v in the box (evaluated with a relative margin :data:`CERT_TOL`, for u = eq. (19)'s
  y, the warm start, every iterate and every Newton direction along which the dual is unbounded).

Solver: the dual of QP(μ) keeping the box in the inner problem. W is diagonal, so the inner
minimiser is a clip and the dual is an unconstrained, concave, C¹, piecewise-quadratic function of
y ∈ R⁶, whatever n is::

    x(y) = clip(z0 + W⁻¹Jᵀy, lo, hi),   d(y) = ½‖x(y) − z0‖²_W − yᵀ(J x(y) − v) − ½ μ ‖y‖²
    ∇d(y) = v − J x(y) − μ y,           ∂²d(y) ∋ −(J_F W_F⁻¹ J_Fᵀ + μ I)   (F: the joints not clipped)

Semismooth Newton: Δy = (J_F W_F⁻¹ J_Fᵀ + μI)⁻¹ ∇d(y), one masked 6x6 Cholesky per iteration (pivots
floored at :data:`PIVOT_FLOOR_NEWTON`, which changes the step, never the fixed point), then
y ← y + t Δy with t from an exact line search (:func:`exact_line_search`; pure Newton steps cycle
between bang-bang active sets). ∇d(y) = 0 ⇔ x(y) is the QP optimum, and ‖∇d‖∞ ≤ tol means x(y) is
the exact optimum of the QP with v replaced by v − ∇d. Start: eq. (19)'s own y (returned as it is
when already optimal); else the previous call's y (``y_warm``, when p.warm = 1); else eq. (19)'s
y (stage 1) or the damped (A + μ_s I)⁻¹(v − J z0) (stage 2). At most :data:`ITERATIONS`
iterations. The Function is built from SX parts in an MX composition (:func:`build_ik_step_qp`):
the prelude (eq. 19, the box, the outputs at eq. (19)'s y and the verdict done0 that it is
optimal), then a CasADi ``if_else`` Switch, a real branch in the generated C: done0 (a loop tick
with no bound active) returns eq. (19)'s y at once (:func:`_epilogue_eq19`); otherwise the solve
runs: the start (:func:`_start`: the warm start, the Farkas certificates, the stage-2 start's
Cholesky, none of which a tick with no bound active computes), one Newton iteration
(:func:`newton_iteration`) called up to :data:`ITERATIONS` times through a second ``if_else``
Switch that skips it once the state is converged (the iteration's code is emitted once), and the
epilogue (:func:`_epilogue`). Whatever the iteration count, q̇ = x(y)
lies in the box: the bounds hold even at the iteration cap.

Inputs: ``q`` (n), ``eta_d`` (6), ``eta_d_dot`` (6), ``p`` (layout :func:`qp_param_fields`), ``q_ref``
(n): the configuration at which the position bounds are evaluated (q for explicit Euler; the tick's
q_k for every RK4 stage, the "frozen box", which keeps every stage state and q_{k+1} inside for
γ·dt ≤ 1: docs/ik.md), ``y_warm`` (6, the previous call's ``y``; ignored when p.warm = 0)::

    p = [ik_step's p (6+2n+5) | q_min (n) | q_max (n) | qd_max (n) | gamma | lambda_task | tol | warm]

Outputs: ``qdot`` (the QP's q̇), ``qdot_ns`` (eq. 19's q̇, = ``<robot>_ik_step``'s), ``eta``, ``e``,
``e_pos``, ``e_rot``, ``w``, ``lambda2``, ``cos_theta`` (as ``<robot>_ik_step``), ``status``, ``active``
(n: −1 at the lower bound, +1 at the upper, 0 free), ``task_residual`` (6: v − J q̇, ~1e-15 when the
task is feasible), ``iterations`` (Newton iterations taken before convergence, ≤ :data:`ITERATIONS`),
``y`` (6, the task multiplier: feed it back as ``y_warm``).

Status bits: 1 damped, 2 RPY singular (as ``<robot>_ik_step``), 4 invalid parameters (some W_i ≤ 0,
qd_max_i < 0, q_min_i > q_max_i, γ ≤ 0 or λ_task ≤ 0: q̇ = 0), 8 iteration cap reached without
‖∇d‖∞ ≤ tol, 16 task infeasible in the box (stage 2 used), 32 some bound active.

>>> from cobot_casadi.robot import load_robot
>>> f = build_ik_step_qp(load_robot("cobot7"))
>>> f.name(), f.name_in(), f.size_in(3)
('cobot7_ik_step_qp', ['q', 'eta_d', 'eta_d_dot', 'p', 'q_ref', 'y_warm'], (50, 1))
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..robot import Robot
from .ik import (STATUS_BAD_PARAMS, IKParams, n_params, param_fields, param_slices, step_expressions,
                 weighted_jacobian)
from .linalg import cholesky, cholesky_solve_factored

STATUS_ITERATION_CAP, STATUS_TASK_INFEASIBLE, STATUS_BOUND_ACTIVE = 8, 16, 32

# Newton iterations at most. The generated C runs one only while the state is not converged (~4k
# instructions each on cobot7). 3: on the cobot7 circle at shrunk limits every call but one in
# 40,000 converges within 3 with the warm start, and 2 leave the task-infeasible ticks at the cap.
ITERATIONS = 3
# Floor of the pivots of the masked Newton matrix J_F W_F⁻¹ J_Fᵀ + μI (m², rad²): singular when
# fewer than 6 independent joints are free; the floor makes the step a bounded, Levenberg-Marquardt-
# like one in the missing directions (the exact line search then sizes it).
PIVOT_FLOOR_NEWTON = 1e-6
# Relative margin of the Farkas certificate: its value must exceed CERT_TOL |u|∞ (|v|∞ + Σ_i
# |J_i|∞ max(|lo_i|, |hi_i|)), the size of its rounding error, before stage 1 is declared infeasible.
CERT_TOL = 1e-9
# |Δu_i| below which a joint's clip does not move along the line search direction.
LINE_SEARCH_TINY = 1e-150
# Beyond every kink of the line search (a stand-in for +∞ in the comparisons).
LINE_SEARCH_BIG = 1e30

# Defaults of QPParams (reasons in docs/ik.md).
GAMMA_DEFAULT = 20.0  # 1/s: a joint approaches its limit no faster than exp(−γ t); γ dt = 0.02 at 1 ms
LAMBDA_TASK_DEFAULT = 0.05  # = λ0 of the damping law: stage 2 degrades the task as damping does
TOL_DEFAULT = 1e-12  # ‖∇d‖∞ (m/s, rad/s): the QP's backward error in the task velocity
# Largest γ·dt with which a step of length dt keeps q inside: 1 in exact arithmetic; 1 − 2⁻⁵⁰ leaves
# room for the roundings of γ(q_max − q_ref), dt·q̇ and the sum (each ≤ 2⁻⁵³ relative).
GAMMA_DT_MAX = 1.0 - 2.0 ** -50


def qp_fields(n: int) -> list[tuple[str, int]]:
    """(name, size) of the QP part of ``p``, after ``<robot>_ik_step``'s own fields."""
    return [("q_min", n), ("q_max", n), ("qd_max", n), ("gamma", 1), ("lambda_task", 1), ("tol", 1), ("warm", 1)]


def qp_param_fields(n: int) -> list[tuple[str, int]]:
    """(name, size) of the whole ``p`` vector of ``<robot>_ik_step_qp``, in order."""
    return param_fields(n) + qp_fields(n)


def n_params_qp(n: int) -> int:
    return sum(s for _, s in qp_param_fields(n))


def _lt(a, b):
    """min(a, b) as a comparison (fmin would call libm in the generated C)."""
    return ca.if_else(a < b, a, b)


def _gt(a, b):
    return ca.if_else(a > b, a, b)


def _max_abs(x):
    """max_i |x_i| by comparisons (mmax would call libm's fmax in the generated C)."""
    m = ca.fabs(x[0])
    for i in range(1, x.numel()):
        m = _gt(m, ca.fabs(x[i]))
    return m


def _all_within(x, tol):
    """1 when every |x_i| <= tol (‖x‖∞ <= tol; 0 when some x_i is NaN)."""
    ok = 1
    for i in range(x.numel()):
        ok = ok * (ca.fabs(x[i]) <= tol)
    return ok


def _clip(u, lo, hi):
    return ca.vertcat(*[_gt(_lt(u[i], hi[i]), lo[i]) for i in range(u.size1())])


def velocity_bounds(robot: Robot, q_ref, q_min, q_max, qd_max, gamma) -> tuple[ca.SX, ca.SX]:
    """lo, hi of the module docstring (lo ≤ hi for any q_ref when qd_max ≥ 0); a continuous joint
    has only its speed bound."""
    lo, hi = [], []
    for i, cont in enumerate(robot.continuous):
        if cont:
            lo.append(-qd_max[i])
            hi.append(qd_max[i])
            continue
        lo.append(_lt(_gt(-qd_max[i], gamma * (q_min[i] - q_ref[i])), qd_max[i]))
        hi.append(_gt(_lt(qd_max[i], gamma * (q_max[i] - q_ref[i])), -qd_max[i]))
    return ca.vertcat(*lo), ca.vertcat(*hi)


@dataclass
class _Box:
    """The data of one QP: J, W⁻¹, the bounds, v and the Farkas certificate's scale."""

    J: ca.SX
    W_inv: ca.SX
    lo: ca.SX
    hi: ca.SX
    v: ca.SX
    scale: ca.SX | None = None  # computed from the others when not given

    def __post_init__(self):
        if self.scale is not None:
            return
        n = self.lo.size1()
        bmax = ca.vertcat(*[_gt(ca.fabs(self.lo[i]), ca.fabs(self.hi[i])) for i in range(n)])
        jmax = ca.vertcat(*[_max_abs(self.J[:, i]) for i in range(n)])
        self.scale = _max_abs(self.v) + ca.dot(jmax, bmax)

    def certificate(self, u, a):
        """> 0 proves J q̇ = v infeasible in the box (Farkas: uᵀJq̇ ≤ Σ max(a_i lo_i, a_i hi_i) with
        a = Jᵀu for every q̇ in it), with the relative margin CERT_TOL."""
        c = ca.dot(u, self.v)
        for i in range(self.lo.size1()):
            c = c - _gt(a[i] * self.lo[i], a[i] * self.hi[i])
        return c - CERT_TOL * _max_abs(u) * self.scale


def exact_line_search(box: _Box, mu, y, u, dy):
    """argmax_{t ≥ 0} d(y + tΔy), and whether d is unbounded along Δy.

    d is concave and piecewise quadratic along the line, so φ'(t) = Δyᵀ∇d(y + tΔy) is decreasing
    and piecewise linear, with its kinks where a joint's clip status changes. With a = JᵀΔy,
    δu = W⁻¹a, β_i = a_i δu_i ≥ 0 and [l_i, r_i] the t-interval in which joint i is free,
    a_i x_i(t) = a_i u_i + β_i clip(t, l_i, r_i) and clip(t, l, r) = ½(|t − l| − |t − r| + l + r), so

        φ'(t) = E − t μ‖Δy‖² − ½ Σ_i β_i (|t − l_i| − |t − r_i|).

    φ' is evaluated at the 2n kinks (no sorting; the |kink − kink| terms are shared between the
    kinks): t_a = the largest kink with φ' ≥ 0 (or 0), t_b = the smallest with φ' < 0; φ' is linear
    on [t_a, t_b], whose root is the answer (kinks at t < 0 have φ' > φ'(0) > 0 and are never t_b).
    With no kink beyond the root the last piece's slope is −μ‖Δy‖²; when that is 0 (μ = 0), d may
    be unbounded along Δy, which is then the Farkas certificate with u = Δy. Returns (t, unbounded,
    a = JᵀΔy)."""
    J, W_inv, lo, hi, v = box.J, box.W_inv, box.lo, box.hi, box.v
    n = u.size1()
    a = J.T @ dy
    du = W_inv * a
    hb = 0.5 * (a * du)  # ½ β_i
    q2 = mu * ca.dot(dy, dy)
    ls, rs, E = [], [], ca.dot(dy, v - mu * y)
    for i in range(n):
        d_safe = ca.if_else(ca.fabs(du[i]) > LINE_SEARCH_TINY, du[i], 1.0)
        t_lo = (lo[i] - u[i]) / d_safe
        t_hi = (hi[i] - u[i]) / d_safe
        c = t_lo < t_hi
        li = ca.if_else(c, t_lo, t_hi)
        ri = ca.if_else(c, t_hi, t_lo)
        ls.append(li)
        rs.append(ri)
        E = E - a[i] * u[i] - hb[i] * (li + ri)
    # |kink_j − kink_i| for every pair of kinks, each computed once
    d_ll, d_rr, d_lr = {}, {}, {}
    for i in range(n):
        for j in range(n):
            if i < j:
                d_ll[i, j] = d_ll[j, i] = ca.fabs(ls[i] - ls[j])
                d_rr[i, j] = d_rr[j, i] = ca.fabs(rs[i] - rs[j])
            d_lr[i, j] = (rs[i] - ls[i]) if i == j else ca.fabs(ls[i] - rs[j])  # |l_i − r_j|

    def dphi_at_kink(tau, kind: str, j: int):
        s = E - tau * q2
        for i in range(n):
            if kind == "l":  # tau = l_j: |l_j − l_i| − |l_j − r_i|
                dl, dr = (0 if i == j else d_ll[i, j]), d_lr[j, i]
            else:  # tau = r_j: |r_j − l_i| − |r_j − r_i|
                dl, dr = d_lr[i, j], (0 if i == j else d_rr[i, j])
            s = s - hb[i] * (dl - dr)
        return s

    def dphi(t):
        s = E - t * q2
        for i in range(n):
            s = s - hb[i] * (ca.fabs(t - ls[i]) - ca.fabs(t - rs[i]))
        return s

    t_a, t_b = ca.SX(0), ca.SX(LINE_SEARCH_BIG)
    for kind, taus in (("l", ls), ("r", rs)):
        for j, tau in enumerate(taus):
            pos = dphi_at_kink(tau, kind, j) >= 0
            t_a = ca.if_else(pos * (tau > t_a), tau, t_a)
            t_b = ca.if_else((1 - pos) * (tau < t_b), tau, t_b)
    f_a = dphi(t_a)
    has_b = t_b < LINE_SEARCH_BIG
    f_b = dphi(ca.if_else(has_b, t_b, t_a + 1.0))
    t_seg = t_a + f_a * (t_b - t_a) / ca.if_else(has_b, f_a - f_b, 1.0)
    t_tail = t_a + f_a / ca.if_else(q2 > 0, q2, 1.0)
    t = ca.if_else(has_b, t_seg, ca.if_else(q2 > 0, t_tail, t_a))
    unbounded = (1 - has_b) * (q2 <= 0) * (box.certificate(dy, a) > 0)
    return t, unbounded, a


# the lower triangle of a 6 x 6 matrix, row by row: the layout of the outer products P (21 per joint)
_LOWER6 = tuple((r, c) for r in range(6) for c in range(r + 1))


class _Packed:
    """Named SX values packed into one column (the data passed between the parts of the QP step)."""

    def __init__(self, values: dict):
        self.names = list(values)
        self.shapes = [ca.SX(v).shape for v in values.values()]
        self.column = self.pack(values)

    def pack(self, values: dict) -> ca.SX:
        """Other values of the same names and shapes in this layout (the next iteration's state)."""
        if list(values) != self.names:
            raise ValueError(f"packing {list(values)} into the layout {self.names}")
        # dense: a structural zero (e.g. of J) would make the MX caller densify the column at run time
        return ca.densify(ca.vertcat(*[ca.vec(ca.SX(v)) for v in values.values()]))

    def offset(self, name: str) -> int:
        i = self.names.index(name)
        return sum(r * c for r, c in self.shapes[:i])

    def unpack(self, column) -> dict:
        out, k = {}, 0
        for name, (r, c) in zip(self.names, self.shapes):
            out[name] = ca.reshape(column[k:k + r * c], r, c)
            k += r * c
        return out


def _prelude(robot: Robot, q, eta_d, eta_d_dot, p, q_ref, y_warm):
    """Eq. (19), the box and the verdict on eq. (19)'s own y: (done0, data, extra, diag).

    done0 = 1 when eq. (19)'s y is already optimal (‖∇d‖∞ ≤ tol at it: no bound active at its q̇,
    or none that matters), which is then returned as it is with the outputs formed here (extra's
    "eq19": :func:`_outputs` at y0, no iteration; :func:`_epilogue_eq19` only passes them on);
    everything only the iteration needs (its start, the Farkas certificates, the stage-2 start's
    Cholesky; W⁻¹ and J W⁻¹ formed again from W and J, to the bit) is left to :func:`_start`,
    which runs only when done0 = 0. diag: eq. (19)'s outputs that the QP step returns as they are."""
    n = robot.n
    n0 = n_params(n)
    sl = param_slices(qp_fields(n))
    pq = p[n0:]
    q_min, q_max, qd_max = pq[sl["q_min"]], pq[sl["q_max"]], pq[sl["qd_max"]]
    gamma, lam_task, tol = pq[sl["gamma"]], pq[sl["lambda_task"]], pq[sl["tol"]]

    s = step_expressions(robot, q, eta_d, eta_d_dot, p[:n0])
    J, JW, v, z0, lambda2 = s.J, s.JW, s.v, s.z0, s.lambda2
    valid = s.valid * (gamma > 0) * (lam_task > 0)
    for i, cont in enumerate(robot.continuous):
        valid = valid * (qd_max[i] >= 0) * (1 if cont else (q_min[i] <= q_max[i]))
    lo, hi = velocity_bounds(robot, q_ref, q_min, q_max, qd_max, gamma)
    lam2_s = _gt(lambda2, lam_task * lam_task)

    # eq. (19)'s own y; already optimal (no bound active at its q̇)? Then it is returned as it is.
    y0 = s.y
    u0 = z0 + JW.T @ y0
    x0 = _clip(u0, lo, hi)  # eq. (19)'s q̇ (s.qdot before its validity select), clipped
    r0 = v - J @ x0
    done0 = _all_within(r0 - lambda2 * y0, tol)
    data = {"J": J, "W": s.W, "lo": lo, "hi": hi, "v": v, "z0": z0, "lambda2": lambda2, "lam2_s": lam2_s, "tol": tol,
            "y0": y0, "A": ca.vertcat(*[s.A[r, c] for r, c in _LOWER6]), "y_warm": y_warm, "warm": pq[sl["warm"]] > 0.5}
    extra = {"valid": valid, "status_ik": s.status, "valid_ik": s.valid}
    at_y0 = _outputs(robot, {"lo": lo, "hi": hi, "v": v}, extra, u0, x0, r0, 1,
                     {"y": y0, "infeasible": 0, "iterations": ca.SX(0)})
    extra.update({f"eq19_{k}": at_y0[k] for k in ("qdot", "status", "active", "task_residual")})
    diag = {"qdot_ns": s.qdot, "eta": s.eta, "e": s.e, "e_pos": s.e_pos, "e_rot": s.e_rot, "w": s.w,
            "lambda2": lambda2, "cos_theta": s.cos_theta}
    return done0, data, extra, diag


def _start(d: dict) -> tuple[dict, dict]:
    """The start of the dual iteration when eq. (19)'s y is not optimal (done0 = 0): (state, more).

    state: y, b = Jᵀy, infeasible, iterations, done (0: the iteration's first verdict is at y).
    Start: the previous call's y (p.warm = 1); else eq. (19)'s y, or in stage 2 (infeasibility
    proved by a Farkas certificate at eq. (19)'s y or at the warm start) eq. (19) damped with μ_s
    (one more 6x6 Cholesky). more: the certificate's scale and the restart point of stage 2 when
    stage 1 is proved infeasible inside the loop."""
    J, W, v, z0, lambda2, lam2_s, y0 = d["J"], d["W"], d["v"], d["z0"], d["lambda2"], d["lam2_s"], d["y0"]
    y_warm, warm = d["y_warm"], d["warm"]
    W_inv = 1.0 / W
    JW = weighted_jacobian(J, W_inv)  # as step_expressions forms it (the same roundings)
    A = ca.SX(6, 6)
    for k, (r, c) in enumerate(_LOWER6):
        A[r, c] = d["A"][k]  # eq. (19)'s A = J W⁻¹ Jᵀ, its lower half: all that cholesky reads
    box = _Box(J, W_inv, d["lo"], d["hi"], v)
    b0 = J.T @ y0
    y_s0 = cholesky_solve_factored(cholesky(A + lam2_s * ca.SX.eye(6)), v - J @ z0)
    b_s0 = J.T @ y_s0
    b_w = J.T @ y_warm
    cert0 = box.certificate(y0, b0) > 0
    cert_w = warm * (box.certificate(y_warm, b_w) > 0)
    infeasible = (lambda2 <= 0) * ((cert0 + cert_w) > 0)
    y = ca.if_else(warm, y_warm, ca.if_else(infeasible, y_s0, y0))
    b = ca.if_else(warm, b_w, ca.if_else(infeasible, b_s0, b0))  # b = Jᵀy, kept along
    state = {"y": y, "b": b, "infeasible": infeasible, "iterations": ca.SX(0), "done": ca.SX(0)}
    more = {"scale": box.scale, "y_r": ca.if_else(warm, y_warm, y_s0), "b_r": ca.if_else(warm, b_w, b_s0),
            "W_inv": W_inv, "JW": JW}
    return state, more


def newton_iteration(state: dict, d: dict, m: dict) -> dict:
    """One semismooth Newton iteration on the dual (module docstring) from a state that is not yet
    known to be converged: the verdict ‖∇d‖∞ ≤ tol at y (then y stays), else a step with the exact
    line search, or the restart in stage 2 when stage 1 is proved infeasible (d: the prelude's
    data, m: :func:`_start`'s)."""
    J, JW, W_inv, lo, hi, v, z0 = d["J"], m["JW"], m["W_inv"], d["lo"], d["hi"], d["v"], d["z0"]
    lambda2, lam2_s, tol = d["lambda2"], d["lam2_s"], d["tol"]
    y, b, infeasible, its = state["y"], state["b"], state["infeasible"], state["iterations"]
    box = _Box(J, W_inv, lo, hi, v, m["scale"])
    n = lo.size1()
    mu = ca.if_else(infeasible, lam2_s, lambda2)
    u = z0 + W_inv * b
    x = _clip(u, lo, hi)
    g = v - J @ x - mu * y
    done = _all_within(g, tol)  # converged: y stays
    free = [(u[i] > lo[i]) * (u[i] < hi[i]) for i in range(n)]
    H = ca.SX(6, 6)
    for r, c in _LOWER6:
        h = mu if r == c else 0
        for i in range(n):
            h = h + free[i] * (JW[r, i] * J[c, i])  # the outer products J_i J_iᵀ / W_i, lower triangle
        H[r, c] = h
    dy = cholesky_solve_factored(cholesky(H, floor=PIVOT_FLOOR_NEWTON), g)
    step, unbounded, a = exact_line_search(box, mu, y, u, dy)
    stage1 = (1 - infeasible) * (lambda2 <= 0)
    newly = stage1 * (1 - done) * (((box.certificate(y, b) > 0) + unbounded) > 0)
    keep = (done + newly) > 0
    return {"y": ca.if_else(newly, m["y_r"], ca.if_else(keep, y, y + step * dy)),
            "b": ca.if_else(newly, m["b_r"], ca.if_else(keep, b, b + step * a)),
            "infeasible": ca.if_else(newly, 1, infeasible), "iterations": its + (1 - done), "done": done}


def _outputs(robot: Robot, d: dict, ex: dict, u, x, residual, converged, state: dict) -> dict:
    """The outputs at q̇ = x = clip(u) (in the box whatever the iteration count) with the residual
    v − J x and the verdicts (the outputs of eq. 19 come from the prelude as they are)."""
    n = robot.n
    lo, hi, v = d["lo"], d["hi"], d["v"]
    active = ca.vertcat(*[(u[i] >= hi[i]) - (u[i] <= lo[i]) * (u[i] < hi[i]) for i in range(n)])
    any_active = _max_abs(active) > 0
    valid = ex["valid"]
    qdot = ca.if_else(valid, x, ca.DM.zeros(n))
    status = ex["status_ik"] + (ex["valid_ik"] - valid) * STATUS_BAD_PARAMS  # status_ik has bit 4 already when some W_i <= 0
    status = status + (1 - converged) * STATUS_ITERATION_CAP + state["infeasible"] * STATUS_TASK_INFEASIBLE
    status = status + any_active * STATUS_BOUND_ACTIVE
    # the task residual v − J q̇: v where q̇ = 0 (invalid parameters)
    return {"qdot": qdot, "status": status, "active": active, "task_residual": ca.if_else(valid, residual, v),
            "iterations": state["iterations"], "y": state["y"]}


def _epilogue_eq19(robot: Robot, d: dict, ex: dict) -> dict:
    """The outputs when eq. (19)'s own y is optimal (done0 = 1), as the prelude formed them: q̇ =
    clip(z0 + W⁻¹Jᵀy), v − J q̇, converged with no iteration, stage 1, y = eq. (19)'s."""
    return {"qdot": ex["eq19_qdot"], "status": ex["eq19_status"], "active": ex["eq19_active"],
            "task_residual": ex["eq19_task_residual"], "iterations": ca.SX(0), "y": d["y0"]}


def _epilogue(robot: Robot, state: dict, d: dict, m: dict, ex: dict) -> dict:
    """q̇ = x(y) after the iteration (in the box whatever the iteration count), the verdicts and the
    outputs."""
    J, lo, hi, v, z0 = d["J"], d["lo"], d["hi"], d["v"], d["z0"]
    y, infeasible, done = state["y"], state["infeasible"], state["done"]
    mu = ca.if_else(infeasible, d["lam2_s"], d["lambda2"])
    u = z0 + m["JW"].T @ y  # from y afresh (not the b kept along)
    x = _clip(u, lo, hi)
    r = v - J @ x
    # converged: the loop found ‖∇d‖∞ ≤ tol (y has not moved since), or the last iterate has it; the
    # two evaluations of ∇d differ in rounding (Jᵀy kept along vs formed afresh), so the loop's own
    # verdict stands, consistent with `iterations`
    converged = (done + _all_within(r - mu * y, d["tol"])) > 0
    return _outputs(robot, d, ex, u, x, r, converged, state)


def _sx_inputs(robot: Robot) -> dict:
    n = robot.n
    return {"q": ca.SX.sym("q", n), "eta_d": ca.SX.sym("eta_d", 6), "eta_d_dot": ca.SX.sym("eta_d_dot", 6),
            "p": ca.SX.sym("p", n_params_qp(n)), "q_ref": ca.SX.sym("q_ref", n), "y_warm": ca.SX.sym("y_warm", 6)}


def build_ik_step_qp(robot: Robot) -> ca.Function:
    """``<robot>_ik_step_qp``: (q, eta_d, eta_d_dot, p, q_ref, y_warm) -> qdot, the bounded QP of
    eq. (19): min ½‖q̇ − z0‖²_W + ‖Jq̇ − v‖²/(2μ) s.t. lo ≤ q̇ ≤ hi (speed limits and γ(q_lim − q_ref)),
    μ = λ² (eq. 19 exactly when no bound is active), else max(λ², λ_task²) when the task is proved
    infeasible in the box; at most 3 dual Newton iterations with an exact line search, each run only
    while not converged. Also qdot_ns (eq. 19), eta, e, e_pos, e_rot, w, lambda2, cos_theta, status
    (8 iteration cap, 16 task infeasible, 32 bound active), active, task_residual, iterations, y.
    p = [ik_step's p, q_min, q_max, qd_max, gamma, lambda_task, tol, warm].

    Built from SX parts in an MX composition: the prelude (eq. 19, the box, the verdict done0 on
    eq. (19)'s y), then a CasADi ``if_else`` Switch (a real branch in the C): done0 = 1 (a loop tick
    with no bound active) returns eq. (19)'s y at once (:func:`_epilogue_eq19`); else the solve
    (:func:`_start`, up to ITERATIONS × :func:`newton_iteration`, each behind its own Switch that
    skips it once converged, and :func:`_epilogue`)."""
    name = f"{robot.name}_ik_step_qp"
    opts = {"cse": True}
    ins = _sx_inputs(robot)
    done0, data, extra, diag = _prelude(robot, *ins.values())
    D, E = _Packed(data), _Packed(extra)
    prelude = ca.Function(f"{name}_prelude", list(ins.values()),
                          [done0, D.column, E.column, *map(ca.densify, diag.values())],
                          list(ins), ["done0", "data", "extra", *diag], opts)
    d_sym, e_sym = ca.SX.sym("data", D.column.numel()), ca.SX.sym("extra", E.column.numel())
    d, ex = D.unpack(d_sym), E.unpack(e_sym)
    fast = _epilogue_eq19(robot, d, ex)
    qp_names = list(fast)  # the outputs the QP decides; diag's are eq. (19)'s

    def sx_outputs(outs: dict) -> list:
        return [ca.densify(outs[k]) for k in qp_names]

    state, more = _start(d)
    S, M = _Packed(state), _Packed(more)
    start = ca.Function(f"{name}_start", [d_sym], [S.column, M.column], ["data"], ["state", "more"], opts)
    s_sym, m_sym = ca.SX.sym("state", S.column.numel()), ca.SX.sym("more", M.column.numel())
    nxt = newton_iteration(S.unpack(s_sym), d, M.unpack(m_sym))
    newton = ca.Function(f"{name}_newton", [s_sym, d_sym, m_sym], [S.pack(nxt)], ["state", "data", "more"],
                         ["state_next"], opts)
    same = ca.Function(f"{name}_converged", [s_sym, d_sym, m_sym], [s_sym], ["state", "data", "more"],
                       ["state_next"], opts)
    iteration = ca.Function.if_else(f"{name}_iteration", same, newton)  # the Newton step runs only while not converged
    epilogue = ca.Function(f"{name}_epilogue", [s_sym, d_sym, m_sym, e_sym],
                           sx_outputs(_epilogue(robot, S.unpack(s_sym), d, M.unpack(m_sym), ex)),
                           ["state", "data", "more", "extra"], qp_names, opts)
    eq19 = ca.Function(f"{name}_eq19", [d_sym, e_sym], sx_outputs(fast), ["data", "extra"], qp_names, opts)
    # the solve, when eq. (19)'s y is not optimal
    dm, em = ca.MX.sym("data", d_sym.shape), ca.MX.sym("extra", e_sym.shape)
    st, mo = start(dm)
    done_at = S.offset("done")
    for _ in range(ITERATIONS):
        st = iteration(st[done_at], st, dm, mo)
    solve = ca.Function(f"{name}_solve", [dm, em], epilogue(st, dm, mo, em), ["data", "extra"], qp_names, opts)
    branch = ca.Function.if_else(f"{name}_branch", eq19, solve)  # done0: eq. (19)'s y as it is
    mx = {k: ca.MX.sym(k, *v.shape) for k, v in ins.items()}
    c0, dt, et, *diag_mx = prelude(*mx.values())
    outs = dict(zip(qp_names, branch(c0, dt, et)))
    outs.update(zip(diag, diag_mx))
    names = ["qdot", *diag, "status", "active", "task_residual", "iterations", "y"]
    return ca.Function(name, list(mx.values()), [outs[k] for k in names], list(mx), names, opts)


# ---------------------------------------------------------------------------------------------
# The parameter vector p, packed from Python
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class QPParams:
    """The parameters of ``<robot>_ik_step_qp``, packed by :meth:`vector` into its ``p``.

    ik: eq. (19)'s parameters (an :class:`~cobot_casadi.symbolic.ik.IKParams` without obstacle);
    q_min, q_max: the position limits of the box (None: the robot's; continuous joints have none
    and their entries are ignored); qd_max: the speed limits, one value or n (None: the robot
    file's, which then must give one for every joint: the QP always bounds |q̇|); gamma: the gain
    γ (1/s) turning the position limits into velocity bounds (keep γ·dt ≤ 1); lambda_task: the
    slack of stage 2 (> 0); tol: ‖∇d‖∞ of convergence; warm: start from ``y_warm``.

    >>> from cobot_casadi.robot import load_robot
    >>> p = QPParams(IKParams(K=20.0, alpha=10.0)).vector(load_robot("cobot7"))
    >>> len(p), p[-4:].tolist()
    (50, [20.0, 0.05, 1e-12, 1.0])
    """

    ik: IKParams = IKParams()
    q_min: tuple | None = None
    q_max: tuple | None = None
    qd_max: float | tuple | None = None
    gamma: float = GAMMA_DEFAULT
    lambda_task: float = LAMBDA_TASK_DEFAULT
    tol: float = TOL_DEFAULT
    warm: bool = True

    def bounds(self, robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_min, q_max, qd_max) of the box, n values each (the robot's where not given)."""
        n = robot.n
        if self.qd_max is None and robot.qd_max is None:
            raise ValueError(f"{robot.name}: the QP step bounds |q̇| by qd_max, which the robot file does not give "
                             "for every joint: set qd_max in the file or pass QPParams(qd_max=...)")
        q_min = robot.q_min if self.q_min is None else np.broadcast_to(np.asarray(self.q_min, float), (n,))
        q_max = robot.q_max if self.q_max is None else np.broadcast_to(np.asarray(self.q_max, float), (n,))
        qd_max = robot.qd_max if self.qd_max is None else np.broadcast_to(np.asarray(self.qd_max, float), (n,))
        return q_min.copy(), q_max.copy(), qd_max.copy()

    def vector(self, robot: Robot) -> np.ndarray:
        if self.ik.obstacle is not None:
            raise ValueError("the QP step has no obstacle objective: use IKParams without obstacle")
        tail = [self.gamma, self.lambda_task, self.tol, float(bool(self.warm))]
        return np.concatenate([self.ik.vector(robot.n), *self.bounds(robot), tail])

    def with_(self, **kw) -> "QPParams":
        return replace(self, **kw)
