"""The C timing harness of one robot, generated from its index header ``<robot>.h``.

Nothing here knows the registered functions: every ``int <fn>(const casadi_real** arg, ...)``
prototype of the header is benchmarked, with the inputs, outputs and work sizes its macros give
(``<FN>_SZ_ARG/_SZ_RES/_SZ_IW/_SZ_W``, ``<FN>_IN_<NAME> <i>  /* RxC */``, ``<FN>_OUT_...``). A
function added to the registry is therefore benchmarked as soon as it is generated. What is
per-input is only how to draw a sensible value for an input *name* (``INPUT_MODELS``), with a
generic fallback for names it does not know.

>>> spec = parse_header('''
... #define R2_FK_SZ_ARG 1
... #define R2_FK_SZ_RES 1
... #define R2_FK_SZ_IW 0
... #define R2_FK_SZ_W 4
... #define R2_FK_IN_Q 0  /* 2x1 */
... #define R2_FK_OUT_T 0  /* 4x4 */
... int r2_fk(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
... ''')
>>> spec[0].name, spec[0].inputs[0], spec[0].n_out
('r2_fk', IOSpec(name='q', index=0, rows=2, cols=1), 16)
"""
from __future__ import annotations

import math
import re
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from cobot_casadi.spatial.rotations import rotation_from_yaw_pitch_roll as matrix_from_rpy
from cobot_casadi.ik.solver import SOLVE_PARAMS
from cobot_casadi.ik.solver import SolveSettings
from cobot_casadi.loops.ik_loop import ALPHA_DEFAULT, K_DEFAULT
from cobot_casadi.numeric.reference import frame_transforms
from cobot_casadi.numeric.reference import tool_transform
from cobot_casadi.spatial.rotations import yaw_pitch_roll_from_rotation as rpy_from_matrix
from cobot_casadi.symbolic.ik import IKParams
from cobot_casadi.symbolic.ik import n_params
from cobot_casadi.symbolic.ik_qp import STATUS_ITERATION_CAP, QPParams, build_ik_step_qp, n_params_qp

TEMPLATE = Path(__file__).resolve().parent / "harness_template.c"

_PROTO = re.compile(
    r"^int (\w+)\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\);",
    re.M,
)
_DEFINE = re.compile(r"^#define (\w+) (\d+)(?:\s*/\*\s*(\d+)x(\d+)\s*\*/)?", re.M)


@dataclass(frozen=True)
class IOSpec:
    """One dense input or output: its name (lower case, as in the header macros), index and shape."""

    name: str
    index: int
    rows: int
    cols: int

    @property
    def size(self) -> int:
        return self.rows * self.cols


@dataclass(frozen=True)
class FunctionSpec:
    """A generated function as its index header describes it."""

    name: str
    sz_arg: int
    sz_res: int
    sz_iw: int
    sz_w: int
    inputs: tuple[IOSpec, ...]
    outputs: tuple[IOSpec, ...]

    @property
    def macro(self) -> str:
        return self.name.upper()

    @property
    def n_in(self) -> int:
        """Input reals in total."""
        return sum(i.size for i in self.inputs)

    @property
    def n_out(self) -> int:
        """Output reals in total."""
        return sum(o.size for o in self.outputs)


def parse_header(text: str) -> list[FunctionSpec]:
    """Every function of an index header, in header order."""
    names = _PROTO.findall(text)
    macros = sorted(((n.upper(), n) for n in names), key=lambda p: -len(p[0]))  # longest prefix first
    fields: dict[str, dict] = {n: {"sz": {}, "in": [], "out": []} for n in names}
    for m in _DEFINE.finditer(text):
        macro, value = m.group(1), int(m.group(2))
        for up, name in macros:
            if not macro.startswith(up + "_"):
                continue
            rest = macro[len(up) + 1 :]
            if rest.startswith("SZ_"):
                fields[name]["sz"][rest[3:]] = value
            elif rest.startswith(("IN_", "OUT_")) and m.group(3):
                kind, io = rest.split("_", 1)
                fields[name][kind.lower()].append(IOSpec(io.lower(), value, int(m.group(3)), int(m.group(4))))
            break
    out = []
    for name in names:
        f = fields[name]
        missing = {"ARG", "RES", "IW", "W"} - set(f["sz"])
        if missing:
            raise ValueError(f"index header: {name} has no {', '.join(sorted(missing))} size macro(s)")
        ins = tuple(sorted(f["in"], key=lambda i: i.index))
        outs = tuple(sorted(f["out"], key=lambda o: o.index))
        for kind, ios in (("input", ins), ("output", outs)):
            if [i.index for i in ios] != list(range(len(ios))):
                raise ValueError(f"index header: {name}: {kind} indices {[i.index for i in ios]} are not 0..n-1")
        if not ins or not outs:
            raise ValueError(f"index header: {name}: no input or no output macros")
        out.append(FunctionSpec(name, f["sz"]["ARG"], f["sz"]["RES"], f["sz"]["IW"], f["sz"]["W"], ins, outs))
    return out


