"""Side-by-side comparison on one path: the plain pseudoinverse, the paper's null-space method, the
bounded QP step and the Ipopt trajectory optimisation with hard bounds.

Methods (keys of ``compare.json``):

``pinv``       eq. (19) with α = 0 (z0 = 0): the minimum-norm q̇, no limit avoidance;
``nullspace``  eq. (19) with the IK loop's default α (:data:`~cobot_casadi.loops.ik_loop.ALPHA_DEFAULT`) and
               Φ of eq. (16) on the limits of the run (c_i = 1/F², see below);
``qp``         ``<robot>_ik_step_qp`` with the same eq. (19) parameters as ``nullspace`` and the box of
               the limits of the run (position limits through γ = :data:`~cobot_casadi.symbolic.ik_qp.GAMMA_DEFAULT`,
               the robot's speed limits): hard bounds tick by tick;
``ipopt``      :class:`~cobot_casadi.analysis.trajopt.TrajOpt` on the knots, warm-started from ``nullspace``.

The three IK-loop methods run the loop of :mod:`cobot_casadi.loops.ik_loop` (compiled C, RK4, dt = 1 ms,
K = 20/s) over the whole path; Ipopt solves on ``knots`` intervals. Every figure of the table is computed
here the same way for the four methods from their joint samples: the pose errors by forward
kinematics (|p_d − p| and the rotation angle of R_d Rᵀ), the normalised margin min(q − q_min,
q_max − q)/(q_max − q_min) against the limits *of the run*, and a limit violation = a sample with a
joint outside them. q̇ is the loop's commanded q̇ (eq. 19, or the QP's), and (q_k − q_{k−1})/h for Ipopt.

Shrunk limits (``shrink`` = F < 1): every range is scaled by F about its middle. The null-space
method then climbs Φ of eq. (16) on the shrunk ranges, which is eq. (16) on the robot's ranges with
c_i = 1/F² (the mid-points are the same), so the compiled robot functions are reused unchanged (the
QP's box is a parameter of its step).

Start: all four methods start from one configuration q_start at η_d(0). It is the IK loop's own
start (:func:`~cobot_casadi.loops.ik_loop.path_start`, as the ``ik`` command: single-pose IK of η_d(0) from
the robot's stated seed, with ``relax_start`` also the null-space self-motion to the optimum of
eq. (16)) when that lies inside the limits of the run; otherwise the single-pose program of
:class:`~cobot_casadi.analysis.trajopt.StartProblem` (the configuration of η_d(0) with the largest smallest
normalised margin), warm-started from the loop's start. Neither the IK solution nor the relaxed
optimum depends on F (Φ is only scaled by 1/F²), so for small F the loop's start falls outside.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from ..loops.ik_loop import ALPHA_DEFAULT, DT_DEFAULT, K_DEFAULT, path_start, run_path
from ..spatial.rotations import rotation_angle, rotation_from_yaw_pitch_roll
from ..robot import Robot
from ..runtime import Model
from ..symbolic.ik import IKParams
from ..symbolic.ik_qp import QPParams
from ..symbolic.kinematics import build_fk
from .plots import pyplot
from .trajopt import KNOTS_DEFAULT, W_MARGIN_DEFAULT, Limits, StartProblem, TrajOpt, robot_limits

LOOP_METHODS = ("pinv", "nullspace", "qp")
METHODS = LOOP_METHODS + ("ipopt",)
LABELS = {"pinv": "pseudoinverse (α = 0)", "nullspace": f"null space (α = {ALPHA_DEFAULT:g})",
          "qp": f"QP step, hard bounds (α = {ALPHA_DEFAULT:g})", "ipopt": "Ipopt, hard bounds"}
COLORS = {"pinv": "tab:orange", "nullspace": "tab:blue", "qp": "tab:purple", "ipopt": "tab:green"}


# ---------------------------------------------------------------------------------------------
# Measurements shared by the three methods
# ---------------------------------------------------------------------------------------------


def pose_errors_many(fk: ca.Function, q: np.ndarray, eta_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """|p_d − p| (m) and the rotation angle of R_d Rᵀ (rad) for rows of q and η_d."""
    m = len(q)
    T = np.array(fk.map(m)(q.T)).reshape(4, 4, m, order="F")  # T[:, :, k] = fk(q_k)
    R, p = T[:3, :3, :].transpose(2, 0, 1), T[:3, 3, :].T
    e_pos = np.linalg.norm(eta_d[:, :3] - p, axis=1)
    Rd = np.array([rotation_from_yaw_pitch_roll(e) for e in eta_d[:, 3:]])
    e_rot = rotation_angle(Rd @ R.transpose(0, 2, 1))
    return e_pos, e_rot


def measure(fk, limits: Limits, t, q, qdot, eta_d) -> dict:
    """The table's figures for one method from its samples (q: rows at the times t)."""
    e_pos, e_rot = pose_errors_many(fk, q, eta_d)
    margin = limits.margins(q)
    excess = np.maximum(limits.q_min - q, q - limits.q_max)
    outside = np.any(margin < 0.0, axis=1)
    too_fast = np.any(np.abs(qdot) > limits.qd_max, axis=1)
    return {
        "max_position_error_m": float(np.max(e_pos)),
        "max_orientation_error_rad": float(np.max(e_rot)),
        "min_joint_margin": float(np.min(margin)),
        "max_abs_qdot_rad_s": float(np.max(np.abs(qdot))),
        "limit_violations": int(np.count_nonzero(outside)),
        "qdot_limit_violations": int(np.count_nonzero(too_fast)),
        "samples": int(len(t)),
        "min_joint_margin_per_joint": np.min(margin, axis=0).tolist(),
        "max_limit_excess_rad": float(max(0.0, np.max(excess))),
        "joints_violating": [i + 1 for i in range(q.shape[1]) if np.any(margin[:, i] < 0.0)],
    }


