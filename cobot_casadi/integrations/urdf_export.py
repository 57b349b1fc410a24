"""Robot file -> URDF text that ROS (urdfdom, KDL, robot_state_publisher, RViz) and Pinocchio load.

Links and joints
----------------
``base`` (the world frame of the robot file) --fixed ``base_joint`` (the file's ``base``)--> ``link0``
(DH frame 0) --revolute joint 1--> ``link1`` ... --revolute joint n--> ``link<n>`` --fixed
``tool_joint`` (the file's ``tool``)--> ``tool``. The revolute joints carry the robot file's joint
names (``joint<i>`` by default), their limits (position; velocity and effort from ``qd_max`` /
``tau_max``, written as 0 with a comment where the file gives none, since urdfdom requires both) and θ_i = q_i + offset_i (the offset is folded into the joint origin, so the
URDF joint position is q_i itself).

Link frames
-----------
URDF turns a child link about an axis through the child frame's origin, so a link frame must lie on
its joint's axis:

* modified (Craig) DH: joint i turns about z of DH frame i, so link i's frame *is* DH frame i;
  joint origin Rx(α_i) Tx(a_i) Tz(d_i) Rz(offset_i), axis z.
* standard DH: joint i turns about z of DH frame i-1 and DH frame i's origin lies a_i off that axis,
  so link i's frame is DH frame i moved by -a_i along its own x axis (same axes; the same frame when
  a_i = 0): L_i = T_i Tx(-a_i) = T_{i-1} Rz(θ_i) Tz(d_i) Rx(α_i); joint origin
  Tx(a_{i-1}) Rz(offset_i) Tz(d_i) Rx(α_i), axis (0, sin α_i, cos α_i).

:func:`link_in_dh_frame` gives that pose of link i in DH frame i (identity or Tx(-a_i)). Inertials
keep the robot file's values — mass, CoM (moved by +a_i along x where the link frame is), the full
inertia tensor about the CoM in DH frame i's axes, which are the link frame's axes. URDF has no
element for a joint's armature (reflected rotor inertia): a non-zero one is listed in the header
comment only, and a URDF consumer must add it (as :func:`compare_with_pinocchio` does). Visuals are
cylinders along each link's DH segments, a cylinder along each joint axis (the last one ending at
the link origin, like a flange) and a sphere at the tool.

>>> from cobot_casadi.robot import load_robot
>>> text = urdf_text(load_robot("cobot7"))
>>> import xml.etree.ElementTree as ET
>>> root = ET.fromstring(text)
>>> [l.get("name") for l in root.findall("link")][:3], len(root.findall("joint"))
(['base', 'link0', 'link1'], 9)
"""
from __future__ import annotations

import math
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis import reference_pinocchio as pref
from ..analysis.validation import random_states
from ..numeric.rotations import (cos_sin_exact, homogeneous, roll_pitch_yaw_from_rotation,
                                 rotation_from_roll_pitch_yaw)
from ..robot import Frame, Robot, RobotFileError

BASE_LINK = "base"
TOOL_LINK = "tool"
BASE_JOINT = "base_joint"
TOOL_JOINT = "tool_joint"

# Visual sizes as fractions of the robot's reach (sum of |a| and |d|): cobot7 (1.53 m of DH lengths)
# gets links of 2.8 cm radius.
LINK_RADIUS_PER_REACH = 0.018
JOINT_RADIUS_PER_REACH = 0.024
TOOL_RADIUS_PER_REACH = 0.014
MATERIALS = {"link": (0.75, 0.75, 0.78, 1.0), "joint": (0.15, 0.35, 0.75, 1.0), "tool": (0.95, 0.45, 0.1, 1.0)}


def link_name(i: int) -> str:
    """URDF name of the link attached to DH frame i (0..n)."""
    return f"link{i}"


@dataclass(frozen=True)
class Origin:
    """A URDF ``<origin xyz rpy>``: translation, then R = Rz(yaw) Ry(pitch) Rx(roll)."""

    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]

    def matrix(self) -> np.ndarray:
        return homogeneous(rotation_from_roll_pitch_yaw(self.rpy), self.xyz)


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str  # "revolute" or "fixed"
    parent: str
    child: str
    origin: Origin
    axis: tuple[float, float, float] | None = None
    limits: dict | None = None  # lower, upper[, velocity][, effort]


def _frame_origin(frame: Frame, shift_x: float = 0.0) -> Origin:
    """Tx(shift_x) · frame (a robot-file base/tool frame) as an Origin, exactly."""
    x, y, z = frame.xyz
    return Origin((shift_x + x, y, z), tuple(frame.rpy))


