"""Prototype: the RK4 step's Jacobian composed forwards with the stages' block structure (issue 16,
step 1), on the AD-based stages of the previous generated form. Measured at -O3: cobot7 217,102 ->
93,102, panda 236,202 -> 112,674 (the generated form is now the backward accumulation of
``cobot_casadi.symbolic.derivatives.rk4_compose`` on the analytical stages: ~58.7k / ~64.5k).

Each stage's continuous-time Jacobian is [[0, I], [A_q, A_v]] (input block [0; M⁻¹]); the stage
states' Jacobians are carried as their q- and q̇-block rows over the 3n columns (q0, q̇0, u), so a
product with A_i is the q̇-row of the previous stage (free) and A_q X_q + A_v X_v (n x 2n times
2n x 3n) for the other. Run: prints old/new instruction counts and the equality figures.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from cobot_casadi.robot import Robot, load_robot
from cobot_casadi.symbolic.derivatives import build_plant_rk4_jacobian
from cobot_casadi.symbolic.derivatives import forward_dynamics_derivatives_ad as forward_dynamics_and_derivatives
from cobot_casadi.symbolic.dynamics import gravity_vector

RK4_C = (0.5, 0.5, 1.0)
RK4_W = (1.0, 2.0, 2.0, 1.0)


def rk4_compose(n: int, dt, stages) -> tuple[ca.SX, ca.SX]:
    """(A, B) of one RK4 step from the stages' (A_q, A_v, M⁻¹), x = (q, q̇), held u."""
    Z, E = ca.SX(n, n), ca.SX.eye(n)
    Xq1, Xv1 = ca.horzcat(E, Z, Z), ca.horzcat(Z, E, Z)  # stage 1's state is x0: [I 0 | 0], [0 I | 0]
    Xq, Xv = Xq1, Xv1
    sq, sv = None, None
    for i, (Aq, Av, Mi) in enumerate(stages):
        Kq = Xv  # the q-rows of A_i X_i: [0 I] X_i
        Kv = Aq @ Xq + Av @ Xv + ca.horzcat(Z, Z, Mi)
        sq = RK4_W[i] * Kq if sq is None else sq + RK4_W[i] * Kq
        sv = RK4_W[i] * Kv if sv is None else sv + RK4_W[i] * Kv
        if i < 3:
            Xq, Xv = Xq1 + RK4_C[i] * dt * Kq, Xv1 + RK4_C[i] * dt * Kv
    Pq, Pv = Xq1 + dt / 6 * sq, Xv1 + dt / 6 * sv
    return ca.vertcat(Pq[:, : 2 * n], Pv[:, : 2 * n]), ca.vertcat(Pq[:, 2 * n :], Pv[:, 2 * n :])


def build_plant_rk4_jacobian_blocks(robot: Robot) -> ca.Function:
    """``<robot>_plant_rk4_jacobian`` with the block composition (same inputs/outputs)."""
    n = robot.n
    q, qd, u = (ca.SX.sym(s, n) for s in ("q", "qd", "u"))
    gc = ca.SX.sym("gcomp")
    g = gravity_vector(robot, q)
    qdd, dq, dqd, Minv = forward_dynamics_and_derivatives(robot, q, qd, u + gc * g)
    dq = dq + gc * (Minv @ ca.jacobian(g, q))  # the gravity-compensated plant: u_c = u + gcomp g(q)
    stage = ca.Function(f"{robot.name}_plant_rk4_jacobian_stage", [q, qd, u, gc], [qdd, dq, dqd, Minv], {"cse": True})
    dts = ca.SX.sym("dt")
    blocks = [[ca.SX.sym(f"{s}{i}", n, n) for s in ("aq", "av", "mi")] for i in range(4)]
    A, B = rk4_compose(n, dts, blocks)
    compose = ca.Function(f"{robot.name}_plant_rk4_jacobian_compose", [dts] + sum(blocks, []), [A, B], {"cse": True})
    Q, QD, U = (ca.MX.sym(s, n) for s in ("q", "qd", "u"))
    DT, GC = ca.MX.sym("dt"), ca.MX.sym("gcomp")
    xq, xv, args = Q, QD, []
    for i in range(4):
        qdd_i, dq_i, dqd_i, Mi_i = stage(xq, xv, U, GC)
        args += [dq_i, dqd_i, Mi_i]
        if i < 3:
            xq, xv = Q + RK4_C[i] * DT * xv, QD + RK4_C[i] * DT * qdd_i
    A, B = compose(DT, *args)
    return ca.Function(f"{robot.name}_plant_rk4_jacobian", [Q, QD, U, DT, GC], [ca.densify(A), ca.densify(B)],
                       ["q", "qd", "u", "dt", "gcomp"], ["A", "B"])


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


def compare(robot: Robot, new: ca.Function, n_states: int = 10, seed: int = 7) -> dict:
    """Worst relative differences of `new` vs the registered builder and vs central differences of plant_rk4."""
    from cobot_casadi.symbolic.dynamics import build_plant_rk4
    old = build_plant_rk4_jacobian(robot)
    step = build_plant_rk4(robot)
    rng = np.random.default_rng(seed)
    n, worst_old, worst_fd = robot.n, 0.0, 0.0
    for _ in range(n_states):
        q, qd, u = rng.uniform(-1.5, 1.5, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-10, 10, n)
        for dt in (1e-3, 2e-2):
            for gc in (0.0, 1.0):
                An, Bn = (np.array(v) for v in new(q, qd, u, dt, gc))
                Ao, Bo = (np.array(v) for v in old(q, qd, u, dt, gc))
                worst_old = max(worst_old, rel(An, Ao), rel(Bn, Bo))
                x0, h = np.concatenate([q, qd]), 1e-6

                def f(x, v):
                    r = step(x[:n], x[n:], v, dt, gc)
                    return np.concatenate([np.array(r[0]).ravel(), np.array(r[1]).ravel()])
                Afd = np.column_stack([(f(x0 + h * e, u) - f(x0 - h * e, u)) / (2 * h) for e in np.eye(2 * n)])
                Bfd = np.column_stack([(f(x0, u + h * e) - f(x0, u - h * e)) / (2 * h) for e in np.eye(n)])
                worst_fd = max(worst_fd, rel(An, Afd), rel(Bn, Bfd))
    return {"vs_current": worst_old, "vs_central_differences": worst_fd}


if __name__ == "__main__":
    import sys
    from bench.prototypes.measure import count
    for name in sys.argv[1:] or ("cobot7", "panda"):
        robot = load_robot(name)
        print(name, compare(robot, build_plant_rk4_jacobian_blocks(robot)), flush=True)
        print(name, "forward-block instr/call:", count(name, "plant_rk4_jacobian", build_plant_rk4_jacobian_blocks), flush=True)
