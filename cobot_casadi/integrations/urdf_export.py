"""Robot file -> URDF text that ROS (urdfdom, KDL, robot_state_publisher, RViz) and Pinocchio load.

Links and joints
----------------
The root link (``Robot.root``; ``link0`` for a DH table) is the URDF's root, or the child of a link
``world`` through a fixed ``world_joint`` when the file has a ``base`` transform. Every joint keeps
its name, type (revolute, continuous, prismatic), origin, axis and limits (position; velocity and
effort from ``qd_max`` / ``tau_max``, written as 0 with a comment where the file gives none, since
urdfdom requires both) and joins the previous link to its own link (``Joint.link``). Every named
frame that is not a link of the chain (a DH table's frames ``dh<i>``, links folded into a moving
link) is a massless link on a fixed joint ``<name>_joint``, and the tool frame is the link
``tool`` (``tool_frame`` if that name is taken) on ``tool_joint``, unless a named frame of a general
robot already sits at the tool's pose on the last link (an imported robot's tip), which is then the tool link.
So every column of
``<robot>_fk_frames`` is the URDF link of the same name (:func:`frame_links`).

Inertials are the links' own (mass, CoM, inertia about the CoM in link axes). URDF has no element
for a joint's armature (reflected rotor inertia): a non-zero one is listed in the header comment
only, and a URDF consumer must add it (as :func:`compare_with_pinocchio` does). Visuals are
cylinders from each link's origin to the next joint's origin, a cylinder along each joint axis and
a sphere at the tool.

>>> from cobot_casadi.robot import load_robot
>>> text = urdf_text(load_robot("cobot7"))
>>> import xml.etree.ElementTree as ET
>>> root = ET.fromstring(text)
>>> [l.get("name") for l in root.findall("link")][:3], len(root.findall("joint"))
(['link0', 'link1', 'link2'], 16)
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
from ..robot import Frame, Robot, RobotFileError
from ..spatial.rotations import homogeneous, rigid_inverse, rotation_about_axis

WORLD_LINK = "world"
WORLD_JOINT = "world_joint"
TOOL_LINK = "tool"
TOOL_JOINT = "tool_joint"
# Visual sizes as fractions of the robot's reach (the sum of its offsets).
LINK_RADIUS_PER_REACH = 0.018
JOINT_RADIUS_PER_REACH = 0.024
TOOL_RADIUS_PER_REACH = 0.014
MATERIALS = {"link": (0.75, 0.75, 0.78, 1.0), "joint": (0.15, 0.35, 0.75, 1.0), "tool": (0.95, 0.45, 0.1, 1.0)}


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str  # revolute, continuous, prismatic or fixed
    parent: str
    child: str
    origin: Frame
    axis: tuple[float, float, float] | None = None
    limits: dict | None = None  # lower, upper (not for continuous), effort, velocity


def link_names(robot: Robot) -> list[str]:
    """The URDF link of each robot link 0..n: the root, then every joint's link."""
    return [robot.root] + [j.link for j in robot.joints]


def urdf_root(robot: Robot) -> str:
    """The URDF's root link: ``world`` when the robot has a base transform, else the robot's root link."""
    return robot.root if robot.base == Frame() else WORLD_LINK


def _tool_frame(robot: Robot):
    """A named frame on the last link at the tool's pose (an imported robot's tip link), or None
    (always for a DH table, whose frames are DH frames, not tools)."""
    if robot.dh is not None:
        return None
    for f in robot.frames:
        if f.link == robot.n and np.array_equal(f.origin.matrix, robot.tool.matrix):
            return f
    return None


def tool_link(robot: Robot) -> str:
    """The URDF link of the tool frame: the named frame at the tool's pose if there is one (so that
    an imported robot's tip keeps its name), else ``tool`` (``tool_frame`` if that name is taken)."""
    same = _tool_frame(robot)
    if same is not None:
        return same.name
    taken = set(link_names(robot)) | {f.name for f in robot.frames}
    return TOOL_LINK if TOOL_LINK not in taken else "tool_frame"


