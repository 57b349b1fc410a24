"""Rigid motions and rigid-body composition in NumPy, exact up to rounding.

A rigid transform is a pair ``(R, p)``: a point x given in frame B has the coordinates R x + p in
frame A (the pose of B in A, URDF's ``<origin>``). A body is :class:`Body` ``(mass, com, inertia)``
*in some frame*: the centre of mass in that frame's coordinates and the inertia tensor about the
centre of mass in that frame's axes. Transforming a body re-expresses it in another frame
(:func:`transform_body`); lumping sums bodies given in one frame into one rigid body, the tensor
taken about the combined centre of mass by the parallel-axis theorem (:func:`lump`).

Two unit point masses on the x axis at ±1 lump into mass 2 at the origin, with moment 2 about y and z:

>>> import numpy as np
>>> a = Body(1.0, np.array([1.0, 0.0, 0.0]), np.zeros((3, 3)))
>>> b = Body(1.0, np.array([-1.0, 0.0, 0.0]), np.zeros((3, 3)))
>>> total = lump([a, b])
>>> total.mass, total.com.tolist(), inertia_six(total.inertia)
(2.0, [0.0, 0.0, 0.0], (0.0, 2.0, 2.0, 0.0, 0.0, 0.0))

The same pair turned a quarter turn about z (exactly: no 6e-17 residue) lies on the y axis:

>>> R, p = rotation_about_axis([0.0, 0.0, 1.0], np.pi / 2), np.zeros(3)
>>> inertia_six(lump([transform_body(a, R, p), transform_body(b, R, p)]).inertia)
(2.0, 0.0, 2.0, 0.0, 0.0, 0.0)
"""
from __future__ import annotations

import math
from typing import Iterable, NamedTuple

import numpy as np

from .rotations import cos_sin_exact, rotation_from_roll_pitch_yaw

# Entries of a composed rotation matrix within this distance of 0 or ±1 are set to exactly that
# value (URDF's rpy = ±π/2 printed to 16 digits otherwise leave 6e-17 residues, which cost the
# generated code multiplications and make exact right angles look skewed).
SNAP = 1e-12


class Body(NamedTuple):
    """A rigid body in some frame: mass (kg), centre of mass (3, m) in that frame's coordinates,
    inertia (3x3, kg m^2) about the centre of mass in that frame's axes."""
    mass: float
    com: np.ndarray
    inertia: np.ndarray


def inertia_matrix(six) -> np.ndarray:
    """The symmetric 3x3 tensor of ``(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)`` (the robot file's order).

    >>> inertia_matrix((1, 2, 3, 0.1, 0.2, 0.3)).tolist()
    [[1.0, 0.1, 0.2], [0.1, 2.0, 0.3], [0.2, 0.3, 3.0]]
    """
    xx, yy, zz, xy, xz, yz = (float(v) for v in six)
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def inertia_six(inertia: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """``(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)`` of a 3x3 tensor (off-diagonal pairs averaged).

    >>> inertia_six(inertia_matrix((1, 2, 3, 0.1, 0.2, 0.3)))
    (1.0, 2.0, 3.0, 0.1, 0.2, 0.3)
    """
    I = np.asarray(inertia, dtype=float) + 0.0  # -0.0 -> 0.0
    return (float(I[0, 0]), float(I[1, 1]), float(I[2, 2]), float(0.5 * (I[0, 1] + I[1, 0]) + 0.0),
            float(0.5 * (I[0, 2] + I[2, 0]) + 0.0), float(0.5 * (I[1, 2] + I[2, 1]) + 0.0))


def snap_rotation(R: np.ndarray) -> np.ndarray:
    """R with every entry within :data:`SNAP` of 0, 1 or −1 set to exactly that value.

    >>> snap_rotation(np.array([[6e-17, -1.0], [1.0 - 1e-16, 6e-17]])).tolist()
    [[0.0, -1.0], [1.0, 0.0]]
    """
    R = np.array(R, dtype=float)
    for target in (0.0, 1.0, -1.0):
        R[np.abs(R - target) < SNAP] = target
    return R + 0.0  # -0.0 -> 0.0


def rotation_from_rpy(rpy) -> np.ndarray:
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll) for rpy = (roll, pitch, yaw), snapped (:func:`snap_rotation`).

    >>> rotation_from_rpy((np.pi / 2, 0.0, 0.0)).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    """
    return snap_rotation(rotation_from_roll_pitch_yaw(rpy))


def rpy_from_rotation(R: np.ndarray) -> tuple[float, float, float]:
    """URDF's (roll, pitch, yaw) of R = Rz(yaw) Ry(pitch) Rx(roll), pitch in [−π/2, π/2], accurate
    to rounding everywhere, also near and at gimbal lock (there yaw = 0 when R is exact).

    Yaw first, atan2(R10, R00); then the rest N = Rz(yaw)ᵀ R = Ry(pitch) Rx(roll) gives pitch =
    atan2(−N20, N00) and roll = atan2(−N12, N11) from entries of order 1. The textbook formulas
    (roll = atan2(R21, R22), or a fixed pitch = ±π/2 once |R20| rounds to 1) lose up to 1e-8 rad
    within 1e-8 of pitch ±π/2, where URDFs with rpy="1.57079632679 -1.57079632679 0" live.

    >>> rpy_from_rotation(rotation_from_rpy((0.3, -np.pi / 2, 0.0)))
    (0.3, -1.5707963267948966, 0.0)
    >>> R = rotation_from_roll_pitch_yaw((1.57079632679, -1.57079632679, 0.0))
    >>> float(np.abs(rotation_from_roll_pitch_yaw(rpy_from_rotation(R)) - R).max()) < 1e-15
    True
    """
    R = np.asarray(R, dtype=float)
    yaw = math.atan2(R[1, 0], R[0, 0])
    c, s = cos_sin_exact(yaw)
    n00 = c * R[0, 0] + s * R[1, 0]
    n11, n12 = -s * R[0, 1] + c * R[1, 1], -s * R[0, 2] + c * R[1, 2]
    pitch = math.atan2(-R[2, 0], n00)
    roll = math.atan2(-n12, n11)
    return float(roll) + 0.0, float(pitch) + 0.0, float(yaw) + 0.0


def rotation_about_axis(axis, angle: float) -> np.ndarray:
    """The rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues' formula; cos and
    sin exact at multiples of π/2, the result snapped).

    >>> rotation_about_axis([1.0, 0.0, 0.0], -np.pi / 2).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]
    """
    x, y, z = (float(v) for v in axis)
    c, s = cos_sin_exact(float(angle))
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return snap_rotation(np.eye(3) + s * K + (1.0 - c) * (K @ K))


def compose(outer: tuple[np.ndarray, np.ndarray], inner: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The pose of C in A from the pose ``outer`` of B in A and ``inner`` of C in B, rotation snapped.

    >>> R, p = compose((rotation_from_rpy((0, 0, np.pi / 2)), np.array([1.0, 0, 0])), (np.eye(3), np.array([1.0, 0, 0])))
    >>> p.tolist()
    [1.0, 1.0, 0.0]
    """
    R1, p1 = outer
    R2, p2 = inner
    return snap_rotation(R1 @ R2), R1 @ p2 + p1


