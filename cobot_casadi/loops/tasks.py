"""The task a command runs: a task file, the shipped task of a shipped robot, or the paper's two
paths placed from the robot itself.

Placement (no task file, a robot that is not shipped): both paths start at the tool pose of the
robot's start configuration (its ``home``, else its mid-range; when that is near a singularity,
the most manipulable of seeded configurations near it) and have the size :data:`SIZE_FRACTION` of
the robot's reach bound, along the horizontal direction tangential to the base (so the tool keeps
its distance from the base axis); the circle bulges upwards; the orientation starts at the pose's
RPY and turns by :data:`ORIENTATION_CHANGE` per angle (towards zero pitch). Nothing of it is a
per-robot table: what was chosen is recorded in the task (``Task.placement``) and printed.
Whether the placed paths can be tracked inside the limits is checked by single-pose IK along
them (:func:`check_reachable`); a path that cannot is one error line suggesting ``--task``.
"""
from __future__ import annotations

import math

import numpy as np

from ..ik.solver import IKSolver, SolveSettings
from ..robot import Robot
from ..robot.shipped import shipped_task_path
from ..robot.task import TF_DEFAULT, PathSpec, Task, load_task
from ..runtime import Model
from ..spatial.rotations import yaw_pitch_roll_from_rotation
from ..symbolic.ik import W0, IKParams
from .paths import paper_path

# The paths' size (circle diameter, line length) as a fraction of the robot's reach bound: the
# paper's 0.27 m circle and 0.19 m line are 0.18 and 0.13 of cobot7's 1.49 m.
SIZE_FRACTION = 0.15
# η2(t_f) − η2(0) per angle (rad), the pitch's sign chosen towards 0 (away from the RPY singularity).
ORIENTATION_CHANGE = 0.2
# A start with manipulability below this (× the damping threshold w0) is moved: from a singular
# pose (a stretched-out arm at mid-range) no path can be tracked.
SINGULAR_START_FACTOR = 10.0
START_CANDIDATES = 200  # seeded configurations tried around a singular start
START_SPREAD = 0.25  # their distance from it, as a fraction of each joint's range
START_SEED = 0
# Single-pose IK at this many points along each placed path decides whether it is reachable.
REACH_SAMPLES = 21
REACH_TOL = 1e-9  # m and rad


class TaskNotReachable(RuntimeError):
    """A placed path the robot cannot track inside its limits; str() is one line that suggests --task."""


def robot_task(robot: Robot, task_file=None, model: Model | None = None) -> Task:
    """The task of `robot`: `task_file` when given, else the shipped task of a shipped robot, else
    the paths placed from the robot (:func:`place_task`)."""
    if task_file is not None:
        return load_task(task_file, n_joints=robot.n)
    shipped = shipped_task_path(robot.source)
    if shipped is not None:
        return load_task(shipped, n_joints=robot.n)
    return place_task(robot, model)


def _manipulability(model: Model, q: np.ndarray) -> float:
    J = model.fk_jac(q)[1]
    return float(math.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


def start_for_placement(robot: Robot, model: Model) -> tuple[np.ndarray, dict]:
    """The configuration the placed paths start from, and how it was chosen."""
    q0 = robot.start_configuration()
    w = _manipulability(model, q0)
    info = {"start": "home" if robot.home is not None else "mid-range", "start_manipulability": w}
    if w >= SINGULAR_START_FACTOR * W0:
        return q0, info
    rng = np.random.default_rng(START_SEED)
    lo, hi = robot.q_range
    best, best_w = q0, w
    for _ in range(START_CANDIDATES):
        q = np.clip(q0 + rng.uniform(-START_SPREAD, START_SPREAD, robot.n) * (hi - lo), lo, hi)
        wq = _manipulability(model, q)
        if wq > best_w:
            best, best_w = q, wq
    info.update({"start": f"{info['start']} was near a singularity (w = {w:.2g}): the most manipulable of "
                          f"{START_CANDIDATES} seeded configurations within {START_SPREAD:g} of each range of it",
                 "start_manipulability": best_w})
    return best, info


def place_task(robot: Robot, model: Model | None = None, tf: float = TF_DEFAULT) -> Task:
    """The paper's circle and line placed from the robot itself (see the module docstring)."""
    model = model if model is not None else Model(robot, "c")
    q0, info = start_for_placement(robot, model)
    T0 = model.fk(q0)
    p0 = T0[:3, 3]
    eta2_0 = yaw_pitch_roll_from_rotation(T0[:3, :3])
    radial = p0 - np.asarray(robot.base.xyz, dtype=float)
    u = np.cross([0.0, 0.0, 1.0], radial)
    u = u / np.linalg.norm(u) if np.linalg.norm(u) > 1e-6 else np.array([1.0, 0.0, 0.0])
    size = SIZE_FRACTION * robot.reach_bound
    change = np.array([ORIENTATION_CHANGE, -math.copysign(ORIENTATION_CHANGE, eta2_0[1]) if eta2_0[1] else ORIENTATION_CHANGE,
                       ORIENTATION_CHANGE])
    eta2_1 = eta2_0 + change
    B = p0 + size * u
    common = dict(A=tuple(p0.tolist()), B=tuple(B.tolist()), eta2_start=tuple(eta2_0.tolist()),
                  eta2_end=tuple(eta2_1.tolist()), tf=tf)
    paths = (PathSpec(kind="circle", bulge=(0.0, 0.0, 1.0), **common), PathSpec(kind="line", **common))
    placement = {"method": "placed from the robot (no task file)", **info, "q_start": q0.tolist(),
                 "reach_bound_m": robot.reach_bound, "size_fraction": SIZE_FRACTION, "size_m": size,
                 "direction": u.tolist(), "orientation_change_rad": change.tolist()}
    return Task(paths=paths, seed_q=tuple(q0.tolist()), source=f"placed for {robot.name}", placement=placement)


def check_reachable(robot: Robot, task: Task, kind: str, model: Model | None = None) -> None:
    """Raise TaskNotReachable (one line, suggesting --task) unless single-pose IK reaches
    :data:`REACH_SAMPLES` points along the task's path `kind` inside the limits, each from the last
    (with a few seeded restarts where that fails)."""
    model = model if model is not None else Model(robot, "c")
    path = paper_path(kind, task)
    solver = IKSolver(robot, model, params=IKParams(K=1.0, alpha=0.0, mode="rotation"),
                      settings=SolveSettings(tol_pos=REACH_TOL, tol_rot=REACH_TOL, max_restarts=0, max_iterations=64))
    retry = IKSolver(robot, model, params=IKParams(K=1.0, alpha=0.0, mode="rotation"),
                     settings=SolveSettings(tol_pos=REACH_TOL, tol_rot=REACH_TOL, max_restarts=10, max_iterations=64))
    q = np.asarray(task.seed_q if task.seed_q is not None else robot.start_configuration(), dtype=float)
    for t in np.linspace(0.0, path.tf, REACH_SAMPLES):
        res = solver.solve(path(t)[0], q)
        if not res.success:
            res = retry.solve(path(t)[0], q)
        if not res.success:
            raise TaskNotReachable(
                f"{robot.source}: the {kind} placed from the robot is not reachable inside its limits at t = {t:.2f} s "
                f"(single-pose IK: {res.reason}, error {res.position_error:.2g} m / {res.orientation_error:.2g} rad): "
                "pass --task FILE with a reachable path")
        q = res.q
