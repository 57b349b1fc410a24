"""Derivatives of the dynamics, exact, as generated functions: what a nonlinear MPC, a shooting
method or an EKF needs (∂τ/∂q̈ = M and ∂q̈/∂u = M⁻¹ come with them).

* ``<robot>_inverse_dynamics_derivatives``: ∂τ/∂q and ∂τ/∂q̇ of τ(q, q̇, q̈) (eq. 20), by CasADi's
  algorithmic differentiation of the Newton-Euler expression graph of
  :func:`~cobot_casadi.symbolic.dynamics.inverse_dynamics` (exact, no finite differences).
* ``<robot>_forward_dynamics_derivatives``: q̈ = M⁻¹(u − C q̇ − g) and its ∂q̈/∂q, ∂q̈/∂q̇,
  ∂q̈/∂u = M⁻¹. Differentiating M(q) q̈ = u − b(q, q̇) at the solution q̈ gives
  ∂q̈/∂x = −M⁻¹ ∂τ/∂x |_(q̈ = q̈(q, q̇, u)) for x = q, q̇ (the identity Pinocchio's
  computeABADerivatives rests on): one Newton-Euler derivative at the computed q̈ and solves with
  the Cholesky factor of M, never an inverse of a derivative.
* ``<robot>_plant_rk4_jacobian``: the Jacobian of one RK4 step of the plant (``<robot>_plant_rk4``)
  in the state x = (q, q̇) and the held input u, composed stage by stage from the forward-dynamics
  derivatives (Φ = I + dt/6 (K1 + 2K2 + 2K3 + K4) with K_i = A_i (I + c_i dt K_(i−1)), A_i the
  continuous-time Jacobian at stage i), so the step's Jacobian costs four forward-dynamics
  derivatives and the stage products instead of the derivative of the whole unrolled step.

>>> from cobot_casadi.robot import load_robot
>>> f = build_inverse_dynamics_derivatives(load_robot("cobot7"))
>>> f.name_out(), f.size_out(0)
(['dtau_dq', 'dtau_dqd'], (7, 7))
"""
from __future__ import annotations

import casadi as ca

from ..robot import Robot
from .dynamics import build_gravity, inverse_dynamics, mass_matrix
from .kinematics import dense_function
from .linalg import cholesky, cholesky_solve_factored


def _solve_columns(L, B: ca.SX) -> ca.SX:
    """M⁻¹ B column by column with the Cholesky factor L of M."""
    return ca.horzcat(*[cholesky_solve_factored(L, B[:, k]) for k in range(B.size2())])


def forward_dynamics_and_derivatives(robot: Robot, q: ca.SX, qd: ca.SX, u: ca.SX):
    """(q̈, ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹) at symbolic q, q̇, u (see the module docstring)."""
    n = robot.n
    M = mass_matrix(robot, q)
    L = cholesky(M)
    bias = inverse_dynamics(robot, q, qd, ca.SX.zeros(n))
    qdd = cholesky_solve_factored(L, u - bias)
    a = ca.SX.sym("a", n)  # τ differentiated at a fixed q̈ = a, then a := q̈(q, q̇, u)
    tau = inverse_dynamics(robot, q, qd, a)
    dtau_dq = ca.substitute(ca.jacobian(tau, q), a, qdd)
    dtau_dqd = ca.substitute(ca.jacobian(tau, qd), a, qdd)
    M_inv = _solve_columns(L, ca.SX.eye(n))
    return qdd, -_solve_columns(L, dtau_dq), -_solve_columns(L, dtau_dqd), M_inv


def build_inverse_dynamics_derivatives(robot: Robot) -> ca.Function:
    """``<robot>_inverse_dynamics_derivatives``: q, qd, qdd -> dtau_dq, dtau_dqd (n x n): the partial
    derivatives of τ = M q̈ + C q̇ + g (eq. 20) by algorithmic differentiation of Newton-Euler
    (∂τ/∂q̈ is M, ``<robot>_mass``)."""
    q, qd, qdd = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "qdd"))
    tau = inverse_dynamics(robot, q, qd, qdd)
    return dense_function(f"{robot.name}_inverse_dynamics_derivatives", {"q": q, "qd": qd, "qdd": qdd},
                          {"dtau_dq": ca.jacobian(tau, q), "dtau_dqd": ca.jacobian(tau, qd)})


