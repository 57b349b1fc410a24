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

from typing import Iterable, NamedTuple

import numpy as np

from .products import matmul
from .rotations import rotation_about_axis, snap_unit_entries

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


def compose(outer: tuple[np.ndarray, np.ndarray], inner: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The pose of C in A from the pose ``outer`` of B in A and ``inner`` of C in B, rotation snapped.

    >>> from cobot_casadi.spatial.rotations import rotation_from_roll_pitch_yaw
    >>> R, p = compose((rotation_from_roll_pitch_yaw((0, 0, np.pi / 2)), np.array([1.0, 0, 0])), (np.eye(3), np.array([1.0, 0, 0])))
    >>> p.tolist()
    [1.0, 1.0, 0.0]
    """
    R1, p1 = outer
    R2, p2 = inner
    return snap_unit_entries(matmul(R1, R2)), matmul(R1, p2) + p1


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
    I = matmul(matmul(R, body.inertia), R.T)
    return Body(float(body.mass), matmul(R, body.com) + np.asarray(p, dtype=float), 0.5 * (I + I.T))


def parallel_axis(mass: float, d: np.ndarray) -> np.ndarray:
    """The tensor m (|d|² E − d dᵀ) a point mass m at offset d adds about the reference point.

    >>> parallel_axis(2.0, np.array([0.0, 0.0, 1.0])).tolist()
    [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]
    """
    d = np.asarray(d, dtype=float)
    return float(mass) * (matmul(d, d) * np.eye(3) - np.outer(d, d))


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


class InertiaAboutOrigin(NamedTuple):
    """A body's inertial parameters about a frame's origin, in that frame's axes: mass m (kg),
    first moment h = m c (kg m) and inertia I_O (3x3, kg m^2) about the origin. Linear in the
    body, so it also holds the non-physical parameter sets of :func:`regrouped` (m = 0, h ≠ 0)."""
    mass: float
    first_moment: np.ndarray
    inertia: np.ndarray


def about_origin(body: Body) -> InertiaAboutOrigin:
    """``body`` as (m, m c, I_C + m(|c|² E − c cᵀ)) about its frame's origin.

    >>> about_origin(Body(2.0, np.array([0.0, 0.0, 1.0]), np.eye(3))).inertia.tolist()
    [[3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 1.0]]
    """
    m, c = float(body.mass), np.asarray(body.com, dtype=float)
    return InertiaAboutOrigin(m, m * c, np.asarray(body.inertia, dtype=float) + parallel_axis(m, c))


def moved_about_origin(b: InertiaAboutOrigin, R: np.ndarray, p: np.ndarray) -> InertiaAboutOrigin:
    """``b`` given about the origin of frame B, about the origin of frame A where B has the pose
    (R, p): u = R h, h' = u + m p, I' = R I Rᵀ + m(|p|² E − p pᵀ) + 2(p·u) E − u pᵀ − p uᵀ. Each
    diagonal entry is summed over the two other axes, so a parameter that cancels is an exact 0.

    >>> b = moved_about_origin(InertiaAboutOrigin(1.0, np.zeros(3), np.zeros((3, 3))), np.eye(3), np.array([0.0, 2.0, 0.0]))
    >>> b.first_moment.tolist(), inertia_six(b.inertia)
    ([0.0, 2.0, 0.0], (4.0, 0.0, 4.0, 0.0, 0.0, 0.0))
    """
    R, p = np.asarray(R, dtype=float), np.asarray(p, dtype=float)
    m, u = float(b.mass), matmul(R, b.first_moment)
    I = matmul(matmul(R, b.inertia), R.T)
    out = np.zeros((3, 3))
    for r in range(3):
        for c in range(3):
            if r == c:
                j, k = (r + 1) % 3, (r + 2) % 3
                out[r, r] = I[r, r] + m * (p[j] * p[j] + p[k] * p[k]) + 2.0 * (p[j] * u[j] + p[k] * u[k])
            else:
                out[r, c] = 0.5 * (I[r, c] + I[c, r]) - m * p[r] * p[c] - (u[r] * p[c] + p[r] * u[c])
    return InertiaAboutOrigin(m, u + m * p, out)


def added(a: InertiaAboutOrigin, b: InertiaAboutOrigin) -> InertiaAboutOrigin:
    """Two parameter sets about the same origin, summed (one rigid body)."""
    return InertiaAboutOrigin(a.mass + b.mass, a.first_moment + b.first_moment, a.inertia + b.inertia)