def _extra_frames(robot: Robot) -> list:
    """The named frames that are not links of the chain (exported as fixed, massless links)."""
    links = link_names(robot)
    return [f for f in robot.frames if not (f.name == links[f.link] and f.origin == Frame())]


def frame_links(robot: Robot) -> list[str]:
    """The URDF link of every column of ``<robot>_fk_frames`` (the named frames, then the tool)."""
    return [f.name for f in robot.frames] + [tool_link(robot)]


def joints(robot: Robot) -> list[UrdfJoint]:
    """The URDF joints, root first: world_joint (if any), the robot's joints, the frames' fixed joints, tool_joint."""
    links = link_names(robot)
    out = [] if robot.base == Frame() else [UrdfJoint(WORLD_JOINT, "fixed", WORLD_LINK, robot.root, robot.base)]
    for i, j in enumerate(robot.joints, start=1):
        # urdfdom requires effort and velocity: 0 (with an XML comment) where the file gives none
        limits = {"effort": j.tau_max or 0.0, "velocity": j.qd_max or 0.0}
        if not j.continuous:
            limits = {"lower": j.q_min, "upper": j.q_max, **limits}
        out.append(UrdfJoint(j.name, j.type, links[i - 1], j.link, j.origin, j.axis, limits))
    for f in _extra_frames(robot):
        out.append(UrdfJoint(f"{f.name}_joint", "fixed", links[f.link], f.name, f.origin))
    if _tool_frame(robot) is None:
        out.append(UrdfJoint(TOOL_JOINT, "fixed", links[-1], tool_link(robot), robot.tool))
    names = [u.name for u in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    child = [u.child for u in out] + [urdf_root(robot)]
    dup_links = sorted({n for n in child if child.count(n) > 1})
    if dup or dup_links:
        raise RobotFileError(f"{robot.source}: names clash in the URDF: {', '.join(dup + dup_links)}")
    return out


def _next_points(robot: Robot, i: int) -> list[np.ndarray]:
    """Where link i's visual cylinders go, in link i's frame: the origins of the joints it carries
    (the next joint, the tool) and of the frames folded into it."""
    pts = [np.asarray(robot.joints[i].origin.xyz, dtype=float)] if i < robot.n else [np.asarray(robot.tool.xyz, dtype=float)]
    pts += [np.asarray(f.origin.xyz, dtype=float) for f in _extra_frames(robot) if f.link == i and robot.dh is None]
    return [p for p in pts if np.linalg.norm(p) > 1e-9]


def reach(robot: Robot) -> float:
    """The scale of the visuals: the robot's reach bound."""
    return max(robot.reach_bound, 1e-3)


# ---- XML -------------------------------------------------------------------------------------


def _num(x: float) -> str:
    x = float(x)
    return "0" if x == 0.0 else repr(x)


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def _origin_el(parent: ET.Element, origin: Frame) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(origin.xyz), rpy=_vec(origin.rpy))


def _direction_rpy(u: np.ndarray) -> tuple[float, float, float]:
    """rpy of a rotation taking z onto the unit vector u: Rz(atan2(u_y, u_x)) Ry(acos(u_z))."""
    pitch = math.acos(max(-1.0, min(1.0, float(u[2]))))
    yaw = math.atan2(float(u[1]), float(u[0])) if abs(math.sin(pitch)) > 1e-12 else 0.0
    return (0.0, pitch, yaw)


def _visual(link: ET.Element, origin: Frame, geometry: str, material: str, **size) -> None:
    v = ET.SubElement(link, "visual")
    _origin_el(v, origin)
    g = ET.SubElement(v, "geometry")
    ET.SubElement(g, geometry, **{k: _num(x) for k, x in size.items()})
    ET.SubElement(v, "material", name=material)


def _cylinder_between(link: ET.Element, p0: np.ndarray, p1: np.ndarray, radius: float, material: str) -> None:
    d = p1 - p0
    length = float(np.linalg.norm(d))
    mid = 0.5 * (p0 + p1)
    _visual(link, Frame(tuple(float(x) for x in mid), _direction_rpy(d / length)), "cylinder", material, radius=radius,
            length=length)