def build_forward_dynamics_derivatives(robot: Robot) -> ca.Function:
    """``<robot>_forward_dynamics_derivatives``: q, qd, u -> qdd = M⁻¹(u − C q̇ − g) and dqdd_dq,
    dqdd_dqd (n x n), dqdd_du = M⁻¹: ∂q̈/∂x = −M⁻¹ ∂τ/∂x at the computed q̈ (Cholesky solves)."""
    q, qd, u = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "u"))
    qdd, d_q, d_qd, M_inv = forward_dynamics_and_derivatives(robot, q, qd, u)
    return dense_function(f"{robot.name}_forward_dynamics_derivatives", {"q": q, "qd": qd, "u": u},
                          {"qdd": qdd, "dqdd_dq": d_q, "dqdd_dqd": d_qd, "dqdd_du": M_inv})


def build_plant_rk4_jacobian(robot: Robot) -> ca.Function:
    """``<robot>_plant_rk4_jacobian``: q, qd, u, dt, gcomp -> A (2n x 2n) = ∂(q_next, qd_next)/∂(q, qd)
    and B (2n x n) = ∂(q_next, qd_next)/∂u of one RK4 step of ``<robot>_plant_rk4`` (u held,
    gcomp = 1 adds g(q) at every stage), composed from the stages' forward-dynamics derivatives
    (one generated stage function called four times)."""
    n = robot.n
    q, qd, uc = (ca.SX.sym(s, n) for s in ("q", "qd", "uc"))
    g = build_gravity(robot)(q)
    # one stage at x = (q, q̇) with the applied torque uc: q̈ and ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹; and the gravity
    # g(q) with ∂g/∂q (the gravity-compensated plant applies uc = u + gcomp g(q))
    stage = ca.Function(f"{robot.name}_plant_rk4_jacobian_stage", [q, qd, uc],
                        list(forward_dynamics_and_derivatives(robot, q, qd, uc)), {"cse": True})
    gravity = ca.Function(f"{robot.name}_plant_rk4_jacobian_gravity", [q], [g, ca.jacobian(g, q)], {"cse": True})
    Q, QD, U = (ca.MX.sym(s, n) for s in ("q", "qd", "u"))
    DT, GC = ca.MX.sym("dt"), ca.MX.sym("gcomp")
    I2 = ca.MX.eye(2 * n)

    def derivatives(xq, xqd):
        """f(x), A = ∂f/∂x, B = ∂f/∂u at the stage state x."""
        gq, dg = gravity(xq)
        qdd, dq, dqd, Minv = stage(xq, xqd, U + GC * gq)
        A = ca.vertcat(ca.horzcat(ca.MX.zeros(n, n), ca.MX.eye(n)), ca.horzcat(dq + GC * (Minv @ dg), dqd))
        return ca.vertcat(xqd, qdd), A, ca.vertcat(ca.MX.zeros(n, n), Minv)

    x = ca.vertcat(Q, QD)
    f, A, B = derivatives(Q, QD)
    ks, Ks, Kus = [f], [A], [B]
    for c in (0.5, 0.5, 1.0):
        xs = x + c * DT * ks[-1]
        f, A, B = derivatives(xs[:n], xs[n:])
        ks.append(f)
        Ks.append(A @ (I2 + c * DT * Ks[-1]))
        Kus.append(A @ (c * DT * Kus[-1]) + B)
    A_step = I2 + DT / 6 * (Ks[0] + 2 * Ks[1] + 2 * Ks[2] + Ks[3])
    B_step = DT / 6 * (Kus[0] + 2 * Kus[1] + 2 * Kus[2] + Kus[3])
    return ca.Function(f"{robot.name}_plant_rk4_jacobian", [Q, QD, U, DT, GC], [ca.densify(A_step), ca.densify(B_step)],
                       ["q", "qd", "u", "dt", "gcomp"], ["A", "B"])
