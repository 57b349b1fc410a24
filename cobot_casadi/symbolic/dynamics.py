"""Symbolic rigid-body dynamics in CasADi SX: M(q) (eq. 21), g(q) (eq. 22), the Christoffel
Coriolis matrix C(q, q̇) (eq. 23) and the inverse dynamics τ = M q̈ + C q̇ + g (eq. 20).

g(q) and C are formed in world axes from the chain of :mod:`cobot_casadi.symbolic.kinematics`, M and τ by
recursions in the DH link frames (no world rotations); the formulations are rearrangements of the
paper's sums chosen for few operations (each docstring says which), and the tests prove them
equal to the literal forms.

>>> from cobot_casadi.robot import load_robot
>>> build_mass_matrix(load_robot("cobot7")).size_out(0)
(7, 7)
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..numeric.rotations import cos_sin_exact
from ..robot import Robot
from .kinematics import (Chain, chain, cos_sin_joint, dense_function, frame_transform, point_jacobian, rot_x,
                         rot_z)
from .linalg import cholesky_solve


@dataclass(frozen=True)
class Links:
    """Per-link world quantities: CoM c_i, rotation R_i, inertia R_i I_Ci R_iᵀ about the CoM."""

    com: tuple
    inertia_world: tuple
    mass: tuple


def _sym3_of(A: ca.SX) -> ca.SX:
    """A's upper triangle mirrored: a symmetric SX matrix with 6 distinct entries."""
    out = ca.SX.zeros(3, 3)
    for r in range(3):
        for c in range(r, 3):
            out[r, c] = A[r, c]
            out[c, r] = A[r, c]
    return out


def _sym3(I: np.ndarray, R: ca.SX) -> ca.SX:
    """R I Rᵀ as an SX matrix, symmetric by construction (upper triangle mirrored)."""
    return _sym3_of(R @ ca.SX(I) @ R.T)


def links(robot: Robot, ch: Chain) -> Links:
    coms, inertias = [], []
    for i, joint in enumerate(robot.joints):
        T = ch.frames[i + 1]
        R, o = T[:3, :3], T[:3, 3]
        coms.append(o + R @ ca.SX(list(joint.com)))
        inertias.append(_sym3(joint.inertia_matrix, R))
    return Links(com=tuple(coms), inertia_world=tuple(inertias), mass=tuple(j.mass for j in robot.joints))


def _skew_outer(v: ca.SX) -> ca.SX:
    """|v|² E − v vᵀ (the point-mass inertia of unit mass at v about the origin)."""
    return ca.dot(v, v) * ca.SX.eye(3) - v @ v.T


Body = tuple  # (m, h, I): mass, first moment m·c and inertia about the frame origin, one frame's axes


def _link_body(joint) -> Body:
    """Link i in DH frame i: (m, m c, I_C + m(|c|²E − c cᵀ)), its inertia moved to the frame origin."""
    c = ca.SX(list(joint.com))
    return (joint.mass, joint.mass * c, ca.SX(joint.inertia_matrix) + joint.mass * _skew_outer(c))


def _move_body(R: ca.SX, p: ca.SX, body: Body) -> Body:
    """A body given in frame B into frame A, with R = R_AB and p = o_B in A: h' = R h + m p and
    I' = R I Rᵀ + m(|p|²E − p pᵀ) + 2(p·Rh)E − (Rh)pᵀ − p(Rh)ᵀ (parallel axes, about o_A)."""
    m, h, I = body
    Rh = R @ h
    E = ca.SX.eye(3)
    I_A = R @ I @ R.T + m * _skew_outer(p) + 2 * ca.dot(p, Rh) * E - Rh @ p.T - p @ Rh.T
    return (m, Rh + m * p, _sym3_of(I_A))


