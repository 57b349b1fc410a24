"""URDF import: the serial chain base -> tip of any URDF tree, every rigidly carried body lumped
into the chain link that carries it, exactly (:func:`import_urdf`, :func:`chain_to_toml`).

The result, :class:`ImportedChain`, is a plain description (names, poses, axes, limits, lumped
inertials), independent of the :class:`~.model.Robot` dataclass; ``robot_from_chain`` builds the
Robot from it, :func:`chain_to_toml` writes it as a general-form robot file.

What the import does
--------------------
* Chain: the unique path from ``base`` (default: the URDF's root link) down to ``tip``. Its
  revolute/continuous/prismatic joints become the moving joints 1..n (unless locked with
  ``locks``); its fixed (and locked) joints are folded: their origins composed into the next
  moving joint's origin (or into the tool), their links kept as named frames.
* Lumping: every body rigidly carried by chain link k (the child of moving joint k) -- through
  fixed joints, or through any other joint held at ``locks.get(name, 0.0)`` (revolute/continuous:
  turned by that angle about its axis, prismatic: moved by that length along it) -- is expressed
  in link k's frame and summed into link k's inertial (mass, CoM, inertia about the combined CoM
  by the parallel-axis theorem; :mod:`cobot_casadi.spatial.inertia`). Each is listed in ``lumped``.
* Dropped: bodies on the base link or hanging from it (before moving joint 1), and bodies not
  below the base at all (above it, or on the other side of it in the tree), are fixed to the
  world and do not enter the dynamics; listed in ``dropped``.
* Frames: the base (link 0), each chain link k (identity in link k), and every link attached to
  them through fixed or chain joints, at its pose in the carrying link. Links reached through a
  locked off-chain joint are lumped but get no frame (their pose is only the lock's).
* Tool: the tip's pose in the last moving link's frame.
* Rotations: composed as matrices, entries within 1e-12 of 0/±1 snapped, written as URDF rpy by
  :func:`~cobot_casadi.spatial.rotations.roll_pitch_yaw_from_rotation` (accurate near gimbal lock, yaw = 0 at
  it); so URDF's rpy = ±π/2 give exact right angles downstream.

Rules for the cases URDF leaves open
------------------------------------
* A moving link needs mass. Its own ``<inertial>`` may be missing if bodies lumped into it give
  it mass (a warning says so); with no ``<inertial>`` in its rigid group it is an error ("missing
  <inertial>"), with only massless ones an error too. The lumped tensor must then be positive
  definite and satisfy the triangle inequality within the robot file's relative tolerance
  (1e-9 of the largest principal moment): a lone point mass or a thin rod is rejected, since the
  robot file would reject it.
* Mimic joints: one on the chain is an error. One carried rigidly by a chain link is held at
  ``multiplier * value(leader) + offset`` when its leader is held too (off the chain or locked);
  following a moving chain joint it is an error (the body moves with q: it cannot be lumped). A
  mimic of a mimic is an error; a lock given for a mimic joint is an error (lock its leader).
  Mimic joints in dropped parts are ignored.
* Floating/planar joints: on the chain, an error. Carried by a chain link (a free body riding on
  the arm) they cannot be held at one value: an error naming the joint (edit the URDF or choose
  another tip). In dropped parts they are ignored.
* xacro: ``xmlns:xacro`` alone is accepted (xacro leaves the declaration in its output, as in
  example-robot-data's panda.urdf); any element or attribute in the xacro namespace (or an
  unbound ``xacro:`` prefix) and any ``${...}``/``$(...)`` in an attribute or text is an error
  ("contains xacro markup: run xacro first").
* Limits: ``<limit>`` is required on every revolute/prismatic joint (URDF), ``lower`` and
  ``upper`` on each moving chain joint (URDF's default 0 would make it immobile), lower < upper.
  ``velocity``/``effort`` give qd_max/tau_max; absent or 0 give None.
* The whole file is checked as urdfdom would (every number parsable and finite, every joint
  naming known links, one parent per link, one root), whether or not it lies on the chain.
* Locks: unknown, fixed, floating/planar and mimic joints are errors; a lock that holds nothing
  of the chain (e.g. on a joint above the base) and a lock value outside the joint's limits are
  warnings.

Why ElementTree: the URDF is XML with a dozen elements; the standard library's parser gives
exact control of every error message (file, element, attribute) and needs no dependency, where
the maintained URDF parsers (urdfdom via ROS, urdf_parser_py, yourdfpy) either pull in ROS or
trimesh/lxml or report errors loosely.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
import textwrap
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..spatial.inertia import Body, compose, inertia_matrix, inertia_six, joint_motion, lump, transform_body
from ..spatial.products import norm
from ..spatial.rotations import roll_pitch_yaw_from_rotation, rotation_from_roll_pitch_yaw, snap_unit_entries
from .errors import RobotFileError
from .model import Robot
from .robot_file import load_robot, parse_robot
from .fields import Context, near

MOVING_TYPES = ("revolute", "continuous", "prismatic")
JOINT_TYPES = MOVING_TYPES + ("fixed", "floating", "planar")
# The robot file's tolerance of its positive-definiteness and triangle-inequality checks
# (relative to the largest principal moment), so that what the import accepts the file accepts.
INERTIA_REL_TOL = 1e-9
GRAVITY = (0.0, 0.0, -9.81)

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)\Z", re.IGNORECASE)
_XACRO_TAG = re.compile(r"<\s*/?\s*xacro:")
_IDENTITY = (np.eye(3), np.zeros(3))


class Pose(NamedTuple):
    """URDF's <origin>: translation xyz (m), then rotation R = Rz(yaw) Ry(pitch) Rx(roll)."""
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]


