"""The equivalence checks behind ``cobot-casadi validate`` and the tests.

Three tiers, each with its own named tolerance:
  generated C vs CasADi (same expression graph),
  independent implementations (plain-NumPy reference, Pinocchio),
  finite differences (J vs FK, Ṁ in the skew-symmetry property).
States are seeded and kept away from q = 0, where many errors cancel.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..ik.solver import SOLVE_PARAMS, SolveSettings
from ..numeric import reference as ref
from ..robot import Robot
from ..runtime import Model
from ..spatial.rotations import rotation_from_yaw_pitch_roll, yaw_pitch_roll_from_rotation
from ..symbolic.ik import IKParams
from ..symbolic.ik_qp import QPParams
from . import reference_pinocchio as pref

# Same expression graph evaluated by CasADi's VM and by compiled C (relative to max(1, |value|)):
# only rounding differs, chiefly the C's own sin/cos (within 1 ulp of libm's).
TOL_SAME_GRAPH = 1e-12
# The same for the functions that solve a linear system (the IK steps and solve, forward dynamics,
# the plant): the solve amplifies those last bits by its condition number (near-singular IK states).
TOL_SAME_GRAPH_SOLVE = 1e-9
SOLVING_FUNCTIONS = ("ik_step", "ik_step_obstacle", "ik_solve", "ik_step_rate", "ik_step_qp", "forward_dynamics",
                     "plant_rk4")
# A different formulation (NumPy RNEA, Pinocchio) of the same model: rounding of O(100) flops on O(1) values.
TOL_INDEPENDENT = 1e-9
# Central differences with step FD_STEP: truncation O(h²) ~ 1e-10 plus cancellation ~ 1e-16/h.
TOL_FD = 1e-5
FD_STEP = 1e-6
# Keep the pitch this far from ±π/2 when testing RPY maps (Q⁻¹ is singular there).
PITCH_LIMIT = 1.2


@dataclass(frozen=True)
class State:
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def random_states(robot: Robot, n: int, seed: int = 0) -> list[State]:
    """Seeded states: q inside the limits (5 % margin) with every |q_i| >= 0.05, random rates."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = robot.random_q(rng)
        if np.min(np.abs(q)) < 0.05:
            continue
        out.append(State(q=q, qd=rng.uniform(-1.5, 1.5, robot.n), qdd=rng.uniform(-3.0, 3.0, robot.n)))
    return out


def random_eta2(rng: np.random.Generator) -> np.ndarray:
    return np.array([rng.uniform(-3.0, 3.0), rng.uniform(-PITCH_LIMIT, PITCH_LIMIT), rng.uniform(-3.0, 3.0)])


def _worst(pairs) -> float:
    return max(float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) for a, b in pairs)


def _worst_relative(pairs) -> float:
    """max |a − b| / max(1, |b|) over the pairs' entries."""
    return max(float(np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.maximum(1.0, np.abs(np.asarray(b))))) for a, b in pairs)


# The IK steps are compared at valid parameters (as the loops call them): K in [1, 50] 1/s, W in
# [0.5, 2], α in [0, 20], either orientation-error mode, a target a small tracking error from the
# pose (the feedback and the null-space term both act), a moderate path velocity.
IK_TRACKING_ERROR = 1e-2  # m and rad
IK_SOLVE_START_OFFSET = 0.2  # rad per joint between the solve's start and the target's configuration
OBSTACLE_OFFSET = 0.15  # m, obstacle point beside the arm's middle frame
# The QP step at the robot's limits (its speed limits, else this one, rad/s or m/s), γ in [5, 50] 1/s.
QP_QD_MAX_FALLBACK = 2.0
QDOT_OUTPUTS = ("qdot",)  # outputs whose norm `validate` reports, to show the IK rows compare non-zero q̇


@dataclass(frozen=True)
class Check:
    name: str
    worst: float
    tol: float
    note: str = ""  # what was compared, when the name alone does not say it

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.worst) and self.worst <= self.tol)


def _ik_params(robot: Robot, rng: np.random.Generator, obstacle=None) -> IKParams:
    return IKParams(K=tuple(rng.uniform(1.0, 50.0, 6)), W=tuple(rng.uniform(0.5, 2.0, robot.n)),
                    alpha=float(rng.uniform(0.0, 20.0)), mode=("rpy", "rotation")[int(rng.integers(0, 2))],
                    **({} if obstacle is None else {"obstacle": tuple(obstacle), "alpha_obstacle": 1.0}))


