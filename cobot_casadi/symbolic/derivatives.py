"""Derivatives of the dynamics, exact, as generated functions: what a nonlinear MPC, a shooting
method or an EKF needs (∂τ/∂q̈ = M and ∂q̈/∂u = M⁻¹ come with them).

* ``<robot>_inverse_dynamics_derivatives``: ∂τ/∂q and ∂τ/∂q̇ of τ(q, q̇, q̈) (eq. 20), by the
  analytical recursion of :mod:`~cobot_casadi.symbolic.rnea_derivatives` (Carpentier and Mansard's
  RNEA derivatives in the link frames; exact, no finite differences). The algorithmic
  differentiation of the Newton-Euler graph, :func:`inverse_dynamics_derivatives_ad`, is kept as
  the reference the tests compare with.
* ``<robot>_forward_dynamics_derivatives``: q̈ = M⁻¹(u − C q̇ − g) and its ∂q̈/∂q, ∂q̈/∂q̇,
  ∂q̈/∂u = M⁻¹. Differentiating M(q) q̈ = u − b(q, q̇) at the solution q̈ gives
  ∂q̈/∂x = −M⁻¹ ∂τ/∂x |_(q̈ = q̈(q, q̇, u)) for x = q, q̇ (the identity Pinocchio's
  computeABADerivatives rests on): one pass of the recursion, M (eq. 21) from the same composites,
  and solves with the Cholesky factor of M, never an inverse of a derivative.
* ``<robot>_plant_rk4_jacobian``: the Jacobian of one RK4 step of the plant (``<robot>_plant_rk4``)
  in the state x = (q, q̇) and the held input u, from the four stages' ∂τ/∂q, ∂τ/∂q̇ and M⁻¹ (one
  generated stage function called four times), accumulated backwards from the step's outputs
  (:func:`rk4_compose`): each stage's continuous-time Jacobian is [[0, I], [A_q, A_v]] with input
  block [0; M⁻¹], so λ A_i needs only λ's q̇-columns times M⁻¹ and that times ∂τ, instead of the
  dense 2n x 2n products of the composition K_i = A_i (I + c_i dt K_(i−1)).

>>> from cobot_casadi.robot import load_robot
>>> f = build_inverse_dynamics_derivatives(load_robot("cobot7"))
>>> f.name_out(), f.size_out(0)
(['dtau_dq', 'dtau_dqd'], (7, 7))
"""
from __future__ import annotations

import casadi as ca

from ..robot import Robot
from . import rigid_bodies as rb
from . import rnea_derivatives as rd
from .dynamics import inverse_dynamics, mass_matrix
from .kinematics import dense_function
from .linalg import cholesky, cholesky_solve_factored, inverse_from_cholesky

RK4_C = (0.5, 0.5, 1.0)  # the stages' offsets c_2..c_4
RK4_W = (1.0, 2.0, 2.0, 1.0)  # the weights (over 6)


def _solve_columns(L, B: ca.SX) -> ca.SX:
    """M⁻¹ B column by column with the Cholesky factor L of M."""
    return ca.horzcat(*[cholesky_solve_factored(L, B[:, k]) for k in range(B.size2())])


def forward_dynamics_parts(robot: Robot, q: ca.SX, qd: ca.SX, u: ca.SX, gravity_scale=None):
    """(q̈, ∂τ/∂q and ∂τ/∂q̇ at q̈, L) at symbolic q, q̇, u: q̈ = M⁻¹(u − C q̇ − g) (eq. 20) by a
    Cholesky solve (L the factor of M), M (eq. 21) and ∂τ from one pass of the link-frame
    recursion; `gravity_scale` multiplies the gravity (1 − gcomp for the plant that applies
    u + gcomp g(q))."""
    n = robot.n
    kin = rb.kinematics(robot, q, qd)
    rows = rd.carried_rows(kin)
    L = cholesky(rd.mass_from_rows(robot, kin, rows))
    a0 = rd.gravity_root(robot, gravity_scale)
    bias = rd.accelerations(robot, kin, qd, ca.SX.zeros(n), a0)[2]
    qdd = cholesky_solve_factored(L, u - bias)
    alpha, F, _ = rd.accelerations(robot, kin, qd, qdd, a0)
    dtau_dq, dtau_dqd = rd.derivative_matrices(kin, rows, alpha, F)
    return qdd, dtau_dq, dtau_dqd, L


