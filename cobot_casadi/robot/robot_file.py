"""The robot file (TOML): reading, validating and building the frozen :class:`~.model.Robot`.

Two forms, told apart by the top-level key ``dh``:

* a **DH table** (``dh = "standard"`` or ``"modified"``): one ``[[joint]]`` row per revolute joint
  with ``a, alpha, d, offset`` and the link's ``mass, com, inertia`` in DH frame i (converted
  exactly into the general model by :mod:`.dh`);
* the **general form** (no ``dh``): per joint a ``type`` (revolute, continuous, prismatic), an
  ``origin`` {xyz, rpy} in the parent link, an ``axis``, and the child link's ``mass, com,
  inertia`` in its own frame (URDF's model; ``cobot-casadi import-urdf`` writes this form), plus
  optional ``[[frame]]`` tables of named frames.

Every key is documented in the README ("Robot file") with its unit. Every problem is one
:class:`RobotFileError` whose text names the file, the joint and the field
(``robots/x.toml: joint 2: field 'mass': must be > 0, got -1.0``); the CLI prints it on one line
and exits with code 2. Values no physical robot has are rejected (:data:`MAX_LENGTH` and friends).

>>> load_robot("panda").name  # a shipped robot by name; any path works too
'panda'
"""
from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np

from .dh import dh_joints
from .fields import Context, check_keys, near, number, read_toml, vector
from .model import DH_CONVENTIONS, JOINT_TYPES, DHRow, Frame, Inertial, Joint, LinkFrame, Robot
from .shipped import resolve_robot_path

TOP_KEYS_REQUIRED = ("name", "joint")
TOP_KEYS_OPTIONAL = ("dh", "gravity", "base", "tool", "home", "root", "frame", "description", "assumptions", "source")
DH_JOINT_REQUIRED = ("a", "alpha", "d", "offset", "q_min", "q_max", "mass", "com", "inertia")
GENERAL_JOINT_REQUIRED = ("type", "mass", "com", "inertia")
JOINT_OPTIONAL = ("qd_max", "tau_max", "armature", "name")
GENERAL_JOINT_OPTIONAL = JOINT_OPTIONAL + ("origin", "axis", "link", "q_min", "q_max")
FRAME_KEYS = ("xyz", "rpy")
NAMED_FRAME_KEYS = ("name", "link", "origin")
GRAVITY_DEFAULT = (0.0, 0.0, -9.81)

# Tolerance of the triangle-inequality and positive-definiteness checks on inertia: relative to
# the largest principal moment, so that tensors printed to 6 digits are not rejected for rounding.
INERTIA_REL_TOL = 1e-9
# Bounds of what a physical robot has; beyond them a value is a typo or a unit mistake.
MAX_LENGTH = 100.0  # m: any translation, DH a and d, CoM, prismatic limit
MAX_ANGLE = 2.0 * math.pi + 1e-9  # rad: any angle read (rpy, DH alpha and offset, revolute limits)
MAX_MASS = 1e5  # kg per link
MAX_INERTIA = 1e7  # kg m^2, largest principal moment about the CoM
MAX_GRAVITY = 100.0  # m/s^2
MAX_RATE = 1e3  # rad/s or m/s (qd_max)
MAX_EFFORT = 1e7  # N m or N (tau_max)
MAX_ARMATURE = 1e5  # kg m^2
AXIS_MIN_NORM = 1e-9  # an axis shorter than this has no direction


def _bounded(ctx: Context, where: str, field: str, value, bound: float, unit: str) -> float:
    v = number(ctx, where, field, value)
    if abs(v) > bound:
        raise ctx.fail(where, f"field '{field}': must be within ±{bound:g} {unit}, got {value!r}")
    return v


def _vector_bounded(ctx: Context, where: str, field: str, value, length: int, bound: float, unit: str) -> tuple:
    v = vector(ctx, where, field, value, length)
    if max(abs(x) for x in v) > bound:
        raise ctx.fail(where, f"field '{field}': entries must be within ±{bound:g} {unit}, got {list(v)}")
    return v