# ---- inputs --------------------------------------------------------------------------------
# An input model draws (value, perturbation scale) for one input, both flat column-major arrays,
# from the robot, the input's spec, the seeded generator and the inputs of the same call drawn
# before it ({name: value}, e.g. q when drawing a reachable target η_d near the pose at q).
InputModel = Callable[["object", IOSpec, np.random.Generator, dict], tuple[np.ndarray, np.ndarray]]

PITCH_MAX = 1.2  # |θ| < 1.2 rad keeps the RPY maps well away from their singularity at ±π/2
Q_MARGIN = 0.1  # fraction of each joint range kept away from the limits
Q_AWAY_FROM_ZERO = 0.2  # rad: |q_i| at least this (q = 0 hides terms: sin 0 = 0, cos 0 = 1)


def _rpy(rng: np.random.Generator) -> np.ndarray:
    """η2 = [ψ, θ, φ] with the pitch θ inside (-1.2, 1.2)."""
    return np.array([rng.uniform(-math.pi, math.pi), rng.uniform(-PITCH_MAX, PITCH_MAX), rng.uniform(-math.pi, math.pi)])


def _flat(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=float).reshape(-1, order="F")


def _q(robot, io: IOSpec, rng, drawn=None):
    lo, hi = robot.q_range  # one turn around 0 for a continuous joint
    span = hi - lo
    lo, hi = lo + Q_MARGIN * span, hi - Q_MARGIN * span
    q = rng.uniform(lo, hi)
    for _ in range(100):  # redraw the joints that came out too close to 0
        near = np.abs(q) < Q_AWAY_FROM_ZERO
        if not near.any():
            break
        q[near] = rng.uniform(lo[near], hi[near])
    return q, np.ones_like(q)


def _qd(robot, io: IOSpec, rng, drawn=None):
    vmax = robot.qd_max if robot.qd_max is not None else np.ones(robot.n)
    v = rng.uniform(-0.5 * vmax, 0.5 * vmax)
    return v, np.ones_like(v)


def _qdd(robot, io: IOSpec, rng, drawn=None):
    a = rng.uniform(-2.0, 2.0, robot.n)
    return a, np.ones_like(a)


def _tau(robot, io: IOSpec, rng, drawn=None):
    tmax = robot.tau_max if robot.tau_max is not None else 10.0 * np.ones(robot.n)
    t = rng.uniform(-0.3 * tmax, 0.3 * tmax)
    return t, np.ones_like(t)


def _eta2(robot, io: IOSpec, rng, drawn=None):
    e = _rpy(rng)
    return e, np.ones(3)


def _eta(robot, io: IOSpec, rng, drawn=None):
    e = np.concatenate([rng.uniform(-0.5, 0.5, 3), _rpy(rng)])
    return e, np.ones(6)


def _R(robot, io: IOSpec, rng, drawn=None):
    return _flat(matrix_from_rpy(_rpy(rng))), np.ones(9)


def _T(robot, io: IOSpec, rng, drawn=None):
    T = np.eye(4)
    T[:3, :3] = matrix_from_rpy(_rpy(rng))
    T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
    scale = np.ones((4, 4))
    scale[3, :] = 0.0  # keep the homogeneous row [0 0 0 1]
    return _flat(T), _flat(scale)


def _gain(lo: float, hi: float):
    def model(robot, io: IOSpec, rng, drawn=None):
        k = rng.uniform(lo, hi, io.size)
        return k, np.ones_like(k)

    return model


def _const(value: float, scale: float):
    def model(robot, io: IOSpec, rng, drawn=None):
        return np.full(io.size, value), np.full(io.size, scale)

    return model


