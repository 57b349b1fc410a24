"""Independent plain-NumPy reference for kinematics and rigid-body dynamics of a :class:`Robot`.

This module is the numerical oracle that the CasADi builders (and their generated C) are tested
against.  It deliberately shares **no code** with the rest of the package except the frozen
``Robot`` data object: it has its own DH matrices, its own rpy rotation, its own Jacobian
(propagated as spatial velocities through the chain, not the textbook ``z × (p - p_i)``
columns) and its own recursive Newton-Euler algorithm in link frames.  A mistake in a shared
helper would otherwise show up identically in the implementation and in its reference, and the
tests comparing them would pass while both are wrong.  It does not import casadi.

Conventions (the same as :mod:`cobot_casadi.robot`)
---------------------------------------------------
A robot read from a DH table is computed from its DH rows (``robot.dh_rows``, ``robot.dh_tool``),
not from the joints the package converts them into, so that the conversion is checked too; any
other robot from its URDF-style joints (``origin``, ``axis``, type), with rotations about arbitrary
axes by Rodrigues' formula (the package aligns axes with z instead).

* ``dh = "standard"``: A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i); joint i turns about the z axis of
  DH frame i-1.
* ``dh = "modified"`` (Craig): A_i = Rx(α) Tx(a) Rz(θ_i) Tz(d_i), with a, α the values printed on
  joint i's row; joint i turns about the z axis of DH frame i.
* θ_i = q_i + offset_i.  Link i is rigidly attached to DH frame i; its centre of mass ``com`` and
  its inertia tensor (about the CoM) are expressed in the axes of DH frame i.
* World -> DH frame 0 is ``robot.base``; DH frame n -> tool is ``robot.dh_tool``; both are
  xyz + rpy with R = Rz(yaw) Ry(pitch) Rx(roll).
* General joints: link i = link i−1 · origin_i · Rot(axis_i, q_i) (revolute, continuous) or
  · Trans(axis_i q_i) (prismatic); the inertial of link i in link i's frame; tool in link n.
* ``gravity`` is given in the root link's frame (DH frame 0).
* Twists and Jacobian rows are ordered [v; ω] (linear first), in world axes, at the tool origin.
* Units: m, rad, kg, kg·m², s, N·m.

Functions take 1-D arrays q, qd, qdd of length ``robot.n`` and return plain ``numpy.ndarray``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robot import Robot

__all__ = [
    "frame_transforms",
    "tool_transform",
    "geometric_jacobian",
    "rnea",
    "mass_matrix",
    "gravity_vector",
    "bias",
]

_EZ = np.array([0.0, 0.0, 1.0])


# ---------------------------------------------------------------------------------------------
# Elementary homogeneous transforms
# ---------------------------------------------------------------------------------------------


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


def _hrot_x(angle: float) -> np.ndarray:
    return _homogeneous(_rot_x(angle), np.zeros(3))


def _hrot_z(angle: float) -> np.ndarray:
    return _homogeneous(_rot_z(angle), np.zeros(3))


def _htrans(x: float, y: float, z: float) -> np.ndarray:
    return _homogeneous(np.eye(3), np.array([x, y, z]))


def _xyz_rpy(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> np.ndarray:
    """4x4 transform of a robot-file frame: translation xyz, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = rpy
    return _homogeneous(_rot_z(yaw) @ _rot_y(pitch) @ _rot_x(roll), np.asarray(xyz, dtype=float))