def _frame(ctx: Context, where: str, value) -> Frame:
    if value is None:
        return Frame()
    if not isinstance(value, dict):
        raise ctx.fail(where, f"expected a table {{xyz = [...], rpy = [...]}}, got {value!r}")
    for key in value:
        if key not in FRAME_KEYS:
            raise ctx.fail(where, f"unknown key '{key}'{near(key, FRAME_KEYS)}")
    xyz = _vector_bounded(ctx, where, "xyz", value.get("xyz", [0.0, 0.0, 0.0]), 3, MAX_LENGTH, "m")
    rpy = _vector_bounded(ctx, where, "rpy", value.get("rpy", [0.0, 0.0, 0.0]), 3, MAX_ANGLE, "rad")
    return Frame(xyz=xyz, rpy=rpy)


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def _check_inertia(ctx: Context, where: str, inertia: tuple[float, ...]) -> None:
    xx, yy, zz, xy, xz, yz = inertia
    moments = np.linalg.eigvalsh(np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
    scale = max(abs(moments).max(), 1e-300)
    if moments[0] <= INERTIA_REL_TOL * scale:
        raise ctx.fail(where, f"field 'inertia': not positive definite (principal moments {_fmt(moments)}), got {list(inertia)}")
    a, b, c = moments  # ascending
    if a + b < c * (1.0 - INERTIA_REL_TOL):
        raise ctx.fail(where, "field 'inertia': principal moments violate the triangle inequality "
                              f"({a:.6g} + {b:.6g} < {c:.6g}), got {list(inertia)}")
    if c > MAX_INERTIA:
        raise ctx.fail(where, f"field 'inertia': principal moments must be within {MAX_INERTIA:g} kg m^2, got {list(inertia)}")


def _link_data(ctx: Context, where: str, table: dict) -> tuple[float, tuple, tuple]:
    mass = number(ctx, where, "mass", table["mass"])
    if not 0.0 < mass <= MAX_MASS:
        raise ctx.fail(where, f"field 'mass': must be > 0 and at most {MAX_MASS:g} kg, got {table['mass']!r}")
    com = _vector_bounded(ctx, where, "com", table["com"], 3, MAX_LENGTH, "m")
    inertia = vector(ctx, where, "inertia", table["inertia"], 6)
    _check_inertia(ctx, where, inertia)
    return mass, com, inertia


def _optional(ctx: Context, where: str, table: dict) -> dict:
    opt = {}
    for f, bound, unit in (("qd_max", MAX_RATE, "rad/s or m/s"), ("tau_max", MAX_EFFORT, "N m or N")):
        if f in table:
            v = number(ctx, where, f, table[f])
            if not 0.0 < v <= bound:
                raise ctx.fail(where, f"field '{f}': must be > 0 and at most {bound:g} {unit}, got {table[f]!r}")
            opt[f] = v
    if "armature" in table:
        v = number(ctx, where, "armature", table["armature"])
        if not 0.0 <= v <= MAX_ARMATURE:
            raise ctx.fail(where, f"field 'armature': must be >= 0 and at most {MAX_ARMATURE:g} kg m^2, got {table['armature']!r}")
        opt["armature"] = v
    if "name" in table:
        if not isinstance(table["name"], str) or not table["name"]:
            raise ctx.fail(where, f"field 'name': expected a non-empty string, got {table['name']!r}")
        opt["name"] = table["name"]
    return opt


def _limits(ctx: Context, where: str, table: dict, bound: float, unit: str) -> tuple[float, float]:
    for f in ("q_min", "q_max"):
        if f not in table:
            raise ctx.fail(where, f"missing key '{f}' (only a continuous joint has no position limits)")
    lo = _bounded(ctx, where, "q_min", table["q_min"], bound, unit)
    hi = _bounded(ctx, where, "q_max", table["q_max"], bound, unit)
    if lo >= hi:
        raise ctx.fail(where, f"field 'q_min': must be < q_max ({hi!r}), got {table['q_min']!r}")
    return lo, hi


def _dh_row(ctx: Context, k: int, table: dict) -> tuple[DHRow, dict]:
    where = f"joint {k + 1}"
    check_keys(ctx, where, table, DH_JOINT_REQUIRED, JOINT_OPTIONAL)
    a = _bounded(ctx, where, "a", table["a"], MAX_LENGTH, "m")
    d = _bounded(ctx, where, "d", table["d"], MAX_LENGTH, "m")
    alpha = _bounded(ctx, where, "alpha", table["alpha"], MAX_ANGLE, "rad")
    offset = _bounded(ctx, where, "offset", table["offset"], MAX_ANGLE, "rad")
    q_min, q_max = _limits(ctx, where, table, MAX_ANGLE, "rad")
    mass, com, inertia = _link_data(ctx, where, table)
    extras = {"mass": mass, "q_min": q_min, "q_max": q_max, **_optional(ctx, where, table)}
    return DHRow(a=a, alpha=alpha, d=d, offset=offset, com=com, inertia=inertia), extras


def _general_joint(ctx: Context, k: int, table: dict) -> Joint:
    where = f"joint {k + 1}"
    check_keys(ctx, where, table, GENERAL_JOINT_REQUIRED, GENERAL_JOINT_OPTIONAL)
    kind = table["type"]
    if kind not in JOINT_TYPES:
        raise ctx.fail(where, f"field 'type': expected one of {', '.join(JOINT_TYPES)}, got {kind!r}{near(str(kind), JOINT_TYPES)}")
    axis = vector(ctx, where, "axis", table.get("axis", [0.0, 0.0, 1.0]), 3)
    norm = math.sqrt(sum(x * x for x in axis))
    if norm < AXIS_MIN_NORM:
        raise ctx.fail(where, f"field 'axis': must be a non-zero vector, got {list(axis)}")
    axis = tuple(x / norm for x in axis)
    if kind == "continuous":
        for f in ("q_min", "q_max"):
            if f in table:
                raise ctx.fail(where, f"field '{f}': a continuous joint has no position limits (use type = \"revolute\")")
        q_min = q_max = None
    elif kind == "revolute":
        q_min, q_max = _limits(ctx, where, table, MAX_ANGLE, "rad")
    else:
        q_min, q_max = _limits(ctx, where, table, MAX_LENGTH, "m")
    mass, com, inertia = _link_data(ctx, where, table)
    link = table.get("link", f"link{k + 1}")
    if not isinstance(link, str) or not link:
        raise ctx.fail(where, f"field 'link': expected a non-empty string, got {link!r}")
    opt = _optional(ctx, where, table)
    return Joint(name=opt.pop("name", f"joint{k + 1}"), type=kind, origin=_frame(ctx, f"{where}: origin", table.get("origin")),
                 axis=axis, inertial=Inertial(mass=mass, com=com, inertia=inertia), link=link, q_min=q_min, q_max=q_max,
                 **opt)


def _named_frames(ctx: Context, raw, n: int) -> tuple[LinkFrame, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ctx.fail("top level", f"field 'frame': expected [[frame]] tables, got {raw!r}")
    out = []
    for k, table in enumerate(raw):
        where = f"frame {k + 1}"
        if not isinstance(table, dict):
            raise ctx.fail(where, f"expected a [[frame]] table, got {table!r}")
        check_keys(ctx, where, table, ("name", "link"), ("origin",))
        name, link = table["name"], table["link"]
        if not isinstance(name, str) or not name:
            raise ctx.fail(where, f"field 'name': expected a non-empty string, got {name!r}")
        if isinstance(link, bool) or not isinstance(link, int) or not 0 <= link <= n:
            raise ctx.fail(where, f"field 'link': expected a link index 0..{n} (0 = the root link), got {link!r}")
        out.append(LinkFrame(name=name, link=link, origin=_frame(ctx, f"{where}: origin", table.get("origin"))))
    return tuple(out)


def parse_robot(data: dict, source: str = "<robot>", sha256: str = "") -> Robot:
    """Validate a parsed robot-file table and build the frozen model (raises RobotFileError)."""
    ctx = Context(source)
    check_keys(ctx, "top level", data, TOP_KEYS_REQUIRED, TOP_KEYS_OPTIONAL)
    name = data["name"]
    if not isinstance(name, str) or not name.isidentifier() or not name.isascii():
        raise ctx.fail("top level", f"field 'name': expected a C identifier such as 'cobot7', got {name!r}")
    gravity = _vector_bounded(ctx, "top level", "gravity", data.get("gravity", list(GRAVITY_DEFAULT)), 3, MAX_GRAVITY, "m/s^2")
    joints_raw = data["joint"]
    if not isinstance(joints_raw, list) or not joints_raw:
        raise ctx.fail("top level", f"field 'joint': expected one or more [[joint]] tables, got {joints_raw!r}")
    for k, t in enumerate(joints_raw):
        if not isinstance(t, dict):
            raise ctx.fail(f"joint {k + 1}", f"expected a [[joint]] table, got {t!r}")
    base = _frame(ctx, "base", data.get("base"))
    tool = _frame(ctx, "tool", data.get("tool"))
    dh = data.get("dh")
    if dh is not None:
        if dh not in DH_CONVENTIONS:
            raise ctx.fail("top level", f"field 'dh': expected 'standard' or 'modified', got {dh!r}{near(str(dh), DH_CONVENTIONS)}")
        for key in ("frame", "root"):
            if key in data:
                raise ctx.fail("top level", f"field '{key}': not used by a DH table (its frames are dh0..dhn)")
        rows, extras = zip(*(_dh_row(ctx, k, t) for k, t in enumerate(joints_raw)))
        dh_tool = tool
        joints, frames, tool = dh_joints(dh, rows, extras, tool)
        root = "link0"
    else:
        rows, dh_tool = (), None
        joints = tuple(_general_joint(ctx, k, t) for k, t in enumerate(joints_raw))
        root = data.get("root", "base")
        if not isinstance(root, str) or not root:
            raise ctx.fail("top level", f"field 'root': expected a link name, got {root!r}")
        if "frame" in data:  # the file's named frames, exactly (an imported robot lists its links there)
            frames = _named_frames(ctx, data["frame"], len(joints))
        else:  # by default the root link and every joint's link
            frames = (LinkFrame(root, 0),) + tuple(LinkFrame(j.link, k) for k, j in enumerate(joints, start=1))
        frames = tuple(sorted(frames, key=lambda f: f.link))  # stable: the file's order within a link
        names = [f.name for f in frames]
        if len(set(names)) != len(names):
            dup = sorted({x for x in names if names.count(x) > 1})
            raise ctx.fail("top level", f"field 'frame': frame names must be unique, repeated: {', '.join(dup)}")
    names = [j.name for j in joints]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise ctx.fail("top level", f"field 'joint': joint names must be unique, repeated: {', '.join(dup)}")
    home = None
    if "home" in data:
        home = vector(ctx, "top level", "home", data["home"], len(joints))
        for k, (v, j) in enumerate(zip(home, joints)):
            if not j.continuous and not j.q_min <= v <= j.q_max:
                raise ctx.fail("top level", f"field 'home[{k}]': must lie in [q_min, q_max] of joint {k + 1} "
                                            f"([{j.q_min!r}, {j.q_max!r}]), got {v!r}")
    return Robot(name=name, gravity=gravity, joints=joints, base=base, tool=tool, frames=frames, source=source,
                 source_sha256=sha256, root=root, home=home, dh=dh, dh_rows=tuple(rows), dh_tool=dh_tool)


def load_robot(path: str | Path) -> Robot:
    """Read and validate a robot file, given by path or as the name of a shipped robot
    (``load_robot("cobot7")``); raises RobotFileError with a one-line message."""
    path = resolve_robot_path(path)
    data, raw = read_toml(path)
    return parse_robot(data, source=str(path), sha256=hashlib.sha256(raw).hexdigest())
