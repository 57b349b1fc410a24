"""Figures in the layout of the paper's Fig. 4 (IK along a path) and Fig. 5 (computed-torque
tracking), with matplotlib (Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..loops.ik_loop import PathRun, link_points
from ..runtime import Model

RPY_LABELS = ("ψ (yaw)", "θ (pitch)", "φ (roll)")
XYZ_LABELS = ("x", "y", "z")


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib  # here, not at the top: ~0.5 s to import, and only the figures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # (see above)

    return plt


def stick_figure(ax, arms: list[np.ndarray], times, eta_d: np.ndarray | None = None) -> None:
    """3-D stick-figure snapshots: `arms[j]` are the (n+2, 3) origins of DH frames 0..n and the
    tool at time `times[j]` (``ik_loop.link_points``), coloured early to late; the desired tool
    path drawn over them."""
    plt = pyplot()
    cmap = plt.get_cmap("viridis")
    for j, (tj, P) in enumerate(zip(times, arms)):
        ax.plot(P[:, 0], P[:, 1], P[:, 2], "-o", color=cmap(j / max(len(arms) - 1, 1)), ms=2.5, lw=1.6, label=f"t = {tj:.1f} s")
    allp = np.vstack(arms)
    if eta_d is not None:
        ax.plot(eta_d[:, 0], eta_d[:, 1], eta_d[:, 2], "r-", lw=2, label="desired path")
        allp = np.vstack([allp, eta_d[:, :3]])
    c, r = 0.5 * (allp.max(0) + allp.min(0)), 0.5 * np.max(allp.max(0) - allp.min(0))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(max(c[2] - r, allp[:, 2].min() - 0.05), c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.view_init(elev=22, azim=-135)
    ax.legend(loc="upper left", fontsize=7)


def _lines(ax, t, Y, labels, title, ylabel, limits=None):
    for i in range(Y.shape[1]):
        (ln,) = ax.plot(t, Y[:, i], lw=1.2, label=labels[i])
        if limits is not None:
            for v in (limits[0][i], limits[1][i]):
                ax.axhline(v, color=ln.get_color(), lw=0.6, ls="--", alpha=0.6)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2)


def control_figures(run, out: Path) -> list[Path]:
    """fig5.png (panels (a)-(h) of the paper's Fig. 5) and torques.png; returns the files written."""
    plt = pyplot()
    robot = run.robot
    fk_frames = Model(run.plant, "c").fk_frames
    n, t = robot.n, run.t
    qlab = [f"q{i + 1}" for i in range(n)]
    fig = plt.figure(figsize=(16, 9))
    ax = fig.add_subplot(2, 4, 1, projection="3d")
    idx = np.linspace(0, len(t) - 1, 6).round().astype(int)
    stick_figure(ax, [link_points(run.plant, fk_frames(run.q[k])) for k in idx], t[idx], run.eta_d)
    ax.set_title("(a) motion of the robot", fontsize=9)
    _lines(fig.add_subplot(2, 4, 2), t, run.q_d - run.q, qlab, "(b) joint errors q_d − q", "rad")
    _lines(fig.add_subplot(2, 4, 3), t, run.q, qlab, "(c) calculated joint variables q", "rad", (run.plant.q_min, run.plant.q_max))
    _lines(fig.add_subplot(2, 4, 4), t, run.q_d, qlab, "(d) desired joint variables q_d", "rad", (robot.q_min, robot.q_max))
    _lines(fig.add_subplot(2, 4, 5), t, run.eta_d[:, :3], XYZ_LABELS, "(e) desired position", "m")
    _lines(fig.add_subplot(2, 4, 6), t, run.eta_d[:, :3] - run.eta[:, :3], XYZ_LABELS, "(f) position error η1_d − η1", "m")
    _lines(fig.add_subplot(2, 4, 7), t, run.eta_d[:, 3:], RPY_LABELS, "(g) desired RPY angles", "rad")
    ax = fig.add_subplot(2, 4, 8)
    ax.plot(t, run.e_rot, "k-", lw=1.2, label="rotation angle of R_d Rᵀ")
    ax.set_title("(h) orientation error", fontsize=9)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rad")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(f"computed-torque tracking: {robot.name} controller on {run.plant.name} plant, "
                 f"{type(run.path).__name__}, dt = {run.dt * 1e3:g} ms, max |e_pos| = {np.max(run.e_pos):.2e} m", fontsize=11)
    fig.tight_layout()
    files = [out / "fig5.png"]
    fig.savefig(files[0], dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 4))
    tu = t[:-1]
    for i in range(n):
        (ln,) = ax.plot(tu, run.u[:, i], lw=1.2, label=f"u{i + 1}")
        if run.saturate and robot.tau_max is not None:
            ax.axhline(robot.tau_max[i], color=ln.get_color(), ls="--", lw=0.6)
            ax.axhline(-robot.tau_max[i], color=ln.get_color(), ls="--", lw=0.6)
    ax.set_title("joint torques u of eq. (25)" + (" (clipped to ±tau_max)" if run.saturate else ""), fontsize=10)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("N·m")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    files.append(out / "torques.png")
    fig.savefig(files[1], dpi=90)
    plt.close(fig)
    return files


def ik_figures(run: PathRun, out_dir, model=None, snapshots: int = 6) -> list[Path]:
    """Fig. 4 (a)-(f) as PNGs in out_dir (matplotlib, Agg): (a) stick-figure snapshots of the arm,
    (b) joint variables with their limits, (c) desired position, (d) position error, (e) desired
    RPY, (f) orientation error; also fig4.png with all six panels. Returns the files written."""
    plt = pyplot()
    model = model if model is not None else Model(run.robot, "c")
    out_dir = Path(out_dir)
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
            if not robot.continuous[i]:
                ax.axhline(lo, color="k", ls="--", lw=0.8), ax.axhline(hi, color="k", ls="--", lw=0.8)
                span = hi - lo
                ax.set_ylim(lo - 0.08 * span, hi + 0.08 * span)
                ax.axhspan(lo - 0.08 * span, lo, color="0.85"), ax.axhspan(hi, hi + 0.08 * span, color="0.85")
            else:  # a continuous joint: no limits to draw, the axis scaled to the motion
                ax.text(0.99, 0.9, "continuous", transform=ax.transAxes, ha="right", va="top", fontsize=6)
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
