"""The fixed-step IK loop of eq. (18) through the compiled generated C, and its outputs (CSV,
summary.json, the figures of Fig. 4).

q(t) = q(t0) + ∫ q̇ dt (eq. 18) with q̇ from ``<robot>_ik_step`` (eq. 19), integrated at a fixed
step by explicit Euler (as in the paper) or classical RK4 (stages at t, t + dt/2, t + dt/2, t + dt
with η_d, η̇_d of the path at those times). Each sample k records q_k, q̇(q_k, t_k), η_d(t_k),
η(q_k) and the errors at (q_k, t_k).

>>> from cobot_casadi.robot import load_robot, ROBOTS_DIR
>>> from cobot_casadi.paths import paper_path
>>> robot = load_robot(ROBOTS_DIR / "cobot7.toml")
>>> run = run_path(robot, paper_path("line", "cobot7", tf=1.0), dt=1e-2)  # a coarse, fast run
>>> run.steps, bool(run.summary()["max_position_error_m"] < 1e-6)
(100, True)
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np

from .ik import STATUS_DAMPED, STATUS_RPY_SINGULAR, IKParams, IKSolver, SolveSettings, start_configuration
from .model import FastCall
from .progress import Progress
from .robot import Robot

# Defaults of the path loop (the "default settings"; reasons in docs/ik.md).
DT_DEFAULT = 1e-3  # s
INTEGRATOR_DEFAULT = "rk4"
# Feedback gain K (1/s) on all six task rows: the error of eq. (19) decays as exp(−K t); with RK4
# at dt = 1e-3 the per-step truncation is ~1e-16 and K dt = 0.05 is far inside RK4's stability.
K_DEFAULT = 20.0
# α of eq. (15) with c_i = 1: the null-space speed of joint i is about α (q̄_i − q_i)/range², i.e.
# ~0.3 rad/s for a joint 1 rad from mid-range on cobot7's 6.1 rad ranges.
ALPHA_DEFAULT = 10.0
INTEGRATORS = ("euler", "rk4")
# Tolerance of the null-space relaxation of the start configuration: |q̇| (rad/s) below which the
# self-motion towards the eq. (16) optimum is considered settled.
RELAX_QDOT_TOL = 1e-10
RELAX_MAX_STEPS = 20000


def joint_margins(robot: Robot, q: np.ndarray) -> np.ndarray:
    """min(q − q_min, q_max − q)/(q_max − q_min) per joint (negative outside the limits)."""
    return np.minimum(q - robot.q_min, robot.q_max - q) / (robot.q_max - robot.q_min)


def wrap(x):
    return (np.asarray(x) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass
class PathRun:
    """Samples k = 0..steps of one run of the loop (arrays have steps + 1 rows)."""

    robot: Robot
    path: object
    params: IKParams
    dt: float
    integrator: str
    q_start: np.ndarray
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    eta_d: np.ndarray
    eta: np.ndarray
    e_pos: np.ndarray
    e_rot: np.ndarray
    e_rpy: np.ndarray
    margin: np.ndarray
    w: np.ndarray
    lambda2: np.ndarray
    cos_theta: np.ndarray
    status: np.ndarray
    seconds: float
    start_info: dict = field(default_factory=dict)
    obstacle_distance: np.ndarray | None = None  # eq. (17) Φ per sample when an obstacle is set

    @property
    def steps(self) -> int:
        return len(self.t) - 1

    def limit_violations(self) -> int:
        """Samples at which at least one joint is outside its limits."""
        return int(np.count_nonzero(np.any(self.margin < 0.0, axis=1)))

    def summary(self) -> dict:
        st = self.status.astype(int)
        return {
            "max_position_error_m": float(np.max(self.e_pos)),
            "max_orientation_error_rad": float(np.max(self.e_rot)),
            "min_joint_margin": float(np.min(self.margin)),
            "limit_violations": self.limit_violations(),
            "steps": self.steps,
            "max_rpy_error_rad": float(np.max(np.abs(self.e_rpy))),
            "min_joint_margin_per_joint": np.min(self.margin, axis=0).tolist(),
            "min_manipulability": float(np.min(self.w)),
            "damped_samples": int(np.count_nonzero(st & STATUS_DAMPED)),
            "rpy_singular_samples": int(np.count_nonzero(st & STATUS_RPY_SINGULAR)),
            "min_cos_pitch": float(np.min(self.cos_theta)),
            "max_abs_qdot_rad_s": float(np.max(np.abs(self.qdot))),
            "status": self.status_text(),
            "robot": self.robot.name,
            "path": type(self.path).__name__,
            "tf_s": float(self.path.tf),
            "dt_s": self.dt,
            "integrator": self.integrator,
            "K": np.broadcast_to(np.asarray(self.params.K, dtype=float), (6,)).tolist(),
            "alpha": self.params.alpha,
            "orientation_error_mode": self.params.mode,
            "q_start": self.q_start.tolist(),
            "start": self.start_info,
            "wall_time_s": self.seconds,
            **({} if self.obstacle_distance is None else {
                "obstacle": list(self.params.obstacle), "alpha_obstacle": self.params.alpha_obstacle,
                "min_obstacle_distance_m": float(np.min(self.obstacle_distance))}),
        }

    def status_text(self) -> str:
        st = self.status.astype(int)
        if not (np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.qdot))):
            return "nan"
        if np.any(st & STATUS_RPY_SINGULAR):
            return "rpy_singular"
        if self.limit_violations():
            return "limit_violation"
        if np.any(st & STATUS_DAMPED):
            return "damped"
        return "ok"


def relax_null_space(robot: Robot, model, q: np.ndarray, eta_d: np.ndarray, params: IKParams, dt: float,
                     tol: float = RELAX_QDOT_TOL, max_steps: int = RELAX_MAX_STEPS) -> tuple[np.ndarray, int]:
    """Run eq. (19) on the fixed target η_d (η̇_d = 0) until |q̇| < tol: the self-motion carries q to
    the configuration of this pose that locally maximises Φ of eq. (16). Returns (q, steps)."""
    step = FastCall(model, "ik_step")
    p = params.vector(robot.n)
    zero = np.zeros(6)
    q = q.copy()
    for k in range(max_steps):
        qdot = step(q, eta_d, zero, p)[0]
        if not np.all(np.isfinite(qdot)) or np.max(np.abs(qdot)) < tol:
            return q, k
        q = q + dt * qdot
    return q, max_steps


def path_start(robot: Robot, path, params: IKParams, model, seed_q=None, relax: bool = False, dt: float = 0.01):
    """The start configuration for `path`: single-pose IK of η_d(0) from `seed_q` (default
    :func:`~cobot_casadi.ik.start_configuration`), then (if `relax` and α > 0) the null-space
    relaxation towards the eq. (16) optimum. Returns (q0, info)."""
    seed = start_configuration(robot) if seed_q is None else np.asarray(seed_q, dtype=float)
    eta0 = path(0.0)[0]
    res = IKSolver(robot, model, settings=SolveSettings(tol_pos=1e-14, tol_rot=1e-14, max_restarts=0,
                                                        max_iterations=200)).solve(eta0, seed)
    if not res.success:
        # 1e-14 may be below the rounding floor of an unlucky pose: accept 1e-13 with restarts
        res = IKSolver(robot, model, settings=SolveSettings(tol_pos=1e-13, tol_rot=1e-13)).solve(eta0, seed)
    info = {"seed_q": seed.tolist(), "ik_success": res.success, "ik_iterations": res.iterations,
            "ik_restarts": res.restarts, "ik_reason": res.reason, "ik_q": res.q.tolist(),
            "ik_position_error_m": res.position_error, "ik_orientation_error_rad": res.orientation_error}
    if not res.success:
        raise ValueError(f"the path start {np.round(eta0, 4).tolist()} is not reachable by {robot.name} "
                         f"from the seed ({res.reason}, error {res.position_error:.3g} m)")
    q0 = res.q
    if relax and params.alpha > 0:
        relax_p = params.with_(K=1.0 / dt)  # the relaxation is a Newton-like fixed-point iteration
        q0, n = relax_null_space(robot, model, q0, eta0, relax_p, dt)
        # remove the O(dt²) drift of the self-motion with a few exact Newton iterations
        fin = IKSolver(robot, model, params=IKParams(K=1.0, alpha=0.0, mode="rotation"),
                       settings=SolveSettings(tol_pos=1e-14, tol_rot=1e-14, max_restarts=0, max_iterations=40))
        r2 = fin.solve(eta0, q0)
        q0 = r2.q
        info.update({"relax_steps": n, "relaxed_q": q0.tolist(), "relaxed_position_error_m": r2.position_error,
                     "relaxed_orientation_error_rad": r2.orientation_error})
    return q0, info


def link_points(robot: Robot, frames: np.ndarray) -> np.ndarray:
    """Origins of DH frames 0..n and the tool from a ``<robot>_fk_frames`` output (4 x 4(n+2))."""
    return np.array([frames[:3, 4 * i + 3] for i in range(robot.n + 2)])


def obstacle_distance(points: np.ndarray, o: np.ndarray) -> float:
    """Φ of eq. (17) in NumPy: the distance from o to the closest point of the polyline `points`."""
    best = math.inf
    for a, b in zip(points[:-1], points[1:]):
        ab = b - a
        L2 = float(ab @ ab)
        t = 0.0 if L2 < 1e-18 else min(1.0, max(0.0, float((o - a) @ ab) / L2))
        best = min(best, float(np.linalg.norm(a + t * ab - o)))
    return best


def run_path(robot: Robot, path, params: IKParams | None = None, dt: float = DT_DEFAULT,
             integrator: str = INTEGRATOR_DEFAULT, q0=None, model=None, progress: bool = False,
             obstacle=None) -> PathRun:
    """Track `path` with eq. (19) integrated by `integrator` at the fixed step `dt` (eq. 18).

    params default: K = K_DEFAULT, α = ALPHA_DEFAULT, RPY error (the paper's). q0 default: the
    :func:`path_start` configuration. `obstacle` = (o, α_o) switches to ``<robot>_ik_step_obstacle``.
    """
    from .model import Model

    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    params = params if params is not None else IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT)
    model = model if model is not None else Model(robot, "c")
    steps = int(round(path.tf / dt))
    if steps < 1 or abs(steps * dt - path.tf) > 1e-9 * path.tf:
        raise ValueError(f"tf = {path.tf} s is not a whole number of steps dt = {dt} s")
    start_info = {}
    if q0 is None:
        q0, start_info = path_start(robot, path, params, model)
    q = np.asarray(q0, dtype=float).copy()
    if obstacle is not None:
        o, alpha_o = obstacle
        params = params.with_(obstacle=tuple(np.asarray(o, dtype=float).tolist()), alpha_obstacle=float(alpha_o))
        step = FastCall(model, "ik_step_obstacle")
    else:
        step = FastCall(model, "ik_step")
    p = params.vector(robot.n)
    n = robot.n
    t = np.arange(steps + 1) * dt
    eta_d, eta_d_dot, _ = path.evaluate(t)
    if integrator == "rk4":
        mid, mid_dot, _ = path.evaluate(t[:-1] + 0.5 * dt)
    Q, QD = np.empty((steps + 1, n)), np.empty((steps + 1, n))
    ETA = np.empty((steps + 1, 6))
    E_POS, E_ROT, W, L2, CT, ST = (np.empty(steps + 1) for _ in range(6))
    prog = Progress(f"{robot.name} {type(path).__name__}", progress)
    for k in range(steps + 1):
        out = step(q, eta_d[k], eta_d_dot[k], p)
        Q[k], QD[k], ETA[k] = q, out[0], out[1]
        E_POS[k], E_ROT[k], W[k], L2[k], CT[k], ST[k] = out[3][0], out[4][0], out[5][0], out[6][0], out[7][0], out[8][0]
        if k == steps:
            break
        k1 = QD[k].copy()
        if integrator == "euler":
            q = q + dt * k1
        else:
            k2 = step(q + 0.5 * dt * k1, mid[k], mid_dot[k], p)[0].copy()
            k3 = step(q + 0.5 * dt * k2, mid[k], mid_dot[k], p)[0].copy()
            k4 = step(q + dt * k3, eta_d[k + 1], eta_d_dot[k + 1], p)[0]
            q = q + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        prog.update(f"step {k + 1}/{steps} (t = {t[k + 1]:.3f} s), max |e_pos| so far {np.max(E_POS[:k + 1]):.2e} m")
    seconds = prog.elapsed
    prog.done(f"{steps} steps in {seconds:.1f} s")
    e_rpy = wrap(eta_d[:, 3:] - ETA[:, 3:])
    margin = joint_margins(robot, Q)
    dist = None
    if obstacle is not None:
        frames, o = FastCall(model, "fk_frames"), np.asarray(params.obstacle)
        dist = np.array([obstacle_distance(link_points(robot, frames(qk)[0].reshape(4, -1, order="F")), o) for qk in Q])
    return PathRun(obstacle_distance=dist, robot=robot, path=path, params=params, dt=dt, integrator=integrator, q_start=np.asarray(q0, float),
                   t=t, q=Q, qdot=QD, eta_d=eta_d, eta=ETA, e_pos=E_POS, e_rot=E_ROT, e_rpy=e_rpy, margin=margin,
                   w=W, lambda2=L2, cos_theta=CT, status=ST, seconds=seconds, start_info=start_info)


# ---------------------------------------------------------------------------------------------
# Outputs: CSV, summary.json, figures
# ---------------------------------------------------------------------------------------------

SUMMARY_KEYS = ("max_position_error_m", "max_orientation_error_rad", "min_joint_margin", "limit_violations", "steps")
TASK = ("x", "y", "z", "psi", "theta", "phi")


def csv_header(n: int) -> list[str]:
    j = range(1, n + 1)
    return (["t"] + [f"q{i}" for i in j] + [f"qdot{i}" for i in j] + [f"eta_d_{c}" for c in TASK]
            + [f"eta_{c}" for c in TASK] + [f"e_{c}" for c in TASK] + ["e_pos", "e_rot"]
            + [f"margin{i}" for i in j] + ["manipulability", "lambda2", "cos_pitch", "status"])


def write_csv(run: PathRun, path) -> None:
    """One row per sample: t, q, q̇, η_d, η, errors (position components, wrapped RPY error,
    |e_pos|, rotation angle), joint margins, manipulability, damping λ², cos θ, status bits."""
    e = np.hstack([run.eta_d[:, :3] - run.eta[:, :3], run.e_rpy])
    data = np.hstack([run.t[:, None], run.q, run.qdot, run.eta_d, run.eta, e, run.e_pos[:, None], run.e_rot[:, None],
                      run.margin, run.w[:, None], run.lambda2[:, None], run.cos_theta[:, None]])
    with open(path, "w", newline="", encoding="utf-8") as fh:
        wr = csv.writer(fh)
        wr.writerow(csv_header(run.robot.n))
        for row, st in zip(data, run.status):
            wr.writerow([f"{v:.17g}" for v in row] + [int(st)])


def write_summary(summary: dict, path) -> None:
    FsPath(path).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")


def plot_figures(run: PathRun, out_dir, model=None, snapshots: int = 6) -> list[FsPath]:
    """Fig. 4 (a)-(f) as PNGs in out_dir (matplotlib, Agg): (a) stick-figure snapshots of the arm,
    (b) joint variables with their limits, (c) desired position, (d) position error, (e) desired
    RPY, (f) orientation error; also fig4.png with all six panels. Returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .model import Model
    from .plots import stick_figure

    model = model if model is not None else Model(run.robot, "c")
    out_dir = FsPath(out_dir)
    robot, t = run.robot, run.t
    n = robot.n
    title = f"{robot.name}, {type(run.path).__name__}, {run.integrator} dt = {run.dt:g} s, K = {np.max(run.params.K):g}, α = {run.params.alpha:g}"
    idx = np.linspace(0, run.steps, snapshots).round().astype(int)
    arms = [link_points(robot, model.fk_frames(run.q[k])) for k in idx]
    files = []

    def panel_a(ax):
        stick_figure(ax, arms, t[idx], run.eta_d)
        ax.set_title("(a) motion of the arm")

    def panel_b(fig, spec):
        sub = spec.subgridspec(n, 1, hspace=0.15)
        for i in range(n):
            ax = fig.add_subplot(sub[i])
            lo, hi = robot.q_min[i], robot.q_max[i]
            ax.plot(t, run.q[:, i], color=f"C{i}", lw=1.4)
            ax.axhline(lo, color="k", ls="--", lw=0.8), ax.axhline(hi, color="k", ls="--", lw=0.8)
            span = hi - lo
            ax.set_ylim(lo - 0.08 * span, hi + 0.08 * span)
            ax.axhspan(lo - 0.08 * span, lo, color="0.85"), ax.axhspan(hi, hi + 0.08 * span, color="0.85")
            ax.set_ylabel(f"q{i + 1}", rotation=0, labelpad=12, fontsize=8)
            ax.tick_params(labelsize=6)
            if i < n - 1:
                ax.set_xticklabels([])
            if i == 0:
                ax.set_title("(b) joint variables [rad], limits dashed")
        ax.set_xlabel("t [s]")

    def lines(ax, y, labels, ttl, ylab):
        for k in range(y.shape[1]):
            ax.plot(t, y[:, k], lw=1.3, label=labels[k])
        ax.set_title(ttl), ax.set_xlabel("t [s]"), ax.set_ylabel(ylab)
        ax.legend(fontsize=7, loc="best"), ax.grid(alpha=0.3)

    def panel_c(ax):
        lines(ax, run.eta_d[:, :3], ["x_d", "y_d", "z_d"], "(c) desired position", "[m]")

    def panel_d(ax):
        lines(ax, run.eta_d[:, :3] - run.eta[:, :3], ["e_x", "e_y", "e_z"], f"(d) position error (max |e| = {run.e_pos.max():.1e} m)", "[m]")

    def panel_e(ax):
        lines(ax, run.eta_d[:, 3:], ["ψ_d (yaw)", "θ_d (pitch)", "φ_d (roll)"], "(e) desired RPY angles", "[rad]")

    def panel_f(ax):
        lines(ax, run.e_rpy, ["e_ψ", "e_θ", "e_φ"], f"(f) orientation error (max {np.abs(run.e_rpy).max():.1e} rad)", "[rad]")

    def save(fig, name):
        fig.tight_layout()
        p = out_dir / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p)

    fig = plt.figure(figsize=(6.5, 6))
    panel_a(fig.add_subplot(projection="3d"))
    save(fig, "fig4a_motion.png")
    fig = plt.figure(figsize=(6.5, 7))
    panel_b(fig, fig.add_gridspec(1, 1)[0])
    fig.subplots_adjust(left=0.15, right=0.97, top=0.95, bottom=0.07)
    p = out_dir / "fig4b_joints.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    files.append(p)
    for name, fn in [("fig4c_desired_position.png", panel_c), ("fig4d_position_error.png", panel_d),
                     ("fig4e_desired_rpy.png", panel_e), ("fig4f_orientation_error.png", panel_f)]:
        fig, ax = plt.subplots(figsize=(6.5, 4))
        fn(ax)
        save(fig, name)

    fig = plt.figure(figsize=(17, 10))
    gs = fig.add_gridspec(2, 3)
    panel_a(fig.add_subplot(gs[0, 0], projection="3d"))
    panel_b(fig, gs[1, 0])
    panel_c(fig.add_subplot(gs[0, 1]))
    panel_d(fig.add_subplot(gs[1, 1]))
    panel_e(fig.add_subplot(gs[0, 2]))
    panel_f(fig.add_subplot(gs[1, 2]))
    fig.suptitle(title)
    fig.subplots_adjust(left=0.05, right=0.98, top=0.92, bottom=0.06, wspace=0.25, hspace=0.3)
    p = out_dir / "fig4.png"
    fig.savefig(p, dpi=90)
    plt.close(fig)
    files.append(p)
    return files