# ---------------------------------------------------------------------------------------------
# The comparison
# ---------------------------------------------------------------------------------------------


@dataclass
class Comparison:
    """The four runs on one path: ``results[method]`` is the table row (a dict, as in compare.json);
    ``t[method]``, ``q[method]`` the joint samples; ``scenario`` the common settings and the start."""

    robot: Robot
    limits: Limits
    results: dict
    t: dict
    q: dict
    scenario: dict = field(default_factory=dict)

    def table(self) -> str:
        """The table as Markdown (one row per method)."""
        head = ["method", "max pos. err. [m]", "max orient. err. [rad]", "min margin", "max abs(q̇) [rad/s]",
                "limit viol.", "q̇ viol.", "task infeas.", "wall [s]", "per sample [µs]", "samples", "Ipopt status",
                "iter."]
        rows = []
        for m in METHODS:
            r = self.results[m]
            infeasible = r.get("task_infeasible_samples")
            rows.append([m, f"{r['max_position_error_m']:.1e}", f"{r['max_orientation_error_rad']:.1e}",
                         f"{r['min_joint_margin']:+.4f}", f"{r['max_abs_qdot_rad_s']:.3f}",
                         str(r["limit_violations"]), str(r["qdot_limit_violations"]),
                         "—" if infeasible is None else str(infeasible), f"{r['wall_time_s']:.3f}",
                         f"{r['wall_time_per_knot_s'] * 1e6:.1f}", str(r["samples"]),
                         r["ipopt_status"] or "—", "—" if r["ipopt_iterations"] is None else str(r["ipopt_iterations"])])
        w = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(head)]
        fmt = lambda cells: "| " + " | ".join(c.ljust(w[i]) for i, c in enumerate(cells)) + " |"  # noqa: E731
        return "\n".join([fmt(head), "|" + "|".join("-" * (x + 2) for x in w) + "|", *map(fmt, rows)])


def choose_start(robot: Robot, path, limits: Limits, nullspace: IKParams, model,
                 relax_start: bool = False, seed_q=None) -> tuple[np.ndarray, dict]:
    """q_start of the module docstring and how it was found (`seed_q`: the task's IK seed, None: the robot's)."""
    q_loop, info = path_start(robot, path, nullspace, model, seed_q=seed_q, relax=relax_start)
    m_loop = float(np.min(limits.margins(q_loop)))
    info = {"loop_start_q": q_loop.tolist(), "loop_start_min_margin": m_loop, "relax_start": relax_start}
    if m_loop >= 0.0:
        return q_loop, {**info, "start": "ik_loop", "min_margin": m_loop}
    q, s, status = StartProblem(robot).solve(path(0.0)[0], limits, q_loop)
    if not (status == "Solve_Succeeded" and s > 0.0):
        raise ValueError(f"no configuration of the path start {np.round(path(0.0)[0], 4).tolist()} lies inside the "
                         f"shrunk limits (best smallest margin {s:.3g}, Ipopt {status}): choose a larger F")
    return q, {**info, "start": "max_min_margin", "min_margin": s, "start_status": status}


def loop_params(robot: Robot, limits: Limits, shrink: float) -> dict:
    """The parameters of the three IK-loop methods within `limits` (the robot's shrunk by `shrink`)."""
    c = tuple(np.full(robot.n, 1.0 / shrink ** 2).tolist())
    nullspace = IKParams(K=K_DEFAULT, alpha=ALPHA_DEFAULT, c=c)
    qp = QPParams(nullspace, q_min=tuple(limits.q_min), q_max=tuple(limits.q_max), qd_max=tuple(limits.qd_max))
    return {"pinv": IKParams(K=K_DEFAULT, alpha=0.0), "nullspace": nullspace, "qp": qp}


