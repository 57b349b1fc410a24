"""Symbolic rigid-body dynamics in CasADi SX: M(q) (eq. 21), g(q) (eq. 22), the Christoffel
Coriolis matrix C(q, q̇) (eq. 23) and the inverse dynamics τ = M q̈ + C q̇ + g (eq. 20), for any
serial chain of revolute, continuous and prismatic joints (:attr:`Robot.bodies`).

M, g, C and τ are formed by recursions in the joint-aligned link frames (no world rotations); the
formulations are rearrangements of the paper's sums chosen for few operations (each docstring says
which), and the tests prove them equal to the literal forms in world axes (``*_literal``, built from
the chain of :mod:`cobot_casadi.symbolic.kinematics`; :func:`coriolis_matrix_world` for C) and to
Pinocchio.

>>> from cobot_casadi.robot import load_robot
>>> build_mass_matrix(load_robot("cobot7")).size_out(0)
(7, 7)
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..robot import Robot
from ..spatial.products import matmul
from .kinematics import Chain, chain, constant, dense_function, joint_motion, point_jacobian
from .base_parameters import regrouped
from .linalg import cholesky_solve, symmetric_from_upper
from .rigid_bodies import (UPPER as _UPPER, Z3, S_dot, composite_inertias, dot6, joint_steps, kinematics,
                           mass_matrix_from_composites, regrouped_inertias, with_armature, zero3)



@dataclass(frozen=True)
class Links:
    """Per-link world quantities: CoM c_i, inertia R_i I_Ci R_iᵀ about the CoM, mass."""

    com: tuple
    inertia_world: tuple
    mass: tuple


def links(robot: Robot, ch: Chain) -> Links:
    coms, inertias = [], []
    for body, T in zip(robot.bodies, ch.bodies):
        R, o = T[:3, :3], T[:3, 3]
        coms.append(o + R @ constant(body.com))
        inertias.append(symmetric_from_upper(R @ constant(body.inertia) @ R.T))
    return Links(com=tuple(coms), inertia_world=tuple(inertias), mass=tuple(b.mass for b in robot.bodies))


def world_gravity(robot: Robot) -> np.ndarray:
    """g⁽⁰⁾ in world axes: the file's gravity (root link frame) rotated by the base."""
    return matmul(robot.base.matrix[:3, :3], robot.gravity)


# ---- scalar building blocks: 3-vectors as lists of SX scalars and floats, exact zeros skipped ----
# The recursions below are written entry by entry so that the constants of a link (its placement,
# mass, CoM, inertia) fold into floats at build time and a product with an exact zero, or a sum
# that cancels exactly (the parallel-axis terms), never reaches the expression graph.


def _is_zero(x) -> bool:
    if isinstance(x, ca.SX):
        return x.is_zero()
    return x == 0


def _add(a, b):
    if _is_zero(a):
        return b
    return a if _is_zero(b) else a + b


def _sub(a, b):
    if _is_zero(b):
        return a
    return -b if _is_zero(a) else a - b


def _mul(a, b):
    if _is_zero(a) or _is_zero(b):
        return 0.0
    if not isinstance(a, ca.SX) and a == 1.0:
        return b
    if not isinstance(a, ca.SX) and a == -1.0:
        return -b
    return a * b


def _lin(coefs, vals):
    """Σ coef_j val_j with float coefficients (±1 without a product, a −1 as a subtraction)."""
    out = 0.0
    for a, v in zip(coefs, vals):
        if a == 0.0 or _is_zero(v):
            continue
        out = _sub(out, v) if a == -1.0 else _add(out, _mul(a, v))
    return out


def _matvec(A: np.ndarray, v: list) -> list:
    """A v for a float matrix A (a signed permutation, as a DH table's or URDF's right angles, is free)."""
    return [_lin(A[r], v) for r in range(3)]


def _rz(cs, v: list) -> list:
    """Rz(q) v with cs = (cos q, sin q); None (a prismatic joint) leaves v as it is."""
    if cs is None:
        return v
    c, s = cs
    return [_sub(_mul(c, v[0]), _mul(s, v[1])), _add(_mul(s, v[0]), _mul(c, v[1])), v[2]]


def _rz_t(cs, v: list) -> list:
    """Rz(q)ᵀ v."""
    if cs is None:
        return v
    c, s = cs
    return [_add(_mul(c, v[0]), _mul(s, v[1])), _sub(_mul(c, v[1]), _mul(s, v[0])), v[2]]