def link_in_dh_frame(robot: Robot, i: int) -> np.ndarray:
    """4x4 pose of URDF link i in DH frame i: Tx(-a_i) for standard DH (i >= 1), else identity."""
    T = np.eye(4)
    if robot.dh == "standard" and i >= 1:
        T[0, 3] = -robot.joints[i - 1].a
    return T


# ---- the tree --------------------------------------------------------------------------------


def _a_prev(robot: Robot, i: int) -> float:
    """Standard DH: x offset of DH frame i-1 from link i-1's frame (a_{i-1}; 0 for frame 0)."""
    return robot.joints[i - 2].a if i >= 2 else 0.0


def joint_origin(robot: Robot, i: int) -> Origin:
    """Origin of revolute joint i (1..n) in link i-1 (see the module docstring)."""
    j = robot.joints[i - 1]
    if robot.dh == "standard":  # Tx(a_{i-1}) Rz(offset) Tz(d) Rx(alpha)
        return Origin((_a_prev(robot, i), 0.0, j.d), (j.alpha, 0.0, j.offset))
    ca_, sa = cos_sin_exact(j.alpha)  # Rx(alpha) Tx(a) Tz(d) Rz(offset)
    xyz = (j.a, -sa * j.d, ca_ * j.d)
    if j.offset == 0.0:
        return Origin(xyz, (j.alpha, 0.0, 0.0))
    R = rotation_from_roll_pitch_yaw((j.alpha, 0.0, 0.0)) @ rotation_from_roll_pitch_yaw((0.0, 0.0, j.offset))  # Rx(α) Rz(offset)
    return Origin(xyz, roll_pitch_yaw_from_rotation(R))


def joint_axis(robot: Robot, i: int) -> tuple[float, float, float]:
    """Axis of revolute joint i in link i's frame."""
    if robot.dh == "modified":
        return (0.0, 0.0, 1.0)
    ca_, sa = cos_sin_exact(robot.joints[i - 1].alpha)
    return (0.0, sa, ca_)


def tool_origin(robot: Robot) -> Origin:
    """Origin of the fixed tool joint in link n."""
    shift = robot.joints[-1].a if robot.dh == "standard" else 0.0
    return _frame_origin(robot.tool, shift)


