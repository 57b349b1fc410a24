"""The robot file (TOML) and the one frozen robot model shared by generator, library and tests.

Units: lengths in m, angles in rad, mass in kg, inertia in kg·m², velocities in rad/s, torques in N·m.

Conventions
-----------
``dh = "standard"``: A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)  (the paper's eq. 1); joint i turns about
the z axis of DH frame i-1.
``dh = "modified"`` (Craig): A_i = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i); a joint row holds the
a_{i-1}, α_{i-1} printed on it, and joint i turns about the z axis of DH frame i.
In both, θ_i = q_i + offset_i, link i is rigidly attached to DH frame i, and its centre of mass and
inertia (about the CoM, tensor entries as in URDF) are expressed in the axes of DH frame i.
The optional ``armature`` of a joint (kg·m², default 0) is the rotor inertia reflected through the
gearing, N² J_rotor: it adds to the diagonal M_ii and to τ_i as armature_i q̈_i (as Pinocchio's
``model.armature``); the paper's model has none.
``base`` maps world -> DH frame 0, ``tool`` maps DH frame n -> tool frame; each is
``{xyz = [x, y, z], rpy = [roll, pitch, yaw]}`` with R = Rz(yaw) Ry(pitch) Rx(roll).

Example
-------
>>> from cobot_casadi.robot import load_robot, ROBOTS_DIR
>>> robot = load_robot(ROBOTS_DIR / "cobot7.toml")
>>> robot.n, robot.dh, round(robot.total_mass, 2)
(7, 'standard', 20.38)
"""
from __future__ import annotations

import difflib
import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROBOTS_DIR = Path(__file__).resolve().parent.parent / "robots"

DH_CONVENTIONS = ("standard", "modified")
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


class RobotFileError(ValueError):
    """A robot file that cannot be used; str() is one line naming file, joint and field."""


@dataclass(frozen=True)
class Joint:
    """One DH row with its link's inertial data (see the module docstring for conventions)."""

    a: float
    alpha: float
    d: float
    offset: float
    q_min: float
    q_max: float
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]  # Ixx, Iyy, Izz, Ixy, Ixz, Iyz
    qd_max: float | None = None
    tau_max: float | None = None
    name: str = ""
    armature: float = 0.0  # kg·m², reflected rotor inertia N² J_rotor, added to M_ii (0: links only)

    @property
    def inertia_matrix(self) -> np.ndarray:
        """3x3 inertia tensor about the CoM in the axes of DH frame i."""
        xx, yy, zz, xy, xz, yz = self.inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


@dataclass(frozen=True)
class Frame:
    """A fixed transform: translation xyz (m) and rpy = [roll, pitch, yaw], R = Rz(yaw)Ry(pitch)Rx(roll)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Robot:
    """The frozen robot model: read once from a robot file, shared by generator, library and tests."""

    name: str
    dh: str
    gravity: tuple[float, float, float]
    joints: tuple[Joint, ...]
    base: Frame
    tool: Frame
    source: str  # path of the robot file it was read from
    source_sha256: str  # hash of the file's bytes, written into the generated provenance header

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def model_sha256(self) -> str:
        """Hash of the model's content (every field but the file path and the file hash): what the
        generated C depends on. A robot changed in memory (``dataclasses.replace``) gets a new one."""
        content = (self.name, self.dh, self.gravity, self.joints, self.base, self.tool)
        return hashlib.sha256(repr(content).encode()).hexdigest()

    @property
    def q_min(self) -> np.ndarray:
        return np.array([j.q_min for j in self.joints])

    @property
    def q_max(self) -> np.ndarray:
        return np.array([j.q_max for j in self.joints])

    @property
    def q_mid(self) -> np.ndarray:
        """Joint mid-range, the q̄ of eq. (16)."""
        return 0.5 * (self.q_min + self.q_max)

    @property
    def qd_max(self) -> np.ndarray | None:
        """Joint speed limits, or None unless every joint states one."""
        v = [j.qd_max for j in self.joints]
        return None if any(x is None for x in v) else np.array(v)

    @property
    def tau_max(self) -> np.ndarray | None:
        """Joint torque limits, or None unless every joint states one."""
        v = [j.tau_max for j in self.joints]
        return None if any(x is None for x in v) else np.array(v)

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertias (kg·m²), one per joint; zeros where the file gives none."""
        return np.array([j.armature for j in self.joints])

    def links_only(self) -> "Robot":
        """The same robot with every armature set to 0: the rigid links alone (the paper's model)."""
        from dataclasses import replace

        return replace(self, joints=tuple(replace(j, armature=0.0) for j in self.joints))

    @property
    def total_mass(self) -> float:
        return float(sum(j.mass for j in self.joints))

    def random_q(self, rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
        """A random configuration inside the limits, `margin` (fraction of each range) from them."""
        lo, hi = self.q_min, self.q_max
        span = hi - lo
        return rng.uniform(lo + margin * span, hi - margin * span)


# ---------------------------------------------------------------------------------------------
# Loading and validation
# ---------------------------------------------------------------------------------------------


def _near(key: str, allowed) -> str:
    m = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.6)
    return f" (did you mean '{m[0]}'?)" if m else ""


class _Ctx:
    """Builds the one-line error messages: '<file>: joint 3: field 'mass': ...'."""

    def __init__(self, path: str):
        self.path = path

    def fail(self, where: str, msg: str) -> RobotFileError:
        return RobotFileError(f"{self.path}: {where}: {msg}")