def _cross(a: list, b: list) -> list:
    return [_sub(_mul(a[1], b[2]), _mul(a[2], b[1])), _sub(_mul(a[2], b[0]), _mul(a[0], b[2])),
            _sub(_mul(a[0], b[1]), _mul(a[1], b[0]))]


def _step_of(body, qi):
    """A joint step as (R0, p, cs): B in its parent is R0 Rz(q) about p (revolute, cs = (cos q, sin q))
    or R0 about p0 + q R0 e_z (prismatic, cs = None); R0 a float matrix, p a list."""
    R0, p0 = np.asarray(body.R, dtype=float), np.asarray(body.p, dtype=float)
    if body.prismatic:
        return R0, [_add(float(p0[r]), _mul(float(R0[r, 2]), qi)) for r in range(3)], None
    return R0, [float(x) for x in p0], (ca.cos(qi), ca.sin(qi))


def mass_matrix(robot: Robot, q: ca.SX) -> ca.SX:
    """M(q) of eq. (21) by the composite-rigid-body recursion in frames fixed to the links.

    Joint k turns about (slides along) the z axis of its body frame B_k (:attr:`Robot.bodies`).
    Inward, the composite of links k..n is formed in B_k as a rigid-body inertia (mass, first
    moment, inertia about the origin; :func:`~cobot_casadi.symbolic.rigid_bodies.composite_inertias`):
    link k's constant parameters (regrouped, :func:`~cobot_casadi.symbolic.base_parameters.regrouped`:
    the same M) plus the composite of k+1..n moved by one joint step, R0 Rz(q) about p
    (:class:`~cobot_casadi.symbolic.kinematics.Step`), with the parallel-axis theorem
    (:func:`~cobot_casadi.symbolic.rigid_bodies.move_inertia`); no world rotation is formed.
    Rz(q) I Rz(q)ᵀ takes 8 products from sin²q, sin q cos q and cos 2q
    (:func:`~cobot_casadi.symbolic.rigid_bodies.rz_congruence`), the constant R0 is a signed
    permutation for right angles, and the link constants fold into numbers. The composite's momentum
    rate at unit q̈_k is the wrench Ic_k S_k: the force z × ĥ and the moment Î z about the origin
    for a revolute joint, m̂ z and ĥ × z for a prismatic one; M_kk is its component along the axis,
    and M_ik (i < k) the axis component of that wrench carried down to B_i (f ← R f, n ← R n + p × f
    per step; :func:`~cobot_casadi.symbolic.rigid_bodies.mass_matrix_from_composites`). Each term of
    eq. (21) is a term of these sums (the tests compare with the literal form and with Pinocchio);
    the joints' armature (not in the paper) adds to the diagonal.
    """
    steps = joint_steps(robot, q)
    return mass_matrix_from_composites(robot, steps, composite_inertias(regrouped_inertias(robot), steps))


def mass_matrix_literal(robot: Robot, ch: Chain, lk: Links) -> ca.SX:
    """M(q) exactly as printed in eq. (21): Σ J_Tiᵀ m_i J_Ti + J_Riᵀ R_i I_Ci R_iᵀ J_Ri (reference)."""
    M = ca.SX.zeros(robot.n, robot.n)
    for i in range(robot.n):
        JT, JR = point_jacobian(ch, lk.com[i], i + 1)
        M += lk.mass[i] * JT.T @ JT + JR.T @ lk.inertia_world[i] @ JR
    return with_armature(robot, M)


def gravity_vector(robot: Robot, q: ca.SX) -> ca.SX:
    """g(q) of eq. (22), −Σ_i m_i J_Tiᵀ g⁽⁰⁾, regrouped per joint in its own body frame B_j: with
    the subtree's mass m̂_j and first moment ĥ_j about the origin o_j (both in B_j) and gravity γ_j
    in B_j, g_j = −e_z · (ĥ_j × γ_j) for a revolute joint (the weight's moment about its axis) and
    g_j = −m̂_j e_z · γ_j for a prismatic one. Outward γ_j = R_jᵀ γ_(j−1) (γ_0 the file's gravity,
    root link frame); inward ĥ_j = m_j c_j + m̂_(j+1) p_(j+1) + R_(j+1) ĥ_(j+1) (one joint step each,
    :class:`~cobot_casadi.symbolic.kinematics.Step`). No world rotation is formed, and a joint whose
    turning cannot change the potential (the first, when gravity is along its axis) gets no sin/cos.
    """
    steps = [joint_motion(b, q[i]) for i, b in enumerate(robot.bodies)]
    gamma, gammas = constant(robot.gravity), []
    for st in steps:
        gamma = st.rot_t(gamma)
        gammas.append(gamma)
    out: list = [None] * robot.n
    m_hat, h_hat = 0.0, None
    for j in reversed(range(robot.n)):
        body = robot.bodies[j]
        h = body.mass * constant(body.com)
        if h_hat is not None:  # the subtree j+1..n, moved into B_j by joint j+1's step
            st = steps[j + 1]
            h = h + m_hat * st.p + st.rot(h_hat)
        m_hat, h_hat = m_hat + body.mass, h
        g = gammas[j]
        out[j] = -m_hat * g[2] if body.prismatic else -(h[0] * g[1] - h[1] * g[0])
    return ca.vertcat(*out)


