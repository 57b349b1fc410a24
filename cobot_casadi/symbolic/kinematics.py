"""Symbolic kinematics in CasADi SX: forward kinematics (eqs. 1-3), the geometric Jacobian
(eqs. 4-7), the Z-Y-X roll-pitch-yaw maps (eqs. 8-9) and the analytic Jacobian (eq. 10).

Every ``build_*`` function is pure: it takes the frozen :class:`~cobot_casadi.robot.Robot` and
returns one named ``casadi.Function`` with dense outputs (column-major, as in the generated C).
The function names are the robot name plus what they return (``cobot7_fk_jac``).

>>> from cobot_casadi.robot import load_robot
>>> fk = build_fk(load_robot("cobot7"))
>>> fk.name(), fk.size_out(0)
('cobot7_fk', (4, 4))
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca

import numpy as np

from ..robot import Body, Frame, Robot

def rot_x(c, s) -> ca.SX:
    return ca.SX(ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c)))


def rot_y(c, s) -> ca.SX:
    return ca.SX(ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c)))


def rot_z(c, s) -> ca.SX:
    return ca.SX(ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1)))


def homogeneous(R, p) -> ca.SX:
    return ca.SX(ca.vertcat(ca.horzcat(R, p), ca.horzcat(0, 0, 0, 1)))


def constant(M) -> ca.SX:
    """A constant matrix as SX with its exact zeros structural, so that products skip them."""
    return ca.SX(ca.sparsify(ca.DM(np.asarray(M, dtype=float))))


def frame_transform(frame: Frame) -> ca.SX:
    """4x4 of a fixed frame: Tr(xyz) · Rz(yaw) Ry(pitch) Rx(roll), exact at right angles."""
    return constant(frame.matrix)


def joint_step(body: Body, q) -> tuple[ca.SX, ca.SX]:
    """(R, p) of a body's frame in its parent's at joint value q: the constant placement (R0, p0)
    followed by Rz(q) (revolute: R0 Rz(q), p0) or Tz(q) (prismatic: R0, p0 + q R0 e_z)."""
    R0, p0 = constant(body.R), constant(body.p)
    if body.prismatic:
        return R0, p0 + q * R0[:, 2]
    return R0 @ rot_z(ca.cos(q), ca.sin(q)), p0


@dataclass(frozen=True)
class Step:
    """The joint step of :func:`joint_step` applied to vectors without forming R = R0 Rz(q):
    R v = R0 (Rz(q) v) and Rᵀ v = Rz(q)ᵀ (R0ᵀ v). Rz mixes two components (4 products), and
    R0, a constant with its exact zeros structural, costs nothing for the right angles of a DH
    table (a signed permutation). ``p`` is the origin of the body frame in its parent's."""

    R0: ca.SX
    p: ca.SX
    c: object  # cos q (revolute), None for a prismatic joint
    s: object

    @cached_property
    def sandwich(self) -> tuple:
        """(sin²q, sin q cos q, cos 2q = 1 − 2 sin²q) of a revolute joint, formed once: the products
        Rz(q) A Rz(q)ᵀ of a symmetric A is made of (:func:`~cobot_casadi.symbolic.rigid_bodies.rz_congruence`)."""
        s2 = self.s * self.s
        return s2, self.c * self.s, 1 - 2 * s2

    def rz(self, v: ca.SX) -> ca.SX:
        if self.c is None:
            return v
        return ca.vertcat(self.c * v[0] - self.s * v[1], self.s * v[0] + self.c * v[1], v[2])

    def rz_t(self, v: ca.SX) -> ca.SX:
        if self.c is None:
            return v
        return ca.vertcat(self.c * v[0] + self.s * v[1], self.c * v[1] - self.s * v[0], v[2])

    def rot(self, v: ca.SX) -> ca.SX:
        """R v: a child-frame vector in the parent frame."""
        return self.R0 @ self.rz(v)

    def rot_t(self, v: ca.SX) -> ca.SX:
        """Rᵀ v: a parent-frame vector in the child frame."""
        return self.rz_t(self.R0.T @ v)

    def motion_to_child(self, motion: tuple) -> tuple:
        """A motion (ω, v) of the parent (at its origin, parent axes) at the child's origin in
        child axes: (Rᵀ ω, Rᵀ (v + ω × p))."""
        w, v = motion
        return self.rot_t(w), self.rot_t(v + ca.cross(w, self.p))

    def force_to_parent(self, force: tuple) -> tuple:
        """A force (n, f), moment about the child's origin in child axes, about the parent's origin
        in parent axes: (R n + p × R f, R f)."""
        f = self.rot(force[1])
        return self.rot(force[0]) + ca.cross(self.p, f), f


def joint_motion(body: Body, q) -> Step:
    """:func:`joint_step` of `body` at joint value q as a :class:`Step`."""
    R0, p0 = constant(body.R), constant(body.p)
    if body.prismatic:
        return Step(R0, p0 + q * R0[:, 2], None, None)
    return Step(R0, p0, ca.cos(q), ca.sin(q))