def _eta_dot(robot, io: IOSpec, rng, drawn=None):
    v = np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.3, 0.3, 3)])  # m/s, rad/s
    return v, np.ones(6)


def _generic(robot, io: IOSpec, rng, drawn=None):
    return rng.uniform(-0.5, 0.5, io.size), np.ones(io.size)


# name -> (expected shape given the robot, model). Names are the header's, lower case; a name
# ending in "_d" (a desired value: q_d, qd_d...) takes the model of the name without it.
INPUT_MODELS: dict[str, tuple[Callable, InputModel]] = {
    "q": (lambda r: (r.n, 1), _q),
    "qd": (lambda r: (r.n, 1), _qd),
    "qdd": (lambda r: (r.n, 1), _qdd),
    "tau": (lambda r: (r.n, 1), _tau),
    "u": (lambda r: (r.n, 1), _tau),  # joint torques commanded
    "kp": (lambda r: (r.n, 1), _gain(50.0, 200.0)),  # diagonal PD gains
    "kd": (lambda r: (r.n, 1), _gain(5.0, 30.0)),
    "eta2": (lambda r: (3, 1), _eta2),
    "eta": (lambda r: (6, 1), _eta),
    "r": (lambda r: (3, 3), _R),
    "t": (lambda r: (4, 4), _T),
    "eta_d_dot": (lambda r: (6, 1), _eta_dot),
    "q0": (lambda r: (r.n, 1), _q),  # an initial guess
    "dt": (lambda r: (1, 1), _const(1e-3, 1e-2)),  # a 1 kHz control period
    "gcomp": (lambda r: (1, 1), _const(0.0, 0.0)),  # a 0/1 switch: off, never perturbed
}

# ---- inputs of the IK functions (eqs. 11-19) ------------------------------------------------
# The IK step is benchmarked as the path loop calls it (cobot_casadi/ik_loop.py): the parameter
# vector p of IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT) (RPY error, the paper's), a target η_d a
# small tracking error away from the pose at the drawn q, a moderate η̇_d. The single-pose solve
# as IKSolver calls it: p of ik.SOLVE_PARAMS, s of ik.SolveSettings(), a start q0 about 0.2 rad per
# joint away from a configuration whose pose is the target (one call = ik.SOLVE_BLOCK iterations).
IK_TRACKING_ERROR = (1e-3, 1e-3)  # m, rad: about what the 1 kHz loop sees
IK_SOLVE_START_OFFSET = 0.2  # rad per joint between q0 and the configuration of the target
OBSTACLE_OFFSET = 0.15  # m: obstacle point beside the middle DH frame's origin


def _pose_eta(robot, q: np.ndarray) -> np.ndarray:
    """η(q) = [x, y, z, ψ, θ, φ] of the tool (NumPy reference FK)."""

    T = tool_transform(robot, q)
    return np.concatenate([T[:3, 3], rpy_from_matrix(T[:3, :3])])


def _q_of(robot, drawn: dict | None, rng) -> np.ndarray:
    if drawn:
        for key in ("q", "q0"):
            if key in drawn and drawn[key].size == robot.n:
                return drawn[key]
    return _q(robot, None, rng)[0]


def _ik_target(robot, io: IOSpec, rng, drawn=None):
    """η_d a small tracking error (IK_TRACKING_ERROR) away from η(q) of the drawn q."""
    eta = _pose_eta(robot, _q_of(robot, drawn, rng))
    e_pos, e_rot = IK_TRACKING_ERROR
    d = np.concatenate([rng.normal(size=3), rng.normal(size=3)])
    d[:3] *= e_pos / np.linalg.norm(d[:3])
    d[3:] *= e_rot / np.linalg.norm(d[3:])
    return eta + d, np.ones(6)


def _ik_solve_target(robot, io: IOSpec, rng, drawn=None):
    """η_d = η(q*) with q* = the drawn q0 moved by ±IK_SOLVE_START_OFFSET per joint (inside the limits)."""
    q0 = _q_of(robot, drawn, rng)
    q_star = np.clip(q0 + rng.choice([-1.0, 1.0], robot.n) * IK_SOLVE_START_OFFSET, robot.q_min, robot.q_max)
    return _pose_eta(robot, q_star), np.ones(6)


def _eta_ddot(robot, io: IOSpec, rng, drawn=None):
    a = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, 3)])  # m/s², rad/s²
    return a, np.ones(6)