def run_loops(robot: Robot, path, shrink: float = 1.0, dt: float = DT_DEFAULT, relax_start: bool = False, model=None,
              progress: bool = False, seed_q=None, methods=LOOP_METHODS) -> tuple[Limits, np.ndarray, dict, dict]:
    """The IK-loop `methods` on `path` within the robot's limits shrunk by `shrink`, from the common
    start: (limits, q_start, how the start was found, {method: PathRun})."""
    model = model if model is not None else Model(robot, "c")
    limits = robot_limits(robot, shrink)
    params = loop_params(robot, limits, shrink)
    q_start, start_info = choose_start(robot, path, limits, params["nullspace"], model, relax_start, seed_q)
    runs = {}
    for m in methods:
        if progress:
            print(f"{m}: IK loop, dt = {dt:g} s ...", flush=True)
        runs[m] = run_path(robot, path, params[m], dt=dt, q0=q_start, model=model)
    return limits, q_start, start_info, runs


def compare(robot: Robot, path, shrink: float = 1.0, knots: int = KNOTS_DEFAULT, w_margin: float = W_MARGIN_DEFAULT,
            dt: float = DT_DEFAULT, relax_start: bool = False, model=None, progress: bool = False, seed_q=None) -> Comparison:
    """Run ``pinv``, ``nullspace``, ``qp`` and ``ipopt`` on `path` within the robot's limits shrunk by `shrink`."""
    model = model if model is not None else Model(robot, "c")
    fk = build_fk(robot)
    limits, q_start, start_info, runs = run_loops(robot, path, shrink, dt, relax_start, model, progress, seed_q)
    results, T, Q = {}, {}, {}
    for m, run in runs.items():
        r = measure(fk, limits, run.t, run.q, run.qdot, run.eta_d)
        s = run.summary()
        r.update({"wall_time_s": run.seconds, "wall_time_per_knot_s": run.seconds / run.steps,
                  "ipopt_status": None, "ipopt_iterations": None, "dt_s": dt, "alpha": run.params.alpha,
                  "c": list(run.params.c) if run.params.c else None, "K": K_DEFAULT, "integrator": run.integrator,
                  "qp_iterations_max": s["qp_iterations_max"], "task_infeasible_samples": s["task_infeasible_samples"],
                  **({"qp": s["qp"]} if m == "qp" else {})})
        results[m], T[m], Q[m] = r, run.t, run.q

    if progress:
        print(f"ipopt: building the NLP ({knots} knots) ...", flush=True)
    opt = TrajOpt(robot, knots)
    t_k = opt.times(path.tf)
    ns = runs["nullspace"]
    warm = np.column_stack([np.interp(t_k, ns.t, ns.q[:, i]) for i in range(robot.n)])
    if progress:
        print(f"ipopt: solving (built in {opt.build_seconds:.1f} s) ...", flush=True)
    sol = opt.solve(path, q_start, limits, warm, w_margin=w_margin)
    eta_k = path.evaluate(t_k)[0]
    qdot_k = np.vstack([np.zeros(robot.n), sol.qdot])  # q̇ at k = 0 is the start's (at rest)
    r = measure(fk, limits, t_k, sol.q, qdot_k, eta_k)
    # between the knots (q linearly interpolated on the loop's grid): what a controller would see
    q_fine = np.column_stack([np.interp(ns.t, t_k, sol.q[:, i]) for i in range(robot.n)])
    e_pos_f, e_rot_f = pose_errors_many(fk, q_fine, ns.eta_d)
    r.update({"wall_time_s": sol.seconds, "wall_time_per_knot_s": sol.seconds / knots,
              "ipopt_status": sol.status, "ipopt_iterations": sol.iterations, "knots": knots,
              "h_s": float(t_k[1] - t_k[0]), "build_time_s": opt.build_seconds, "objective": sol.objective,
              "w_margin": w_margin, "max_pose_residual": sol.max_residual,
              "max_position_error_between_knots_m": float(np.max(e_pos_f)),
              "max_orientation_error_between_knots_rad": float(np.max(e_rot_f)),
              "max_deviation_from_warm_start_rad": float(np.max(np.abs(sol.q - warm)))})
    r.update({"qp_iterations_max": None, "task_infeasible_samples": None})
    results["ipopt"], T["ipopt"], Q["ipopt"] = r, t_k, sol.q

    scenario = {"robot": robot.name, "robot_file": robot.source, "path": type(path).__name__, "tf_s": float(path.tf),
                "eta2_start": list(getattr(path, "eta2_start", ())), "eta2_end": list(getattr(path, "eta2_end", ())),
                "shrink": shrink, "q_min": limits.q_min.tolist(), "q_max": limits.q_max.tolist(),
                "qd_max": limits.qd_max.tolist(), "q_start": q_start.tolist(), **start_info}
    for m in METHODS:
        results[m] = {"method": LABELS[m], "robot": robot.name, "path": type(path).__name__, "shrink": shrink, **results[m]}
    return Comparison(robot=robot, limits=limits, results=results, t=T, q=Q, scenario=scenario)