@dataclass(frozen=True)
class Chain:
    """World-frame quantities of the kinematic chain at symbolic q.

    bodies[i]: world transform of body i+1's joint-aligned frame (:attr:`Robot.bodies`), whose z
    axis is joint i+1's axis and whose origin lies on it; axes[i], axis_points[i]: that axis and
    origin; prismatic[i]: joint i+1 slides; root: the root link's world transform; frames: the
    robot's named frames (:attr:`Robot.frames`); tool: world transform of the tool frame;
    tool_offset: the tool origin in the last body's frame (a constant).
    """

    root: ca.SX
    bodies: tuple
    axes: tuple
    axis_points: tuple
    prismatic: tuple
    frames: tuple
    tool: ca.SX
    tool_offset: tuple = (0.0, 0.0, 0.0)


def chain(robot: Robot, q: ca.SX) -> Chain:
    """Forward kinematics of every link, T_k = T_(k-1) · A_k(q_k) from the root (eq. 2, with
    A_k the joint's constant placement and its motion, :func:`joint_step`)."""
    T = frame_transform(robot.base)
    root, bodies = T, []
    for i, body in enumerate(robot.bodies):
        R, p = joint_step(body, q[i])
        T = T @ homogeneous(R, p)
        bodies.append(T)
    link_T = [root] + bodies
    frames = tuple(link_T[f.link] @ constant(robot.in_body_frame(f.link, f.origin)) for f in robot.frames)
    tool = bodies[-1] @ constant(robot.tool_in_body)
    return Chain(root=root, bodies=tuple(bodies), axes=tuple(T[:3, 2] for T in bodies),
                 axis_points=tuple(T[:3, 3] for T in bodies), prismatic=tuple(b.prismatic for b in robot.bodies),
                 frames=frames, tool=tool, tool_offset=tuple(float(x) for x in robot.tool_in_body[:3, 3]))


def point_jacobian(ch: Chain, p: ca.SX, upto: int) -> tuple[ca.SX, ca.SX]:
    """[J_T; J_R] of a point p fixed to link `upto` (joints 1..upto move it), eqs. (6)-(7):
    a revolute joint's column is [z × (p − o); z], a prismatic joint's [z; 0]."""
    n = len(ch.axes)
    cols_t, cols_r = [], []
    for j in range(n):
        if j >= upto:
            cols_t.append(ca.SX.zeros(3, 1))
            cols_r.append(ca.SX.zeros(3, 1))
        elif ch.prismatic[j]:
            cols_t.append(ch.axes[j])
            cols_r.append(ca.SX.zeros(3, 1))
        else:
            z, pj = ch.axes[j], ch.axis_points[j]
            cols_t.append(ca.cross(z, p - pj))
            cols_r.append(z)
    return ca.horzcat(*cols_t), ca.horzcat(*cols_r)


def geometric_jacobian(ch: Chain) -> ca.SX:
    """6 x n geometric Jacobian [J_T; J_R] of the tool origin, world axes (eqs. 4-7).

    The last column's linear part, z_n × (p − o_n) for a revolute joint, is formed as R_n (e_z × t)
    from the tool offset t = R_nᵀ(p − o_n) (a constant of body n): two scaled columns of R_n, and
    exactly zero when the tool lies on the last axis, instead of a cross product of world vectors."""
    n = len(ch.axes)
    JT, JR = point_jacobian(ch, ch.tool[:3, 3], n)
    if not ch.prismatic[n - 1]:
        t = ch.tool_offset
        JT[:, n - 1] = ch.bodies[n - 1][:3, :3] @ constant([-t[1], t[0], 0.0])
    return ca.vertcat(JT, JR)


# ---- Z-Y-X roll-pitch-yaw (section 2.3): η2 = [ψ, θ, φ], R = Rz(ψ) Ry(θ) Rx(φ) -------------


def rotation_from_yaw_pitch_roll(eta2) -> ca.SX:
    """R = Rz(ψ) Ry(θ) Rx(φ) for η2 = [ψ, θ, φ] (section 2.3)."""
    psi, theta, phi = eta2[0], eta2[1], eta2[2]
    return rot_z(ca.cos(psi), ca.sin(psi)) @ rot_y(ca.cos(theta), ca.sin(theta)) @ rot_x(ca.cos(phi), ca.sin(phi))


def yaw_pitch_roll_from_rotation(R) -> ca.SX:
    """η2 = [ψ, θ, φ] from R = Rz(ψ)Ry(θ)Rx(φ), θ in [-π/2, π/2], ψ, φ in (-π, π]."""
    psi = ca.atan2(R[1, 0], R[0, 0])
    theta = ca.atan2(-R[2, 0], ca.sqrt(R[2, 1] ** 2 + R[2, 2] ** 2))
    phi = ca.atan2(R[2, 1], R[2, 2])
    return ca.vertcat(psi, theta, phi)