@dataclass(frozen=True)
class ImportedJoint:
    """A moving joint of the chain. ``origin``: the joint frame in the previous moving link's frame
    (the base's for joint 1) at q = 0, fixed joints in between composed; ``axis``: unit, in the
    joint frame; ``inertial``: (mass, com, (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)) of the child link with
    every rigidly carried body lumped in, in the child link's frame (= the joint frame moved by q)."""
    name: str
    type: str
    origin: Pose
    axis: tuple[float, float, float]
    link: str
    inertial: tuple[float, tuple[float, float, float], tuple[float, float, float, float, float, float]]
    q_min: float | None
    q_max: float | None
    qd_max: float | None
    tau_max: float | None


@dataclass(frozen=True)
class ImportedFrame:
    """A named frame: link ``name`` rigidly attached to link ``link`` (0 = the base, k = the child
    of moving joint k) at ``origin`` in that link's frame."""
    name: str
    link: int
    origin: Pose


@dataclass(frozen=True)
class ImportedChain:
    """What :func:`import_urdf` found; see the module docstring for the rules."""
    robot_name: str                      # the URDF's <robot name="...">
    source: str                          # the file (as given)
    sha256: str                          # of its bytes
    root: str                            # the base link
    tip: str
    joints: tuple[ImportedJoint, ...]
    frames: tuple[ImportedFrame, ...]    # sorted by link index (the base first)
    tool: Pose                           # the tip in the last moving link's frame
    locked: tuple[tuple[str, float], ...]  # every joint held at a value that shapes the model
    lumped: tuple[str, ...]              # "body -> chain link (fixed)" or "(held: joint = value, ...)"
    dropped: tuple[str, ...]             # "body (why)"
    warnings: tuple[str, ...]

    @property
    def n(self) -> int:
        return len(self.joints)

    @property
    def total_mass(self) -> float:
        return float(sum(j.inertial[0] for j in self.joints))


# ----------------------------------------------------------------------------- the parsed tree

@dataclass
class _Link:
    name: str
    body: Body | None        # its own <inertial>, in the link frame
    parent: str | None = None  # the joint whose child it is
    children: list = None    # joint names, file order

    def __post_init__(self):
        self.children = []


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: tuple            # (R, p)
    axis: np.ndarray         # unit (moving and planar joints), else as given
    limit: bool              # has a <limit>
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None
    mimic: tuple | None      # (leader, multiplier, offset)