# ---------------------------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------------------------


def figure(cmp: Comparison, path_png: Path, dpi: int = 80) -> Path:
    """Joint trajectories of the four methods, one panel per joint, with the limits of the run
    (dashed; outside shaded) and, if shrunk, the robot's own limits (dotted)."""
    plt = pyplot()
    robot, lim = cmp.robot, cmp.limits
    n = robot.n
    cols = 2
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(11, 2.1 * rows), sharex=True)
    axes = np.atleast_1d(axes).ravel()
    for i in range(n):
        ax = axes[i]
        lo_d = min(float(np.min(cmp.q[m][:, i])) for m in METHODS)
        hi_d = max(float(np.max(cmp.q[m][:, i])) for m in METHODS)
        reach = max(0.15, 0.6 * (hi_d - lo_d))
        lo, hi = lo_d, hi_d
        for v in (lim.q_min[i], lim.q_max[i]):
            if lo_d - reach <= v <= hi_d + reach:
                lo, hi = min(lo, v), max(hi, v)
        pad = 0.08 * max(hi - lo, 1e-3)
        lo, hi = lo - pad, hi + pad
        for m in METHODS:
            style = {"lw": 1.3, "color": COLORS[m], "label": LABELS[m]}
            if m == "ipopt":
                style.update(lw=1.0, ls="-", marker=".", ms=2.5)
            elif m == "qp":  # dashed: it lies on the null-space curve wherever no bound is active
                style.update(ls="--", lw=1.5)
            ax.plot(cmp.t[m], cmp.q[m][:, i], **style)
        off = []
        if lim.limited[i]:  # a continuous joint has no limits to draw
            ax.axhspan(lim.q_max[i], max(hi, lim.q_max[i]), color="red", alpha=0.08, lw=0)
            ax.axhspan(min(lo, lim.q_min[i]), lim.q_min[i], color="red", alpha=0.08, lw=0)
            for v in (lim.q_min[i], lim.q_max[i]):
                ax.axhline(v, color="red", lw=0.9, ls="--")
            if cmp.scenario.get("shrink", 1.0) < 1.0:
                for v in (robot.q_min[i], robot.q_max[i]):
                    ax.axhline(v, color="grey", lw=0.8, ls=":")
            off = [f"{v:.2f}" for v in (lim.q_min[i], lim.q_max[i]) if not (lo <= v <= hi)]
        ax.set_ylim(lo, hi)
        note = f"  (limit {', '.join(off)} off-scale)" if off else ("" if lim.limited[i] else "  (continuous)")
        ax.set_title(f"q{i + 1} [rad]" + note, fontsize=8, loc="left")
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in axes[n:]:
        ax.axis("off")
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(plt.Line2D([], [], color="red", ls="--", lw=0.9))
    labels.append("limits of the run")
    if cmp.scenario.get("shrink", 1.0) < 1.0:
        handles.append(plt.Line2D([], [], color="grey", ls=":", lw=0.8))
        labels.append("robot's limits")
    (axes[n] if n < len(axes) else axes[-1]).legend(handles, labels, loc="center", fontsize=8, frameon=False)
    for ax in axes[max(0, n - cols):n]:
        ax.set_xlabel("t [s]", fontsize=8)
    sc = cmp.scenario
    viol = ", ".join(f"{m} {cmp.results[m]['limit_violations']}" for m in METHODS)
    fig.suptitle(f"{sc['robot']}, {sc['path']}, joint ranges × {sc['shrink']:g}: samples outside the limits — {viol}",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path_png, dpi=dpi)
    plt.close(fig)
    return path_png


def write_outputs(cmp: Comparison, out: Path) -> list[Path]:
    """compare.json (keyed pinv, nullspace, qp, ipopt), scenario.json, compare.md (the table),
    q_<method>.csv (t, q1..qn) and compare.png; returns the files written."""
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "compare.json", out / "scenario.json", out / "compare.md"]
    files[0].write_text(json.dumps({m: cmp.results[m] for m in METHODS}, indent=2) + "\n")
    files[1].write_text(json.dumps(cmp.scenario, indent=2) + "\n")
    files[2].write_text(cmp.table() + "\n")
    for m in METHODS:
        f = out / f"q_{m}.csv"
        head = "t," + ",".join(f"q{i + 1}" for i in range(cmp.robot.n))
        np.savetxt(f, np.column_stack([cmp.t[m], cmp.q[m]]), delimiter=",", header=head, comments="", fmt="%.17g")
        files.append(f)
    files.append(figure(cmp, out / "compare.png"))
    return files