def gravity_vector_literal(robot: Robot, ch: Chain, lk: Links) -> ca.SX:
    """g(q) exactly as printed in eq. (22): −Σ_i J_Tiᵀ m_i g⁽⁰⁾, world frame (reference)."""
    g0 = ca.SX(list(world_gravity(robot)))
    g = ca.SX.zeros(robot.n)
    for i in range(robot.n):
        JT, _ = point_jacobian(ch, lk.com[i], i + 1)
        g -= lk.mass[i] * JT.T @ g0
    return g


def _skew(v: ca.SX) -> ca.SX:
    """[v]×, the cross-product matrix."""
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0))


def _blocks(a: ca.SX, b: ca.SX, c: ca.SX, d: ca.SX) -> ca.SX:
    return ca.vertcat(ca.horzcat(a, b), ca.horzcat(c, d))


def _motion_cross(v: ca.SX) -> ca.SX:
    """v× on 6-D motion vectors (angular part first): [[ω×, 0], [v_O×, ω×]]."""
    w, vo = _skew(v[:3]), _skew(v[3:])
    return _blocks(w, ca.SX.zeros(3, 3), vo, w)


def coriolis_matrix_world(robot: Robot, ch: Chain, lk: Links, qd: ca.SX) -> ca.SX:
    """C(q, q̇) of eq. (23), the Christoffel-symbol matrix, by an O(n²) recursion in world axes (the
    reference :func:`coriolis_matrix` is proved equal to; not generated) instead of the n³ symbols (Echeandia and Wensing, 2021; the form Pinocchio's computeCoriolisMatrix uses).

    In 6-D world vectors about the world origin (angular part first): joint j's motion vector
    S_j = (z_j, p_j × z_j) (revolute) or (0, z_j) (prismatic), link velocities v_k = Σ_(j<=k) S_j q̇_j,
    Ṡ_j = v_j × S_j, the spatial inertia Y_k of link k and B_k = ½ (v_k×* Y_k − Y_k v_k× + (Y_k v_k)×̄*),
    the 6-D form of ½ ([ω]× I − I [ω]× − [I ω]×). The symbols c_ijk are linear in M, so
    C = Σ_k J_kᵀ (Y_k J̇_k + B_k J_k); with the subtree sums Yc_j = Σ_(k>=j) Y_k and Bc_j = Σ_(k>=j) B_k
    this is C_ij = S_iᵀ (Yc_j Ṡ_j + Bc_j S_j) for i <= j and C_ij = (Yc_i S_i)·Ṡ_j + (Bc_iᵀ S_i)·S_j
    for i > j: one or two 6-vector products per entry. The tests compare it with the literal n³
    construction of eq. (23).
    """
    n = robot.n
    S, Sd, velocities, v = [], [], [], ca.SX.zeros(6)
    for j in range(n):
        z = ch.axes[j]
        S.append(ca.vertcat(ca.SX.zeros(3), z) if ch.prismatic[j] else ca.vertcat(z, ca.cross(ch.axis_points[j], z)))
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


# ---- the Coriolis recursion's (C, eq. 23) matrix-form blocks ----