class _Parser:
    def __init__(self, ctx: Context):
        self.ctx = ctx

    def numbers(self, where: str, el, attr: str, n: int, default=None) -> tuple[float, ...] | None:
        text = el.get(attr)
        if text is None:
            if default is None:
                raise self.ctx.fail(where, f"missing attribute '{attr}'")
            return default
        parts = text.split()
        if len(parts) != n:
            what = "a number" if n == 1 else f"{n} numbers"
            raise self.ctx.fail(where, f"attribute '{attr}': expected {what}, got {text!r}")
        out = []
        for part in parts:
            if _NON_FINITE.match(part):
                raise self.ctx.fail(where, f"attribute '{attr}': must be finite, got {text!r}")
            if not _NUMBER.match(part):
                raise self.ctx.fail(where, f"attribute '{attr}': not a number: {text!r}")
            v = float(part)
            if not math.isfinite(v):
                raise self.ctx.fail(where, f"attribute '{attr}': must be finite, got {text!r}")
            out.append(v)
        return tuple(out)

    def number(self, where: str, el, attr: str, default=None) -> float | None:
        v = self.numbers(where, el, attr, 1, default=None if default is None else (default,))
        return v[0]

    def optional_number(self, where: str, el, attr: str) -> float | None:
        return None if el is None or el.get(attr) is None else self.number(where, el, attr)

    def origin(self, where: str, el) -> tuple[np.ndarray, np.ndarray]:
        o = el.find("origin")
        if o is None:
            return _IDENTITY
        xyz = self.numbers(f"{where}: <origin>", o, "xyz", 3, default=(0.0, 0.0, 0.0))
        rpy = self.numbers(f"{where}: <origin>", o, "rpy", 3, default=(0.0, 0.0, 0.0))
        return rotation_from_roll_pitch_yaw(rpy), np.array(xyz, dtype=float)

    def name(self, where: str, el) -> str:
        name = el.get("name")
        if name is None or not name.strip():
            raise self.ctx.fail(where, "missing attribute 'name'")
        return name

    def link(self, el) -> _Link:
        name = self.name("<link>", el)
        where = f"link '{name}'"
        inertial = el.find("inertial")
        if inertial is None:
            return _Link(name, None)
        where = f"{where}: <inertial>"
        R, com = self.origin(where, inertial)
        m = inertial.find("mass")
        if m is None:
            raise self.ctx.fail(where, "missing <mass>")
        mass = self.number(f"{where}: <mass>", m, "value")
        if mass < 0:
            raise self.ctx.fail(f"{where}: <mass>", f"attribute 'value': must be >= 0, got {m.get('value')!r}")
        i = inertial.find("inertia")
        if i is None:
            raise self.ctx.fail(where, "missing <inertia>")
        w = f"{where}: <inertia>"
        xx, xy, xz, yy, yz, zz = (self.number(w, i, a) for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
        body = transform_body(Body(mass, np.zeros(3), inertia_matrix((xx, yy, zz, xy, xz, yz))), R, com)
        return _Link(name, body)

    def joint(self, el, links: dict) -> _Joint:
        name = self.name("<joint>", el)
        where = f"joint '{name}'"
        kind = el.get("type")
        if kind is None:
            raise self.ctx.fail(where, "missing attribute 'type'")
        if kind not in JOINT_TYPES:
            raise self.ctx.fail(where, f"attribute 'type': unknown joint type {kind!r}{near(kind, JOINT_TYPES)}")
        ends = []
        for tag in ("parent", "child"):
            e = el.find(tag)
            if e is None:
                raise self.ctx.fail(where, f"missing <{tag}>")
            link = e.get("link")
            if link is None:
                raise self.ctx.fail(f"{where}: <{tag}>", "missing attribute 'link'")
            if link not in links:
                raise self.ctx.fail(f"{where}: <{tag}>", f"attribute 'link': unknown link '{link}'{near(link, links)}")
            ends.append(link)
        parent, child = ends
        if parent == child:
            raise self.ctx.fail(where, f"parent and child are the same link '{parent}'")
        origin = self.origin(where, el)
        a = el.find("axis")
        axis = np.array(self.numbers(f"{where}: <axis>", a, "xyz", 3) if a is not None else (1.0, 0.0, 0.0))
        if kind in MOVING_TYPES or kind == "planar":
            length = norm(axis)
            if length == 0.0:
                raise self.ctx.fail(f"{where}: <axis>", f"attribute 'xyz': zero-length axis {a.get('xyz')!r}")
            axis = axis / length
        lim = el.find("limit")
        if lim is None and kind in ("revolute", "prismatic"):
            raise self.ctx.fail(where, f"missing <limit> (URDF requires it on a {kind} joint)")
        w = f"{where}: <limit>"
        lower, upper = self.optional_number(w, lim, "lower"), self.optional_number(w, lim, "upper")
        effort, velocity = self.optional_number(w, lim, "effort"), self.optional_number(w, lim, "velocity")
        for attr, v in (("effort", effort), ("velocity", velocity)):
            if v is not None and v < 0:
                raise self.ctx.fail(w, f"attribute '{attr}': must be >= 0, got {lim.get(attr)!r}")
        mimic = None
        mel = el.find("mimic")
        if mel is not None:
            leader = mel.get("joint")
            if leader is None:
                raise self.ctx.fail(f"{where}: <mimic>", "missing attribute 'joint'")
            mimic = (leader, self.number(f"{where}: <mimic>", mel, "multiplier", 1.0),
                     self.number(f"{where}: <mimic>", mel, "offset", 0.0))
        return _Joint(name, kind, parent, child, origin, axis, lim is not None, lower, upper, effort, velocity, mimic)


def _check_xacro(ctx: Context, root) -> None:
    def is_xacro(qname: str) -> bool:
        return qname.startswith("{") and "xacro" in qname[1:qname.find("}")]

    for el in root.iter():
        tag = el.tag if isinstance(el.tag, str) else ""
        if is_xacro(tag):
            raise ctx.fail(f"<xacro:{tag.split('}', 1)[1]}>", "contains xacro markup: run xacro first")
        for key, value in el.attrib.items():
            if is_xacro(key):
                raise ctx.fail(f"<{tag}> attribute 'xacro:{key.split('}', 1)[1]}'", "contains xacro markup: run xacro first")
            if "${" in value or "$(" in value:
                raise ctx.fail(f"<{tag}> attribute '{key}'", f"contains xacro markup {value!r}: run xacro first")
        if el.text and ("${" in el.text or "$(" in el.text):
            raise ctx.fail(f"<{tag}>", f"contains xacro markup {el.text.strip()!r}: run xacro first")


def _parse_tree(ctx: Context, data: bytes):
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        text = data.decode("utf-8", errors="replace")
        if _XACRO_TAG.search(text):
            raise ctx.fail("<xacro:...>", "contains xacro markup: run xacro first") from None
        line, col = exc.position
        reason = str(exc).split(": line ")[0]
        raise ctx.fail(f"line {line}:{col + 1}", f"malformed XML: {reason}") from None
    _check_xacro(ctx, root)
    if root.tag != "robot":
        raise ctx.fail(f"<{root.tag}>", "the root element must be <robot>")
    robot_name = root.get("name")
    if robot_name is None or not robot_name.strip():
        raise ctx.fail("<robot>", "missing attribute 'name'")
    p = _Parser(ctx)
    links: dict[str, _Link] = {}
    for el in root.findall("link"):
        link = p.link(el)
        if link.name in links:
            raise ctx.fail(f"link '{link.name}'", "defined twice")
        links[link.name] = link
    if not links:
        raise ctx.fail("<robot>", "no <link>")
    joints: dict[str, _Joint] = {}
    for el in root.findall("joint"):
        j = p.joint(el, links)
        if j.name in joints:
            raise ctx.fail(f"joint '{j.name}'", "defined twice")
        child = links[j.child]
        if child.parent is not None:
            raise ctx.fail(f"joint '{j.name}'", f"link '{j.child}' has two parents: joints '{child.parent}' and '{j.name}'")
        child.parent = j.name
        links[j.parent].children.append(j.name)
        joints[j.name] = j
    for j in joints.values():
        if j.mimic is not None and j.mimic[0] not in joints:
            raise ctx.fail(f"joint '{j.name}': <mimic>", f"attribute 'joint': unknown joint '{j.mimic[0]}'{near(j.mimic[0], joints)}")
    roots = [name for name, link in links.items() if link.parent is None]
    if len(roots) != 1:
        what = "no root link" if not roots else f"{len(roots)} root links ({', '.join(roots[:5])})"
        raise ctx.fail("<robot>", f"{what}: the links and joints must form one tree")
    seen, stack = set(), [roots[0]]
    while stack:
        name = stack.pop()
        seen.add(name)
        stack.extend(joints[j].child for j in links[name].children)
    if len(seen) != len(links):
        cut = sorted(set(links) - seen)
        raise ctx.fail("<robot>", f"links not connected to the root '{roots[0]}' (a cycle of joints): {', '.join(cut[:5])}")
    return robot_name, roots[0], links, joints


# ----------------------------------------------------------------------------- the chain

def _fmt(x: float) -> str:
    return repr(float(x))


def _pose(T) -> Pose:
    R, p = T
    return Pose(tuple(float(v) + 0.0 for v in p), roll_pitch_yaw_from_rotation(snap_unit_entries(R)))


def _check_inertia(ctx: Context, where: str, body: Body) -> None:
    moments = np.linalg.eigvalsh(body.inertia)
    scale = max(float(np.abs(moments).max()), 1e-300)
    shown = ", ".join(f"{m:.6g}" for m in moments)
    if moments[0] <= INERTIA_REL_TOL * scale:
        raise ctx.fail(where, f"lumped inertia not positive definite (principal moments {shown} kg m^2 about the CoM): "
                              "give the link an <inertia> (a point mass or a rod alone has none about some axis)")
    a, b, c = moments
    if a + b < c * (1.0 - INERTIA_REL_TOL):
        raise ctx.fail(where, f"lumped inertia violates the triangle inequality (principal moments {shown} kg m^2)")


def _check_locks(ctx: Context, locks: dict, joints: dict) -> dict[str, float]:
    out = {}
    for name, value in locks.items():
        where = f"lock '{name}'"
        if name not in joints:
            raise ctx.fail(where, f"unknown joint{near(name, joints)}")
        j = joints[name]
        if j.type == "fixed":
            raise ctx.fail(where, "the joint is fixed: nothing to lock")
        if j.type in ("floating", "planar"):
            raise ctx.fail(where, f"a {j.type} joint cannot be held at one value")
        if j.mimic is not None:
            raise ctx.fail(where, f"the joint mimics '{j.mimic[0]}': lock '{j.mimic[0]}' instead")
        v = float(value)
        if not math.isfinite(v):
            raise ctx.fail(where, f"value must be finite, got {value!r}")
        out[name] = v
    return out


def parse_urdf(data: bytes | str, tip: str, base: str | None = None, locks: dict | None = None,
               source: str = "<urdf>") -> ImportedChain:
    """The chain base -> tip of the URDF text ``data`` (see the module docstring); raises
    :class:`RobotFileError` (one line: ``<source>: <where>: <what>``) on anything it cannot use."""
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    ctx = Context(source)
    robot_name, root, links, joints = _parse_tree(ctx, raw)
    base = root if base is None else base
    for what, name in (("base", base), ("tip", tip)):
        if name not in links:
            raise ctx.fail(f"{what} '{name}'", f"unknown link{near(name, links)}")
    locks = _check_locks(ctx, dict(locks or {}), joints)
    warnings: list[str] = []

    # the chain: up from the tip to the base
    path, name = [], tip
    while name != base:
        j = links[name].parent
        if j is None:
            raise ctx.fail(f"tip '{tip}'", f"not below the base '{base}' (its root is '{root}')")
        path.append(j)
        name = joints[j].parent
    path.reverse()
    if not path:
        raise ctx.fail(f"tip '{tip}'", "is the base: no joint between them")
    for jn in path:
        j = joints[jn]
        if j.type in ("floating", "planar"):
            raise ctx.fail(f"joint '{jn}'", f"a {j.type} joint on the chain {base} -> {tip} is not supported")
        if j.mimic is not None:
            raise ctx.fail(f"joint '{jn}'", f"a mimic joint (of '{j.mimic[0]}') on the chain {base} -> {tip} is not supported")
    on_chain = set(path)
    moving = [jn for jn in path if joints[jn].type in MOVING_TYPES and jn not in locks]
    if not moving:
        raise ctx.fail(f"tip '{tip}'", f"no moving joint between the base '{base}' and the tip")
    moving_set = set(moving)
    used_locks: set[str] = set()
    locked: dict[str, float] = {}

    def lock_value(jn: str, carrier: str) -> float:
        j = joints[jn]
        if j.mimic is None:
            used_locks.add(jn)
            return locks.get(jn, 0.0)
        leader, mult, off = j.mimic
        where = f"joint '{jn}'"
        if leader in moving_set:
            raise ctx.fail(where, f"mimics the moving chain joint '{leader}' but is carried by link '{carrier}': "
                                  "its body moves with q and cannot be lumped")
        lj = joints[leader]
        if lj.mimic is not None:
            raise ctx.fail(where, f"mimics '{leader}', itself a mimic joint: not supported")
        if lj.type not in MOVING_TYPES:
            raise ctx.fail(where, f"mimics the {lj.type} joint '{leader}': not supported")
        used_locks.add(leader)
        return mult * locks.get(leader, 0.0) + off

    def segment(start: str, stop: str | None, k: int):
        """The links rigidly attached to ``start`` (up to the moving joint ``stop``): name ->
        (pose in start, rigid (fixed/chain joints only), how: [(joint, value or None)])."""
        out = {start: (_IDENTITY, True, [])}
        stack = [start]
        while stack:
            lname = stack.pop()
            T, rigid, how = out[lname]
            for jn in reversed(links[lname].children):
                if jn == stop:
                    continue
                j = joints[jn]
                if j.type == "fixed":
                    value = None
                elif k == 0 and jn not in on_chain:
                    continue  # hanging from the base behind a joint: dropped, no frame
                elif j.type in ("floating", "planar"):
                    raise ctx.fail(f"joint '{jn}'", f"a {j.type} joint carried by link '{start}' cannot be held at "
                                                    "one value (edit the URDF or choose another tip)")
                else:
                    value = lock_value(jn, start)
                    locked[jn] = value
                    lo, hi = (j.lower, j.upper) if j.type != "continuous" else (None, None)
                    if (lo is not None and value < lo) or (hi is not None and value > hi):
                        warnings.append(f"joint '{jn}' held at {value!r}, outside its limits [{lo!r}, {hi!r}]")
                motion = _IDENTITY if value is None else joint_motion(j.type, j.axis, value)
                Tc = compose(compose(T, j.origin), motion)
                out[j.child] = (Tc, rigid and (value is None or jn in on_chain), how + [(jn, value)])
                stack.append(j.child)
        return {n: out[n] for n in _dfs_order(start, out, links, joints)}

    segments = []
    starts = [base] + [joints[jn].child for jn in moving]
    for k, start in enumerate(starts):
        stop = moving[k] if k < len(moving) else None
        segments.append(segment(start, stop, k))

    out_joints, frames, lumped, in_chain_links = [], [], [], set()
    for k, seg in enumerate(segments):
        for lname, (T, rigid, _) in seg.items():
            if rigid:
                frames.append(ImportedFrame(lname, k, _pose(T)))
        if k == 0:
            continue
        jn = moving[k - 1]
        j = joints[jn]
        lname0 = j.child
        where = f"link '{lname0}' (child of joint '{jn}')"
        bodies, any_inertial = [], False
        for lname, (T, _, how) in seg.items():
            in_chain_links.add(lname)
            body = links[lname].body
            if body is None:
                continue
            any_inertial = True
            bodies.append(transform_body(body, *T))
            if lname != lname0 and body.mass > 0:
                held = [f"{x} = {v!r}" for x, v in how if v is not None]
                lumped.append(f"{lname} -> {lname0} ({'held: ' + ', '.join(held) if held else 'fixed'})")
        if not any_inertial:
            raise ctx.fail(where, "missing <inertial>: a moving link needs mass (and no body with mass is rigidly attached to it)")
        total = lump(bodies)
        if not total.mass > 0:
            raise ctx.fail(where, "mass 0: a moving link needs mass (its <inertial> and the bodies attached to it are massless)")
        if links[lname0].body is None:
            warnings.append(f"link '{lname0}' has no <inertial> of its own: it carries only the bodies lumped into it")
        _check_inertia(ctx, where, total)
        # the joint's origin: in the previous segment's start frame
        origin = compose(segments[k - 1][j.parent][0], j.origin)
        if j.type == "continuous":
            q_min = q_max = None
        else:
            if j.lower is None or j.upper is None:
                missing = "lower" if j.lower is None else "upper"
                raise ctx.fail(f"joint '{jn}': <limit>", f"missing attribute '{missing}' (a moving joint needs both limits)")
            if not j.lower < j.upper:
                raise ctx.fail(f"joint '{jn}': <limit>", f"lower must be < upper, got lower={j.lower!r} upper={j.upper!r}")
            q_min, q_max = j.lower, j.upper
        for attr, v in (("velocity", j.velocity), ("effort", j.effort)):
            if v == 0:
                warnings.append(f"joint '{jn}': <limit> {attr}=0 read as no limit")
        out_joints.append(ImportedJoint(
            name=jn, type=j.type, origin=_pose(origin), axis=tuple(float(v) + 0.0 for v in j.axis), link=lname0,
            inertial=(total.mass, tuple(float(v) + 0.0 for v in total.com), inertia_six(total.inertia)),
            q_min=q_min, q_max=q_max, qd_max=j.velocity or None, tau_max=j.effort or None))

    # the bodies that do not move with the chain
    below_base = set()
    stack = [base]
    while stack:
        name = stack.pop()
        below_base.add(name)
        stack.extend(joints[jn].child for jn in links[name].children)
    dropped = []
    for lname, link in links.items():
        if lname in in_chain_links or link.body is None or not link.body.mass > 0:
            continue
        why = "the base" if lname == base else (f"carried by the base '{base}'" if lname in below_base
                                                 else f"not below the base '{base}'")
        dropped.append(f"{lname} ({why}, {link.body.mass!r} kg)")
    for jn in sorted(set(locks) - used_locks):
        warnings.append(f"lock '{jn}': holds nothing of the chain {base} -> {tip} (no effect)")

    tool = _pose(segments[-1][tip][0])
    return ImportedChain(robot_name=robot_name, source=source, sha256=hashlib.sha256(raw).hexdigest(), root=base,
                         tip=tip, joints=tuple(out_joints), frames=tuple(frames), tool=tool,
                         locked=tuple(sorted(locked.items())), lumped=tuple(lumped), dropped=tuple(dropped),
                         warnings=tuple(warnings))


def _dfs_order(start: str, members: dict, links: dict, joints: dict) -> list[str]:
    """The members of a segment in the URDF's depth-first file order, from ``start``."""
    order, stack = [], [start]
    while stack:
        name = stack.pop()
        order.append(name)
        stack.extend(c for c in (joints[jn].child for jn in reversed(links[name].children)) if c in members)
    return order


def import_urdf(path, tip: str, base: str | None = None, locks: dict | None = None) -> ImportedChain:
    """:func:`parse_urdf` of the file at ``path`` (its sha256 recorded)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot read the file: {exc.strerror or exc}") from None
    return parse_urdf(data, tip=tip, base=base, locks=locks, source=str(path))


# ----------------------------------------------------------------------------- the robot file

def c_identifier(name: str) -> str:
    """A C identifier made of ``name``: every other character as '_', a leading digit prefixed.

    >>> c_identifier("ur5-e robot"), c_identifier("3dof")
    ('ur5_e_robot', 'r_3dof')
    """
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name.strip()) or "robot"
    return f"r_{ident}" if ident[0].isdigit() else ident


def _toml_str(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)


def _vec(v) -> str:
    return "[" + ", ".join(_fmt(x) for x in v) + "]"


def _origin(p: Pose) -> str:
    return f"{{ xyz = {_vec(p.xyz)}, rpy = {_vec(p.rpy)} }}"


def _comment(s: str) -> str:
    return " ".join(str(s).split())


def chain_to_toml(chain: ImportedChain, name: str, source_path: str, sha256: str) -> str:
    """The general-form robot file of ``chain`` (floats as repr(), so they read back exactly), with a
    comment header naming the source URDF and its sha256 and listing what was lumped and dropped."""
    lines = [
        "# Imported by `cobot-casadi import-urdf` from a URDF: edit the URDF and import again rather than this file.",
        f"# source: {_comment(source_path)}",
        f"# sha256: {sha256}",
        f"# chain: {_comment(chain.root)} -> {_comment(chain.tip)} ({chain.n} moving joints, URDF robot "
        f"'{_comment(chain.robot_name)}')",
    ]
    if chain.locked:
        held = ", ".join(f"{_comment(j)} = {v!r}" for j, v in chain.locked)
        lines.append(f"# held joints ({len(chain.locked)}):")
        lines += textwrap.wrap(held, width=100, initial_indent="#   ", subsequent_indent="#   ", break_on_hyphens=False)
    lines.append(f"# lumped into the chain links ({len(chain.lumped)}):" if chain.lumped else "# lumped: none")
    lines += [f"#   {_comment(s)}" for s in chain.lumped]
    lines.append(f"# dropped, fixed to the world ({len(chain.dropped)}):" if chain.dropped else "# dropped: none")
    lines += [f"#   {_comment(s)}" for s in chain.dropped]
    lines += [f"# warning: {_comment(s)}" for s in chain.warnings]
    lines += [
        "",
        f"name = {_toml_str(name)}",
        f"gravity = {_vec(GRAVITY)}",
        f"root = {_toml_str(chain.root)}",
        f"tool = {_origin(chain.tool)}",
    ]
    for j in chain.joints:
        mass, com, inertia = j.inertial
        lines += ["", "[[joint]]", f"name = {_toml_str(j.name)}", f"type = {_toml_str(j.type)}",
                  f"link = {_toml_str(j.link)}", f"origin = {_origin(j.origin)}", f"axis = {_vec(j.axis)}"]
        if j.q_min is not None:
            lines += [f"q_min = {_fmt(j.q_min)}", f"q_max = {_fmt(j.q_max)}"]
        if j.qd_max is not None:
            lines.append(f"qd_max = {_fmt(j.qd_max)}")
        if j.tau_max is not None:
            lines.append(f"tau_max = {_fmt(j.tau_max)}")
        lines += [f"mass = {_fmt(mass)}", f"com = {_vec(com)}", f"inertia = {_vec(inertia)}"]
    for f in chain.frames:
        lines += ["", "[[frame]]", f"name = {_toml_str(f.name)}", f"link = {f.link}", f"origin = {_origin(f.origin)}"]
    return "\n".join(lines) + "\n"


def load_urdf(path, tip: str, base: str | None = None, locks: dict | None = None, name: str | None = None) -> Robot:
    """The robot of the chain base -> tip of a URDF file: :func:`import_urdf`, written as the
    general-form robot file (:func:`chain_to_toml`) and read back by the robot file's own checks,
    so that ``cobot-casadi import-urdf`` then ``load_robot(file)`` gives the same model."""
    chain = import_urdf(path, tip=tip, base=base, locks=locks)
    return robot_from_chain(chain, name or c_identifier(chain.robot_name))


def robot_from_chain(chain: ImportedChain, name: str) -> Robot:
    """The Robot of an imported chain (through its robot-file text; the URDF's path and sha256 as source)."""
    text = chain_to_toml(chain, name, chain.source, chain.sha256)
    return parse_robot(tomllib.loads(text), source=chain.source, sha256=chain.sha256)


def load_any_robot(path, base: str | None = None, tip: str | None = None, locks: dict | None = None) -> Robot:
    """A robot file (TOML, or a shipped robot's name) or, for a ``.urdf`` path, the chain base -> tip
    of the URDF (``tip`` required); what every command's ROBOT argument accepts."""
    if str(path).lower().endswith(".urdf"):
        if tip is None:
            raise RobotFileError(f"{path}: a URDF needs the chain's last link: --tip LINK (and --base LINK, default its root)")
        return load_urdf(path, tip=tip, base=base, locks=locks)
    if base is not None or tip is not None or locks:
        raise RobotFileError(f"{path}: --base, --tip and --lock apply to a URDF only (a robot file is one chain already)")
    return load_robot(path)
