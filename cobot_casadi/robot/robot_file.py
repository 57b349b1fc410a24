"""The robot file (TOML): reading, validating and building the frozen :class:`~.model.Robot`.

Every problem is one :class:`RobotFileError` whose text names the file, the joint and the field
(``robots/x.toml: joint 2: field 'mass': must be > 0, got -1.0``); the CLI prints it on one line
and exits with code 2.

>>> load_robot("panda").name  # a shipped robot by name; any path works too
'panda'
"""
from __future__ import annotations

import hashlib
import tomllib
from pathlib import Path

import numpy as np

from .errors import RobotFileError
from .fields import Context, check_keys, near, number, vector
from .model import DH_CONVENTIONS, Frame, Joint, Robot
from .shipped import resolve_robot_path

TOP_KEYS_REQUIRED = ("name", "dh", "gravity", "joint")
TOP_KEYS_OPTIONAL = ("base", "tool", "description", "assumptions", "home")
JOINT_KEYS_REQUIRED = ("a", "alpha", "d", "offset", "q_min", "q_max", "mass", "com", "inertia")
JOINT_KEYS_OPTIONAL = ("qd_max", "tau_max", "armature", "name")
FRAME_KEYS = ("xyz", "rpy")
# The Python API returns n-vectors as 1-D arrays and 1x1 outputs as floats: with one joint the two
# cannot be told apart (M would be a float, J a 6-vector), so a robot has at least two joints.
MIN_JOINTS = 2

# Tolerance of the triangle-inequality and positive-definiteness checks on inertia: relative to
# the largest principal moment, so that tensors printed to 6 digits are not rejected for rounding.
INERTIA_REL_TOL = 1e-9



def _frame(ctx: Context, field: str, value) -> Frame:
    if value is None:
        return Frame()
    if not isinstance(value, dict):
        raise ctx.fail(field, f"expected a table {{xyz = [...], rpy = [...]}}, got {value!r}")
    for key in value:
        if key not in FRAME_KEYS:
            raise ctx.fail(field, f"unknown key '{key}'{near(key, FRAME_KEYS)}")
    xyz = vector(ctx, field, "xyz", value.get("xyz", [0.0, 0.0, 0.0]), 3)
    rpy = vector(ctx, field, "rpy", value.get("rpy", [0.0, 0.0, 0.0]), 3)
    return Frame(xyz=xyz, rpy=rpy)


def _check_inertia(ctx: Context, where: str, inertia: tuple[float, ...]) -> None:
    xx, yy, zz, xy, xz, yz = inertia
    moments = np.linalg.eigvalsh(np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
    scale = max(abs(moments).max(), 1e-300)
    if moments[0] <= INERTIA_REL_TOL * scale:
        raise ctx.fail(
            where,
            f"field 'inertia': not positive definite (principal moments {_fmt(moments)}), got {list(inertia)}",
        )
    a, b, c = moments  # ascending
    if a + b < c * (1.0 - INERTIA_REL_TOL):
        raise ctx.fail(
            where,
            "field 'inertia': principal moments violate the triangle inequality "
            f"({a:.6g} + {b:.6g} < {c:.6g}), got {list(inertia)}",
        )


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in v) + "]"


def _joint(ctx: Context, k: int, table) -> Joint:
    where = f"joint {k + 1}"
    if not isinstance(table, dict):
        raise ctx.fail(where, f"expected a [[joint]] table, got {table!r}")
    check_keys(ctx, where, table, JOINT_KEYS_REQUIRED, JOINT_KEYS_OPTIONAL)
    num = {f: number(ctx, where, f, table[f]) for f in ("a", "alpha", "d", "offset", "q_min", "q_max", "mass")}
    if num["mass"] <= 0.0:
        raise ctx.fail(where, f"field 'mass': must be > 0, got {table['mass']!r}")
    if num["q_min"] >= num["q_max"]:
        raise ctx.fail(where, f"field 'q_min': must be < q_max ({num['q_max']!r}), got {table['q_min']!r}")
    com = vector(ctx, where, "com", table["com"], 3)
    inertia = vector(ctx, where, "inertia", table["inertia"], 6)
    _check_inertia(ctx, where, inertia)
    opt = {}
    for f in ("qd_max", "tau_max"):
        if f in table:
            opt[f] = number(ctx, where, f, table[f])
            if opt[f] <= 0.0:
                raise ctx.fail(where, f"field '{f}': must be > 0, got {table[f]!r}")
    if "armature" in table:
        opt["armature"] = number(ctx, where, "armature", table["armature"])
        if opt["armature"] < 0.0:
            raise ctx.fail(where, f"field 'armature': must be >= 0 (kg m^2), got {table['armature']!r}")
    name = table.get("name", f"joint{k + 1}")
    if not isinstance(name, str):
        raise ctx.fail(where, f"field 'name': expected a string, got {name!r}")
    return Joint(com=com, inertia=inertia, name=name, **num, **opt)


def parse_robot(data: dict, source: str = "<robot>", sha256: str = "") -> Robot:
    """Validate a parsed robot-file table and build the frozen model (raises RobotFileError)."""
    ctx = Context(source)
    check_keys(ctx, "top level", data, TOP_KEYS_REQUIRED, TOP_KEYS_OPTIONAL)
    name = data["name"]
    if not isinstance(name, str) or not name.isidentifier():
        raise ctx.fail("top level", f"field 'name': expected a C identifier such as 'cobot7', got {name!r}")
    dh = data["dh"]
    if dh not in DH_CONVENTIONS:
        raise ctx.fail("top level", f"field 'dh': expected 'standard' or 'modified', got {dh!r}{near(str(dh), DH_CONVENTIONS)}")
    gravity = vector(ctx, "top level", "gravity", data["gravity"], 3)
    joints_raw = data["joint"]
    if not isinstance(joints_raw, list):
        raise ctx.fail("top level", f"field 'joint': expected [[joint]] tables, got {joints_raw!r}")
    if len(joints_raw) < MIN_JOINTS:
        raise ctx.fail("top level", f"field 'joint': a robot needs at least {MIN_JOINTS} [[joint]] tables, got {len(joints_raw)}")
    joints = tuple(_joint(ctx, k, t) for k, t in enumerate(joints_raw))
    home = None
    if "home" in data:
        home = vector(ctx, "top level", "home", data["home"], len(joints))
        for k, (v, j) in enumerate(zip(home, joints)):
            if not j.q_min <= v <= j.q_max:
                raise ctx.fail("top level", f"field 'home[{k}]': must lie in [q_min, q_max] of joint {k + 1} "
                                            f"([{j.q_min!r}, {j.q_max!r}]), got {v!r}")
    return Robot(
        name=name,
        dh=dh,
        gravity=gravity,
        joints=joints,
        base=_frame(ctx, "base", data.get("base")),
        tool=_frame(ctx, "tool", data.get("tool")),
        source=source,
        source_sha256=sha256,
        home=home,
    )


def load_robot(path: str | Path) -> Robot:
    """Read and validate a robot file, given by path or as the name of a shipped robot
    (``load_robot("cobot7")``); raises RobotFileError with a one-line message."""
    path = resolve_robot_path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RobotFileError(f"{path}: not valid TOML: {exc}") from None
    return parse_robot(data, source=str(path), sha256=hashlib.sha256(raw).hexdigest())