def _loop_params(robot, io: IOSpec, rng, drawn=None):
    """p of the path loop's defaults: IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT); never perturbed."""

    p = IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT).vector(robot.n)
    return p, np.zeros_like(p)


def _loop_params_obstacle(robot, io: IOSpec, rng, drawn=None):
    """As _loop_params with an obstacle point OBSTACLE_OFFSET beside the middle DH frame's origin
    at the drawn q and α_o = 1 (the ik command's default --alpha-obstacle)."""

    frames = frame_transforms(robot, _q_of(robot, drawn, rng))
    mid = frames[len(frames) // 2]
    o = mid[:3, 3] + OBSTACLE_OFFSET * mid[:3, 0]
    p = IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT, obstacle=tuple(o), alpha_obstacle=1.0).vector(robot.n)
    return p, np.zeros_like(p)


def _solve_params(robot, io: IOSpec, rng, drawn=None):
    """p of the single-pose solve (ik.SOLVE_PARAMS); never perturbed."""

    p = SOLVE_PARAMS.vector(robot.n)
    return p, np.zeros_like(p)


def _solve_settings(robot, io: IOSpec, rng, drawn=None):
    """s = ik.SolveSettings().vector() = [tol_pos, tol_rot, max_step, e_ref]; never perturbed."""

    s = SolveSettings().vector()
    return s, np.zeros_like(s)


def _n_params(obstacle: bool = False):
    def shape(r):

        return (n_params(r.n, obstacle=obstacle), 1)

    return shape


def _six(r):
    return (6, 1)


# ---- inputs of the QP step <robot>_ik_step_qp ----------------------------------------------------
# As the path loop calls it (loops/ik_loop.py): p of QPParams(IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT))
# with the robot's limits, q_ref = q (the box at the drawn q; perturbed with it), y_warm = 0. Inside
# the limits with a small tracking error no bound is active: eq. (19)'s y is optimal at once and the
# generated C runs no Newton iteration (it runs one only while not converged). The worst case, the
# variant "cap" (``--inputs ik_step_qp=cap``), measures a call at the iteration cap: a seeded state
# with the limits shrunk by QP_CAP_SHRINK about their middle (joints outside), speed limits ×
# QP_CAP_SPEED, a fast task, a cold start, found by evaluating the CasADi Function until status
# bit 8 is set; nothing is perturbed there (every call is that state).
QP_CAP_SHRINK = 0.6
QP_CAP_SPEED = 0.1
QP_CAP_TRIES = 500
_QP_CAP_STATES: dict = {}  # (robot name, q bytes) -> the cap state whose q was drawn


def _qp_loop_params(robot, io: IOSpec, rng, drawn=None):
    """p of the path loop's QP step (QPParams of the loop's eq. 19 parameters); never perturbed."""
    p = QPParams(IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT), qd_max=None if robot.qd_max is not None else 1.0).vector(robot)
    return p, np.zeros_like(p)


def _qp_ref(robot, io: IOSpec, rng, drawn=None):
    """q_ref = the drawn q, perturbed with it (the box of explicit Euler)."""
    q = _q_of(robot, drawn, rng)
    return q.copy(), np.ones_like(q)


def _zeros_fixed(robot, io: IOSpec, rng, drawn=None):
    return np.zeros(io.size), np.zeros(io.size)


def _qp_cap_state(robot, rng) -> dict:
    """A seeded state at which <robot>_ik_step_qp ends at its iteration cap (see above)."""
    f = build_ik_step_qp(robot)
    mid, half = robot.q_mid, 0.5 * (robot.q_max - robot.q_min)
    qd = (robot.qd_max if robot.qd_max is not None else np.ones(robot.n)) * QP_CAP_SPEED
    c = tuple(np.full(robot.n, 1.0 / QP_CAP_SHRINK ** 2))
    box = QPParams(IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT, c=c), q_min=mid - QP_CAP_SHRINK * half,
                   q_max=mid + QP_CAP_SHRINK * half, qd_max=qd, gamma=50.0, warm=False)
    p = box.vector(robot)
    for _ in range(QP_CAP_TRIES):
        q = _q(robot, None, rng)[0]
        eta_d = _pose_eta(robot, q) + np.concatenate([rng.normal(0, 0.01, 3), rng.normal(0, 0.02, 3)])
        eta_d_dot = 5.0 * np.concatenate([rng.normal(0, 0.1, 3), rng.normal(0, 0.2, 3)])
        out = f(q=q, eta_d=eta_d, eta_d_dot=eta_d_dot, p=p, q_ref=q, y_warm=np.zeros(6))
        if int(out["status"]) & STATUS_ITERATION_CAP:
            state = {"q": q, "eta_d": eta_d, "eta_d_dot": eta_d_dot, "p": p, "q_ref": q, "y_warm": np.zeros(6)}
            _QP_CAP_STATES[robot.name, q.tobytes()] = state
            return state
    raise RuntimeError(f"{robot.name}: no state at the QP step's iteration cap in {QP_CAP_TRIES} draws")