def coriolis_matrix(robot: Robot, q: ca.SX, qd: ca.SX) -> ca.SX:
    """C(q, q̇) of eq. (23), the Christoffel-symbol matrix, by an O(n²) recursion in the joint-aligned
    link frames B_k (no world rotation; the same sums as :func:`coriolis_matrix_world`).

    6-D vectors in B_k about its origin, angular part first; a motion (ω, v), a force (n, f). Joint k's
    motion is S_k = (z, 0) (revolute) or (0, z) (prismatic), z = e_z; the link velocity v_k =
    X v_(k−1) + S_k q̇_k (ω ← Rᵀω, v ← Rᵀ(v + ω × p) per joint step), Ṡ_k = v_k × S_k =
    ((ω_y, −ω_x, 0), (v_y, −v_x, 0)) for a revolute joint, (0, (ω_y, −ω_x, 0)) for a prismatic one.
    With the spatial inertia Y_k (constant in B_k) and B_k = ½ (v×* Y − Y v× + (Y v)×̄*) of the world
    form, B_k S = ½ (Ẏ_k S + S ×* h_k), since v×* Y − Y v× = Ẏ_k (the inertia's rate; mass rate 0,
    first-moment rate the link's linear momentum m v + ω × m c, inertia rate [ω]I − I[ω] + 2(v·mc)E −
    mc vᵀ − v mcᵀ about the origin) and h_k = Y_k v_k (its momentum). So with the subtree sums (inward,
    each moved by one joint step) Yc_k, Ẏc_k and hc_k, and in B_k the forces P_k = Yc_k S_k (M's
    column), U_k = Yc_k Ṡ_k + ½ Ẏc_k S_k + ½ S_k ×* hc_k and W_k = ½ Ẏc_k S_k − ½ S_k ×* hc_k:
    C_ik = S_i · U_k (i <= k) and C_ki = Ṡ_i · P_k + S_i · W_k (i < k), the forces carried down to
    B_i (:meth:`~cobot_casadi.symbolic.kinematics.Step.force_to_parent` per step) and the dot
    products taken there (S_i · F is n_z or f_z).
    W_k is a couple (Ẏc S and S ×* hc have the same force part, z × ḣ, for a revolute joint, and
    none for a prismatic one), carried down by the rotations alone.
    These are the entries C_ij = S_iᵀ(Yc_j Ṡ_j + Bc_j S_j) and (Yc_i S_i)·Ṡ_j + (Bc_iᵀ S_i)·S_j of
    the world form (dot products of a motion and a force do not depend on the frame); the tests
    compare it with that form, with the literal n³ construction of eq. (23) and with Pinocchio.
    """
    n = robot.n
    kin = kinematics(robot, q, qd)  # v_k, Ṡ_k (= ν_k), Yc_k, hc_k, Ẏc_k, all in B_k
    prismatic = kin.prismatic
    zero = zero3()
    C = ca.SX.zeros(n, n)
    for k in range(n):
        n_h, f_h = kin.Hc[k]  # f_h: the first-moment rate of Ẏc_k
        P = kin.r[k]  # Yc_k S_k
        G = kin.Ic[k].times(kin.nu[k])  # Yc_k Ṡ_k
        # Ẏc S = (İ a + ḣ × b, −ḣ × a) and S ×* hc = (a × n + b × f, a × f) for S = (a, b), ḣ = f_h
        if prismatic[k]:  # Ẏc S = (ḣ × z, 0) = −S ×* hc
            U, W = G, (ca.cross(f_h, Z3), zero)
        else:  # Ẏc S = (İ z, z × ḣ), S ×* hc = (z × n, z × ḣ)
            Iz, z_n = kin.Dc[k].I[:, 2], ca.cross(Z3, n_h)
            U = (G[0] + 0.5 * (Iz + z_n), G[1] + ca.cross(Z3, f_h))
            W = (0.5 * (Iz - z_n), zero)
        C[k, k] = S_dot(U, prismatic[k])
        for i in reversed(range(k)):
            st = kin.steps[i + 1]
            U, P = st.force_to_parent(U), st.force_to_parent(P)
            W = (st.rot(W[0]), zero)  # a couple: no moment arm
            C[i, k] = S_dot(U, prismatic[i])
            C[k, i] = dot6(kin.nu[i], P) + S_dot(W, prismatic[i])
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


def _monomials(w: list) -> dict:
    """{(i, j): ω_i ω_j} for i <= j: the six products every velocity term below is a sum of."""
    return {(i, j): _mul(w[i], w[j]) for i, j in _UPPER}