def _dh_matrix(convention: str, a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """A_i (DH frame i-1 -> DH frame i) as a product of the four elementary transforms."""
    if convention == "standard":
        return _hrot_z(theta) @ _htrans(0.0, 0.0, d) @ _htrans(a, 0.0, 0.0) @ _hrot_x(alpha)
    if convention == "modified":
        return _hrot_x(alpha) @ _htrans(a, 0.0, 0.0) @ _hrot_z(theta) @ _htrans(0.0, 0.0, d)
    raise ValueError(f"unknown DH convention {convention!r}")


def _as_vector(robot: Robot, x, name: str) -> np.ndarray:
    v = np.asarray(x, dtype=float).reshape(-1)
    if v.shape != (robot.n,):
        raise ValueError(f"{name}: expected {robot.n} values, got shape {np.shape(x)}")
    return v


# ---------------------------------------------------------------------------------------------
# Forward kinematics
# ---------------------------------------------------------------------------------------------


def _rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by `angle` about the unit vector `axis` (I + sin θ K + (1 − cos θ) K²)."""
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def _link_transforms(robot: Robot, q: np.ndarray) -> list[np.ndarray]:
    """A_1 .. A_n: link (or DH) frame i-1 -> frame i at configuration q."""
    if robot.dh is not None:
        return [_dh_matrix(robot.dh, r.a, r.alpha, r.d, qi + r.offset) for r, qi in zip(robot.dh_rows, q)]
    out = []
    for j, qi in zip(robot.joints, q):
        origin = _xyz_rpy(j.origin.xyz, j.origin.rpy)
        axis = np.asarray(j.axis, dtype=float)
        if j.type == "prismatic":
            motion = _homogeneous(np.eye(3), axis * qi)
        else:
            motion = _homogeneous(_rodrigues(axis, qi), np.zeros(3))
        out.append(origin @ motion)
    return out


def frame_transforms(robot: Robot, q) -> list[np.ndarray]:
    """World transforms of frames 0..n (n+1 4x4 arrays): DH frames of a DH robot, else the link frames;
    frame 0 is the base transform.

    T_0 = base, T_i = T_{i-1} · A_i(q_i) (see the module docstring).
    """
    q = _as_vector(robot, q, "q")
    frames = [_xyz_rpy(robot.base.xyz, robot.base.rpy)]
    for a_i in _link_transforms(robot, q):
        frames.append(frames[-1] @ a_i)
    return frames


def tool_transform(robot: Robot, q) -> np.ndarray:
    """World -> tool transform (4x4): T_n · tool (the DH table's tool for a DH robot)."""
    tool = robot.dh_tool if robot.dh is not None else robot.tool
    return frame_transforms(robot, q)[-1] @ _xyz_rpy(tool.xyz, tool.rpy)


# ---------------------------------------------------------------------------------------------
# Chain description in link (body) frames, shared by the Jacobian and the RNEA below
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Link:
    """Link i seen from its parent: all vectors in the axes named.

    rot:    rotation of frame i in frame i-1 (3x3).
    pos:    origin of frame i in frame i-1.
    axis:   unit joint axis in frame i axes.
    arm:    vector from a point on the joint axis to the origin of frame i, in frame i axes
            (standard DH: o_i - o_{i-1}; modified DH and general joints: zero, the axis passes through o_i).
    prismatic: the joint slides along the axis instead of turning about it.
    """

    rot: np.ndarray
    pos: np.ndarray
    axis: np.ndarray
    arm: np.ndarray
    prismatic: bool = False


def _chain(robot: Robot, q: np.ndarray) -> list[_Link]:
    links = []
    for k, a_i in enumerate(_link_transforms(robot, q)):
        rot, pos = a_i[:3, :3], a_i[:3, 3]
        if robot.dh == "standard":
            # joint i turns about z of frame i-1, through o_{i-1}
            axis, arm, prismatic = rot.T @ _EZ, rot.T @ pos, False
        elif robot.dh == "modified":
            # joint i turns about z of frame i, through o_i
            axis, arm, prismatic = _EZ.copy(), np.zeros(3), False
        else:
            j = robot.joints[k]
            axis = np.asarray(j.axis, dtype=float) / np.linalg.norm(j.axis)
            arm, prismatic = np.zeros(3), j.type == "prismatic"
        links.append(_Link(rot=rot, pos=pos, axis=axis, arm=arm, prismatic=prismatic))
    return links


def _inertials(robot: Robot) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(mass, CoM, inertia about the CoM) of each link in the frame the chain uses for it."""
    out = []
    for k, j in enumerate(robot.joints):
        if robot.dh is not None:
            r = robot.dh_rows[k]
            xx, yy, zz, xy, xz, yz = r.inertia
            out.append((j.mass, np.asarray(r.com, dtype=float), np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])))
        else:
            out.append((j.mass, np.asarray(j.inertial.com, dtype=float), j.inertial.inertia_matrix))
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b where b is a 3-vector or a 3xk stack of column vectors (a: 3-vector or 3xk)."""
    return np.cross(a, b, axis=0)


# ---------------------------------------------------------------------------------------------
# Jacobian by outward propagation of link twists
# ---------------------------------------------------------------------------------------------


def geometric_jacobian(robot: Robot, q) -> np.ndarray:
    """Geometric Jacobian (6 x n) of the tool: rows [v; ω] in world axes at the tool origin.

    Computed without any ``z_i × (p - p_i)`` formula: the twist of every link, expressed in its
    own DH frame at its own origin, is propagated outward with the joint-rate vector left
    symbolic as the n columns of a 3 x n matrix (column k = unit rate on joint k):

        ω_i = R_iᵀ ω_{i-1} + axis_i e_iᵀ
        v_i = R_iᵀ (v_{i-1} + ω_{i-1} × p_i) + (axis_i × arm_i) e_iᵀ

    then moved rigidly to the tool frame and rotated to world axes.
    """
    q = _as_vector(robot, q, "q")
    n = robot.n
    tool_frame = robot.dh_tool if robot.dh is not None else robot.tool
    base = _xyz_rpy(robot.base.xyz, robot.base.rpy)
    tool = _xyz_rpy(tool_frame.xyz, tool_frame.rpy)

    omega = np.zeros((3, n))  # angular velocity of the current link, its own axes
    vel = np.zeros((3, n))  # velocity of the current link's origin, its own axes
    rot_world = base[:3, :3].copy()
    for k, link in enumerate(_chain(robot, q)):
        vel = link.rot.T @ (vel + _cross(omega, link.pos[:, None]))
        omega = link.rot.T @ omega
        if link.prismatic:
            vel[:, k] += link.axis
        else:
            omega[:, k] += link.axis
            vel[:, k] += np.cross(link.axis, link.arm)
        rot_world = rot_world @ link.rot

    # rigid move from frame n to the tool origin (tool offset given in frame n axes)
    vel_tool = vel + _cross(omega, tool[:3, 3][:, None])
    return np.vstack([rot_world @ vel_tool, rot_world @ omega])


# ---------------------------------------------------------------------------------------------
# Recursive Newton-Euler in link frames
# ---------------------------------------------------------------------------------------------


def rnea(robot: Robot, q, qd, qdd, gravity=None) -> np.ndarray:
    """Inverse dynamics τ = M(q) qdd + C(q, qd) qd + g(q) by recursive Newton-Euler.

    Outward pass (link i, every vector in frame i axes): angular velocity ω_i and acceleration ω̇_i,
    linear acceleration of the origin o_i and of the CoM. Gravity enters as an upward acceleration
    -g of the root. Inward pass: force f_i and moment n_i (about o_i) exerted on link i by link
    i-1; τ_i is the component along joint i's axis of the moment (revolute; standard DH: axis
    z_{i-1} through o_{i-1}, modified DH: z_i through o_i, general: the joint's axis through o_i)
    or of the force (prismatic), plus the joint's armature times q̈_i.

    Args:
        robot: the robot model.
        q, qd, qdd: joint positions, rates, accelerations, length n.
        gravity: gravitational acceleration in the root link's frame (3,), default ``robot.gravity``;
            pass zeros to switch gravity off.

    Returns:
        Joint torques (forces) τ, shape (n,).
    """
    q = _as_vector(robot, q, "q")
    qd = _as_vector(robot, qd, "qd")
    qdd = _as_vector(robot, qdd, "qdd")
    g_root = np.asarray(robot.gravity if gravity is None else gravity, dtype=float).reshape(3)

    links = _chain(robot, q)
    inertials = _inertials(robot)

    # Frame 0 (fixed root): at rest, accelerating upward by -g to account for gravity.
    omega = np.zeros(3)
    omega_dot = np.zeros(3)
    acc = -g_root

    forces: list[np.ndarray] = []  # resultant inertial force of link i (F = m a_c), frame i
    moments: list[np.ndarray] = []  # resultant inertial moment about the CoM of link i, frame i
    for (mass, com, inertia), link, qd_i, qdd_i in zip(inertials, links, qd, qdd):
        rt = link.rot.T
        omega_parent = rt @ omega  # parent's angular velocity, in frame i axes
        if link.prismatic:
            omega_new, omega_dot_new = omega_parent, rt @ omega_dot
        else:
            omega_new = omega_parent + link.axis * qd_i
            omega_dot_new = rt @ omega_dot + link.axis * qdd_i + np.cross(omega_parent, link.axis * qd_i)
        if robot.dh == "standard":
            # o_{i-1} is on joint i's axis, hence a point of link i: move rigidly with link i
            arm = link.arm
            acc = rt @ acc + np.cross(omega_dot_new, arm) + np.cross(omega_new, np.cross(omega_new, arm))
        else:
            # o_i is on joint i's axis: the parent's point there, plus the slide of a prismatic joint
            p = link.pos
            acc = rt @ (acc + np.cross(omega_dot, p) + np.cross(omega, np.cross(omega, p)))
            if link.prismatic:
                acc = acc + 2.0 * np.cross(omega_parent, link.axis * qd_i) + link.axis * qdd_i
        omega, omega_dot = omega_new, omega_dot_new

        acc_com = acc + np.cross(omega_dot, com) + np.cross(omega, np.cross(omega, com))
        forces.append(mass * acc_com)
        moments.append(inertia @ omega_dot + np.cross(omega, inertia @ omega))

    tau = np.zeros(robot.n)
    f_child = np.zeros(3)  # force exerted on link i+1 by link i, in frame i+1 axes
    n_child = np.zeros(3)  # its moment about o_{i+1}, in frame i+1 axes
    rot_child = np.eye(3)
    pos_child = np.zeros(3)
    for i in range(robot.n - 1, -1, -1):
        link, com = links[i], inertials[i][1]
        f_out = rot_child @ f_child  # in frame i axes
        f = forces[i] + f_out
        n = moments[i] + np.cross(com, forces[i]) + rot_child @ n_child + np.cross(pos_child, f_out)
        if robot.dh == "standard":
            # moment about o_{i-1}, along z_{i-1}
            tau[i] = _EZ @ (link.rot @ (n + np.cross(link.arm, f)))
        elif link.prismatic:
            tau[i] = link.axis @ f
        else:
            tau[i] = link.axis @ n
        f_child, n_child = f, n
        rot_child, pos_child = link.rot, link.pos
    return tau + robot.armature * qdd  # the rotors' own inertia torques (armature)


def mass_matrix(robot: Robot, q) -> np.ndarray:
    """Joint-space inertia matrix M(q) (n x n): column k = rnea(q, 0, e_k) without gravity."""
    q = _as_vector(robot, q, "q")
    zero = np.zeros(robot.n)
    no_gravity = np.zeros(3)
    return np.column_stack(
        [rnea(robot, q, zero, np.eye(robot.n)[k], gravity=no_gravity) for k in range(robot.n)]
    )


def gravity_vector(robot: Robot, q, gravity=None) -> np.ndarray:
    """Gravity torques g(q) = rnea(q, 0, 0) with ``gravity`` (default robot.gravity), shape (n,)."""
    zero = np.zeros(robot.n)
    return rnea(robot, q, zero, zero, gravity=gravity)


def bias(robot: Robot, q, qd) -> np.ndarray:
    """Velocity-product torques C(q, qd) qd = rnea(q, qd, 0) without gravity, shape (n,)."""
    return rnea(robot, q, qd, np.zeros(robot.n), gravity=np.zeros(3))