def _check_keys(ctx: _Ctx, where: str, table: dict, required, optional) -> None:
    allowed = tuple(required) + tuple(optional)
    for key in table:
        if key not in allowed:
            raise ctx.fail(where, f"unknown key '{key}'{_near(key, allowed)}")
    for key in required:
        if key not in table:
            raise ctx.fail(where, f"missing key '{key}'")


def _number(ctx: _Ctx, where: str, field: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ctx.fail(where, f"field '{field}': expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ctx.fail(where, f"field '{field}': must be finite, got {value!r}")
    return v


def _vector(ctx: _Ctx, where: str, field: str, value, length: int) -> tuple[float, ...]:
    if not isinstance(value, list):
        raise ctx.fail(where, f"field '{field}': expected a list of {length} numbers, got {value!r}")
    if len(value) != length:
        raise ctx.fail(where, f"field '{field}': expected {length} numbers, got {len(value)}")
    return tuple(_number(ctx, where, f"{field}[{k}]", x) for k, x in enumerate(value))


def _frame(ctx: _Ctx, field: str, value) -> Frame:
    if value is None:
        return Frame()
    if not isinstance(value, dict):
        raise ctx.fail(field, f"expected a table {{xyz = [...], rpy = [...]}}, got {value!r}")
    for key in value:
        if key not in FRAME_KEYS:
            raise ctx.fail(field, f"unknown key '{key}'{_near(key, FRAME_KEYS)}")
    xyz = _vector(ctx, field, "xyz", value.get("xyz", [0.0, 0.0, 0.0]), 3)
    rpy = _vector(ctx, field, "rpy", value.get("rpy", [0.0, 0.0, 0.0]), 3)
    return Frame(xyz=xyz, rpy=rpy)


def _check_inertia(ctx: _Ctx, where: str, inertia: tuple[float, ...]) -> None:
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


def _joint(ctx: _Ctx, k: int, table) -> Joint:
    where = f"joint {k + 1}"
    if not isinstance(table, dict):
        raise ctx.fail(where, f"expected a [[joint]] table, got {table!r}")
    _check_keys(ctx, where, table, JOINT_KEYS_REQUIRED, JOINT_KEYS_OPTIONAL)
    num = {f: _number(ctx, where, f, table[f]) for f in ("a", "alpha", "d", "offset", "q_min", "q_max", "mass")}
    if num["mass"] <= 0.0:
        raise ctx.fail(where, f"field 'mass': must be > 0, got {table['mass']!r}")
    if num["q_min"] >= num["q_max"]:
        raise ctx.fail(where, f"field 'q_min': must be < q_max ({num['q_max']!r}), got {table['q_min']!r}")
    com = _vector(ctx, where, "com", table["com"], 3)
    inertia = _vector(ctx, where, "inertia", table["inertia"], 6)
    _check_inertia(ctx, where, inertia)
    opt = {}
    for f in ("qd_max", "tau_max"):
        if f in table:
            opt[f] = _number(ctx, where, f, table[f])
            if opt[f] <= 0.0:
                raise ctx.fail(where, f"field '{f}': must be > 0, got {table[f]!r}")
    if "armature" in table:
        opt["armature"] = _number(ctx, where, "armature", table["armature"])
        if opt["armature"] < 0.0:
            raise ctx.fail(where, f"field 'armature': must be >= 0 (kg m^2), got {table['armature']!r}")
    name = table.get("name", f"joint{k + 1}")
    if not isinstance(name, str):
        raise ctx.fail(where, f"field 'name': expected a string, got {name!r}")
    return Joint(com=com, inertia=inertia, name=name, **num, **opt)


def parse_robot(data: dict, source: str = "<robot>", sha256: str = "") -> Robot:
    """Validate a parsed robot-file table and build the frozen model (raises RobotFileError)."""
    ctx = _Ctx(source)
    _check_keys(ctx, "top level", data, TOP_KEYS_REQUIRED, TOP_KEYS_OPTIONAL)
    name = data["name"]
    if not isinstance(name, str) or not name.isidentifier():
        raise ctx.fail("top level", f"field 'name': expected a C identifier such as 'cobot7', got {name!r}")
    dh = data["dh"]
    if dh not in DH_CONVENTIONS:
        raise ctx.fail("top level", f"field 'dh': expected 'standard' or 'modified', got {dh!r}{_near(str(dh), DH_CONVENTIONS)}")
    gravity = _vector(ctx, "top level", "gravity", data["gravity"], 3)
    joints_raw = data["joint"]
    if not isinstance(joints_raw, list):
        raise ctx.fail("top level", f"field 'joint': expected [[joint]] tables, got {joints_raw!r}")
    if len(joints_raw) < MIN_JOINTS:
        raise ctx.fail("top level", f"field 'joint': a robot needs at least {MIN_JOINTS} [[joint]] tables, got {len(joints_raw)}")
    joints = tuple(_joint(ctx, k, t) for k, t in enumerate(joints_raw))
    return Robot(
        name=name,
        dh=dh,
        gravity=gravity,
        joints=joints,
        base=_frame(ctx, "base", data.get("base")),
        tool=_frame(ctx, "tool", data.get("tool")),
        source=source,
        source_sha256=sha256,
    )


def load_robot(path: str | Path) -> Robot:
    """Read and validate a robot file; raises RobotFileError with a one-line message."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RobotFileError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RobotFileError(f"{path}: not valid TOML: {exc}") from None
    return parse_robot(data, source=str(path), sha256=hashlib.sha256(raw).hexdigest())


def shipped_robots() -> list[Path]:
    """The robot files in robots/, sorted by name."""
    return sorted(ROBOTS_DIR.glob("*.toml"))