def _k_matrix(w: list, dw: list, mono: dict) -> list:
    """K = [ω̇]× + ω ωᵀ − |ω|² E as rows, so that K x = ω̇ × x + ω × (ω × x) for any x: the
    acceleration of the point x of a body turning at ω, ω̇ (relative to its origin's)."""
    K = [[0.0] * 3 for _ in range(3)]
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        K[i][i] = _mul(-1.0, _add(mono[(j, j)], mono[(k, k)]))
        # [ω̇]× has +ω̇_i at (k, j) and −ω̇_i at (j, k)
        a, b = min(j, k), max(j, k)
        K[k][j] = _add(mono[(a, b)], dw[i])
        K[j][k] = _sub(mono[(a, b)], dw[i])
    return K


def _k_times(K: list, x) -> list:
    """K x for a float vector x."""
    return [_lin([float(v) for v in x], K[r]) for r in range(3)]


def _euler_coefficients(I: np.ndarray) -> list:
    """ω × (I ω) of a symmetric I in Euler's form, row r (j, k the next two axes cyclically):
    (I_kk − I_jj) ω_j ω_k + I_jk (ω_j² − ω_k²) + I_rk ω_r ω_j − I_rj ω_r ω_k, as
    [[(coefficient, term)]] with term a monomial key (a, b) or ("d", j, k) for ω_j² − ω_k²."""
    out = []
    for r in range(3):
        j, k = (r + 1) % 3, (r + 2) % 3
        terms = [(float(I[k, k] - I[j, j]), (min(j, k), max(j, k))), (float(I[j, k]), ("d", j, k)),
                 (float(I[r, k]), (min(r, j), max(r, j))), (-float(I[r, j]), (min(r, k), max(r, k)))]
        out.append([(c, t) for c, t in terms if c != 0.0])
    return out


def _gyro(I: np.ndarray, mono: dict) -> list:
    """ω × (I ω) in Euler's form from the monomials ω_i ω_j (shared with :func:`_k_matrix`): at most
    4 products a row (12 for a full tensor, 3 for a diagonal one) instead of the 15 of ω × (I ω)."""
    out = []
    for terms in _euler_coefficients(I):
        vals = [_sub(mono[(key[1], key[1])], mono[(key[2], key[2])]) if key[0] == "d" else mono[key] for _, key in terms]
        out.append(_lin([c for c, _ in terms], vals))
    return out


def _symmetric_about_axis(b) -> bool:
    """The parameters (m, h, I_O) are unchanged by turning the link about its joint axis (z):
    first moment on the axis, I_O = diag(a, a, b). Then its Newton-Euler wrench, formed in the joint
    frame before the turn Rz(q) with the same constants, is the wrench of the turned frame expressed there."""
    h, I = np.asarray(b.first_moment, dtype=float), np.asarray(b.inertia, dtype=float)
    return bool(h[0] == 0.0 and h[1] == 0.0 and I[0, 0] == I[1, 1] and I[0, 1] == 0.0 and I[0, 2] == 0.0
                and I[1, 2] == 0.0)