def _axis_frames(robot: Robot, q: ca.SX) -> tuple[list, list]:
    """The axis frames A_k of the joints: A_k turns with link k, its z axis is joint k's axis and
    its origin is on it. Standard DH: A_k = DH frame k-1 · Rz(θ_k) (origin o_(k-1)), and DH frame k
    = A_k · Tz(d_k) Tx(a_k) Rx(α_k), a constant step; modified DH: A_k = DH frame k.

    Returns the links as bodies in their A_k (constants) and, per k < n, the step (R, p) of
    A_(k+1) in A_k: standard R = Rx(α_k) Rz(θ_(k+1)), p = [a_k, 0, d_k]; modified
    R = Rx(α_(k+1)) Rz(θ_(k+1)), p = [a_(k+1), −d_(k+1) sin α_(k+1), d_(k+1) cos α_(k+1)].
    Only the joint angles θ_2..θ_n enter (M does not depend on θ_1)."""
    n, joints = robot.n, robot.joints
    bodies, steps = [], []
    for k, j in enumerate(joints):
        cal, sal = cos_sin_exact(j.alpha)
        body = _link_body(j)
        if robot.dh == "standard":
            body = _move_body(rot_x(cal, sal), ca.SX([j.a, 0.0, j.d]), body)
        bodies.append(body)
        if k + 1 < n:
            nxt = joints[k + 1]
            ct, st = cos_sin_joint(q[k + 1], nxt.offset)
            if robot.dh == "standard":
                steps.append((rot_x(cal, sal) @ rot_z(ct, st), ca.SX([j.a, 0.0, j.d])))
            else:
                cn, sn = cos_sin_exact(nxt.alpha)
                steps.append((rot_x(cn, sn) @ rot_z(ct, st), ca.SX([nxt.a, -sn * nxt.d, cn * nxt.d])))
    return bodies, steps


def mass_matrix(robot: Robot, q: ca.SX) -> ca.SX:
    """M(q) of eq. (21) by the composite-rigid-body recursion in frames fixed to the links.

    Joint k turns about the z axis of its axis frame A_k (see :func:`_axis_frames`). Inward, the
    composite of links k..n is formed in A_k as (mass, first moment, inertia about the origin):
    link k's constant body plus the composite of k+1..n moved by one step (R, p) of eq. (1) with
    the parallel-axis theorem; no world rotation is formed. Its momentum rate at unit q̈_k is the
    force f = z × ĥ_k and the moment n = Î_k z about the axis, so M_kk = Î_k[2, 2], and M_ik
    (i < k) is the z component of that wrench carried down to A_i (f ← R f, n ← R n + p × f per
    step). Each term of eq. (21) is a term of these sums (the tests compare with the literal
    form); the joints' armature (not in the paper) adds to the diagonal.
    """
    n = robot.n
    bodies, steps = _axis_frames(robot, q)
    composite: list = [None] * n  # composite of links k..n in A_k
    composite[n - 1] = bodies[n - 1]
    for k in reversed(range(n - 1)):
        composite[k] = tuple(a + b for a, b in zip(bodies[k], _move_body(*steps[k], composite[k + 1])))
    M = ca.SX.zeros(n, n)
    for k in range(n):
        _, h, I = composite[k]
        f, moment = ca.vertcat(-h[1], h[0], 0.0), I[:, 2]
        M[k, k] = I[2, 2]
        for i in reversed(range(k)):
            R, p = steps[i]
            f = R @ f
            moment = R @ moment + ca.cross(p, f)
            M[i, k] = moment[2]
            M[k, i] = moment[2]
    return _with_armature(robot, M)


def _with_armature(robot: Robot, M: ca.SX) -> ca.SX:
    """M + diag(armature): each rotor spins with its joint at N q̇_i (reflected inertia N² J)."""
    for i, j in enumerate(robot.joints):
        if j.armature != 0.0:
            M[i, i] = M[i, i] + j.armature
    return M


def mass_matrix_literal(robot: Robot, ch: Chain, lk: Links) -> ca.SX:
    """M(q) exactly as printed in eq. (21): Σ J_Tiᵀ m_i J_Ti + J_Riᵀ R_i I_Ci R_iᵀ J_Ri (reference)."""
    M = ca.SX.zeros(robot.n, robot.n)
    for i in range(robot.n):
        JT, JR = point_jacobian(ch, lk.com[i], i + 1)
        M += lk.mass[i] * JT.T @ JT + JR.T @ lk.inertia_world[i] @ JR
    return _with_armature(robot, M)