def urdf_text(robot: Robot) -> str:
    """The URDF of `robot` as text (deterministic; see the module docstring)."""
    scale = reach(robot)
    r_link, r_joint, r_tool = (k * scale for k in (LINK_RADIUS_PER_REACH, JOINT_RADIUS_PER_REACH, TOOL_RADIUS_PER_REACH))
    root = ET.Element("robot", name=robot.name)
    origin = f"{robot.dh} DH table" if robot.dh else "robot file"
    root.append(ET.Comment(
        f" generated by cobot-casadi from the {origin} {Path(robot.source).name} (sha256 {robot.source_sha256}). "
        "Inertials: mass, CoM and inertia about the CoM in link axes. "
        + (f"URDF has no element for the joints' armature (reflected rotor inertia, kg m^2), so it is "
           f"listed here only, joints 1..{robot.n}: {_vec(robot.armature)} " if np.any(robot.armature) else "")
    ))
    for name, rgba in MATERIALS.items():
        m = ET.SubElement(root, "material", name=name)
        ET.SubElement(m, "color", rgba=_vec(rgba))

    if robot.base != Frame():
        ET.SubElement(root, "link", name=WORLD_LINK)
    for i, name in enumerate(link_names(robot)):
        link = ET.SubElement(root, "link", name=name)
        if i >= 1:
            j = robot.joints[i - 1]
            inertial = ET.SubElement(link, "inertial")
            _origin_el(inertial, Frame(j.inertial.com, (0.0, 0.0, 0.0)))
            ET.SubElement(inertial, "mass", value=_num(j.mass))
            xx, yy, zz, xy, xz, yz = j.inertial.inertia
            ET.SubElement(inertial, "inertia", ixx=_num(xx), ixy=_num(xy), ixz=_num(xz), iyy=_num(yy), iyz=_num(yz), izz=_num(zz))
            axis = np.asarray(j.axis, dtype=float)  # the joint, drawn along its axis through the link origin
            _cylinder_between(link, -r_joint * axis, r_joint * axis, r_joint, "joint")
        else:  # a plinth under the root
            _visual(link, Frame((0.0, 0.0, -0.5 * r_joint)), "cylinder", "joint", radius=2 * r_joint, length=r_joint)
        for p in _next_points(robot, i):
            _cylinder_between(link, np.zeros(3), p, r_link, "link")
    for f in _extra_frames(robot):
        extra = ET.SubElement(root, "link", name=f.name)
        if f is _tool_frame(robot):
            _visual(extra, Frame(), "sphere", "tool", radius=r_tool)
    if _tool_frame(robot) is None:
        tool = ET.SubElement(root, "link", name=tool_link(robot))
        _visual(tool, Frame(), "sphere", "tool", radius=r_tool)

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


def joint_names(robot: Robot) -> list[str]:
    """Names of the moving joints in order (the JointState ``name`` field)."""
    return [j.name for j in robot.joints]


# ---- the URDF's link frames at a configuration (what robot_state_publisher puts on /tf) ------


def _moving_origin(j, qi: float) -> np.ndarray:
    """A joint's transform parent link -> child link at q_i: origin, then the motion about/along its axis."""
    T = j.origin.matrix
    axis = np.asarray(j.axis, dtype=float)
    if j.prismatic:
        return T @ homogeneous(np.eye(3), axis * qi)
    return T @ homogeneous(rotation_about_axis(axis, qi), np.zeros(3))


