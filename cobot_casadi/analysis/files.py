"""The files a run writes: the IK loop's and the control loop's CSV (one row per sample, every
column named) and summary.json."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..loops.ik_loop import PathRun

SUMMARY_KEYS = ("max_position_error_m", "max_orientation_error_rad", "min_joint_margin", "limit_violations", "steps")
TASK = ("x", "y", "z", "psi", "theta", "phi")


def csv_header(n: int) -> list[str]:
    j = range(1, n + 1)
    return (["t"] + [f"q{i}" for i in j] + [f"qdot{i}" for i in j] + [f"eta_d_{c}" for c in TASK]
            + [f"eta_{c}" for c in TASK] + [f"e_{c}" for c in TASK] + ["e_pos", "e_rot"]
            + [f"margin{i}" for i in j] + ["manipulability", "lambda2", "cos_pitch", "status"])


def write_ik_csv(run: PathRun, path) -> None:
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
    """summary.json: the run's figures and settings, indented JSON."""
    Path(path).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")


def write_control_csv(run, path: Path) -> None:
    """One row per tick: t, q, q̇, q_d, q̇_d, q̈_d, u (NaN on the last sample), saturated, η_d, η, errors."""
    n = run.robot.n
    cols = ["t"] + [f"q{i + 1}" for i in range(n)] + [f"qd{i + 1}" for i in range(n)]
    cols += [f"q_d{i + 1}" for i in range(n)] + [f"qd_d{i + 1}" for i in range(n)] + [f"qdd_d{i + 1}" for i in range(n)]
    cols += [f"u{i + 1}" for i in range(n)] + ["saturated"]
    cols += [f"eta_d_{c}" for c in ("x", "y", "z", "psi", "theta", "phi")] + [f"eta_{c}" for c in ("x", "y", "z", "psi", "theta", "phi")]
    cols += ["e_pos_m", "e_rot_rad"] + [f"e_q{i + 1}" for i in range(n)]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for k in range(len(run.t)):
            u = run.u[k] if k < len(run.u) else np.full(n, np.nan)
            sat = int(run.saturated[k]) if k < len(run.saturated) else 0
            w.writerow([f"{run.t[k]:.6f}", *(f"{x:.17g}" for x in np.concatenate([
                run.q[k], run.qd[k], run.q_d[k], run.qd_d[k], run.qdd_d[k], u])), sat,
                *(f"{x:.17g}" for x in np.concatenate([run.eta_d[k], run.eta[k], [run.e_pos[k], run.e_rot[k]], run.q_d[k] - run.q[k]]))])