def gravity_vector(robot: Robot, ch: Chain, lk: Links) -> ca.SX:
    """g(q) of eq. (22), −Σ_i m_i J_Tiᵀ g⁽⁰⁾, regrouped per joint:
    g_j = −z_j · ((ĥ_j − m̂_j p_j) × g⁽⁰⁾) with the subtree mass m̂_j and first moment ĥ_j."""
    g0 = ca.SX(list(robot.gravity))
    n = robot.n
    out = []
    m_hat, h_hat = 0.0, ca.SX.zeros(3, 1)
    for j in reversed(range(n)):
        m_hat += lk.mass[j]
        h_hat = h_hat + lk.mass[j] * lk.com[j]
        out.append(-ca.dot(ch.axes[j], ca.cross(h_hat - m_hat * ch.axis_points[j], g0)))
    return ca.vertcat(*reversed(out))


def _skew(v: ca.SX) -> ca.SX:
    """[v]×, the cross-product matrix."""
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def _blocks(a: ca.SX, b: ca.SX, c: ca.SX, d: ca.SX) -> ca.SX:
    return ca.vertcat(ca.horzcat(a, b), ca.horzcat(c, d))


def _motion_cross(v: ca.SX) -> ca.SX:
    """v× on 6-D motion vectors (angular part first): [[ω×, 0], [v_O×, ω×]]."""
    w, vo = _skew(v[:3]), _skew(v[3:])
    return _blocks(w, ca.SX.zeros(3, 3), vo, w)


def coriolis_matrix(robot: Robot, ch: Chain, lk: Links, qd: ca.SX) -> ca.SX:
    """C(q, q̇) of eq. (23), the Christoffel-symbol matrix, by an O(n²) recursion instead of the
    n³ symbols (Echeandia and Wensing, 2021; the form Pinocchio's computeCoriolisMatrix uses).

    In 6-D world vectors about the world origin (angular part first): joint j's motion vector
    S_j = (z_j, p_j × z_j), link velocities v_k = Σ_(j<=k) S_j q̇_j, Ṡ_j = v_j × S_j, the spatial
    inertia Y_k of link k and B_k = ½ (v_k×* Y_k − Y_k v_k× + (Y_k v_k)×̄*), the 6-D form of
    ½ ([ω]× I − I [ω]× − [I ω]×). The symbols c_ijk are linear in M, so C = Σ_k J_kᵀ (Y_k J̇_k +
    B_k J_k); with the subtree sums Yc_j = Σ_(k>=j) Y_k and Bc_j = Σ_(k>=j) B_k this is
    C_ij = S_iᵀ (Yc_j Ṡ_j + Bc_j S_j) for i <= j and C_ij = (Yc_i S_i)·Ṡ_j + (Bc_iᵀ S_i)·S_j for
    i > j: one or two 6-vector products per entry. The tests compare it with the literal n³
    construction of eq. (23).
    """
    n = robot.n
    S, Sd, velocities, v = [], [], [], ca.SX.zeros(6)
    for j in range(n):
        S.append(ca.vertcat(ch.axes[j], ca.cross(ch.axis_points[j], ch.axes[j])))
        v = v + S[j] * qd[j]
        velocities.append(v)
        Sd.append(_motion_cross(v) @ S[j])
    Yc = Bc = None
    rows_low: list = [None] * n  # (Yc_i S_i, Bc_iᵀ S_i) for the entries below the diagonal
    C = ca.SX.zeros(n, n)
    for k in reversed(range(n)):
        m, c, I = lk.mass[k], lk.com[k], lk.inertia_world[k]
        cx = _skew(c)
        Y = _blocks(I - m * cx @ cx, m * cx, -m * cx, m * ca.SX.eye(3))  # about the world origin
        vk = velocities[k]
        vk_cross = _motion_cross(vk)
        h = Y @ vk  # the link's momentum
        h_bar = _blocks(-_skew(h[:3]), -_skew(h[3:]), -_skew(h[3:]), ca.SX.zeros(3, 3))  # (h ×̄*) w = w ×* h
        B = 0.5 * (-vk_cross.T @ Y - Y @ vk_cross + h_bar)
        Yc = Y if Yc is None else Yc + Y
        Bc = B if Bc is None else Bc + B
        F = Yc @ Sd[k] + Bc @ S[k]
        for i in range(k + 1):
            C[i, k] = ca.dot(S[i], F)
        rows_low[k] = (Yc @ S[k], Bc.T @ S[k])
    for i in range(n):
        a, b = rows_low[i]
        for j in range(i):
            C[i, j] = ca.dot(a, Sd[j]) + ca.dot(b, S[j])
    return C