def forward_dynamics_and_derivatives(robot: Robot, q: ca.SX, qd: ca.SX, u: ca.SX, gravity_scale=None):
    """(q̈, ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹) at symbolic q, q̇, u (see the module docstring): ∂q̈/∂x =
    −M⁻¹ ∂τ/∂x at the computed q̈, by solves with the Cholesky factor (measured cheaper than the
    product with the M⁻¹ that is an output anyway: 10,632 vs 10,819 instructions on cobot7)."""
    qdd, dtau_dq, dtau_dqd, L = forward_dynamics_parts(robot, q, qd, u, gravity_scale)
    return qdd, -_solve_columns(L, dtau_dq), -_solve_columns(L, dtau_dqd), inverse_from_cholesky(L)


def inverse_dynamics_derivatives_ad(robot: Robot, q: ca.SX, qd: ca.SX, qdd: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(∂τ/∂q, ∂τ/∂q̇) by CasADi's algorithmic differentiation of the Newton-Euler graph of
    :func:`~cobot_casadi.symbolic.dynamics.inverse_dynamics` (reference for the tests)."""
    tau = inverse_dynamics(robot, q, qd, qdd)
    return ca.jacobian(tau, q), ca.jacobian(tau, qd)


def forward_dynamics_derivatives_ad(robot: Robot, q: ca.SX, qd: ca.SX, u: ca.SX):
    """(q̈, ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹) from :func:`inverse_dynamics_derivatives_ad` and the composite-
    rigid-body M (the previous generated form; reference for the tests)."""
    n = robot.n
    L = cholesky(mass_matrix(robot, q))
    qdd = cholesky_solve_factored(L, u - inverse_dynamics(robot, q, qd, ca.SX.zeros(n)))
    a = ca.SX.sym("a", n)  # τ differentiated at a fixed q̈ = a, then a := q̈(q, q̇, u)
    dq, dqd = (ca.substitute(d, a, qdd) for d in inverse_dynamics_derivatives_ad(robot, q, qd, a))
    return qdd, -_solve_columns(L, dq), -_solve_columns(L, dqd), _solve_columns(L, ca.SX.eye(n))


def build_inverse_dynamics_derivatives(robot: Robot) -> ca.Function:
    """``<robot>_inverse_dynamics_derivatives``: q, qd, qdd -> dtau_dq, dtau_dqd (n x n): the partial
    derivatives of τ = M q̈ + C q̇ + g (eq. 20) by the analytical link-frame recursion (∂τ/∂q̇ is
    2C of eq. 23; ∂τ/∂q̈ is M, ``<robot>_mass``)."""
    q, qd, qdd = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "qdd"))
    _, dq, dqd = rd.rnea_derivatives(robot, q, qd, qdd)
    return dense_function(f"{robot.name}_inverse_dynamics_derivatives", {"q": q, "qd": qd, "qdd": qdd},
                          {"dtau_dq": dq, "dtau_dqd": dqd})


def build_forward_dynamics_derivatives(robot: Robot) -> ca.Function:
    """``<robot>_forward_dynamics_derivatives``: q, qd, u -> qdd = M⁻¹(u − C q̇ − g) and dqdd_dq,
    dqdd_dqd (n x n), dqdd_du = M⁻¹: ∂q̈/∂x = −M⁻¹ ∂τ/∂x at the computed q̈ (Cholesky solves)."""
    q, qd, u = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "u"))
    qdd, d_q, d_qd, M_inv = forward_dynamics_and_derivatives(robot, q, qd, u)
    return dense_function(f"{robot.name}_forward_dynamics_derivatives", {"q": q, "qd": qd, "u": u},
                          {"qdd": qdd, "dqdd_dq": d_q, "dqdd_dqd": d_qd, "dqdd_du": M_inv})


def rk4_compose(n: int, dt, stages) -> tuple[ca.SX, ca.SX]:
    """(A, B) = ∂(q_next, q̇_next)/∂(q, q̇) and ∂/∂u of one RK4 step from the four stages'
    (T_q, T_v, M⁻¹): ∂τ/∂q, ∂τ/∂q̇ at the stage's q̈ and M⁻¹ (A_q = −M⁻¹ T_q, A_v = −M⁻¹ T_v).

    Accumulated backwards from the step's 2n outputs y = x0 + dt/6 Σ w_i k_i: with λ_i = ∂y/∂k_i,
    λ_4 = dt/6 w_4 I and λ_(i−1) = dt/6 w_(i−1) I + c_i dt λ_i A_i, the step's Jacobians are
    A = I + Σ λ_i A_i and B = Σ λ_i B_i. A_i = [[0, I], [A_q, A_v]] and B_i = [0; M⁻¹] make
    P_i = λ_i B_i = λ_v M⁻¹ (λ_v the q̇-columns of λ_i) the only product with M⁻¹, and
    λ_i A_i = [−P_i T_q, λ_q − P_i T_v]; λ_4's and λ_3's identity blocks are structural, so the
    last stages' products are a half and three quarters the size."""
    E2 = ca.SX.eye(2 * n)
    lam = dt / 6 * RK4_W[3] * E2
    A, B = E2, None
    for i in reversed(range(4)):
        Tq, Tv, Mi = stages[i]
        P = lam[:, n:] @ Mi
        LA = ca.horzcat(-(P @ Tq), lam[:, :n] - P @ Tv)
        A, B = A + LA, (P if B is None else B + P)
        if i > 0:
            lam = dt / 6 * RK4_W[i - 1] * E2 + RK4_C[i - 1] * dt * LA
    return A, B


def build_plant_rk4_jacobian(robot: Robot) -> ca.Function:
    """``<robot>_plant_rk4_jacobian``: q, qd, u, dt, gcomp -> A (2n x 2n) = ∂(q_next, qd_next)/∂(q, qd)
    and B (2n x n) = ∂(q_next, qd_next)/∂u of one RK4 step of ``<robot>_plant_rk4`` (u held,
    gcomp = 1 adds g(q) at every stage), composed from the stages' forward-dynamics derivatives
    (one generated stage function called four times, one composition :func:`rk4_compose`). The
    stage applies u + gcomp g(q) as the plant with its gravity scaled by 1 − gcomp (the same
    q̈ = M⁻¹(u + gcomp g − C q̇ − g), and ∂g/∂q inside the recursion's derivative)."""
    n = robot.n
    q, qd, u = (ca.SX.sym(s, n) for s in ("q", "qd", "u"))
    gc = ca.SX.sym("gcomp")
    qdd, tq, tv, L = forward_dynamics_parts(robot, q, qd, u, 1.0 - gc)
    stage = ca.Function(f"{robot.name}_plant_rk4_jacobian_stage", [q, qd, u, gc],
                        [qdd, tq, tv, inverse_from_cholesky(L)], {"cse": True})
    dts = ca.SX.sym("dt")
    blocks = [[ca.SX.sym(f"{s}{i}", n, n) for s in ("tq", "tv", "mi")] for i in range(4)]
    compose = ca.Function(f"{robot.name}_plant_rk4_jacobian_compose", [dts, *sum(blocks, [])],
                          list(rk4_compose(n, dts, blocks)), {"cse": True})
    Q, QD, U = (ca.MX.sym(s, n) for s in ("q", "qd", "u"))
    DT, GC = ca.MX.sym("dt"), ca.MX.sym("gcomp")
    xq, xv, args = Q, QD, []
    for i in range(4):
        qdd_i, tq_i, tv_i, Mi_i = stage(xq, xv, U, GC)
        args += [tq_i, tv_i, Mi_i]
        if i < 3:  # the next stage's state x0 + c dt k_i, k_i = (q̇_i, q̈_i)
            xq, xv = Q + RK4_C[i] * DT * xv, QD + RK4_C[i] * DT * qdd_i
    A, B = compose(DT, *args)
    return ca.Function(f"{robot.name}_plant_rk4_jacobian", [Q, QD, U, DT, GC], [ca.densify(A), ca.densify(B)],
                       ["q", "qd", "u", "dt", "gcomp"], ["A", "B"])
