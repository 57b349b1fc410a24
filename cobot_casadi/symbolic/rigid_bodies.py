"""Spatial vectors and rigid-body inertias in CasADi SX, each in one link frame, and the
velocity-level composite recursion shared by the Christoffel matrix C (eq. 23,
:func:`~cobot_casadi.symbolic.dynamics.coriolis_matrix`) and the inverse dynamics' derivatives
(:mod:`~cobot_casadi.symbolic.rnea_derivatives`).

Spatial vectors are pairs of 3-vectors (angular part first), motions (ω, u) with u the velocity of
the body point at the frame origin, forces (n, f) with the moment about the origin. Joint j turns
about (slides along) the z axis of its body frame B_j, so its motion subspace is S_j = (z, 0)
(resp. (0, z)) there and every product with it is a choice of components. A rigid-body inertia
(:class:`Inertia`) is (m, h = m c, I about the origin) in one frame's axes, moved between frames by
one joint step (:func:`move_inertia`, the parallel-axis theorem).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..robot import Robot
from .base_parameters import regrouped
from .kinematics import Step, constant, joint_motion

Z3 = ca.SX([0.0, 0.0, 1.0])  # every joint's axis in its own body frame


def zero3() -> ca.SX:
    return ca.SX.zeros(3)


def joint_S(prismatic: bool) -> tuple:
    """S, the joint's unit motion in its body frame: (z, 0) for a revolute joint, (0, z) prismatic."""
    return (zero3(), Z3) if prismatic else (Z3, zero3())


def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    return ca.cross(a, b)


def _z_cross(v: ca.SX) -> ca.SX:
    """z × v: (−v_y, v_x, 0), no arithmetic."""
    return ca.vertcat(-v[1], v[0], 0)


def _cross_z(v: ca.SX) -> ca.SX:
    """v × z: (v_y, −v_x, 0)."""
    return ca.vertcat(v[1], -v[0], 0)


def _dot(a: ca.SX, b: ca.SX):
    return ca.dot(a, b)


# ---- spatial algebra in one frame ----------------------------------------------------------------

def motion_cross(a, b):
    """a × b for motions a = (a0, a1), b = (b0, b1): (a0 × b0, a0 × b1 + a1 × b0)."""
    return _cross(a[0], b[0]), _cross(a[0], b[1]) + _cross(a[1], b[0])


def force_cross(a, f):
    """a ×* f for a motion a and a force f = (n, f): (a0 × n + a1 × f, a0 × f)."""
    return _cross(a[0], f[0]) + _cross(a[1], f[1]), _cross(a[0], f[1])


def cross_S(a, prismatic: bool):
    """a × S for the joint's motion S = (z, 0) (revolute) or (0, z) (prismatic)."""
    if prismatic:
        return zero3(), _cross_z(a[0])
    return _cross_z(a[0]), _cross_z(a[1])


def S_force_cross(f, prismatic: bool):
    """S ×* f."""
    if prismatic:
        return _z_cross(f[1]), zero3()
    return _z_cross(f[0]), _z_cross(f[1])


def S_dot(f, prismatic: bool):
    """S · f: the axis component of the force (prismatic) or of the moment (revolute)."""
    return f[1][2] if prismatic else f[0][2]


def dot6(a, b):
    return _dot(a[0], b[0]) + _dot(a[1], b[1])


def add6(*vs):
    return tuple(sum((v[k] for v in vs[1:]), vs[0][k]) for k in range(2))


def scale6(s, v):
    return s * v[0], s * v[1]


@dataclass(frozen=True)
class Inertia:
    """A rigid-body inertia about a frame's origin: mass m, first moment h = m c, inertia I about
    the origin (symmetric 3 x 3); m = 0 also holds an inertia rate D (h its linear momentum)."""

    m: object
    h: ca.SX
    I: ca.SX

    def times(self, v):
        """The inertia applied to a motion v = (ω, u): (I ω + h × u, m u − h × ω)."""
        w, u = v
        lin = -_cross(self.h, w) if _is_zero(self.m) else self.m * u - _cross(self.h, w)
        return self.I @ w + _cross(self.h, u), lin

    def times_S(self, prismatic: bool):
        """The inertia applied to S: (I z, −h × z) (revolute) or (h × z, m z) (prismatic)."""
        if prismatic:
            return _cross_z(self.h), self.m * Z3
        return self.I[:, 2], -_cross_z(self.h)

    def plus(self, other: "Inertia") -> "Inertia":
        return Inertia(self.m + other.m, self.h + other.h, self.I + other.I)


def _is_zero(x) -> bool:
    return isinstance(x, (int, float)) and x == 0