def function_inputs(robot: Robot, c: Model, suffix: str, names: list[str], shapes, st: State,
                    rng: np.random.Generator) -> list[np.ndarray]:
    """Seeded, meaningful inputs of a registered function at the state `st`."""
    values = {}
    q_target = st.q
    if suffix == "ik_solve":
        lo, hi = robot.q_range
        q_target = np.clip(st.q + rng.choice([-1.0, 1.0], robot.n) * IK_SOLVE_START_OFFSET, lo, hi)
    T = c.fk(q_target)
    eta = np.concatenate([T[:3, 3], yaw_pitch_roll_from_rotation(T[:3, :3])])
    for name, shape in zip(names, shapes):
        if name == "eta_d":
            values[name] = eta if suffix == "ik_solve" else eta + rng.uniform(-IK_TRACKING_ERROR, IK_TRACKING_ERROR, 6)
        elif name == "eta_d_dot":
            values[name] = np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.3, 0.3, 3)])
        elif name == "eta_d_ddot":
            values[name] = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, 3)])
        elif name == "p" and suffix == "ik_solve":
            values[name] = SOLVE_PARAMS.with_(alpha=float(rng.uniform(0.0, 5.0))).vector(robot.n)
        elif name == "p" and suffix == "ik_step_obstacle":
            frames = c.fk_frames(st.q)
            k = robot.skeleton[len(robot.skeleton) // 2]
            mid = frames[:, 4 * k : 4 * k + 4]
            values[name] = _ik_params(robot, rng, mid[:3, 3] + OBSTACLE_OFFSET * mid[:3, 0]).vector(robot.n)
        elif name == "p" and suffix == "ik_step_qp":
            qp = QPParams(_ik_params(robot, rng), qd_max=None if robot.qd_max is not None else QP_QD_MAX_FALLBACK,
                          gamma=float(rng.uniform(5.0, 50.0)), warm=bool(rng.integers(0, 2)))
            values[name] = qp.vector(robot)
        elif name == "p":
            values[name] = _ik_params(robot, rng).vector(robot.n)
        elif name == "q_ref":  # the QP's box at the state itself (explicit Euler)
            values[name] = st.q
        elif name == "y_warm":
            values[name] = rng.uniform(-0.5, 0.5, 6)
        elif name == "s":
            values[name] = SolveSettings().vector()
        elif name == "q0":
            values[name] = st.q
        else:
            values[name] = _input_for(name, shape, st, rng)
    return [values[name] for name in names]


def c_vs_casadi(robot: Robot, c: Model, sx: Model, states: list[State], seed: int = 0) -> list[Check]:
    """Every registered function: generated C vs its CasADi Function on the same inputs (for the IK
    steps also the smallest and largest |q̇| compared, which must not be 0)."""
    rng = np.random.default_rng(seed + 1)
    checks = []
    for suffix, fc in c.functions.items():
        fs = sx.functions[suffix]
        names = fs.function.name_in()
        worst, norms = 0.0, []
        for st in states:
            args = function_inputs(robot, c, suffix, names, fs.in_shapes, st, rng)
            oc, os_ = fc(*args), fs(*args)
            oc, os_ = (oc, os_) if isinstance(oc, tuple) else ((oc,), (os_,))
            worst = max(worst, _worst_relative(zip(oc, os_)))
            norms += [float(np.linalg.norm(o)) for o, nm in zip(oc, fs.out_names) if nm in QDOT_OUTPUTS]
        note = f"|qdot| {min(norms):.2g}..{max(norms):.2g}" if norms else ""
        if norms and min(norms) == 0.0:
            worst = math.inf  # a zero q̇ compares nothing: the inputs are wrong
            note += " (a zero q̇: invalid inputs)"
        tol = TOL_SAME_GRAPH_SOLVE if suffix in SOLVING_FUNCTIONS else TOL_SAME_GRAPH
        checks.append(Check(f"C vs CasADi: {robot.name}_{suffix} (relative)", worst, tol, note))
    return checks


def _input_for(name: str, shape, st: State, rng: np.random.Generator) -> np.ndarray:
    """A sensible value for a named function input."""
    if name == "q":
        return st.q
    if name == "qd":
        return st.qd
    if name == "qdd":
        return st.qdd
    if name == "eta2":
        return random_eta2(rng)
    if name == "R":
        return rotation_from_yaw_pitch_roll(random_eta2(rng))
    if name == "dt":  # a plant step: a control period, not a random second (forwards or backwards)
        return np.array([1e-3])
    if name == "gcomp":
        return np.array([float(rng.integers(0, 2))])
    return rng.uniform(-1.0, 1.0, shape[0] * shape[1])


def vs_numpy_reference(robot: Robot, m: Model, states: list[State]) -> list[Check]:
    """Generated C vs the plain-NumPy reference (own DH matrices, body-frame Newton-Euler)."""
    res: dict[str, list] = {k: [] for k in ("T", "J", "M", "g", "tau", "Cqd")}
    for st in states:
        T, J = m.fk_jac(st.q)
        res["T"].append((T, ref.tool_transform(robot, st.q)))
        res["J"].append((J, ref.geometric_jacobian(robot, st.q)))
        res["M"].append((m.mass(st.q), ref.mass_matrix(robot, st.q)))
        res["g"].append((m.gravity(st.q), ref.gravity_vector(robot, st.q)))
        res["tau"].append((m.inverse_dynamics(st.q, st.qd, st.qdd), ref.rnea(robot, st.q, st.qd, st.qdd)))
        res["Cqd"].append((m.coriolis(st.q, st.qd) @ st.qd, ref.bias(robot, st.q, st.qd)))
    names = {"T": "FK T", "J": "geometric J", "M": "M", "g": "g", "tau": "tau (RNEA)", "Cqd": "C qd vs NE bias"}
    return [Check(f"vs NumPy reference: {names[k]}", _worst(v), TOL_INDEPENDENT) for k, v in res.items()]


def vs_pinocchio(robot: Robot, m: Model, states: list[State], model=None, frame_id=None, label="robot file") -> list[Check]:
    """Generated C vs Pinocchio (built from the robot file, or a given model such as a URDF's)."""
    if model is None:
        model, frame_id = pref.model_from_robot(robot)
    res: dict[str, list] = {k: [] for k in ("T", "J", "M", "g", "C", "tau")}
    for st in states:
        p = pref.evaluate(model, frame_id, st.q, st.qd, st.qdd)
        T, J = m.fk_jac(st.q)
        res["T"].append((T, p["T"]))
        res["J"].append((J, p["J"]))
        res["M"].append((m.mass(st.q), p["M"]))
        res["g"].append((m.gravity(st.q), p["g"]))
        res["C"].append((m.coriolis(st.q, st.qd), p["C"]))
        res["tau"].append((m.inverse_dynamics(st.q, st.qd, st.qdd), p["tau"]))
    return [Check(f"vs Pinocchio ({label}): {k}", _worst(v), TOL_INDEPENDENT) for k, v in res.items()]


def _fd(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, direction: np.ndarray) -> np.ndarray:
    return (f(x + FD_STEP * direction) - f(x - FD_STEP * direction)) / (2 * FD_STEP)


def _vee(S: np.ndarray) -> np.ndarray:
    return np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2


def properties(robot: Robot, m: Model, states: list[State], seed: int = 0) -> list[Check]:
    """Defining properties of the quantities that are not unique or that FD can check."""
    rng = np.random.default_rng(seed + 2)
    n = robot.n
    sym, pd, skew, bias, jac, jac_rpy, qq, rt = ([] for _ in range(8))
    for st in states:
        M = m.mass(st.q)
        sym.append(np.max(np.abs(M - M.T)))
        pd.append(0.0 if np.linalg.eigvalsh(0.5 * (M + M.T)).min() > 0.0 else 1.0)
        Mdot = _fd(lambda q: m.mass(q), st.q, st.qd)
        N = Mdot - 2 * m.coriolis(st.q, st.qd)
        skew.append(np.max(np.abs(N + N.T)))
        bias.append(np.max(np.abs(m.coriolis(st.q, st.qd) @ st.qd - (m.inverse_dynamics(st.q, st.qd, np.zeros(n)) - m.gravity(st.q)))))
        T, J = m.fk_jac(st.q)
        J_fd = np.zeros((6, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = 1.0
            J_fd[:3, j] = _fd(lambda q: m.fk(q)[:3, 3], st.q, e)
            dR = _fd(lambda q: m.fk(q)[:3, :3], st.q, e)
            J_fd[3:, j] = _vee(dR @ T[:3, :3].T)
        jac.append(np.max(np.abs(J - J_fd)))
        eta, J_rpy = m.jac_rpy(st.q)
        if abs(eta[4]) < PITCH_LIMIT:
            J_rpy_fd = np.column_stack([_fd(lambda q: m.jac_rpy(q)[0], st.q, e) for e in np.eye(n)])
            jac_rpy.append(np.max(np.abs(J_rpy - J_rpy_fd)))
        eta2 = random_eta2(rng)
        qq.append(np.max(np.abs(m.rpy_qinv(eta2) @ m.rpy_q(eta2) - np.eye(3))))
        rt.append(np.max(np.abs(m.rpy_from_rot(rotation_from_yaw_pitch_roll(eta2)) - eta2)))
    return [
        Check("M symmetric", max(sym), TOL_SAME_GRAPH),
        Check("M not positive definite (states)", sum(pd), 0.0),
        Check("Mdot - 2C skew-symmetric (Mdot by FD)", max(skew), TOL_FD),
        Check("C qd = NE bias - gravity", max(bias), TOL_INDEPENDENT),
        Check("J = FD of FK", max(jac), TOL_FD),
        Check("J_rpy = FD of eta(q)", max(jac_rpy) if jac_rpy else math.nan, TOL_FD,
              f"{len(jac_rpy)} of {len(states)} states with |pitch| < {PITCH_LIMIT}" + ("" if jac_rpy else ": none, nothing compared")),
        Check("Q_inv Q = I", max(qq), TOL_INDEPENDENT),
        Check("RPY round trip R(eta2) -> eta2", max(rt), TOL_INDEPENDENT),
    ]


# Central differences of the dynamics (step FD_STEP on O(1..100) values): truncation ~h² times the
# third derivative plus cancellation ~1e-16 |τ|/h; relative to max(1, |value|).
TOL_FD_DERIVATIVES = 1e-6


def _fd_columns(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    return np.column_stack([_fd(f, x, e) for e in np.eye(len(x))])


def derivatives(robot: Robot, m: Model, states: list[State], pinocchio_model=None) -> list[Check]:
    """The generated derivatives vs central differences of the generated functions, and (given a
    Pinocchio model of the robot) vs computeRNEADerivatives / computeABADerivatives."""
    fd_pairs, pin_pairs = {"rnea": [], "aba": [], "rk4": []}, {"rnea": [], "aba": []}
    dt = np.array([1e-3])
    for st in states:
        q, qd, qdd = st.q, st.qd, st.qdd
        u = m.inverse_dynamics(q, qd, qdd)
        dq, dqd = m.inverse_dynamics_derivatives(q, qd, qdd)
        fd_pairs["rnea"] += [(dq, _fd_columns(lambda x: m.inverse_dynamics(x, qd, qdd), q)),
                             (dqd, _fd_columns(lambda x: m.inverse_dynamics(q, x, qdd), qd))]
        a, aq, aqd, au = m.forward_dynamics_derivatives(q, qd, u)
        fd_pairs["aba"] += [(a, m.forward_dynamics(q, qd, u)), (aq, _fd_columns(lambda x: m.forward_dynamics(x, qd, u), q)),
                            (aqd, _fd_columns(lambda x: m.forward_dynamics(q, x, u), qd)),
                            (au, _fd_columns(lambda x: m.forward_dynamics(q, qd, x), u))]
        A, B = m.plant_rk4_jacobian(q, qd, u, dt, np.array([0.0]))

        def step(x, v=u):
            qn, qdn = m.plant_rk4(x[: robot.n], x[robot.n :], v, dt, np.array([0.0]))
            return np.concatenate([qn, qdn])

        x0 = np.concatenate([q, qd])
        fd_pairs["rk4"] += [(A, _fd_columns(step, x0)), (B, _fd_columns(lambda v: step(x0, v), u))]
        if pinocchio_model is not None:
            p = pref.derivatives(pinocchio_model, q, qd, qdd, u)
            pin_pairs["rnea"] += [(dq, p["dtau_dq"]), (dqd, p["dtau_dv"])]
            pin_pairs["aba"] += [(aq, p["dqdd_dq"]), (aqd, p["dqdd_dv"]), (au, p["Minv"])]
    names = {"rnea": "inverse_dynamics_derivatives", "aba": "forward_dynamics_derivatives", "rk4": "plant_rk4_jacobian"}
    checks = [Check(f"{names[k]} = FD (relative)", _worst_relative(v), TOL_FD_DERIVATIVES) for k, v in fd_pairs.items()]
    if pinocchio_model is not None:
        checks += [Check(f"{names[k]} vs Pinocchio (relative)", _worst_relative(v), TOL_INDEPENDENT) for k, v in pin_pairs.items()]
    return checks


def run_all(robot: Robot, n_states: int = 100, seed: int = 0, pinocchio: bool | None = None) -> list[Check]:
    """All checks for one robot; Pinocchio ones when it is installed (or when asked). The C against
    CasADi and the references on all `n_states` states; the properties and the derivatives (finite
    differences, a Function call per perturbed input) on the first 20."""
    states = random_states(robot, n_states, seed)
    c, sx = Model(robot, "c"), Model(robot, "casadi")
    first = states[:20]
    checks = c_vs_casadi(robot, c, sx, states, seed)
    checks += vs_numpy_reference(robot, c, states)
    checks += properties(robot, c, first, seed)
    if pinocchio is None:
        pinocchio = pref.available()
    checks += derivatives(robot, c, first,
                          pref.model_from_robot(robot)[0] if pinocchio else None)
    if pinocchio:
        checks += vs_pinocchio(robot, c, states)
    return checks


def format_table(checks: list[Check]) -> str:
    w = max(len(c.name) for c in checks)
    lines = [f"{'check':{w}s}  {'worst error':>11s}  {'tolerance':>9s}  result  note", "-" * (w + 45)]
    for c in checks:
        lines.append(f"{c.name:{w}s}  {c.worst:11.3e}  {c.tol:9.1e}  {'pass' if c.passed else 'FAIL'}    {c.note}".rstrip())
    return "\n".join(lines)
