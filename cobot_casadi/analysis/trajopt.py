"""Trajectory optimisation of a whole path with hard joint bounds, solved by Ipopt.

The paper keeps the joints away from their limits with a null-space gradient (eqs. 15-16), which
pushes but guarantees nothing. Here the same task is one nonlinear program over the path's time
grid t_k = k h, h = t_f/N, k = 0..N, whose bounds Ipopt enforces exactly::

    min over q_1..q_N   Σ_k h ‖q̇_k‖²  +  w_m Σ_k h Σ_i ((q_k,i − q̄_i)/(q_iM − q_im))²
    s.t.  p(q_k) = p_d(t_k),  e_R(q_k, t_k) = 0          (k = 1..N, 6 equalities each)
          q_min <= q_k <= q_max                           (bounds on the decision variables)
          −q̇_max <= q̇_k <= q̇_max,  q̇_k = (q_k − q_{k−1})/h  (k = 1..N)

with q_0 = the given start (a parameter, so every method of the comparison starts from the same
configuration). The second term is −2 w_m h Σ_k Φ(q_k) of eq. (16) with c_i = 1 (optional: w_m = 0
by default). The orientation residual e_R = ½ (R_dᵀR − RᵀR_d)∨ = sin ϑ · a (ϑ, a: angle and axis of
R_dᵀR, tool axes) is smooth everywhere and has a full-rank Jacobian at R = R_d, unlike the RPY
difference (singular at pitch ±π/2) or the log map (not differentiable at ϑ = 0); it vanishes only at
ϑ = 0 and at ϑ = π, which is 180° away from the warm start.

The program is built once per (robot, N) in CasADi SX — the exact gradient, Jacobian and Hessian of
the Lagrangian come from CasADi — and handed to ``casadi.nlpsol`` (Ipopt with MUMPS). That solver
object *is* a ``casadi.Function`` (inputs x0, p, lbx, ubx, lbg, ubg, ...): the start, the path
samples, the margin reference and the time step are in ``p``; the joint limits are ``lbx``/``ubx``
and the speed limits ``lbg``/``ubg``. A new path, start, limit set or duration is a new call, not a
rebuild. :class:`TrajOpt` packs those inputs; the warm start is the null-space IK trajectory at the
knots (see :mod:`cobot_casadi.analysis.compare`).

Parameter vector ``p`` (n joints, N intervals; layout also in :meth:`TrajOpt.param_slices`)::

    p[0:n]             q_start   q_0, fixed
    p[n]               h         knot spacing t_f/N (s)
    p[n+1]             w_margin  weight w_m of the joint-margin term
    p[n+2:2n+2]        q_mid     q̄ of eq. (16)
    p[2n+2:3n+2]       inv_range 1/(q_iM − q_im)
    p[3n+2:3n+2+6N]    eta_d     η_d(t_1), ..., η_d(t_N), each [x, y, z, ψ, θ, φ] (R = Rz Ry Rx)

>>> from cobot_casadi.robot import load_robot
>>> robot = load_robot("cobot7")
>>> opt = TrajOpt(robot, knots=4)
>>> opt.solver.name(), opt.solver.size_in("x0"), opt.solver.size_in("p")
('cobot7_trajopt', (28, 1), (47, 1))
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..robot import Robot
from ..symbolic.kinematics import chain, dense_function, rotation_from_yaw_pitch_roll

# Default number of intervals N over the path: 200 over the paper's 10 s (h = 50 ms = 50 of the IK
# loop's 1 ms steps, so the loop's samples include every knot). Build ~1 s, one solve < 0.1 s here.
KNOTS_DEFAULT = 200
# Weight w_m of the optional joint-margin term (0: the objective is Σ h‖q̇‖² only).
W_MARGIN_DEFAULT = 0.0

# Ipopt settings (reasons):
# - tol / constr_viol_tol: the pose must hold to 1e-8 at every knot; the equalities are in m and in
#   sin ϑ, so 1e-10 leaves two digits of room; Newton's last steps usually land at ~1e-15.
# - bound_relax_factor = 0: Ipopt by default relaxes every bound by 1e-8 (relative) and projects the
#   result back at the end, which would move q by up to ~1e-8 after the pose was converged; with 0 the
#   iterates stay strictly inside the original bounds and nothing is moved afterwards.
# - mu_strategy adaptive: fewer iterations on these well-scaled problems than the monotone default.
IPOPT_OPTIONS = {
    "tol": 1e-10,
    "constr_viol_tol": 1e-10,
    "acceptable_tol": 1e-8,
    "acceptable_constr_viol_tol": 1e-10,
    "bound_relax_factor": 0.0,
    "mu_strategy": "adaptive",
    "max_iter": 500,
    "linear_solver": "mumps",
    "print_level": 0,
    "sb": "yes",
}


# ---------------------------------------------------------------------------------------------
# Symbolic pieces
# ---------------------------------------------------------------------------------------------


def orientation_residual(R_d, R) -> ca.SX:
    """e_R = ½ (R_dᵀR − RᵀR_d)∨ = sin ϑ · a, ϑ and a the angle and axis of R_dᵀR (tool axes)."""
    E = R_d.T @ R
    return 0.5 * ca.vertcat(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])


def pose_residual(robot: Robot, q, eta_d) -> ca.SX:
    """[p(q) − p_d; e_R(R_d, R(q))] (6): zero iff the tool pose equals η_d (for ϑ < π)."""
    T = chain(robot, q).tool
    return ca.vertcat(T[:3, 3] - eta_d[:3], orientation_residual(rotation_from_yaw_pitch_roll(eta_d[3:]), T[:3, :3]))


def build_pose_residual(robot: Robot) -> ca.Function:
    """``<robot>_pose_residual``: (q, eta_d) -> r (6) = [p(q) − p_d; ½ (R_dᵀR − RᵀR_d)∨]."""
    q, eta_d = ca.SX.sym("q", robot.n), ca.SX.sym("eta_d", 6)
    return dense_function(f"{robot.name}_pose_residual", {"q": q, "eta_d": eta_d}, {"r": pose_residual(robot, q, eta_d)})


# ---------------------------------------------------------------------------------------------
# Limits
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Limits:
    """Joint position bounds (rad) and speed bounds (rad/s) the program enforces."""

    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray

    @property
    def limited(self) -> np.ndarray:
        """Per joint: whether it has position bounds (a continuous joint has none: ±inf)."""
        return np.isfinite(self.q_min) & np.isfinite(self.q_max)

    @property
    def finite_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_min, q_max) with 0 in place of a joint's ±inf, for arithmetic in which an unbounded
        joint's term is multiplied by its 1/span = 0 (inf · 0 would be NaN)."""
        return np.where(self.limited, self.q_min, 0.0), np.where(self.limited, self.q_max, 0.0)

    @property
    def q_mid(self) -> np.ndarray:
        """The middle of each range, 0 for a joint without bounds (as ``Robot.q_mid``; its 1/span is 0)."""
        lo, hi = self.finite_bounds
        return 0.5 * (lo + hi)

    @property
    def span(self) -> np.ndarray:
        return self.q_max - self.q_min

    def margins(self, q: np.ndarray) -> np.ndarray:
        """min(q − q_min, q_max − q)/(q_max − q_min) per joint (negative outside; +inf without limits)."""
        finite = self.limited
        span = np.where(finite, self.span, 1.0)
        lo, hi = self.finite_bounds
        margin = np.minimum(q - lo, hi - q) / span
        return np.where(finite, margin, np.inf)