def _qp_cap_input(name: str):
    def model(robot, io: IOSpec, rng, drawn=None):
        if name == "q":
            v = _qp_cap_state(robot, rng)["q"]
        else:
            v = _QP_CAP_STATES[robot.name, drawn["q"].tobytes()][name]
        return np.array(v, dtype=float), np.zeros(io.size)

    return model


def _n_params_qp(r):
    return (n_params_qp(r.n), 1)


# Per function (by suffix), models that take precedence over INPUT_MODELS: for inputs whose
# meaning depends on the function, e.g. a packed parameter vector ``p``. Inputs without any model
# get uniform(-0.5, 0.5) and are listed in the results ("generic_inputs"), since figures measured
# with meaningless inputs (a negative damping, a solver that never converges) may not be typical.
FUNCTION_INPUTS: dict[str, dict[str, tuple[Callable, InputModel]]] = {
    "ik_step": {"eta_d": (_six, _ik_target), "p": (_n_params(), _loop_params)},
    "ik_step_rate": {"eta_d": (_six, _ik_target), "eta_d_ddot": (_six, _eta_ddot), "p": (_n_params(), _loop_params)},
    "ik_step_obstacle": {"eta_d": (_six, _ik_target), "p": (_n_params(obstacle=True), _loop_params_obstacle)},
    "ik_solve": {"eta_d": (_six, _ik_solve_target), "p": (_n_params(), _solve_params),
                 "s": (lambda r: (4, 1), _solve_settings)},
    "ik_step_qp": {"eta_d": (_six, _ik_target), "p": (_n_params_qp, _qp_loop_params),
                   "q_ref": (lambda r: (r.n, 1), _qp_ref), "y_warm": (_six, _zeros_fixed)},
}
# Named input variants of a function ("<suffix>@<variant>", chosen by ``--inputs SUFFIX=VARIANT``): a
# model for every input.
FUNCTION_INPUTS["ik_step_qp@cap"] = {
    name: (shape, _qp_cap_input(name)) for name, shape in (
        ("q", lambda r: (r.n, 1)), ("eta_d", _six), ("eta_d_dot", _six), ("p", _n_params_qp),
        ("q_ref", lambda r: (r.n, 1)), ("y_warm", _six))}


def _model_of(robot, spec: FunctionSpec, io: IOSpec, variants: dict | None = None):
    suffix = spec.name[len(robot.name) + 1 :]
    variant = (variants or {}).get(suffix)
    own = FUNCTION_INPUTS[f"{suffix}@{variant}"] if variant else FUNCTION_INPUTS.get(suffix, {})
    for key in (io.name, io.name.removesuffix("_d")):
        for table in (own, INPUT_MODELS):
            if key in table:
                shape_of, model = table[key]
                if shape_of(robot) == (io.rows, io.cols):
                    return model
    return None


def draw_inputs(robot, spec: FunctionSpec, seed: int, warn=True,
                variants: dict | None = None) -> tuple[list[np.ndarray], list[np.ndarray], list[str]]:
    """Seeded values and perturbation scales of every input of `spec` (flat, column-major), and
    the names of the inputs drawn by the generic fallback; `variants` = {suffix: variant} selects
    the input models ``FUNCTION_INPUTS["<suffix>@<variant>"]``."""
    rng = np.random.default_rng([seed, zlib.crc32(spec.name.encode())])
    values, scales, generic = [], [], []
    drawn: dict[str, np.ndarray] = {}
    for io in spec.inputs:
        model = _model_of(robot, spec, io, variants)
        if model is None:
            model = _generic
            generic.append(io.name)
            if warn:
                print(f"bench: note: {spec.name}: no input model for '{io.name}' ({io.rows}x{io.cols}); "
                      "using uniform(-0.5, 0.5)", file=sys.stderr)
        v, s = model(robot, io, rng, drawn)
        drawn[io.name] = _flat(v)
        values.append(_flat(v))
        scales.append(_flat(s))
    return values, scales, generic