def joint_motion(kind: str, axis, value: float) -> tuple[np.ndarray, np.ndarray]:
    """The motion of a joint at ``value``: a rotation by ``value`` about ``axis`` (revolute,
    continuous), a translation by ``value`` along it (prismatic), identity (fixed).

    >>> joint_motion("prismatic", [0.0, 1.0, 0.0], 0.25)[1].tolist()
    [0.0, 0.25, 0.0]
    """
    axis = np.asarray(axis, dtype=float)
    if kind in ("revolute", "continuous"):
        return rotation_about_axis(axis, value), np.zeros(3)
    if kind == "prismatic":
        return np.eye(3), float(value) * axis
    if kind == "fixed":
        return np.eye(3), np.zeros(3)
    raise ValueError(f"no motion of a {kind!r} joint at a value")


def transform_body(body: Body, R: np.ndarray, p: np.ndarray) -> Body:
    """``body`` given in frame B, re-expressed in frame A where B has the pose (R, p): the centre
    of mass moves to R com + p and the tensor (still about the centre of mass) turns to R I Rᵀ.

    >>> b = transform_body(Body(2.0, np.array([0.1, 0.0, 0.0]), np.diag([1.0, 2.0, 3.0])),
    ...                    rotation_about_axis([0.0, 0.0, 1.0], np.pi / 2), np.array([0.0, 0.0, 1.0]))
    >>> b.com.tolist(), inertia_six(b.inertia)
    ([0.0, 0.1, 1.0], (2.0, 1.0, 3.0, 0.0, 0.0, 0.0))
    """
    R = np.asarray(R, dtype=float)
    I = R @ np.asarray(body.inertia, dtype=float) @ R.T
    return Body(float(body.mass), R @ np.asarray(body.com, dtype=float) + np.asarray(p, dtype=float), 0.5 * (I + I.T))


def parallel_axis(mass: float, d: np.ndarray) -> np.ndarray:
    """The tensor m (|d|² E − d dᵀ) a point mass m at offset d adds about the reference point.

    >>> parallel_axis(2.0, np.array([0.0, 0.0, 1.0])).tolist()
    [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]
    """
    d = np.asarray(d, dtype=float)
    return float(mass) * (float(d @ d) * np.eye(3) - np.outer(d, d))


def lump(bodies: Iterable[Body]) -> Body:
    """The one rigid body made of ``bodies`` (all given in the same frame): total mass, combined
    centre of mass Σ mᵢ cᵢ / M, tensor about it Σ (Iᵢ + mᵢ (|dᵢ|² E − dᵢ dᵢᵀ)), dᵢ = cᵢ − c.

    Massless bodies are allowed: they add their tensor (if any) and move nothing. With no mass at
    all the centre of mass is the origin. An empty list is the massless body.

    >>> lump([]).mass, lump([Body(0.0, np.array([5.0, 0, 0]), np.zeros((3, 3)))]).com.tolist()
    (0.0, [0.0, 0.0, 0.0])
    >>> b = lump([Body(1.0, np.array([0.0, 0, 0]), np.eye(3)), Body(3.0, np.array([4.0, 0, 0]), np.eye(3))])
    >>> b.mass, b.com.tolist(), inertia_six(b.inertia)
    (4.0, [3.0, 0.0, 0.0], (2.0, 14.0, 14.0, 0.0, 0.0, 0.0))
    """
    bodies = list(bodies)
    mass = float(sum(float(b.mass) for b in bodies))
    if mass > 0.0:
        com = sum((float(b.mass) * np.asarray(b.com, dtype=float) for b in bodies), np.zeros(3)) / mass
    else:
        com = np.zeros(3)
    I = np.zeros((3, 3))
    for b in bodies:
        I = I + np.asarray(b.inertia, dtype=float)
        if b.mass:
            I = I + parallel_axis(b.mass, np.asarray(b.com, dtype=float) - com)
    return Body(mass, com, 0.5 * (I + I.T))