def coriolis_matrix_literal(M: ca.SX, q: ca.SX, qd: ca.SX) -> ca.SX:
    """C(q, q̇) from the n³ Christoffel symbols c_ijk exactly as in eq. (23) (reference)."""
    n = q.numel()
    dM = [ca.jacobian(M[:, :], q[k]) for k in range(n)]  # dM[k] = ∂M/∂q_k as a column
    dM = [ca.reshape(d, n, n) for d in dM]
    C = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sum(0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * qd[k] for k in range(n))
    return C


def _rz_t(c, s, v):  # Rz(θ)ᵀ v
    return ca.vertcat(c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2])


def _rz(c, s, v):  # Rz(θ) v
    return ca.vertcat(c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def _rx_t(c, s, v):  # Rx(α)ᵀ v
    return ca.vertcat(v[0], c * v[1] + s * v[2], -s * v[1] + c * v[2])


def _rx(c, s, v):  # Rx(α) v
    return ca.vertcat(v[0], c * v[1] - s * v[2], s * v[1] + c * v[2])


def inverse_dynamics(robot: Robot, q: ca.SX, qd: ca.SX, qdd: ca.SX) -> ca.SX:
    """τ = M(q) q̈ + C(q, q̇) q̇ + g(q) (eq. 20), by recursive Newton-Euler in the DH link frames.

    Each link's inertia, CoM and joint-to-joint vector are constants in its own frame, and each
    frame change is one rotation by θ_i and the constant Rx(α_i) (a signed permutation at right
    angles), so the recursion needs no world rotations (standard DH: Siciliano et al., eqs.
    7.107-7.114; modified DH: Craig, eqs. 6.45-6.53). Gravity enters as the base accelerating at
    −g⁽⁰⁾ (rotated into DH frame 0). Outward: ω_i, ω̇_i and the acceleration of the origin o_i;
    inward: the force and moment link i needs, whose component along its joint axis is τ_i.
    A joint's armature adds armature_i q̈_i to τ_i (the rotor's own inertia torque).
    """
    n = robot.n
    R_base = np.array(ca.evalf(frame_transform(robot.base)[:3, :3]))
    a = ca.SX(list(-(R_base.T @ np.array(robot.gravity))))  # acceleration of o_0 in frame 0
    w, dw, Z = ca.SX.zeros(3), ca.SX.zeros(3), ca.SX([0.0, 0.0, 1.0])
    per_link = []
    for i, j in enumerate(robot.joints):
        ct, st = cos_sin_joint(q[i], j.offset)
        cal, sal = cos_sin_exact(j.alpha)
        c, I = ca.SX(list(j.com)), ca.SX(j.inertia_matrix)
        if robot.dh == "standard":  # R^{i-1}_i = Rz(θ) Rx(α); joint axis z_{i-1}

            def to_i(v, ct=ct, st=st, cal=cal, sal=sal):
                return _rx_t(cal, sal, _rz_t(ct, st, v))

            dw = to_i(dw + Z * qdd[i] + ca.cross(w, Z) * qd[i])
            w = to_i(w + Z * qd[i])
            r = ca.SX([j.a, j.d * sal, j.d * cal])  # o_{i-1} -> o_i in frame i
            a = to_i(a) + ca.cross(dw, r) + ca.cross(w, ca.cross(w, r))
            axis = ca.SX([0.0, sal, cal])  # z_{i-1} in frame i
        else:  # R^{i-1}_i = Rx(α) Rz(θ); joint axis z_i

            def to_i(v, ct=ct, st=st, cal=cal, sal=sal):
                return _rz_t(ct, st, _rx_t(cal, sal, v))

            r = ca.SX([j.a, -sal * j.d, cal * j.d])  # origin of frame i in frame i-1
            a = to_i(ca.cross(dw, r) + ca.cross(w, ca.cross(w, r)) + a)
            wi = to_i(w)
            w = wi + Z * qd[i]
            dw = to_i(dw) + ca.cross(wi, Z) * qd[i] + Z * qdd[i]
            axis = Z
        a_c = a + ca.cross(dw, c) + ca.cross(w, ca.cross(w, c))
        per_link.append({"rot": (ct, st, cal, sal), "r": r, "c": c, "axis": axis, "F": j.mass * a_c,
                         "N": I @ dw + ca.cross(w, I @ w)})
    tau = [None] * n
    f_next = mu_next = None
    for i in reversed(range(n)):
        lk = per_link[i]
        f = lk["F"]
        if robot.dh == "standard":  # moments about o_{i-1}
            fr = mr = None
            if f_next is not None:
                ct, st, cal, sal = per_link[i + 1]["rot"]
                fr, mr = _rz(ct, st, _rx(cal, sal, f_next)), _rz(ct, st, _rx(cal, sal, mu_next))
                f = f + fr
            mu = -ca.cross(f, lk["r"] + lk["c"]) + lk["N"]
            if fr is not None:
                mu = mu + mr + ca.cross(fr, lk["c"])
        else:  # moments about o_i
            mu = lk["N"] + ca.cross(lk["c"], lk["F"])
            if f_next is not None:
                ct, st, cal, sal = per_link[i + 1]["rot"]
                fr, mr = _rx(cal, sal, _rz(ct, st, f_next)), _rx(cal, sal, _rz(ct, st, mu_next))
                f = f + fr
                mu = mu + mr + ca.cross(per_link[i + 1]["r"], fr)
        tau[i] = ca.dot(mu, lk["axis"])
        if robot.joints[i].armature != 0.0:
            tau[i] = tau[i] + robot.joints[i].armature * qdd[i]
        f_next, mu_next = f, mu
    return ca.vertcat(*tau)


def build_mass_matrix(robot: Robot) -> ca.Function:
    """``<robot>_mass``: q -> M (n x n), the joint-space mass matrix of eq. (21)."""
    q = ca.SX.sym("q", robot.n)
    return dense_function(f"{robot.name}_mass", {"q": q}, {"M": mass_matrix(robot, q)})


def build_gravity(robot: Robot) -> ca.Function:
    """``<robot>_gravity``: q -> g (n), the generalised gravity force of eq. (22)."""
    q = ca.SX.sym("q", robot.n)
    ch = chain(robot, q)
    return dense_function(f"{robot.name}_gravity", {"q": q}, {"g": gravity_vector(robot, ch, links(robot, ch))})


def build_coriolis(robot: Robot) -> ca.Function:
    """``<robot>_coriolis``: q, qd -> C (n x n), the Christoffel Coriolis matrix of eq. (23)."""
    q, qd = ca.SX.sym("q", robot.n), ca.SX.sym("qd", robot.n)
    ch = chain(robot, q)
    return dense_function(f"{robot.name}_coriolis", {"q": q, "qd": qd}, {"C": coriolis_matrix(robot, ch, links(robot, ch), qd)})


def build_inverse_dynamics(robot: Robot) -> ca.Function:
    """``<robot>_inverse_dynamics``: q, qd, qdd -> tau (n) = M q̈ + C q̇ + g (eq. 20)."""
    q, qd, qdd = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "qdd"))
    tau = inverse_dynamics(robot, q, qd, qdd)
    return dense_function(f"{robot.name}_inverse_dynamics", {"q": q, "qd": qd, "qdd": qdd}, {"tau": tau})


