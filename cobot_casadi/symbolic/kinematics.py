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

import casadi as ca

from ..numeric.rotations import cos_sin_exact, quarter_turns
from ..robot import Frame, Joint, Robot

def cos_sin_joint(q: ca.SX, offset: float) -> tuple[ca.SX, ca.SX]:
    """cos and sin of θ = q + offset; offsets that are multiples of π/2 are applied exactly."""
    k = quarter_turns(offset)
    if k is None:
        return ca.cos(q + offset), ca.sin(q + offset)
    c, s = ca.cos(q), ca.sin(q)
    return [(c, s), (-s, c), (-c, -s), (s, -c)][k % 4]


def rot_x(c, s) -> ca.SX:
    return ca.SX(ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c)))


def rot_y(c, s) -> ca.SX:
    return ca.SX(ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c)))


def rot_z(c, s) -> ca.SX:
    return ca.SX(ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1)))


def homogeneous(R, p) -> ca.SX:
    return ca.SX(ca.vertcat(ca.horzcat(R, p), ca.horzcat(0, 0, 0, 1)))


def frame_transform(frame: Frame) -> ca.SX:
    """4x4 of a fixed frame: Tr(xyz) · Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = frame.rpy
    R = rot_z(*cos_sin_exact(yaw)) @ rot_y(*cos_sin_exact(pitch)) @ rot_x(*cos_sin_exact(roll))
    return homogeneous(R, ca.SX(list(frame.xyz)))


def dh_transform(convention: str, joint: Joint, q: ca.SX) -> ca.SX:
    """A_i^{i-1}(q_i) of one DH row (eq. 1 for "standard"; Craig's form for "modified")."""
    ct, st = cos_sin_joint(q, joint.offset)
    ca_, sa = cos_sin_exact(joint.alpha)
    a, d = joint.a, joint.d
    if convention == "standard":  # Rz(θ) Tz(d) Tx(a) Rx(α), eq. (1)
        R = ca.vertcat(
            ca.horzcat(ct, -st * ca_, st * sa),
            ca.horzcat(st, ct * ca_, -ct * sa),
            ca.horzcat(0, sa, ca_),
        )
        p = ca.vertcat(a * ct, a * st, d)
    else:  # Rx(α) Tx(a) Rz(θ) Tz(d)
        R = ca.vertcat(
            ca.horzcat(ct, -st, 0),
            ca.horzcat(st * ca_, ct * ca_, -sa),
            ca.horzcat(st * sa, ct * sa, ca_),
        )
        p = ca.vertcat(a, -sa * d, ca_ * d)
    return homogeneous(R, p)


@dataclass(frozen=True)
class Chain:
    """World-frame quantities of the kinematic chain at symbolic q.

    frames[i]: world transform of DH frame i (frames[0] = base, frames[n] = last link);
    axes[i], axis_points[i]: unit axis and a point on the axis of joint i+1, world frame
    (z and origin of DH frame i for "standard", of frame i+1 for "modified");
    tool: world transform of the tool frame.
    """

    frames: tuple
    axes: tuple
    axis_points: tuple
    tool: ca.SX


def chain(robot: Robot, q: ca.SX) -> Chain:
    """Forward kinematics of every DH frame, T_k^0 = A_1^0 ... A_k^{k-1} (eq. 2), from the base."""
    T = frame_transform(robot.base)
    frames, axes, points = [T], [], []
    for i, joint in enumerate(robot.joints):
        if robot.dh == "standard":
            axes.append(T[:3, 2])
            points.append(T[:3, 3])
            T = T @ dh_transform("standard", joint, q[i])
        else:
            T = T @ dh_transform("modified", joint, q[i])
            axes.append(T[:3, 2])
            points.append(T[:3, 3])
        frames.append(T)
    tool = T @ frame_transform(robot.tool)
    return Chain(frames=tuple(frames), axes=tuple(axes), axis_points=tuple(points), tool=tool)


def point_jacobian(ch: Chain, p: ca.SX, upto: int) -> tuple[ca.SX, ca.SX]:
    """[J_T; J_R] of a point p fixed to link `upto` (joints 1..upto move it), eqs. (6)-(7)."""
    n = len(ch.axes)
    cols_t, cols_r = [], []
    for j in range(n):
        if j < upto:
            z, pj = ch.axes[j], ch.axis_points[j]
            cols_t.append(ca.cross(z, p - pj))
            cols_r.append(z)
        else:
            cols_t.append(ca.SX.zeros(3, 1))
            cols_r.append(ca.SX.zeros(3, 1))
    return ca.horzcat(*cols_t), ca.horzcat(*cols_r)


def geometric_jacobian(ch: Chain) -> ca.SX:
    """6 x n geometric Jacobian [J_T; J_R] of the tool origin, world axes (eqs. 4-7)."""
    JT, JR = point_jacobian(ch, ch.tool[:3, 3], len(ch.axes))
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
