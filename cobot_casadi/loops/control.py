"""Computed-torque trajectory tracking (eqs. 24-25) of a simulated plant (eq. 20), Fig. 5.

Per control tick k (period dt, fixed):
  1. the desired joint motion q_d, q̇_d comes from the null-space IK of eq. (19) run at the same
     period (``ik_loop.run_path``); q̈_d is the *analytic* time derivative of the IK step along
     the trajectory, d/dt q̇(q, η_d, η̇_d) = ∂q̇/∂q q̇ + ∂q̇/∂η_d η̇_d + ∂q̇/∂η̇_d η̈_d, generated
     as ``<robot>_ik_step_rate`` (no filter, no finite differences; a test compares it with
     central differences of q̇_d);
  2. u_k = M(q) y + C(q, q̇) q̇ + g(q), y = q̈_d + K_d (q̇_d − q̇) + K_p (q_d − q)
     (eq. 25, ``<robot>_computed_torque`` of the *controller's* robot file), optionally clipped
     to ±tau_max;
  3. the plant (``<robot>_plant_rk4`` of the *plant's* robot file, possibly a different one:
     model mismatch) advances one RK4 step of dt with u_k held (zero-order hold).

>>> from cobot_casadi.robot import load_robot
>>> from cobot_casadi.robot.shipped import TASKS_DIR
>>> from cobot_casadi.robot.task import load_task
>>> from cobot_casadi.loops.paths import paper_path
>>> path = paper_path("line", load_task(TASKS_DIR / "cobot7.toml"), tf=0.5)
>>> run = run_control(load_robot("cobot7"), path, dt=1e-2)  # a coarse, fast run
>>> run.steps, bool(run.summary()["max_position_error_m"] < 1e-3)
(50, True)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..spatial.rotations import pose_errors, yaw_pitch_roll_from_rotation
from ..robot import Robot
from ..runtime import Model, Progress
from .ik_loop import run_path

# Default gains: ω_n = 100 rad/s, critically damped (K_d = 2 ω_n); at dt = 1 ms, ω_n dt = 0.1.
KP_DEFAULT = 1.0e4  # 1/s²
KD_DEFAULT = 200.0  # 1/s
DT_DEFAULT = 1e-3  # s, the control period


def energy_drift(model, q0, qd0, dt: float, seconds: float, gcomp: bool) -> float:
    """The plant's energy check: RK4 steps of `dt` for `seconds` with u = 0 (gcomp False: largest
    |E − E0| / |E0| of kinetic + potential energy, potential zero at the base frame) or with
    gravity cancelled inside the plant (gcomp True: of the kinetic energy alone). `model` is a
    compiled :class:`cobot_casadi.runtime.Model` of the plant."""
    step, energy = model.raw("plant_rk4"), model.raw("energy")
    q, qd = np.array(q0, dtype=float), np.array(qd0, dtype=float)
    u = np.zeros(len(q))

    def total(q, qd):
        k, p = (x[0] for x in energy(q, qd))
        return k if gcomp else k + p

    e0, drift = total(q, qd), 0.0
    for _ in range(int(round(seconds / dt))):
        out = step(q, qd, u, dt, float(gcomp))
        q, qd = out[0].copy(), out[1].copy()
        drift = max(drift, abs(total(q, qd) - e0))
    return drift / abs(e0)


@dataclass
class ControlRun:
    """Samples k = 0..steps of a tracking run (arrays have steps + 1 rows; u has steps rows)."""

    robot: Robot
    plant: Robot
    path: object
    dt: float
    Kp: np.ndarray
    Kd: np.ndarray
    saturate: bool
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    u: np.ndarray
    saturated: np.ndarray
    eta_d: np.ndarray
    eta: np.ndarray
    e_pos: np.ndarray
    e_rot: np.ndarray
    seconds: float
    ik_summary: dict

    @property
    def steps(self) -> int:
        return len(self.t) - 1

    def limit_violations(self) -> int:
        lo, hi = self.plant.q_min, self.plant.q_max
        return int(np.count_nonzero(np.any((self.q < lo) | (self.q > hi), axis=1)))

    def summary(self) -> dict:
        return {
            "max_position_error_m": float(np.max(self.e_pos)),
            "max_orientation_error_rad": float(np.max(self.e_rot)),
            "max_joint_error_rad": float(np.max(np.abs(self.q_d - self.q))),
            "limit_violations": self.limit_violations(),
            "saturated_steps": int(np.count_nonzero(self.saturated)),
            "steps": self.steps,
            "robot": self.robot.name,
            "plant": self.plant.name,
            "path": type(self.path).__name__,
            "tf_s": float(self.path.tf),
            "dt_s": self.dt,
            "Kp": self.Kp.tolist(),
            "Kd": self.Kd.tolist(),
            "saturate": self.saturate,
            "max_abs_torque_Nm": np.max(np.abs(self.u), axis=0).tolist(),
            "ik_max_position_error_m": self.ik_summary["max_position_error_m"],
            "wall_time_s": self.seconds,
        }


def run_control(robot: Robot, path, plant: Robot | None = None, dt: float = DT_DEFAULT, Kp=KP_DEFAULT, Kd=KD_DEFAULT,
                saturate: bool = False, ik_params=None, progress: bool = False) -> ControlRun:
    """Track `path` with the computed-torque law of `robot` on the plant `plant` (default: the same
    robot file, i.e. the exact model); everything runs through the compiled generated C."""
    plant = plant if plant is not None else robot
    if plant.n != robot.n:
        raise ValueError(f"plant {plant.name} has {plant.n} joints, controller {robot.name} has {robot.n}")
    n = robot.n
    Kp = np.broadcast_to(np.asarray(Kp, dtype=float), (n,)).copy()
    Kd = np.broadcast_to(np.asarray(Kd, dtype=float), (n,)).copy()
    tau_max = robot.tau_max
    if saturate and tau_max is None:
        raise ValueError(f"{robot.source}: --saturate needs tau_max on every joint")
    mc = Model(robot, "c")
    mp = mc if plant is robot else Model(plant, "c")
    ik_run = run_path(robot, path, ik_params, dt=dt, model=mc, progress=progress)
    p = ik_run.params.vector(n)
    t = ik_run.t
    eta_d, eta_d_dot, eta_d_ddot = path.evaluate(t)
    rate = mc.raw("ik_step_rate")
    qdd_d = np.empty((len(t), n))
    for k in range(len(t)):
        qdd_d[k] = rate(ik_run.q[k], eta_d[k], eta_d_dot[k], eta_d_ddot[k], p)[1]
    law = mc.raw("computed_torque")
    step = mp.raw("plant_rk4")
    fk = mp.raw("fk")
    steps = len(t) - 1
    Q, QD = np.empty((steps + 1, n)), np.empty((steps + 1, n))
    U, SAT = np.zeros((steps, n)), np.zeros(steps, dtype=bool)
    ETA = np.empty((steps + 1, 6))
    E_POS, E_ROT = np.empty(steps + 1), np.empty(steps + 1)
    # the plant starts on the desired motion: q_d(0) and q̇_d(0) (the path is at rest at t = 0, but
    # the null-space term of eq. (19) may already move the joints)
    q, qd = ik_run.q[0].copy(), ik_run.qdot[0].copy()
    prog = Progress(f"control {robot.name} on {plant.name}", progress)
    for k in range(steps + 1):
        Q[k], QD[k] = q, qd
        T = fk(q)[0].reshape(4, 4, order="F")
        E_POS[k], E_ROT[k] = pose_errors(T, eta_d[k])  # |p_d − p|, rotation angle of R_d Rᵀ
        ETA[k, :3], ETA[k, 3:] = T[:3, 3], yaw_pitch_roll_from_rotation(T[:3, :3])
        if k == steps:
            break
        u = law(q, qd, ik_run.q[k], ik_run.qdot[k], qdd_d[k], Kp, Kd)[0].copy()
        if not np.all(np.isfinite(u)):
            raise FloatingPointError(f"non-finite torque at t = {t[k]:.4f} s (state q = {q.tolist()})")
        if saturate:
            clipped = np.clip(u, -tau_max, tau_max)
            SAT[k] = bool(np.any(clipped != u))
            u = clipped
        U[k] = u
        out = step(q, qd, u, dt, 0.0)
        q, qd = out[0].copy(), out[1].copy()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise FloatingPointError(f"the plant state became non-finite at t = {t[k + 1]:.4f} s")
        prog.update(f"tick {k + 1}/{steps}")
    seconds = prog.elapsed
    prog.done(f"{steps} ticks in {seconds:.1f} s")
    return ControlRun(robot=robot, plant=plant, path=path, dt=dt, Kp=Kp, Kd=Kd, saturate=saturate, t=t, q=Q, qd=QD,
                      q_d=ik_run.q, qd_d=ik_run.qdot, qdd_d=qdd_d, u=U, saturated=SAT, eta_d=eta_d, eta=ETA,
                      e_pos=E_POS, e_rot=E_ROT, seconds=seconds, ik_summary=ik_run.summary())