def build_christoffel_literal(robot: Robot) -> ca.Function:
    """``<robot>_coriolis_literal``: C from n³ Christoffel symbols of the literal eq. (21) M (reference, not generated)."""
    q, qd = ca.SX.sym("q", robot.n), ca.SX.sym("qd", robot.n)
    ch = chain(robot, q)
    M = mass_matrix_literal(robot, ch, links(robot, ch))
    return dense_function(f"{robot.name}_coriolis_literal", {"q": q, "qd": qd}, {"C": coriolis_matrix_literal(M, q, qd)})


def potential_energy(robot: Robot, lk: Links) -> ca.SX:
    """V(q) = −Σ m_i g⁽⁰⁾ · c_i, whose gradient is g(q) of eq. (22)."""
    g0 = ca.SX(list(robot.gravity))
    return -sum(m * ca.dot(g0, c) for m, c in zip(lk.mass, lk.com))


def build_energy(robot: Robot) -> ca.Function:
    """``<robot>_energy``: q, qd -> kinetic ½ q̇ᵀ M q̇ and potential −Σ m_i g⁽⁰⁾·c_i (J)."""
    q, qd = ca.SX.sym("q", robot.n), ca.SX.sym("qd", robot.n)
    ch = chain(robot, q)
    lk = links(robot, ch)
    kinetic = 0.5 * ca.dot(qd, mass_matrix(robot, q) @ qd)
    return dense_function(f"{robot.name}_energy", {"q": q, "qd": qd}, {"kinetic": kinetic, "potential": potential_energy(robot, lk)})