class TfTree:
    """The URDF's links at a configuration, as robot_state_publisher computes them, but from the
    generated ``<robot>_fk_frames`` (4 x 4k at q, the columns of :func:`frame_links`):

    * :meth:`link_poses`: the world pose of every link. A column's link is that column. A chain
      link (the root, each joint's link) is a frame on it with the frame's constant origin taken
      off, ``F_f · origin_f⁻¹`` (the frame at the link's origin where there is one); only a link
      that carries no named frame is composed from its parent and its joint (origin, then motion).
      The URDF's root is the world (identity).
    * :meth:`moving`: one parent -> child transform per moving URDF joint, ``inv(W_parent) · W_child``;
    * :meth:`static`: one per fixed joint, its constant URDF origin (what goes on /tf_static).

    Chaining them from the root gives the link poses back (tests/test_ros2_outputs.py).
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        self.root = urdf_root(robot)
        self.columns = frame_links(robot)
        self.joints = joints(robot)
        self._links = link_names(robot)
        self._source = []  # per chain link: (column, inverse origin) or None (composed from the joint)
        for i in range(len(self._links)):
            on_link = [k for k, f in enumerate(robot.frames) if f.link == i]
            if on_link:
                k = next((k for k in on_link if robot.frames[k].origin == Frame()), on_link[0])
                self._source.append((k, rigid_inverse(robot.frames[k].origin.matrix)))
            else:
                self._source.append(None)
        self._base = robot.base.matrix
        self._static = [(u.parent, u.child, u.origin.matrix) for u in self.joints if u.kind == "fixed"]
        self._moving = [(u.parent, u.child) for u in self.joints if u.kind != "fixed"]

    def link_poses(self, frames: np.ndarray, q) -> dict[str, np.ndarray]:
        """World pose (4x4) of every URDF link at q, from one fk_frames output at q."""
        frames = np.asarray(frames, dtype=float)
        if frames.shape != (4, 4 * len(self.columns)):
            raise ValueError(f"fk_frames: expected shape (4, {4 * len(self.columns)}), got {frames.shape}")
        q = np.asarray(q, dtype=float).reshape(-1)
        out = {self.root: np.eye(4)}
        for i, (name, src) in enumerate(zip(self._links, self._source)):
            if src is not None:
                k, inv_origin = src
                out[name] = frames[:, 4 * k:4 * k + 4] @ inv_origin
            elif i == 0:
                out[name] = self._base
            else:
                out[name] = out[self._links[i - 1]] @ _moving_origin(self.robot.joints[i - 1], q[i - 1])
        for k, name in enumerate(self.columns):
            out.setdefault(name, frames[:, 4 * k:4 * k + 4])
        return out

    def moving(self, frames: np.ndarray, q) -> list[tuple[str, str, np.ndarray]]:
        """(parent, child, parent_T_child) of every moving joint at q."""
        W = self.link_poses(frames, q)
        return [(parent, child, rigid_inverse(W[parent]) @ W[child]) for parent, child in self._moving]

    def static(self) -> list[tuple[str, str, np.ndarray]]:
        """(parent, child, parent_T_child) of every fixed joint."""
        return list(self._static)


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
    """Worst |ours - Pinocchio(URDF)| over seeded states for T, J, M, g, C, tau, every frame of
    ``fk_frames`` (the URDF link of the same name, :func:`frame_links`) and the position limits.
    `model` is a :class:`cobot_casadi.runtime.Model` of `robot` ("c" or "casadi"). Pinocchio's
    parser gives a continuous joint two coordinates (cos q, sin q): :func:`reference_pinocchio.configuration`."""
    import pinocchio as pin  # optional (PyPI `pin`): only this check needs it

    pm = pin.buildModelFromXML(urdf_text(robot))
    pm.gravity = pin.Motion(robot.base.matrix[:3, :3] @ np.array(robot.gravity, dtype=float), np.zeros(3))
    pm.armature = robot.armature.copy()  # not in URDF (see the file's comment): set as a URDF user must
    if pm.nv != robot.n:
        raise ValueError(f"Pinocchio read {pm.nv} joints from the URDF, the robot file has {robot.n}")
    tool = pm.getFrameId(tool_link(robot))
    frame_ids = [pm.getFrameId(name) for name in frame_links(robot)]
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
        pin.framesForwardKinematics(pm, data, pref.configuration(pm, st.q))
        F = model.fk_frames(st.q)
        for i, fid in enumerate(frame_ids):
            upd("link frames", F[:, 4 * i : 4 * i + 4], data.oMf[fid].homogeneous)
    limited = ~robot.continuous
    lower, upper = pref.position_limits(pm)
    upd("q limits", lower[limited], robot.q_min[limited])
    upd("q limits", upper[limited], robot.q_max[limited])
    return worst