def rz_congruence(sandwich, cs, xx, yy, zz, xy, xz, yz) -> tuple:
    """Rz(q) A Rz(q)ᵀ of a symmetric A = (xx, yy, zz, xy, xz, yz), in the same order, in 8 products:
    with d = xx − yy and w = d sin²q + 2 xy sin q cos q, (xx − w, yy + w, zz, xy cos 2q + d sin q cos q)
    and the (xz, yz) pair turned as a vector. `sandwich` = (sin²q, sin q cos q, cos 2q) of the joint
    (:attr:`~cobot_casadi.symbolic.kinematics.Step.sandwich`), cs = (cos q, sin q). Entries may be
    floats or SX."""
    s2, sc, c2 = sandwich
    c, s = cs
    d = xx - yy
    w = d * s2 + xy * (2 * sc)
    return xx - w, yy + w, zz, xy * c2 + d * sc, c * xz - s * yz, s * xz + c * yz


def rz_sym(st: Step, A: ca.SX) -> ca.SX:
    """Rz A Rzᵀ for symmetric A (the joint's rotation; 6 distinct entries), :func:`rz_congruence`."""
    if st.c is None:
        return A
    xx, yy, zz, xy, xz, yz = rz_congruence(st.sandwich, (st.c, st.s), A[0, 0], A[1, 1], A[2, 2], A[0, 1], A[0, 2], A[1, 2])
    return ca.vertcat(ca.horzcat(xx, xy, xz), ca.horzcat(xy, yy, yz), ca.horzcat(xz, yz, zz))


UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))  # a symmetric 3 x 3's distinct entries


def parallel_axis_terms(m, p, u) -> tuple[dict, dict]:
    """The two parts of moving an inertia about a child frame's origin to its parent's, with the
    child's origin p and its first moment u = R h, both in parent axes (upper triangles): the point
    mass m(|p|²E − p pᵀ) and the cross term 2(p·u)E − u pᵀ − p uᵀ, each diagonal entry written as
    the sum over the two other axes (so that nothing cancels symbolically). Floats or SX."""
    fixed, cross = {}, {}
    for r, c in UPPER:
        if r == c:
            j, k = (r + 1) % 3, (r + 2) % 3
            fixed[(r, c)] = m * (p[j] * p[j] + p[k] * p[k])
            cross[(r, c)] = 2.0 * (p[j] * u[j] + p[k] * u[k])
        else:
            fixed[(r, c)] = -m * (p[r] * p[c])
            cross[(r, c)] = -1.0 * (u[r] * p[c] + p[r] * u[c])
    return fixed, cross


def move_inertia(st: Step, body: Inertia) -> Inertia:
    """A rigid-body inertia given in the child frame, in the parent's (about its origin):
    h' = R h + m p, I' = R I Rᵀ + m(|p|²E − p pᵀ) + 2(p·Rh)E − (Rh)pᵀ − p(Rh)ᵀ
    (:func:`parallel_axis_terms`). Linear in (m, h, I), so it also moves an inertia rate (m = 0)."""
    Rh = st.rot(body.h)
    I_rot = st.R0 @ rz_sym(st, body.I) @ st.R0.T
    fixed, cross = parallel_axis_terms(body.m, st.p, Rh)
    I = ca.SX.zeros(3, 3)
    for r, c in UPPER:
        I[r, c] = I_rot[r, c] + fixed[(r, c)] + cross[(r, c)]
        I[c, r] = I[r, c]
    h = Rh if _is_zero(body.m) else Rh + body.m * st.p
    return Inertia(body.m, h, I)


def regrouped_inertias(robot: Robot) -> list:
    """The links' regrouped parameters (:func:`~cobot_casadi.symbolic.base_parameters.regrouped`:
    the same τ, hence the same derivatives) as :class:`Inertia` constants."""
    return [Inertia(b.mass, constant(b.first_moment), constant(b.inertia)) for b in regrouped(robot)]


def inertia_rate(inertia: Inertia, v, momentum) -> Inertia:
    """D = v ×* I − I v× of a rigid body moving with v = (ω, u): zero mass, first moment its linear
    momentum m u + ω × h, and E = ω×I − Iω× − h uᵀ − u hᵀ + 2(u·h)E (h the first moment)."""
    w, u = v
    h = inertia.h
    A = ca.vertcat(*[_cross(w, inertia.I[:, k]).T for k in range(3)]).T  # A = [ω]× I, column by column
    uh = _dot(u, h)
    E = ca.SX.zeros(3, 3)
    for r in range(3):
        for c in range(r, 3):
            e = A[r, c] + A[c, r] - h[r] * u[c] - u[r] * h[c]
            if r == c:
                e = e + 2 * uh
            E[r, c] = e
            E[c, r] = e
    return Inertia(0.0, momentum[1], E)


@dataclass
class Kinematics:
    """The velocity-level quantities of the chain at (q, q̇), each link in its own frame."""

    steps: list
    prismatic: list
    bodies: list  # the links' regrouped inertial parameters (:func:`regrouped_inertias`)
    vp: list  # v_(i−1) seen at link i's origin in its axes
    v: list
    h: list  # the links' momenta I_i v_i
    nu: list  # ν_i = v_(i−1) × S_i
    Ic: list  # composite inertia of links i..n
    Hc: list  # composite momentum
    Dc: list  # composite inertia rate
    r: list  # Ic_i S_i
    b: list  # Dc_i S_i − S_i ×* Hc_i


