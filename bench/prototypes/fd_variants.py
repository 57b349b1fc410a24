"""Prototype: other ways to write the forward dynamics q̈ = M⁻¹(u − C q̇ − g) (eq. 20), measured
against the generated one for panda's missed fd targets (≤ 2,718 instructions against the best
CasADi peer, ≤ 2,428 against Pinocchio's aba).

* ``ldlt``: M = L D Lᵀ with a unit L (no square root; the bias solved with L, then D⁻¹, then Lᵀ)
  instead of the Cholesky factor M = L Lᵀ;
* ``spatial_bias``: the bias C q̇ + g from the spatial-vector recursion of the derivatives
  (``rnea_derivatives.accelerations`` at q̈ = 0) instead of the Euler-form Newton-Euler pass of τ.

``python bench/prototypes/fd_variants.py [ROBOT ...]`` prints instructions per call (callgrind,
gcc -O3, through the bench's harness: ``measure.count``). Measured on this commit:

    robot    as generated    ldlt    spatial_bias
    cobot7          2,140   2,121          2,455
    panda           2,853   2,907          3,272

Neither closes the 135 instructions panda's fd needs.
"""
from __future__ import annotations

import sys

import casadi as ca

from bench.prototypes.measure import count
from cobot_casadi.robot import Robot
from cobot_casadi.symbolic import dynamics as dy
from cobot_casadi.symbolic import rigid_bodies as rb
from cobot_casadi.symbolic import rnea_derivatives as rd
from cobot_casadi.symbolic.kinematics import dense_function


def ldlt_solve(A: ca.SX, b: ca.SX) -> ca.SX:
    """A⁻¹ b for symmetric positive definite A by A = L D Lᵀ (L unit lower triangular)."""
    n = A.size1()
    L = [[None] * n for _ in range(n)]
    E = [[None] * n for _ in range(n)]  # E_ij = L_ij D_j
    inv_d = [None] * n
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d = d - L[j][k] * E[j][k]
        inv_d[j] = 1.0 / d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s = s - L[i][k] * E[j][k]
            E[i][j] = s
            L[i][j] = s * inv_d[j]
    y = [None] * n
    for i in range(n):
        s = b[i]
        for k in range(i):
            s = s - L[i][k] * y[k]
        y[i] = s
    x = [None] * n
    for i in reversed(range(n)):
        s = y[i] * inv_d[i]
        for k in range(i + 1, n):
            s = s - L[k][i] * x[k]
        x[i] = s
    return ca.vertcat(*x)


def _fd(robot: Robot, bias_of, solve) -> ca.Function:
    q, qd, u = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "u"))
    qdd = solve(dy.mass_matrix(robot, q), u - bias_of(robot, q, qd))
    return dense_function(f"{robot.name}_forward_dynamics", {"q": q, "qd": qd, "u": u}, {"qdd": qdd})


def euler_bias(robot: Robot, q, qd):
    return dy.inverse_dynamics(robot, q, qd, ca.SX.zeros(robot.n))


def spatial_bias(robot: Robot, q, qd):
    kin = rb.kinematics(robot, q, qd)
    return rd.accelerations(robot, kin, qd, ca.SX.zeros(robot.n), rd.gravity_root(robot))[2]


def main(names) -> None:
    from cobot_casadi.symbolic.linalg import cholesky_solve
    variants = {"as generated": dy.build_forward_dynamics,
                "ldlt": lambda r: _fd(r, euler_bias, ldlt_solve),
                "spatial_bias": lambda r: _fd(r, spatial_bias, cholesky_solve)}
    print(f"{'robot':8s}" + "".join(f"{k:>16s}" for k in variants))
    for name in names:
        print(f"{name:8s}" + "".join(f"{count(name, 'forward_dynamics', b):>16,d}" for b in variants.values()), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["cobot7", "panda"])
