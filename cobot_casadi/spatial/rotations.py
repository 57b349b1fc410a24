"""Rotations and pose errors in NumPy: the one copy of each helper, named after its angle order.

Every RPY here is the same rotation, R = Rz(yaw) Ry(pitch) Rx(roll) (Z-Y-X Euler angles, the
paper's section 2.3); the names say in which order the three angles are listed:

* the paper's η2 = [ψ, θ, φ] is **yaw, pitch, roll** (:func:`rotation_from_yaw_pitch_roll`,
  :func:`yaw_pitch_roll_from_rotation`);
* URDF's ``rpy="r p y"`` and the robot and task files' ``rpy`` are **roll, pitch, yaw**
  (:func:`rotation_from_roll_pitch_yaw`, :func:`roll_pitch_yaw_from_rotation`).

The symbolic (CasADi SX) counterparts that are generated as C live in
:mod:`cobot_casadi.symbolic.kinematics`.

>>> import numpy as np
>>> R = rotation_from_yaw_pitch_roll([0.3, -0.2, 1.1])
>>> bool(np.allclose(rotation_from_roll_pitch_yaw([1.1, -0.2, 0.3]), R))
True
>>> [round(float(x), 12) for x in yaw_pitch_roll_from_rotation(R)]
[0.3, -0.2, 1.1]
"""
from __future__ import annotations

import math

import numpy as np


# An angle within this distance of a multiple of π/2 is treated as exactly that multiple, so that
# cos/sin are the exact 0/±1 (no 6e-17 residue in constant transforms or in the generated code).
RIGHT_ANGLE_SNAP = 1e-12

_QUARTER_TURNS = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))  # (cos, sin) of k·π/2


def quarter_turns(angle: float) -> int | None:
    """k if ``angle`` is k·π/2 (within RIGHT_ANGLE_SNAP), else None."""
    k = round(angle / (math.pi / 2))
    return k if abs(angle - k * math.pi / 2) < RIGHT_ANGLE_SNAP else None


def cos_sin_exact(angle: float) -> tuple[float, float]:
    """cos and sin of a constant angle, exact at multiples of π/2."""
    k = quarter_turns(angle)
    if k is not None:
        return _QUARTER_TURNS[k % 4]
    return math.cos(angle), math.sin(angle)


def rotation_from_yaw_pitch_roll(eta2) -> np.ndarray:
    """R = Rz(ψ) Ry(θ) Rx(φ) for η2 = [ψ, θ, φ] = [yaw, pitch, roll] (exact at right angles)."""
    (cz, sz), (cy, sy), (cx, sx) = (cos_sin_exact(float(x)) for x in eta2)
    return np.array([[cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
                     [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
                     [-sy, cy * sx, cy * cx]])


def yaw_pitch_roll_from_rotation(R: np.ndarray) -> np.ndarray:
    """η2 = [ψ, θ, φ] (yaw, pitch, roll) with R = Rz(ψ) Ry(θ) Rx(φ), θ in [−π/2, π/2]: the same
    branch as the generated ``<robot>_rpy_from_rot``."""
    return np.array([math.atan2(R[1, 0], R[0, 0]), math.atan2(-R[2, 0], math.hypot(R[2, 1], R[2, 2])),
                     math.atan2(R[2, 1], R[2, 2])])


def rotation_from_roll_pitch_yaw(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for URDF's order rpy = [roll, pitch, yaw]."""
    roll, pitch, yaw = rpy
    return rotation_from_yaw_pitch_roll((yaw, pitch, roll))


def roll_pitch_yaw_from_rotation(R: np.ndarray) -> tuple[float, float, float]:
    """URDF's (roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll); at gimbal lock (pitch = ±π/2,
    where only roll − yaw or roll + yaw is defined) yaw = 0."""
    if abs(R[2, 0]) >= 1.0 - 1e-15:
        return math.atan2(-R[1, 2], R[1, 1]), math.copysign(math.pi / 2, -R[2, 0]), 0.0
    yaw, pitch, roll = yaw_pitch_roll_from_rotation(R)
    return float(roll), float(pitch), float(yaw)


def homogeneous(R, p) -> np.ndarray:
    """The 4x4 transform with rotation R and translation p."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """The angle (rad) of rotation matrices R (..., 3, 3), accurate near 0 and near π: atan2 of
    the norm of the skew part and of the symmetric part (½(tr R − 1))."""
    R = np.asarray(R)
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    return np.arctan2(np.linalg.norm(v, axis=-1), 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0))


def pose_errors(T: np.ndarray, eta_d: np.ndarray) -> tuple[float, float]:
    """|p_d − p| (m) and the rotation angle of R_d Rᵀ (rad), from a 4x4 T and η_d = [x, y, z, ψ, θ, φ]."""
    e_pos = float(np.linalg.norm(np.asarray(eta_d[:3]) - T[:3, 3]))
    return e_pos, float(rotation_angle(rotation_from_yaw_pitch_roll(eta_d[3:]) @ T[:3, :3].T))


def eta_from_transform(T: np.ndarray) -> np.ndarray:
    """η = [x, y, z, ψ, θ, φ] of a 4x4 world transform (position, then yaw-pitch-roll)."""
    return np.concatenate([T[:3, 3], yaw_pitch_roll_from_rotation(T[:3, :3])])