def inverse_dynamics(robot: Robot, q: ca.SX, qd: ca.SX, qdd: ca.SX) -> ca.SX:
    """τ = M(q) q̈ + C(q, q̇) q̇ + g(q) (eq. 20), by recursive Newton-Euler in the body frames.

    Each link's inertia and CoM are constants in its own (joint-aligned) frame and each frame change
    is one joint step, R0 Rz(q) about p (:func:`~cobot_casadi.symbolic.kinematics.joint_step`; R0 a
    constant, a signed permutation at right angles), so the recursion needs no world rotations
    (Craig, eqs. 6.45-6.53, with prismatic joints). Gravity enters as the root link accelerating at
    −g (the file's gravity is in the root link's frame). Outward: ω_i, ω̇_i and the acceleration a_i
    of the origin o_i; the acceleration of any point x of link i is a_i + K_i x with
    K_i = [ω̇_i]× + ω_i ω_iᵀ − |ω_i|² E (:func:`_k_matrix`, shared by the CoM and the next origin).
    Link i needs the force F = m a_i + K_i h and, about o_i, the moment
    N = I_O ω̇ + ω × I_O ω + h × a_i, with its regrouped parameters (m, h, I_O) about the origin
    (:func:`~cobot_casadi.symbolic.base_parameters.regrouped`: the same τ, and for every link after
    the first m = 0, h_z = 0, I_xx = 0); ω × I ω is a linear form in the six products ω_i ω_j
    (Euler's, :func:`_euler_coefficients`). Inward: the force and moment
    (about o_i) links i..n need, whose axis component is τ_i (the moment for a revolute joint, the
    force for a prismatic one). A joint's armature adds armature_i q̈_i to τ_i (the rotor's torque).
    A last link symmetric about its axis (:func:`_symmetric_about_axis`) is treated in its joint frame
    before the turn, so τ needs no sin/cos of q_n there (the turn changes none of its constants).
    """
    n = robot.n
    w, dw, K = [0.0] * 3, [0.0] * 3, None
    a = [float(x) for x in -np.asarray(robot.gravity, dtype=float)]  # acceleration of the root origin
    per_link = []
    params = regrouped(robot)
    for i, body in enumerate(robot.bodies):
        R0, p, cs = _step_of(body, q[i])  # body i in its parent
        if i == n - 1 and cs is not None and _symmetric_about_axis(params[i]):
            cs = None  # the last link turning about its own symmetry axis: its frame before the turn will do
        origin = a if K is None else [_add(x, y) for x, y in zip(a, _k_times(K, p) if cs is not None
                                                                   else _k_symbolic(K, p))]
        w_in, dw_in = _rz_t(cs, _matvec(R0.T, w)), _rz_t(cs, _matvec(R0.T, dw))
        a = _rz_t(cs, _matvec(R0.T, origin))
        if body.prismatic:
            w, dw = w_in, dw_in
            a = [_add(a[0], _mul(2.0, _mul(w_in[1], qd[i]))), _sub(a[1], _mul(2.0, _mul(w_in[0], qd[i]))),
                 _add(a[2], qdd[i])]
        else:
            w = [w_in[0], w_in[1], _add(w_in[2], qd[i])]
            dw = [_add(dw_in[0], _mul(w_in[1], qd[i])), _sub(dw_in[1], _mul(w_in[0], qd[i])), _add(dw_in[2], qdd[i])]
        mono = _monomials(w)
        K = _k_matrix(w, dw, mono)
        m, h, I = params[i]
        F = [_add(_mul(m, a[r]), x) for r, x in enumerate(_k_times(K, h))]
        N = [_add(_add(_lin([float(v) for v in I[r]], dw), g), e) for r, (g, e) in
             enumerate(zip(_gyro(I, mono), _cross([float(x) for x in h], a)))]
        per_link.append((R0, p, cs, F, N))
    tau = [None] * n
    f_next = mu_next = None
    for i in reversed(range(n)):
        _, _, _, f, mu = per_link[i]
        if f_next is not None:
            R0, p, cs = per_link[i + 1][:3]
            fr, mr = _matvec(R0, _rz(cs, f_next)), _matvec(R0, _rz(cs, mu_next))
            f = [_add(x, y) for x, y in zip(f, fr)]
            mu = [_add(_add(x, y), z) for x, y, z in zip(mu, mr, _cross(p, fr))]
        tau[i] = f[2] if robot.bodies[i].prismatic else mu[2]
        if robot.joints[i].armature != 0.0:
            tau[i] = _add(tau[i], _mul(robot.joints[i].armature, qdd[i]))
        f_next, mu_next = f, mu
    return ca.vertcat(*[ca.SX(t) for t in tau])


def _k_symbolic(K: list, x: list) -> list:
    """K x for a vector x with symbolic entries (a prismatic joint's origin)."""
    return [_add(_add(_mul(K[r][0], x[0]), _mul(K[r][1], x[1])), _mul(K[r][2], x[2])) for r in range(3)]


def build_mass_matrix(robot: Robot) -> ca.Function:
    """``<robot>_mass``: q -> M (n x n), the joint-space mass matrix of eq. (21)."""
    q = ca.SX.sym("q", robot.n)
    return dense_function(f"{robot.name}_mass", {"q": q}, {"M": mass_matrix(robot, q)})


def build_gravity(robot: Robot) -> ca.Function:
    """``<robot>_gravity``: q -> g (n), the generalised gravity force of eq. (22)."""
    q = ca.SX.sym("q", robot.n)
    return dense_function(f"{robot.name}_gravity", {"q": q}, {"g": gravity_vector(robot, q)})


def build_coriolis(robot: Robot) -> ca.Function:
    """``<robot>_coriolis``: q, qd -> C (n x n), the Christoffel Coriolis matrix of eq. (23)."""
    q, qd = ca.SX.sym("q", robot.n), ca.SX.sym("qd", robot.n)
    return dense_function(f"{robot.name}_coriolis", {"q": q, "qd": qd}, {"C": coriolis_matrix(robot, q, qd)})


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
    g0 = ca.SX(list(world_gravity(robot)))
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