def robot_limits(robot: Robot, shrink: float = 1.0) -> Limits:
    """The robot's limits with every joint range scaled by `shrink` (0 < F <= 1) about its middle;
    the speed limits stay (robot.qd_max, required)."""
    if not (0.0 < shrink <= 1.0):
        raise ValueError(f"shrink factor must be in (0, 1], got {shrink}")
    if robot.qd_max is None:
        raise ValueError(f"{robot.name}: the robot file must give qd_max for every joint")
    mid, half = robot.q_mid, 0.5 * (robot.q_max - robot.q_min)
    return Limits(q_min=mid - shrink * half, q_max=mid + shrink * half, qd_max=robot.qd_max.copy())


# ---------------------------------------------------------------------------------------------
# The program
# ---------------------------------------------------------------------------------------------


@dataclass
class TrajOptResult:
    """One Ipopt solve: q at the knots t_k (N+1 rows, q[0] = the start), q̇_k = (q_k − q_{k−1})/h
    for k = 1..N (N rows), Ipopt's return status and iteration count, and the wall time of the call."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    status: str
    success: bool
    iterations: int
    seconds: float
    objective: float
    max_residual: float
    stats: dict = field(default_factory=dict, repr=False)


class TrajOpt:
    """The NLP of the module docstring for `robot` with `knots` intervals, built once.

    ``solver`` is the ``casadi.nlpsol`` Function; :meth:`solve` fills its inputs from a path, a start,
    limits and a warm start, and can be called any number of times.
    """

    def __init__(self, robot: Robot, knots: int = KNOTS_DEFAULT, ipopt: dict | None = None):
        if knots < 1:
            raise ValueError(f"knots must be >= 1, got {knots}")
        t0 = time.perf_counter()
        n, N = robot.n, knots
        self.robot, self.knots = robot, N
        sl = self.param_slices()
        p = ca.SX.sym("p", sl["eta_d"].stop)
        X = ca.SX.sym("q", n, N)  # column k-1 = q_k, k = 1..N
        q_start, h, w_m = p[sl["q_start"]], p[sl["h"]], p[sl["w_margin"]]
        q_mid, inv_range = p[sl["q_mid"]], p[sl["inv_range"]]
        eta_d = ca.reshape(p[sl["eta_d"]], 6, N)

        r = build_pose_residual(robot)
        f, g = 0, []
        q_prev = q_start
        for k in range(N):
            qk = X[:, k]
            qdot = (qk - q_prev) / h
            z = (qk - q_mid) * inv_range
            f = f + h * ca.dot(qdot, qdot) + w_m * h * ca.dot(z, z)
            g += [r(qk, eta_d[:, k]), qdot]
            q_prev = qk
        nlp = {"x": ca.vec(X), "p": p, "f": f, "g": ca.vertcat(*g)}
        opts = {"ipopt": {**IPOPT_OPTIONS, **(ipopt or {})}, "print_time": False}
        self.solver = ca.nlpsol(f"{robot.name}_trajopt", "ipopt", nlp, opts)
        self.build_seconds = time.perf_counter() - t0

    def param_slices(self) -> dict[str, slice]:
        n, N = self.robot.n, self.knots
        sizes = [("q_start", n), ("h", 1), ("w_margin", 1), ("q_mid", n), ("inv_range", n), ("eta_d", 6 * N)]
        out, k = {}, 0
        for name, size in sizes:
            out[name] = slice(k, k + size)
            k += size
        return out

    def times(self, tf: float) -> np.ndarray:
        """The knot times t_k = k t_f/N, k = 0..N."""
        return np.linspace(0.0, tf, self.knots + 1)

    def inputs(self, path, q_start, limits: Limits, q_warm=None, w_margin: float = W_MARGIN_DEFAULT) -> dict:
        """The nlpsol inputs for `path` (η_d at the knots), start, limits and warm start (N+1 rows or
        N rows without the start; default: q_start at every knot)."""
        n, N = self.robot.n, self.knots
        t = self.times(path.tf)
        eta_d = path.evaluate(t)[0]
        q_start = np.asarray(q_start, dtype=float).reshape(n)
        if q_warm is None:
            q_warm = np.tile(q_start, (N, 1))
        q_warm = np.asarray(q_warm, dtype=float)
        if q_warm.shape == (N + 1, n):
            q_warm = q_warm[1:]
        if q_warm.shape != (N, n):
            raise ValueError(f"q_warm must have {N + 1} (or {N}) rows of {n}, got shape {q_warm.shape}")
        p = np.concatenate([q_start, [t[1] - t[0], w_margin], limits.q_mid, 1.0 / limits.span, eta_d[1:].ravel()])
        lbg = np.tile(np.concatenate([np.zeros(6), -limits.qd_max]), N)
        ubg = np.tile(np.concatenate([np.zeros(6), limits.qd_max]), N)
        return {"x0": q_warm.ravel(), "p": p, "lbx": np.tile(limits.q_min, N), "ubx": np.tile(limits.q_max, N),
                "lbg": lbg, "ubg": ubg}

    def solve(self, path, q_start, limits: Limits, q_warm=None, w_margin: float = W_MARGIN_DEFAULT) -> TrajOptResult:
        """Solve for `path` from `q_start` within `limits`, warm-started at `q_warm`."""
        n, N = self.robot.n, self.knots
        args = self.inputs(path, q_start, limits, q_warm, w_margin)
        t0 = time.perf_counter()
        sol = self.solver(**args)
        seconds = time.perf_counter() - t0
        stats = self.solver.stats()
        x = np.array(sol["x"]).ravel()
        q = np.vstack([args["p"][:n], x.reshape(N, n)])
        t = self.times(path.tf)
        g = np.array(sol["g"]).ravel().reshape(N, 6 + n)
        return TrajOptResult(
            t=t, q=q, qdot=np.diff(q, axis=0) / (t[1] - t[0]), status=str(stats["return_status"]),
            success=bool(stats["success"]), iterations=int(stats["iter_count"]), seconds=seconds,
            objective=float(sol["f"]), max_residual=float(np.max(np.abs(g[:, :6]))), stats=stats)


class StartProblem:
    """The start configuration inside (possibly shrunk) limits: the single-pose program

        max s  s.t.  p(q) = p_d,  e_R(q) = 0,  q_min + s·span <= q <= q_max − s·span

    i.e. the configuration of the pose η_d(0) with the largest smallest normalised joint margin s
    (the limits are those of the solve, so s >= 0 means inside them). Built once per robot.
    """

    def __init__(self, robot: Robot, ipopt: dict | None = None):
        n = robot.n
        self.robot = robot
        x = ca.SX.sym("x", n + 1)  # [q; s]
        p = ca.SX.sym("p", 6 + 3 * n)  # [eta_d; q_min; q_max; 1/span]
        q, s = x[:n], x[n]
        eta_d, lo, hi, inv_span = p[:6], p[6:6 + n], p[6 + n:6 + 2 * n], p[6 + 2 * n:]
        g = ca.vertcat(pose_residual(robot, q, eta_d), (q - lo) * inv_span - s, (hi - q) * inv_span - s)
        opts = {"ipopt": {**IPOPT_OPTIONS, **(ipopt or {})}, "print_time": False}
        self.solver = ca.nlpsol(f"{robot.name}_trajopt_start", "ipopt", {"x": x, "p": p, "f": -s, "g": g}, opts)

    def solve(self, eta_d, limits: Limits, q_warm) -> tuple[np.ndarray, float, str]:
        """(q, s, Ipopt status) from the warm start q_warm."""
        n = self.robot.n
        q_warm = np.asarray(q_warm, dtype=float)
        s0 = float(np.min(limits.margins(q_warm)))
        # a joint without bounds: its two margin rows read 0 - s, left free (no bound on s)
        free = ~limits.limited
        p = np.concatenate([np.asarray(eta_d, dtype=float), *limits.finite_bounds, 1.0 / limits.span])
        lbg = np.concatenate([np.zeros(6), np.where(free, -np.inf, 0.0), np.where(free, -np.inf, 0.0)])
        ubg = np.concatenate([np.zeros(6), np.full(2 * n, np.inf)])
        sol = self.solver(x0=np.concatenate([q_warm, [s0]]), p=p, lbg=lbg, ubg=ubg,
                          lbx=np.full(n + 1, -np.inf), ubx=np.full(n + 1, np.inf))
        x = np.array(sol["x"]).ravel()
        return x[:n], float(x[n]), str(self.solver.stats()["return_status"])