def joints(robot: Robot) -> list[UrdfJoint]:
    """The URDF joints, root first: base_joint, the n revolute joints, tool_joint."""
    out = [UrdfJoint(BASE_JOINT, "fixed", BASE_LINK, link_name(0), _frame_origin(robot.base))]
    for i, j in enumerate(robot.joints, start=1):
        # urdfdom requires effort and velocity: 0 (with an XML comment) where the file gives none
        limits = {"lower": j.q_min, "upper": j.q_max, "effort": j.tau_max or 0.0, "velocity": j.qd_max or 0.0}
        out.append(
            UrdfJoint(
                j.name or f"joint{i}", "revolute", link_name(i - 1), link_name(i),
                joint_origin(robot, i), joint_axis(robot, i), limits,
            )
        )
    out.append(UrdfJoint(TOOL_JOINT, "fixed", link_name(robot.n), TOOL_LINK, tool_origin(robot)))
    names = [u.name for u in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise RobotFileError(f"{robot.source}: joint names clash with the URDF's own joints: {', '.join(dup)}")
    return out


def segments(robot: Robot, i: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Straight pieces (start, end) in link i's frame from its origin to the next joint's origin
    (or the tool), along the DH translations, for the visuals."""
    if i < robot.n:
        nxt = robot.joints[i]
        if robot.dh == "standard":  # Tx(a_i) then Tz(d_{i+1}) (Rz(offset) leaves z alone)
            a = _a_prev(robot, i + 1)
            pts = [(0.0, 0.0, 0.0), (a, 0.0, 0.0), (a, 0.0, nxt.d)]
        else:  # Rx(alpha_{i+1}) Tx(a_{i+1}) Tz(d_{i+1})
            ca_, sa = cos_sin_exact(nxt.alpha)
            pts = [(0.0, 0.0, 0.0), (nxt.a, 0.0, 0.0), (nxt.a, -sa * nxt.d, ca_ * nxt.d)]
    else:
        shift = robot.joints[-1].a if robot.dh == "standard" else 0.0
        pts = [(0.0, 0.0, 0.0), (shift, 0.0, 0.0), tool_origin(robot).xyz]
    arr = [np.array(p, dtype=float) for p in pts]
    return [(p0, p1) for p0, p1 in zip(arr, arr[1:]) if np.linalg.norm(p1 - p0) > 1e-9]


def reach(robot: Robot) -> float:
    """Sum of the DH lengths and the tool offset: the scale of the visuals."""
    return sum(abs(j.a) + abs(j.d) for j in robot.joints) + float(np.linalg.norm(robot.tool.xyz))


# ---- XML -------------------------------------------------------------------------------------


def _num(x: float) -> str:
    x = float(x)
    return "0" if x == 0.0 else repr(x)


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _origin_el(parent: ET.Element, origin: Origin) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(origin.xyz), rpy=_vec(origin.rpy))


def _direction_rpy(u: np.ndarray) -> tuple[float, float, float]:
    """rpy of a rotation taking z onto the unit vector u: Rz(atan2(u_y, u_x)) Ry(acos(u_z))."""
    pitch = math.acos(max(-1.0, min(1.0, float(u[2]))))
    yaw = math.atan2(float(u[1]), float(u[0])) if abs(math.sin(pitch)) > 1e-12 else 0.0
    return (0.0, pitch, yaw)


def _visual(link: ET.Element, origin: Origin, geometry: str, material: str, **size) -> None:
    v = ET.SubElement(link, "visual")
    _origin_el(v, origin)
    g = ET.SubElement(v, "geometry")
    ET.SubElement(g, geometry, **{k: _num(x) for k, x in size.items()})
    ET.SubElement(v, "material", name=material)


def _cylinder_between(link: ET.Element, p0: np.ndarray, p1: np.ndarray, radius: float, material: str) -> None:
    d = p1 - p0
    length = float(np.linalg.norm(d))
    mid = 0.5 * (p0 + p1)
    _visual(link, Origin(tuple(mid), _direction_rpy(d / length)), "cylinder", material, radius=radius, length=length)


def urdf_text(robot: Robot) -> str:
    """The URDF of `robot` as text (deterministic; see the module docstring)."""
    scale = reach(robot)
    r_link, r_joint, r_tool = (k * scale for k in (LINK_RADIUS_PER_REACH, JOINT_RADIUS_PER_REACH, TOOL_RADIUS_PER_REACH))
    root = ET.Element("robot", name=robot.name)
    root.append(ET.Comment(
        f" generated by cobot-casadi from {robot.source} (sha256 {robot.source_sha256}); {robot.dh} DH. "
        f"Link i is attached to DH frame i ({'the same frame' if robot.dh == 'modified' else 'same axes, moved by -a_i along x onto joint i axis'}); "
        "inertials: mass, CoM and inertia about the CoM in DH frame i axes. "
        + (f"URDF has no element for the joints' armature (reflected rotor inertia, kg m^2), so it is "
           f"listed here only, joints 1..{robot.n}: {_vec(robot.armature)} " if np.any(robot.armature) else "")
    ))
    for name, rgba in MATERIALS.items():
        m = ET.SubElement(root, "material", name=name)
        ET.SubElement(m, "color", rgba=_vec(rgba))

    ET.SubElement(root, "link", name=BASE_LINK)
    for i in range(robot.n + 1):
        link = ET.SubElement(root, "link", name=link_name(i))
        if i >= 1:
            j = robot.joints[i - 1]
            shift = -link_in_dh_frame(robot, i)[0, 3]
            inertial = ET.SubElement(link, "inertial")
            _origin_el(inertial, Origin((j.com[0] + shift, j.com[1], j.com[2]), (0.0, 0.0, 0.0)))
            ET.SubElement(inertial, "mass", value=_num(j.mass))
            xx, yy, zz, xy, xz, yz = j.inertia
            ET.SubElement(inertial, "inertia", ixx=_num(xx), ixy=_num(xy), ixz=_num(xz), iyy=_num(yy), iyz=_num(yz), izz=_num(zz))
            # the joint, drawn along its axis (the last one ends at the link origin, like a flange)
            axis = np.array(joint_axis(robot, i))
            end = 0.0 if i == robot.n else r_joint
            _cylinder_between(link, (end - 2 * r_joint) * axis, end * axis, r_joint, "joint")
        else:  # a plinth under DH frame 0
            _visual(link, Origin((0.0, 0.0, -0.5 * r_joint), (0.0, 0.0, 0.0)), "cylinder", "joint", radius=2 * r_joint, length=r_joint)
        for p0, p1 in segments(robot, i):
            _cylinder_between(link, p0, p1, r_link, "link")
    tool = ET.SubElement(root, "link", name=TOOL_LINK)
    _visual(tool, Origin((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "sphere", "tool", radius=r_tool)

    for u in joints(robot):
        el = ET.SubElement(root, "joint", name=u.name, type=u.kind)
        _origin_el(el, u.origin)
        ET.SubElement(el, "parent", link=u.parent)
        ET.SubElement(el, "child", link=u.child)
        if u.axis is not None:
            ET.SubElement(el, "axis", xyz=_vec(u.axis))
        if u.limits is not None:
            ET.SubElement(el, "limit", **{k: _num(v) for k, v in u.limits.items()})
            missing = [k for k in ("effort", "velocity") if u.limits[k] == 0.0]
            if missing:
                el.append(ET.Comment(f" {' and '.join(missing)} not given in the robot file: 0 means unknown "))
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def revolute_joint_names(robot: Robot) -> list[str]:
    """Names of the revolute joints in order (the JointState ``name`` field)."""
    return [j.name or f"joint{i}" for i, j in enumerate(robot.joints, start=1)]


# ---- checks (the `urdf --check` command and tests/test_urdf.py) ------------------------------

# Pinocchio loading the URDF vs the robot file's generated code: both are double-precision
# evaluations of the same model, differing in operation order and in cos(π/2) = 6e-17 from the
# rpy text; the bound is absolute (gravity torques are ~1e2 N·m, so ~1e-14 relative).
TOL_URDF = 1e-12


def check_urdf(text: str) -> tuple[bool, str]:
    """Run urdfdom's ``check_urdf`` (Debian liburdfdom-tools) on URDF text: (accepted, its output).

    Raises FileNotFoundError when check_urdf is not installed.
    """
    exe = shutil.which("check_urdf")
    if exe is None:
        raise FileNotFoundError("check_urdf not installed (Debian: apt-get install liburdfdom-tools)")
    with tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False) as f:
        f.write(text)
    try:
        res = subprocess.run([exe, f.name], capture_output=True, text=True, timeout=60)
    finally:
        Path(f.name).unlink()
    ok = res.returncode == 0 and "Successfully Parsed XML" in res.stdout
    return ok, (res.stdout + res.stderr).strip()


def compare_with_pinocchio(robot: Robot, model, n_states: int = 100, seed: int = 11) -> dict[str, float]:
    """Worst |ours - Pinocchio(URDF)| over seeded states for T, J, M, g, C, tau, every link frame
    (via :func:`link_in_dh_frame`) and the position limits. `model` is a
    :class:`cobot_casadi.runtime.Model` of `robot` ("c" or "casadi")."""
    import pinocchio as pin  # optional (PyPI `pin`): only this check needs it

    pm = pin.buildModelFromXML(urdf_text(robot))
    pm.gravity = pin.Motion(np.array(robot.gravity, dtype=float), np.zeros(3))
    pm.armature = robot.armature.copy()  # not in URDF (see the file's comment): set as a URDF user must
    if pm.nq != robot.n or pm.nv != robot.n:
        raise ValueError(f"Pinocchio read {pm.nq} joints from the URDF, the robot file has {robot.n}")
    tool = pm.getFrameId(TOOL_LINK)
    frame_ids = [pm.getFrameId(link_name(i)) for i in range(robot.n + 1)]
    worst: dict[str, float] = {}

    def upd(key, a, b):
        worst[key] = max(worst.get(key, 0.0), float(np.max(np.abs(np.asarray(a) - np.asarray(b)))))

    for st in random_states(robot, n_states, seed=seed):
        ref = pref.evaluate(pm, tool, st.q, st.qd, st.qdd)
        T, J = model.fk_jac(st.q)
        upd("T", T, ref["T"])
        upd("J", J, ref["J"])
        upd("M", model.mass(st.q), ref["M"])
        upd("g", model.gravity(st.q), ref["g"])
        upd("C", model.coriolis(st.q, st.qd), ref["C"])
        upd("tau", model.inverse_dynamics(st.q, st.qd, st.qdd), ref["tau"])
        data = pm.createData()
        pin.framesForwardKinematics(pm, data, st.q)
        F = model.fk_frames(st.q)
        for i, fid in enumerate(frame_ids):
            upd("link frames", F[:, 4 * i : 4 * i + 4] @ link_in_dh_frame(robot, i), data.oMf[fid].homogeneous)
    upd("q limits", pm.lowerPositionLimit, robot.q_min)
    upd("q limits", pm.upperPositionLimit, robot.q_max)
    return worst
