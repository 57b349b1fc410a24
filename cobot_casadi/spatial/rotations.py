"""Rotations and pose errors in NumPy: the one copy of each helper, named after its angle order.

Every RPY here is the same rotation, R = Rz(yaw) Ry(pitch) Rx(roll) (Z-Y-X Euler angles, the
paper's section 2.3); the names say in which order the three angles are listed:

* the paper's η2 = [ψ, θ, φ] is **yaw, pitch, roll** (:func:`rotation_from_yaw_pitch_roll`,
  :func:`yaw_pitch_roll_from_rotation`);
* URDF's ``rpy="r p y"`` and the robot and task files' ``rpy`` are **roll, pitch, yaw**
  (:func:`rotation_from_roll_pitch_yaw`, :func:`roll_pitch_yaw_from_rotation`).

Rigid transforms are 4x4 NumPy arrays; the constant ones of a robot (joint origins, link frames)
are built exactly at right angles (:func:`cos_sin_exact`, :func:`snap_unit_entries`), so that the
generated code gets exact zeros and ones. The symbolic (CasADi SX) counterparts that are generated
as C live in :mod:`cobot_casadi.symbolic.kinematics`.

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

from .products import matmul, norm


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
    """R = Rz(yaw) Ry(pitch) Rx(roll) for URDF's order rpy = [roll, pitch, yaw] (a constant pose:
    entries snapped, :func:`snap_unit_entries`).

    >>> rotation_from_roll_pitch_yaw((np.pi / 2, 0.0, 0.0)).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    """
    roll, pitch, yaw = rpy
    return snap_unit_entries(rotation_from_yaw_pitch_roll((yaw, pitch, roll)))


def roll_pitch_yaw_from_rotation(R: np.ndarray) -> tuple[float, float, float]:
    """URDF's (roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll), pitch in [−π/2, π/2], accurate
    to rounding everywhere, also near and at gimbal lock (there yaw = 0 when R is exact).

    Yaw first, atan2(R10, R00); then the rest N = Rz(yaw)ᵀ R = Ry(pitch) Rx(roll) gives pitch =
    atan2(−N20, N00) and roll = atan2(−N12, N11) from entries of order 1. The textbook formulas
    (roll = atan2(R21, R22), or a fixed pitch = ±π/2 once |R20| rounds to 1) lose up to 1e-8 rad
    within 1e-8 of pitch ±π/2, where URDFs with rpy="1.57079632679 -1.57079632679 0" live.

    >>> roll_pitch_yaw_from_rotation(rotation_from_roll_pitch_yaw((0.3, -np.pi / 2, 0.0)))
    (0.3, -1.5707963267948966, 0.0)
    """
    R = np.asarray(R, dtype=float)
    yaw = math.atan2(R[1, 0], R[0, 0])
    c, s = cos_sin_exact(yaw)
    n00 = c * R[0, 0] + s * R[1, 0]
    n11, n12 = -s * R[0, 1] + c * R[1, 1], -s * R[0, 2] + c * R[1, 2]
    pitch = math.atan2(-R[2, 0], n00)
    roll = math.atan2(-n12, n11)
    return float(roll) + 0.0, float(pitch) + 0.0, float(yaw) + 0.0


def quaternion_from_rotation(R: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation matrix, w >= 0 (ROS's
    geometry_msgs/Quaternion order). Shepperd's method: the largest of w, x, y, z is taken from
    the diagonal, the other three from off-diagonal sums, so no branch divides by a small number.

    >>> [round(v, 12) for v in quaternion_from_rotation(rotation_from_roll_pitch_yaw((0.0, 0.0, np.pi / 2)))]
    [0.0, 0.0, 0.707106781187, 0.707106781187]
    """
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[0, 0], R[1, 1], R[2, 2]
    tr = m00 + m11 + m22
    if tr >= max(m00, m11, m22):
        w = 0.5 * math.sqrt(max(0.0, 1.0 + tr))
        f = 0.25 / w
        x, y, z = (R[2, 1] - R[1, 2]) * f, (R[0, 2] - R[2, 0]) * f, (R[1, 0] - R[0, 1]) * f
    elif m00 >= m11 and m00 >= m22:
        x = 0.5 * math.sqrt(max(0.0, 1.0 + m00 - m11 - m22))
        f = 0.25 / x
        w, y, z = (R[2, 1] - R[1, 2]) * f, (R[0, 1] + R[1, 0]) * f, (R[0, 2] + R[2, 0]) * f
    elif m11 >= m22:
        y = 0.5 * math.sqrt(max(0.0, 1.0 - m00 + m11 - m22))
        f = 0.25 / y
        w, x, z = (R[0, 2] - R[2, 0]) * f, (R[0, 1] + R[1, 0]) * f, (R[1, 2] + R[2, 1]) * f
    else:
        z = 0.5 * math.sqrt(max(0.0, 1.0 - m00 - m11 + m22))
        f = 0.25 / z
        w, x, y = (R[1, 0] - R[0, 1]) * f, (R[0, 2] + R[2, 0]) * f, (R[1, 2] + R[2, 1]) * f
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    return float(x) + 0.0, float(y) + 0.0, float(z) + 0.0, float(w) + 0.0


