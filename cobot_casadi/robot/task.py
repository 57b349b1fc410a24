"""The task file (TOML): where the paper's two section-4 paths lie for one robot, and how to start.

The paper gives the end points of its paths but no orientations, durations or start; those are a
task's choices, so they are data, not code. A task file holds one table per path::

    tf = 10.0                          # s, duration of every path (eq. 26's t_f); a path may override it
    seed_q = [0.0, -0.785, ...]        # optional, rad: seed of the start configuration's IK
                                       #   (default: the robot file's `home`, else mid-range)

    [circle]                           # the half circle with AB as diameter (section 4, case 1)
    A = [0.3335, -0.4781, 0.2654]      # m, world frame: start point
    B = [0.3205, -0.2131, 0.2855]      # m, world frame: end point
    bulge = [0.0, 0.0, 1.0]            # the circle's plane holds AB and this direction; it bulges towards it
    eta2_start = [2.5, 0.0, -2.0]      # rad, tool RPY [psi, theta, phi] at t = 0, R = Rz(psi) Ry(theta) Rx(phi)
    eta2_end = [2.8, 0.3, -1.7]        # rad, tool RPY at t = t_f (interpolated by eq. 26's sigma)

    [line]                             # the segment AB (section 4, case 2): A, B, eta2_start, eta2_end, optional tf

Units: m, rad, s. A bad file gets one line naming the file, the table and the field (exit 2 in the
CLI), like a bad robot file.

>>> from cobot_casadi.robot.shipped import TASKS_DIR
>>> task = load_task(TASKS_DIR / "cobot7.toml")
>>> task.path("line").A, task.path("circle").tf
((0.3534, -0.4814, 0.2818), 10.0)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from .errors import RobotFileError
from .fields import Context, check_keys, number, read_toml, vector

PATH_KINDS = ("circle", "line")
TOP_KEYS = ("tf", "seed_q", "description", "assumptions") + PATH_KINDS
PATH_KEYS_REQUIRED = ("A", "B", "eta2_start", "eta2_end")
PATH_KEYS_OPTIONAL = {"circle": ("bulge", "tf"), "line": ("tf",)}
TF_DEFAULT = 10.0  # s, when a task file gives none
BULGE_DEFAULT = (0.0, 0.0, 1.0)  # the half circle bulges upwards unless the task says otherwise
# A position farther than this from the world origin is no robot's workspace (m).
MAX_COORDINATE = 100.0
# RPY angles are read within ±2π (rad): anything beyond is a unit mistake (degrees).
MAX_ANGLE = 2.0 * math.pi


@dataclass(frozen=True)
class PathSpec:
    """One path of a task: end points A, B (m, world), tool RPY at both ends (rad), duration (s),
    and for the circle the direction it bulges to."""

    kind: str
    A: tuple[float, float, float]
    B: tuple[float, float, float]
    eta2_start: tuple[float, float, float]
    eta2_end: tuple[float, float, float]
    tf: float = TF_DEFAULT
    bulge: tuple[float, float, float] = BULGE_DEFAULT

    def as_dict(self) -> dict:
        d = {"A": list(self.A), "B": list(self.B), "eta2_start": list(self.eta2_start),
             "eta2_end": list(self.eta2_end), "tf": self.tf}
        if self.kind == "circle":
            d["bulge"] = list(self.bulge)
        return d


@dataclass(frozen=True)
class Task:
    """The paths of one robot's task and the seed of its start configuration (None: the robot's own)."""

    paths: tuple[PathSpec, ...]
    seed_q: tuple[float, ...] | None = None
    source: str = "<task>"
    placement: dict = field(default_factory=dict, compare=False)  # how a placed task was chosen (empty for files)

    def path(self, kind: str) -> PathSpec:
        for p in self.paths:
            if p.kind == kind:
                return p
        have = ", ".join(p.kind for p in self.paths) or "none"
        raise RobotFileError(f"{self.source}: no [{kind}] table (this task has: {have})")

    def with_tf(self, tf: float) -> "Task":
        return replace(self, paths=tuple(replace(p, tf=float(tf)) for p in self.paths))

    def as_dict(self) -> dict:
        """JSON-ready: what a run records in its summary."""
        out = {"source": self.source, "paths": {p.kind: p.as_dict() for p in self.paths},
               "seed_q": None if self.seed_q is None else list(self.seed_q)}
        if self.placement:
            out["placement"] = self.placement
        return out


def _point(ctx: Context, where: str, key: str, value) -> tuple[float, float, float]:
    v = vector(ctx, where, key, value, 3)
    if max(abs(x) for x in v) > MAX_COORDINATE:
        raise ctx.fail(where, f"field '{key}': coordinates must be within ±{MAX_COORDINATE:g} m, got {list(v)}")
    return v


def _angles(ctx: Context, where: str, key: str, value) -> tuple[float, float, float]:
    v = vector(ctx, where, key, value, 3)
    if max(abs(x) for x in v) > MAX_ANGLE:
        raise ctx.fail(where, f"field '{key}': angles must be within ±2π rad (degrees given?), got {list(v)}")
    return v


def _duration(ctx: Context, where: str, value) -> float:
    tf = number(ctx, where, "tf", value)
    if tf <= 0.0:
        raise ctx.fail(where, f"field 'tf': must be > 0 s, got {value!r}")
    return tf


def _path(ctx: Context, kind: str, table, tf: float) -> PathSpec:
    where = f"[{kind}]"
    if not isinstance(table, dict):
        raise ctx.fail(where, f"expected a table, got {table!r}")
    check_keys(ctx, where, table, PATH_KEYS_REQUIRED, PATH_KEYS_OPTIONAL[kind])
    A, B = _point(ctx, where, "A", table["A"]), _point(ctx, where, "B", table["B"])
    if math.dist(A, B) < 1e-6:
        raise ctx.fail(where, f"field 'B': must differ from A by more than 1 µm, got {list(B)}")
    spec = PathSpec(kind=kind, A=A, B=B, eta2_start=_angles(ctx, where, "eta2_start", table["eta2_start"]),
                    eta2_end=_angles(ctx, where, "eta2_end", table["eta2_end"]),
                    tf=_duration(ctx, where, table["tf"]) if "tf" in table else tf)
    if "bulge" in table:
        bulge = vector(ctx, where, "bulge", table["bulge"], 3)
        ab = [b - a for a, b in zip(A, B)]
        cross = (ab[1] * bulge[2] - ab[2] * bulge[1], ab[2] * bulge[0] - ab[0] * bulge[2], ab[0] * bulge[1] - ab[1] * bulge[0])
        if math.hypot(*cross) <= 1e-9 * math.hypot(*ab) * max(math.hypot(*bulge), 1e-300):
            raise ctx.fail(where, f"field 'bulge': must not be zero or parallel to AB, got {list(bulge)}")
        spec = replace(spec, bulge=bulge)
    return spec


def parse_task(data: dict, source: str = "<task>", n_joints: int | None = None) -> Task:
    """Validate a parsed task table (raises RobotFileError); `n_joints` checks the length of seed_q."""
    ctx = Context(source)
    check_keys(ctx, "top level", data, (), TOP_KEYS)
    tf = _duration(ctx, "top level", data["tf"]) if "tf" in data else TF_DEFAULT
    paths = tuple(_path(ctx, kind, data[kind], tf) for kind in PATH_KINDS if kind in data)
    if not paths:
        raise ctx.fail("top level", f"a task needs at least one of the tables {', '.join(f'[{k}]' for k in PATH_KINDS)}")
    seed_q = None
    if "seed_q" in data:
        raw = data["seed_q"]
        length = n_joints if n_joints is not None else (len(raw) if isinstance(raw, list) else 0)
        seed_q = vector(ctx, "top level", "seed_q", raw, length)
    return Task(paths=paths, seed_q=seed_q, source=source)


def load_task(path: str | Path, n_joints: int | None = None) -> Task:
    """Read and validate a task file; raises RobotFileError with a one-line message."""
    path = Path(path)
    data, _ = read_toml(path)
    return parse_task(data, source=str(path), n_joints=n_joints)