def joint_steps(robot: Robot, q: ca.SX) -> list:
    """Each body frame B_k in its parent's at q, as a :class:`~cobot_casadi.symbolic.kinematics.Step`."""
    return [joint_motion(b, q[i]) for i, b in enumerate(robot.bodies)]


def composite_inertias(bodies: list, steps: list) -> list:
    """Ic_k, the composite of links k..n in B_k (inward, one joint step each: Ic_k = I_k + X Ic_(k+1)),
    from the links' parameters `bodies` (:func:`regrouped_inertias`)."""
    Ic = list(bodies)
    for i in reversed(range(len(bodies) - 1)):
        Ic[i] = bodies[i].plus(move_inertia(steps[i + 1], Ic[i + 1]))
    return Ic


def mass_matrix_from_composites(robot: Robot, steps: list, Ic: list) -> ca.SX:
    """M of eq. (21) by the composite-rigid-body algorithm: M_kk = S_k · Ic_k S_k and M_ik (i < k)
    the axis component of the wrench Ic_k S_k carried down to B_i, plus the joints' armature on the
    diagonal (not in the paper: each rotor spins with its joint at N q̇_i, reflected inertia N² J)."""
    pris = [b.prismatic for b in robot.bodies]
    carried = []
    for k in range(robot.n):
        F = [None] * (k + 1)
        F[k] = Ic[k].times_S(pris[k])
        for i in reversed(range(k)):
            F[i] = steps[i + 1].force_to_parent(F[i + 1])
        carried.append(F)
    return mass_from_carried(robot, pris, carried)


def mass_from_carried(robot: Robot, prismatic: list, carried: list) -> ca.SX:
    """M of eq. (21) from carried[k][i] = Ic_k S_k in B_i (i <= k): M_ik = M_ki = S_i · carried[k][i],
    plus the armature on the diagonal (shared by the composite M and the derivatives' M)."""
    n = robot.n
    M = ca.SX.zeros(n, n)
    for k in range(n):
        for i in range(k + 1):
            M[i, k] = S_dot(carried[k][i], prismatic[i])
            M[k, i] = M[i, k]
    return with_armature(robot, M)


def with_armature(robot: Robot, M: ca.SX) -> ca.SX:
    """M + diag(armature): each rotor spins with its joint at N q̇_i (reflected inertia N² J)."""
    for i, jt in enumerate(robot.joints):
        if jt.armature != 0.0:
            M[i, i] = M[i, i] + jt.armature
    return M


def kinematics(robot: Robot, q: ca.SX, qd: ca.SX) -> Kinematics:
    """The velocity-level recursion at (q, q̇), each quantity in its link's frame B_i. Outward: the
    inboard velocity v_(i−1) seen at link i (vp), v_i = vp_i + S_i q̇_i, ν_i = vp_i × S_i (= Ṡ_i),
    the link momenta h_i = I_i v_i and inertia rates D_i. Inward: the composites Ic_i
    (:func:`composite_inertias`), Hc_i (momentum) and Dc_i (inertia rate, first moment the
    subtree's linear momentum), and the rows r_i = Ic_i S_i, b_i = Dc_i S_i − S_i ×* Hc_i. Shared by
    the Christoffel matrix C (eq. 23) and the inverse dynamics' derivatives."""
    n = robot.n
    steps = joint_steps(robot, q)
    pris = [b.prismatic for b in robot.bodies]
    bodies = regrouped_inertias(robot)
    Ic = composite_inertias(bodies, steps)
    vp, v, nu, h, D = [], [], [], [], []
    prev = (zero3(), zero3())
    for i in range(n):
        x = steps[i].motion_to_child(prev) if i > 0 else (zero3(), zero3())
        vp.append(x)
        vi = add6(x, scale6(qd[i], joint_S(pris[i])))
        v.append(vi)
        nu.append(cross_S(x, pris[i]))
        hi = bodies[i].times(vi)
        h.append(hi)
        D.append(inertia_rate(bodies[i], vi, hi))
        prev = vi
    Hc, Dc = [None] * n, [None] * n
    for i in reversed(range(n)):
        if i == n - 1:
            Hc[i], Dc[i] = h[i], D[i]
        else:
            st = steps[i + 1]
            Hc[i] = add6(h[i], st.force_to_parent(Hc[i + 1]))
            moved = move_inertia(st, Inertia(0.0, Dc[i + 1].h, Dc[i + 1].I))
            Dc[i] = Inertia(0.0, Hc[i][1], D[i].I + moved.I)  # its first moment is the subtree's linear momentum
    r = [Ic[i].times_S(pris[i]) for i in range(n)]
    b = [add6(Dc[i].times_S(pris[i]), scale6(-1.0, S_force_cross(Hc[i], pris[i]))) for i in range(n)]
    return Kinematics(steps, pris, bodies, vp, v, h, nu, Ic, Hc, Dc, r, b)
