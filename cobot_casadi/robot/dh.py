"""A DH table converted exactly into the general joint model (:mod:`.model`).

Standard DH (the paper's eq. 1), A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i), θ_i = q_i + offset_i:
joint i turns about z of DH frame i−1. Its link frame is taken as DH frame i−1 turned by θ_i
(z = the joint axis, origin on it), so that DH frame i = link i · F_i with the constant
F_i = Tz(d_i) Tx(a_i) Rx(α_i). Hence

* origin of joint i in link i−1 = F_{i−1} · Rz(offset_i)  (F_0 = identity: link 0 = DH frame 0),
* link i's CoM and inertia, given in DH frame i, are moved into link i's frame by F_i,
* the named frame ``dh<i>`` is F_i in link i (``dh0`` = the root link), the tool is F_n · tool.

Modified DH (Craig), A_i = Rx(α_i) Tx(a_i) Rz(θ_i) Tz(d_i) = Rx(α_i) Tx(a_i) Tz(d_i) Rz(offset_i) · Rz(q_i)
(Rz and Tz commute): link i's frame is DH frame i, so the origin of joint i is
Rx(α_i) Tx(a_i) Tz(d_i) Rz(offset_i), the inertials stay as given, ``dh<i>`` is link i itself.

Right angles stay exact (α = ±π/2 gives exact zeros and ones), so the generated code of a DH robot
is the same arithmetic as before the general model.

>>> from cobot_casadi.robot.model import DHRow, Frame
>>> row = DHRow(a=0.1, alpha=1.5707963267948966, d=0.2, offset=0.0, com=(0.0, 0.0, 0.05), inertia=(1e-3,) * 3 + (0.0,) * 3)
>>> joints, frames, tool = dh_joints("standard", [row, row], [dict(mass=1.0)] * 2, Frame())
>>> joints[1].origin.xyz, frames[1].origin.xyz, tool.xyz
((0.1, 0.0, 0.2), (0.1, 0.0, 0.2), (0.1, 0.0, 0.2))
"""
from __future__ import annotations

import numpy as np

from ..spatial.products import matmul
from ..spatial.rotations import cos_sin_exact, homogeneous, snap_unit_entries, xyz_rpy_from_transform
from .model import DHRow, Frame, Inertial, Joint, LinkFrame


def _rx(alpha: float) -> np.ndarray:
    c, s = cos_sin_exact(alpha)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(theta: float) -> np.ndarray:
    c, s = cos_sin_exact(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _frame(T: np.ndarray) -> Frame:
    xyz, rpy = xyz_rpy_from_transform(T)
    return Frame(xyz=xyz, rpy=rpy)


def _standard_F(row: DHRow) -> np.ndarray:
    """F = Tz(d) Tx(a) Rx(α): DH frame i in link i's frame (standard DH)."""
    return homogeneous(_rx(row.alpha), [row.a, 0.0, row.d])


def _moved(T: np.ndarray, row: DHRow) -> tuple[tuple, tuple]:
    """CoM and inertia tensor of a link given in DH frame coordinates, expressed through T."""
    c = matmul(T[:3, :3], row.com) + T[:3, 3]
    xx, yy, zz, xy, xz, yz = row.inertia
    I = matmul(matmul(T[:3, :3], [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]), T[:3, :3].T)
    return tuple(float(x) for x in c), (float(I[0, 0]), float(I[1, 1]), float(I[2, 2]), float(I[0, 1]), float(I[0, 2]),
                                       float(I[1, 2]))


def dh_joints(convention: str, rows, extras, tool: Frame) -> tuple[tuple[Joint, ...], tuple[LinkFrame, ...], Frame]:
    """Joints, named frames ``dh0..dhn`` and the tool (in link n) of a DH table.

    `extras[i]` holds joint i's other keys (mass, q_min, q_max, qd_max, tau_max, armature, name)."""
    joints, frames = [], [LinkFrame("dh0", 0)]
    prev_F = np.eye(4)
    for i, (row, ex) in enumerate(zip(rows, extras), start=1):
        if convention == "standard":
            origin = matmul(prev_F, homogeneous(_rz(row.offset), [0.0, 0.0, 0.0]))
            F = _standard_F(row)
            com, inertia = _moved(F, row)
            frames.append(LinkFrame(f"dh{i}", i, _frame(F)))
            prev_F = F
        else:
            ca, sa = cos_sin_exact(row.alpha)
            origin = homogeneous(snap_unit_entries(matmul(_rx(row.alpha), _rz(row.offset))), [row.a, -sa * row.d, ca * row.d])
            com, inertia = tuple(row.com), tuple(row.inertia)
            frames.append(LinkFrame(f"dh{i}", i))
        joints.append(Joint(name=ex.get("name") or f"joint{i}", type="revolute", origin=_frame(origin), axis=(0.0, 0.0, 1.0),
                            inertial=Inertial(mass=ex["mass"], com=com, inertia=inertia), link=f"link{i}",
                            q_min=ex.get("q_min"), q_max=ex.get("q_max"), qd_max=ex.get("qd_max"),
                            tau_max=ex.get("tau_max"), armature=ex.get("armature", 0.0)))
    if convention == "standard":
        tool = _frame(matmul(prev_F, tool.matrix))
    return tuple(joints), tuple(frames), tool