def rigid_inverse(T: np.ndarray) -> np.ndarray:
    """The inverse of a rigid 4x4 transform: [Rᵀ, −Rᵀ p]."""
    R, p = T[:3, :3], T[:3, 3]
    return homogeneous(R.T, -matmul(R.T, p))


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


# An entry of a constant rotation within this of 0 or ±1 is that value exactly: URDF's
# rpy = ±π/2 leaves 6e-17 residues (and rpy written as 1.57079632679 leaves 5e-12) that would
# otherwise survive into the generated code; the same bound as RIGHT_ANGLE_SNAP on angles.
UNIT_ENTRY_SNAP = RIGHT_ANGLE_SNAP


def snap_unit_entries(R: np.ndarray) -> np.ndarray:
    """R with every entry within UNIT_ENTRY_SNAP of 0, 1 or −1 set to it exactly."""
    R = np.array(R, dtype=float)
    for target in (0.0, 1.0, -1.0):
        R[np.abs(R - target) < UNIT_ENTRY_SNAP] = target
    return R + 0.0  # -0.0 -> 0.0


def transform_from_xyz_rpy(xyz, rpy) -> np.ndarray:
    """The 4x4 transform of a URDF-style origin: translation xyz, then R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return homogeneous(rotation_from_roll_pitch_yaw(rpy), np.asarray(xyz, dtype=float))


def xyz_rpy_from_transform(T: np.ndarray) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(xyz, rpy) of a rigid 4x4 transform, rpy in URDF's order (roll, pitch, yaw)."""
    return tuple(float(x) for x in T[:3, 3]), roll_pitch_yaw_from_rotation(snap_unit_entries(T[:3, :3]))


def rotation_about_axis(axis, angle: float) -> np.ndarray:
    """The rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues' formula; cos and
    sin exact at multiples of π/2, the result snapped).

    >>> rotation_about_axis([1.0, 0.0, 0.0], -np.pi / 2).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]
    """
    a = np.asarray(axis, dtype=float)
    a = a / norm(a)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    c, s = cos_sin_exact(float(angle))
    return snap_unit_entries(np.eye(3) + s * K + (1.0 - c) * matmul(K, K))


def axis_alignment(axis) -> np.ndarray:
    """A rotation R with R·e_z = `axis` (unit): exact signed permutations for ±x, ±y, ±z, else the
    smallest rotation taking z to the axis. A joint about `axis` is then a joint about z of the
    frame rotated by R (what the generated code exploits: one cos, one sin, no general rotation).

    >>> axis_alignment([1.0, 0.0, 0.0]) @ [0.0, 0.0, 1.0]
    array([1., 0., 0.])
    """
    a = np.asarray(axis, dtype=float)
    a = a / norm(a)
    exact = {(0, 0, 1): np.eye(3),
             (0, 0, -1): np.diag([1.0, -1.0, -1.0]),                          # Rx(π)
             (1, 0, 0): np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]]),      # Ry(π/2)
             (-1, 0, 0): np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),     # Ry(−π/2)
             (0, 1, 0): np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),      # Rx(−π/2)
             (0, -1, 0): np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])}     # Rx(π/2)
    key = tuple(int(round(x)) for x in a)
    if key in exact and np.max(np.abs(a - key)) < UNIT_ENTRY_SNAP:
        return exact[key].copy()
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, a)
    s, c = norm(v), matmul(z, a)
    if s < 1e-300:  # a = −z (handled above) or numerically so
        return np.diag([1.0, -1.0, -1.0])
    return rotation_about_axis(v / s, math.atan2(s, c))
