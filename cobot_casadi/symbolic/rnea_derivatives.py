"""Analytical partial derivatives of the inverse dynamics τ = M q̈ + C q̇ + g (eq. 20) in the
joint-aligned link frames: ∂τ/∂q and ∂τ/∂q̇ by the recursion of Carpentier and Mansard (2018,
"Analytical derivatives of rigid body dynamics algorithms"), rewritten here for frames fixed to the
links and for the composites that need no 6 x 6 matrix.

Spatial vectors are pairs of 3-vectors (angular part first), motions (ω, u) with u the velocity of
the body point at the frame origin, forces (n, f) with the moment about the origin. Joint j turns
about (slides along) the z axis of its body frame B_j, so its motion subspace is S_j = (z, 0)
(resp. (0, z)) there and every product with it is a choice of components.

The derivation (world frame, coordinate-free, each result then evaluated in one link frame): moving
q_j carries every link k ≥ j along with the motion S_j, so the outboard velocities, accelerations
and forces change by the rigid motion (S_j × ·, S_j ×* ·) and, relative to that, by what the
inboard motion v_(j−1), a_(j−1) looks like from the rotated chain:
δv_k = ν_j = v_(j−1) × S_j and δa_k = α_j + ν_j × v_k, α_j = a_(j−1) × S_j + v_(j−1) × ν_j,
the same for every k ≥ j. With the link force f_k = I_k a_k + v_k ×* I_k v_k this gives
δf_k = I_k α_j + D_k ν_j + ν_j ×* h_k, where h_k = I_k v_k is the link's momentum and
D_k = v_k ×* I_k − I_k v_k× = dI_k/dt is the rate of its inertia (a rigid-body inertia of zero
mass: first moment h_k's linear part, a symmetric 3 x 3 E_k). Summed over the subtree (composites
Ic_j, Hc_j, Dc_j, all of rigid-body form or 6-vectors, moved inward by one joint step each) and
projected on S_i (the rotation terms cancel: (S_j × S_i)·F + S_i·(S_j ×* F) = 0):

* i ≥ j: ∂τ_i/∂q_j = r_i·α_j + b_i·ν_j and ∂τ_i/∂q̇_j = 2 r_i·ν_j + b_i·S_j, with the row
  covectors r_i = Ic_i S_i and b_i = Dc_i S_i − S_i ×* Hc_i carried inward to B_j;
* i < j: ∂τ_i/∂q_j = S_i·G_j and ∂τ_i/∂q̇_j = S_i·H_j with the column wrenches
  G_j = Ic_j α_j + Dc_j ν_j + ν_j ×* Hc_j + S_j ×* F_j and H_j = 2 Ic_j ν_j + Dc_j S_j + S_j ×* Hc_j
  carried inward to B_i (F_j the subtree's force of the Newton-Euler backward pass);

(∂v_k/∂q̇_j = S_j, ∂a_k/∂q̇_j = 2ν_j + S_j × v_k give the q̇ forms the same way; they are 2C of
eq. 23, C the Christoffel matrix.) The r_i carried inward also give M (eq. 21): M_ij = r_i·S_j.
Gravity enters as the root accelerating at −g; armature adds only to ∂τ/∂q̈ = M. The links enter
with their regrouped parameters about their origins (:func:`regrouped_inertias`; m = 0 and
h_z = I_xx = 0 for every link after the first): τ is linear in them and the same for every q, q̇, q̈,
so are its derivatives.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..robot import Robot
from .kinematics import constant
from .rigid_bodies import (Kinematics, S_dot, S_force_cross, add6, cross_S, dot6, force_cross, joint_S, kinematics,
                           mass_from_carried, motion_cross, scale6, zero3)


def gravity_root(robot: Robot, scale=None):
    """The root's spatial acceleration (0, −g) (the file's gravity, root link frame), times `scale`."""
    g = -np.asarray(robot.gravity, dtype=float)
    lin = constant(g) if scale is None else constant(g) * scale
    return zero3(), lin


def accelerations(robot: Robot, kin: Kinematics, qd: ca.SX, qdd: ca.SX, a0):
    """Outward: ap_i (a_(i−1) at link i), α_i; inward: the subtree forces F_i; and τ (eq. 20)."""
    n, bodies = robot.n, kin.bodies
    prev, ap, alpha, f = a0, [], [], []
    for i in range(n):
        st, pris = kin.steps[i], kin.prismatic[i]
        x = st.motion_to_child(prev)
        ap.append(x)
        alpha.append(add6(cross_S(x, pris), motion_cross(kin.vp[i], kin.nu[i])))
        ai = add6(x, scale6(qdd[i], joint_S(pris)), scale6(qd[i], kin.nu[i]))
        prev = ai
        f.append(add6(bodies[i].times(ai), force_cross(kin.v[i], kin.h[i])))
    F = [None] * n
    for i in reversed(range(n)):
        F[i] = f[i] if i == n - 1 else add6(f[i], kin.steps[i + 1].force_to_parent(F[i + 1]))
    tau = [S_dot(F[i], kin.prismatic[i]) for i in range(n)]
    for i, j in enumerate(robot.joints):
        if j.armature != 0.0:
            tau[i] = tau[i] + j.armature * qdd[i]
    return alpha, F, ca.vertcat(*tau)


def carried_rows(kin: Kinematics) -> list:
    """rows[i][j] = (r_i, b_i) carried inward to B_j, j <= i (velocity level: no q̈)."""
    rows = []
    for i in range(len(kin.steps)):
        out = [None] * (i + 1)
        r, b = kin.r[i], kin.b[i]
        out[i] = (r, b)
        for j in reversed(range(i)):
            st = kin.steps[j + 1]
            r, b = st.force_to_parent(r), st.force_to_parent(b)
            out[j] = (r, b)
        rows.append(out)
    return rows


def mass_from_rows(robot: Robot, kin: Kinematics, rows: list) -> ca.SX:
    """M of eq. (21) from the carried rows: r_i = Ic_i S_i in B_j is M_ij (i >= j)."""
    return mass_from_carried(robot, kin.prismatic, [[r for r, _ in row] for row in rows])


def derivative_matrices(kin: Kinematics, rows: list, alpha: list, F: list) -> tuple[ca.SX, ca.SX]:
    """∂τ/∂q and ∂τ/∂q̇ (module docstring) from the kinematics, the carried rows and the
    acceleration-level α_j, F_j of :func:`accelerations`."""
    n = len(kin.steps)
    pris = kin.prismatic
    dq, dqd = ca.SX.zeros(n, n), ca.SX.zeros(n, n)
    nu2 = [scale6(2.0, nu) for nu in kin.nu]  # 2ν_j (ν has 4 nonzeros, 2 for a prismatic joint)
    for j in range(n):  # columns: the wrenches G_j, H_j carried inward to every i < j
        Ic, Dc, Hc, nu = kin.Ic[j], kin.Dc[j], kin.Hc[j], kin.nu[j]
        G = add6(Ic.times(alpha[j]), Dc.times(nu), force_cross(nu, Hc), S_force_cross(F[j], pris[j]))
        H = add6(Ic.times(nu2[j]), Dc.times_S(pris[j]), S_force_cross(Hc, pris[j]))
        dq[j, j] = S_dot(G, pris[j])
        dqd[j, j] = S_dot(H, pris[j])
        for i in reversed(range(j)):
            st = kin.steps[i + 1]
            G, H = st.force_to_parent(G), st.force_to_parent(H)
            dq[i, j] = S_dot(G, pris[i])
            dqd[i, j] = S_dot(H, pris[i])
    for i in range(n):  # rows: r_i, b_i in B_j against α_j, ν_j, S_j, j < i
        for j in range(i):
            r, b = rows[i][j]
            dq[i, j] = dot6(r, alpha[j]) + dot6(b, kin.nu[j])
            dqd[i, j] = dot6(r, nu2[j]) + S_dot(b, pris[j])
    return dq, dqd


def rnea_derivatives(robot: Robot, q: ca.SX, qd: ca.SX, qdd: ca.SX, gravity_scale=None, with_mass: bool = False):
    """(τ, ∂τ/∂q, ∂τ/∂q̇[, M]) of eq. (20) at symbolic q, q̇, q̈ by the link-frame recursion of the
    module docstring; `gravity_scale` multiplies the gravity (the plant's gcomp: 1 − gcomp)."""
    kin = kinematics(robot, q, qd)
    rows = carried_rows(kin)
    alpha, F, tau = accelerations(robot, kin, qd, qdd, gravity_root(robot, gravity_scale))
    dq, dqd = derivative_matrices(kin, rows, alpha, F)
    if with_mass:
        return tau, dq, dqd, mass_from_rows(robot, kin, rows)
    return tau, dq, dqd