def build_forward_dynamics(robot: Robot) -> ca.Function:
    """``<robot>_forward_dynamics``: q, qd, u -> qdd = M⁻¹(u − C q̇ − g) (eq. 20 solved for q̈).

    C q̇ + g is one Newton-Euler pass with q̈ = 0; M (eq. 21) is factored by an unrolled
    Cholesky and the system solved by substitution, never with an explicit inverse.
    """
    q, qd, u = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "u"))
    bias = inverse_dynamics(robot, q, qd, ca.SX.zeros(robot.n))
    qdd = cholesky_solve(mass_matrix(robot, q), u - bias)
    return dense_function(f"{robot.name}_forward_dynamics", {"q": q, "qd": qd, "u": u}, {"qdd": qdd})


def build_computed_torque(robot: Robot) -> ca.Function:
    """``<robot>_computed_torque``: q, qd, q_d, qd_d, qdd_d, Kp, Kd -> u, the control law of eq. (25).

    u = M(q) y + C(q, q̇) q̇ + g(q) with y = q̈_d + K_d (q̇_d − q̇) + K_p (q_d − q) (K_p, K_d
    diagonal, given as n-vectors, 1/s² and 1/s). Computed as one Newton-Euler pass τ(q, q̇, y),
    which equals M y + C q̇ + g exactly (the tests compare with the literal form).
    """
    q, qd, q_d, qd_d, qdd_d, Kp, Kd = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "q_d", "qd_d", "qdd_d", "Kp", "Kd"))
    y = qdd_d + Kd * (qd_d - qd) + Kp * (q_d - q)
    u = inverse_dynamics(robot, q, qd, y)
    inputs = {"q": q, "qd": qd, "q_d": q_d, "qd_d": qd_d, "qdd_d": qdd_d, "Kp": Kp, "Kd": Kd}
    return dense_function(f"{robot.name}_computed_torque", inputs, {"u": u})


def build_plant_rk4(robot: Robot) -> ca.Function:
    """``<robot>_plant_rk4``: q, qd, u, dt, gcomp -> q_next, qd_next: one classical RK4 step of
    the plant q̈ = M⁻¹(u − C q̇ − g) (eq. 20), torque u held over the step (zero-order hold,
    as a digital controller applies it). gcomp = 1 adds g(q) at every stage, i.e. an ideal
    gravity compensation inside the plant (used to check energy conservation); 0 for a real plant.
    """
    q, qd, u = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "u"))
    dt, gcomp = ca.SX.sym("dt"), ca.SX.sym("gcomp")
    fd = build_forward_dynamics(robot)
    grav = build_gravity(robot)

    def f(x_q, x_qd):
        return x_qd, fd(x_q, x_qd, u + gcomp * grav(x_q))

    k1q, k1v = f(q, qd)
    k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
    k3q, k3v = f(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
    k4q, k4v = f(q + dt * k3q, qd + dt * k3v)
    q_next = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
    qd_next = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    inputs = {"q": q, "qd": qd, "u": u, "dt": dt, "gcomp": gcomp}
    return dense_function(f"{robot.name}_plant_rk4", inputs, {"q_next": q_next, "qd_next": qd_next})