# ---- C source ------------------------------------------------------------------------------


def _c_array(name: str, values) -> str:
    body = ", ".join(repr(float(x)) for x in values)
    return f"static const double {name}[{len(values)}] = {{{body}}};"


def function_block(spec: FunctionSpec, values: list[np.ndarray], scales: list[np.ndarray]) -> str:
    fn, up = spec.name, spec.macro
    lines = [f"/* {fn}: in " + ", ".join(f"{i.name} {i.rows}x{i.cols}" for i in spec.inputs)
             + "; out " + ", ".join(f"{o.name} {o.rows}x{o.cols}" for o in spec.outputs) + " */"]
    lines.append(_c_array(f"{fn}_base", np.concatenate(values)))
    lines.append(_c_array(f"{fn}_scale", np.concatenate(scales)))
    lines.append(f"BENCH_STORAGE({fn}, {up}, {spec.n_in}, {spec.n_out})")
    lines.append(f"static void {fn}_wire(void) {{")
    off = 0
    for io in spec.inputs:
        lines.append(f"  {fn}_arg[{up}_IN_{io.name.upper()}] = {fn}_in + {off};")
        off += io.size
    off = 0
    for io in spec.outputs:
        lines.append(f"  {fn}_res[{up}_OUT_{io.name.upper()}] = {fn}_out + {off};")
        off += io.size
    lines.append("}")
    lines.append(f"BENCH_DEFINE({fn}, {spec.n_in}, {spec.n_out})")
    return "\n".join(lines) + "\n"


# The harness loop around a function that does nothing (compiled apart, so not inlined): what the
# perturbation, the call and the accumulation cost by themselves, with the robot's q as input.
EMPTY = "bench_empty"
EMPTY_SOURCE = f"""/* {EMPTY}: the benchmark harness's empty function (GENERATED by `python -m bench`). */
#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int int
#endif
int {EMPTY}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
int {EMPTY}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {{
  (void)arg; (void)res; (void)iw; (void)w; (void)mem;
  return 0;
}}
"""


def empty_spec(robot) -> FunctionSpec:
    return FunctionSpec(EMPTY, 1, 1, 0, 0, (IOSpec("q", 0, robot.n, 1),), (IOSpec("y", 0, 1, 1),))


def _empty_declarations() -> str:
    up = EMPTY.upper()
    return "\n".join([
        f"#define {up}_SZ_ARG 1", f"#define {up}_SZ_RES 1", f"#define {up}_SZ_IW 0", f"#define {up}_SZ_W 0",
        f"#define {up}_IN_Q 0", f"#define {up}_OUT_Y 0",
        f"int {EMPTY}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);", "",
    ])


def harness_source(robot, header: Path, specs: list[FunctionSpec], seed: int,
                   overrides: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] | None = None,
                   variants: dict | None = None) -> tuple[str, dict, dict]:
    """The harness C of `specs` (and of the empty function ``bench_empty``, see EMPTY_SOURCE), the
    base inputs it uses ({function: [flat input arrays]}) and the inputs drawn generically
    ({function: [input names]}); `variants` as for :func:`draw_inputs`. `overrides`: {function:
    (values, scales)} given instead of drawn (the peers get exactly the inputs of our function of
    the same suffix)."""
    blocks, table, inputs, generic = [_empty_declarations()], [], {}, {}
    for spec in [*specs, empty_spec(robot)]:
        if overrides and spec.name in overrides:
            (values, scales), generic[spec.name] = overrides[spec.name], []
        else:
            values, scales, generic[spec.name] = draw_inputs(robot, spec, seed, variants=variants)
        inputs[spec.name] = values
        blocks.append(function_block(spec, values, scales))
        table.append(f'    {{"{spec.name}", {spec.name}_setup, {spec.name}_loop, {spec.name}_dump}},')
    src = TEMPLATE.read_text(encoding="utf-8")
    for key, val in (("@ROBOT@", robot.name), ("@HEADER@", header.name),
                     ("@FUNCTIONS@", "\n".join(blocks)), ("@TABLE@", "\n".join(table))):
        src = src.replace(key, val)
    return src, inputs, generic