def rpy_rate_matrix(eta2) -> ca.SX:
    """Q(η2) of eq. (8): ω = Q(η2) η̇2."""
    psi, theta = eta2[0], eta2[1]
    cps, sps, cth, sth = ca.cos(psi), ca.sin(psi), ca.cos(theta), ca.sin(theta)
    return ca.vertcat(
        ca.horzcat(0, -sps, cps * cth),
        ca.horzcat(0, cps, sps * cth),
        ca.horzcat(1, 0, -sth),
    )


def rpy_rate_matrix_inv(eta2) -> ca.SX:
    """Closed-form Q⁻¹(η2) of eq. (9): η̇2 = Q⁻¹(η2) ω; singular at θ = ±π/2."""
    psi, theta = eta2[0], eta2[1]
    cps, sps, cth, tth = ca.cos(psi), ca.sin(psi), ca.cos(theta), ca.tan(theta)
    return ca.vertcat(
        ca.horzcat(cps * tth, sps * tth, 1),
        ca.horzcat(-sps, cps, 0),
        ca.horzcat(cps / cth, sps / cth, 0),
    )


def dense_function(name: str, inputs: dict, outputs: dict) -> ca.Function:
    """A named Function with dense outputs and common-subexpression elimination."""
    outs = [ca.densify(v) for v in outputs.values()]
    return ca.Function(name, list(inputs.values()), outs, list(inputs), list(outputs), {"cse": True})


def build_fk(robot: Robot) -> ca.Function:
    """``<robot>_fk``: q (n) -> T (4x4), world -> tool, eqs. (1)-(2)."""
    q = ca.SX.sym("q", robot.n)
    return dense_function(f"{robot.name}_fk", {"q": q}, {"T": chain(robot, q).tool})


def build_fk_frames(robot: Robot) -> ca.Function:
    """``<robot>_fk_frames``: q -> T_frames (4 x 4(n+2)): world transforms of DH frames 0..n,
    then the tool, side by side (eq. 2 for every k; the origins give eq. 3)."""
    q = ca.SX.sym("q", robot.n)
    ch = chain(robot, q)
    return dense_function(f"{robot.name}_fk_frames", {"q": q}, {"T_frames": ca.horzcat(*ch.frames, ch.tool)})


def build_fk_jac(robot: Robot) -> ca.Function:
    """``<robot>_fk_jac``: q -> T (4x4) and J (6 x n), the geometric Jacobian [J_T; J_R] of the
    tool origin in world axes, rows [v; ω] (eqs. 4-7)."""
    q = ca.SX.sym("q", robot.n)
    ch = chain(robot, q)
    return dense_function(f"{robot.name}_fk_jac", {"q": q}, {"T": ch.tool, "J": geometric_jacobian(ch)})


def build_rpy_from_rot(robot: Robot) -> ca.Function:
    """``<robot>_rpy_from_rot``: R (3x3) -> eta2 = [ψ, θ, φ] with R = Rz(ψ)Ry(θ)Rx(φ) (section 2.3)."""
    R = ca.SX.sym("R", 3, 3)
    return dense_function(f"{robot.name}_rpy_from_rot", {"R": R}, {"eta2": yaw_pitch_roll_from_rotation(R)})


def build_rpy_q(robot: Robot) -> ca.Function:
    """``<robot>_rpy_q``: eta2 -> Q (3x3) of eq. (8), ω = Q η̇2."""
    eta2 = ca.SX.sym("eta2", 3)
    return dense_function(f"{robot.name}_rpy_q", {"eta2": eta2}, {"Q": rpy_rate_matrix(eta2)})


def build_rpy_qinv(robot: Robot) -> ca.Function:
    """``<robot>_rpy_qinv``: eta2 -> Q_inv (3x3), the closed form of eq. (9)."""
    eta2 = ca.SX.sym("eta2", 3)
    return dense_function(f"{robot.name}_rpy_qinv", {"eta2": eta2}, {"Q_inv": rpy_rate_matrix_inv(eta2)})


def analytic_jacobian(ch: Chain) -> tuple[ca.SX, ca.SX]:
    """η = [η1; η2] of the tool and J(η2, q) = [J_T; Q⁻¹(η2) J_R] of eq. (10)."""
    eta2 = yaw_pitch_roll_from_rotation(ch.tool[:3, :3])
    J = geometric_jacobian(ch)
    J_rpy = ca.vertcat(J[:3, :], rpy_rate_matrix_inv(eta2) @ J[3:, :])
    return ca.vertcat(ch.tool[:3, 3], eta2), J_rpy


def build_jac_rpy(robot: Robot) -> ca.Function:
    """``<robot>_jac_rpy``: q -> eta (6) = [x, y, z, ψ, θ, φ] and J_rpy (6 x n) of eq. (10)."""
    q = ca.SX.sym("q", robot.n)
    eta, J_rpy = analytic_jacobian(chain(robot, q))
    return dense_function(f"{robot.name}_jac_rpy", {"q": q}, {"eta": eta, "J_rpy": J_rpy})
