"""Computed-torque tracking (eqs. 24-25) on the simulated plant: energy of the plant, the q̈_d
feed-forward, exact-model accuracy on the paper's line and bounded error under model mismatch."""
from __future__ import annotations

import numpy as np
import pytest

from cobot_casadi.loops.control import energy_drift, run_control
from cobot_casadi.loops.ik_loop import path_start, run_path
from cobot_casadi.robot import ROBOTS_DIR, load_robot
from cobot_casadi.symbolic.ik import IKParams
from conftest import model_of, task_path

# RK4 energy drift over 2 s at dt = 1 ms, relative to the initial total energy (issue target, kept):
# measured 2.1e-7 (cobot7, u = 0 from rest), 1.6e-7 (panda); 1.4e-13 with gravity cancelled (below).
ENERGY_DRIFT_REL = 1e-6
# With u = g(q) at every stage ½ q̇ᵀMq̇ is exactly conserved, so what drifts is RK4 truncation of a
# smooth, slow motion plus any mismatch between the plant's gravity and g(q): deterministic (cobot7,
# seeded q̇0), ~70x the measured value.
KINETIC_DRIFT_GCOMP_REL = 1e-11  # measured 1.4e-13 (cobot7)
# Fourth order: halving dt divides the error by 16 in theory; the issue asks for at least 10.
MIN_ORDER_RATIO = 10.0
# ik_step_rate vs central differences of q̇_d at the IK step dt: O(dt²) truncation of a smooth path
# (a truncation bound, kept): measured 3.3e-6 rad/s² (cobot7 line, dt = 1 ms).
TOL_QDD_FD = 1e-5
# The paper reports 1e-4 m; the issue demands 1e-6 m with the exact model at a 1 ms period (a spec
# bound, kept): measured 3.2e-8 m (cobot7 line), 9.0e-8 m (the `control` command's run).
MAX_POSITION_ERROR_EXACT = 1e-6


def start_state(robot):
    """A stated start for the energy checks: the line path's start configuration, at rest."""
    q0, _ = path_start(robot, task_path(robot, "line"), IKParams(K=50.0, alpha=10.0), model_of(robot, "c"))
    return q0


def simulate_energy(robot, q0, qd0, dt, seconds, gcomp):
    return energy_drift(model_of(robot, "c"), q0, qd0, dt, seconds, gcomp)


def test_plant_conserves_kinetic_energy_with_gravity_cancelled(cobot7):
    """u = g(q) at every RK4 stage, no friction: ½ q̇ᵀMq̇ is a constant of the motion."""
    qd0 = np.random.default_rng(21).uniform(-1.0, 1.0, cobot7.n)
    drift = simulate_energy(cobot7, start_state(cobot7), qd0, 1e-3, 2.0, gcomp=True)
    print(f"kinetic energy drift (relative) over 2 s at 1 ms: {drift:.3e}")
    assert drift < ENERGY_DRIFT_REL
    assert drift < KINETIC_DRIFT_GCOMP_REL


def seeded_starts(robot, count, seed=7):
    rng = np.random.default_rng(seed)
    return [robot.random_q(rng, margin=0.1) for _ in range(count)]


@pytest.mark.parametrize("name", ["cobot7", "panda"])
def test_plant_energy_drift_is_fourth_order(name):
    """u = 0 from rest, 2 s: halving dt cuts the total-energy drift at least tenfold (RK4 shows)."""
    robot = load_robot(ROBOTS_DIR / f"{name}.toml")
    for q0 in seeded_starts(robot, 3):
        d1 = simulate_energy(robot, q0, np.zeros(robot.n), 1e-3, 2.0, gcomp=False)
        d2 = simulate_energy(robot, q0, np.zeros(robot.n), 5e-4, 2.0, gcomp=False)
        print(f"{name}: drift {d1:.3e} (1 ms), {d2:.3e} (0.5 ms), ratio {d1 / d2:.1f}")
        assert d1 / d2 >= MIN_ORDER_RATIO


@pytest.mark.parametrize("name", ["cobot7", "panda"])
def test_plant_energy_drift_below_1e_6(name):
    """u = 0 from rest: kinetic + potential energy drifts < 1e-6 relative over 2 s at 1 ms (10 seeded starts)."""
    robot = load_robot(ROBOTS_DIR / f"{name}.toml")
    drifts = [simulate_energy(robot, q0, np.zeros(robot.n), 1e-3, 2.0, gcomp=False) for q0 in seeded_starts(robot, 10)]
    print(f"{name} drifts:", " ".join(f"{d:.2e}" for d in drifts))
    assert max(drifts) < ENERGY_DRIFT_REL


@pytest.mark.xfail(strict=True, reason="known: without armature (the paper's links-only model) cobot7's light wrist "
                   "whips to ~140 rad/s in a 2 s free fall and RK4 at 1 ms drifts up to ~4e-6 (fourth order still holds)")
def test_plant_energy_drift_cobot7_links_only_below_1e_6(cobot7):
    bare = cobot7.links_only()
    drifts = [simulate_energy(bare, q0, np.zeros(bare.n), 1e-3, 2.0, gcomp=False) for q0 in seeded_starts(bare, 10)]
    print("cobot7 links only, drifts:", " ".join(f"{d:.2e}" for d in drifts))
    assert max(drifts) < ENERGY_DRIFT_REL


def test_qdd_feedforward_equals_derivative_of_ik_velocity(cobot7):
    path = task_path(cobot7, "line", tf=2.0)
    dt = 1e-3
    run = run_path(cobot7, path, dt=dt, model=model_of(cobot7, "c"))
    rate = model_of(cobot7, "c").raw("ik_step_rate")
    eta, eta_dot, eta_ddot = path.evaluate(run.t)
    p = run.params.vector(cobot7.n)
    worst = 0.0
    for k in range(1, len(run.t) - 1, 50):
        qdd = rate(run.q[k], eta[k], eta_dot[k], eta_ddot[k], p)[1]
        fd = (run.qdot[k + 1] - run.qdot[k - 1]) / (2 * dt)
        worst = max(worst, float(np.max(np.abs(qdd - fd))))
    assert worst < TOL_QDD_FD, worst


def test_line_exact_model_meets_1e_6(cobot7):
    run = run_control(cobot7, task_path(cobot7, "line"), dt=1e-3)
    s = run.summary()
    print({k: s[k] for k in ("max_position_error_m", "max_orientation_error_rad", "max_joint_error_rad")})
    assert s["max_position_error_m"] <= MAX_POSITION_ERROR_EXACT
    assert s["limit_violations"] == 0 and s["steps"] == len(run.t) - 1


def test_heavier_plant_keeps_error_bounded(cobot7):
    """Plant links +10 % mass (robots/cobot7_heavy.toml): the error stays bounded (no divergence)."""
    heavy = load_robot(ROBOTS_DIR / "cobot7_heavy.toml")
    run = run_control(cobot7, task_path(cobot7, "line"), plant=heavy, dt=1e-3)
    s = run.summary()
    print(f"mismatch: max position error {s['max_position_error_m']:.3e} m")
    assert np.all(np.isfinite(run.q))
    assert s["max_position_error_m"] < 1e-3  # bounded: well under a millimetre
    # the error is not growing: the last 10 % of the run stays below the maximum of the rest
    cut = int(0.9 * len(run.e_pos))
    assert run.e_pos[cut:].max() <= run.e_pos[:cut].max()


def test_heavy_file_is_cobot7_with_masses_plus_10_percent(cobot7):
    heavy = load_robot(ROBOTS_DIR / "cobot7_heavy.toml")
    assert heavy.n == cobot7.n and heavy.dh == cobot7.dh
    for ra, rb in zip(cobot7.dh_rows, heavy.dh_rows):
        assert (ra.a, ra.alpha, ra.d, ra.offset, ra.com) == (rb.a, rb.alpha, rb.d, rb.offset, rb.com)
        assert np.allclose(rb.inertia, 1.1 * np.array(ra.inertia), rtol=1e-12, atol=0)
    for a, b in zip(cobot7.joints, heavy.joints):
        assert (a.q_min, a.q_max, a.origin, a.axis) == (b.q_min, b.q_max, b.origin, b.axis)
        assert np.isclose(b.mass, 1.1 * a.mass, rtol=1e-12, atol=0)
        assert b.armature == a.armature  # the motors are the same; only the links are heavier


def test_saturation_reported(cobot7, tmp_path):
    """Torque limits scaled down until they bind: saturated steps are counted, torques clipped."""
    import dataclasses

    weak = dataclasses.replace(cobot7, joints=tuple(dataclasses.replace(j, tau_max=j.tau_max * 0.05) for j in cobot7.joints))
    run = run_control(weak, task_path(cobot7, "line", tf=2.0), dt=2e-3, saturate=True)
    s = run.summary()
    assert 0 < s["saturated_steps"] == int(np.count_nonzero(run.saturated))
    # the law's own torque at each tick, recomputed: where it exceeds ±tau_max the applied torque is
    # exactly the limit, elsewhere it is the law's torque unchanged, and the ticks counted are those
    law = model_of(weak, "c").computed_torque
    exceeded = np.zeros(len(run.u), dtype=bool)
    for k in range(len(run.u)):
        u = law(run.q[k], run.qd[k], run.q_d[k], run.qd_d[k], run.qdd_d[k], run.Kp, run.Kd)
        over = np.abs(u) > weak.tau_max
        exceeded[k] = bool(np.any(over))
        assert np.array_equal(run.u[k][over], np.sign(u[over]) * weak.tau_max[over])
        assert np.array_equal(run.u[k][~over], u[~over])
    assert np.array_equal(exceeded, run.saturated)


@pytest.mark.parametrize("name", ["cobot7", "panda"])
def test_ik_step_rate_qdot_and_diagnostics_equal_ik_step_bit_for_bit(name):
    """The C tick takes q̇_d (= the RK4 k1) and the IK diagnostics from one ik_step_rate call; the
    Python loop takes them from ik_step: the two generated functions must agree exactly."""
    robot = load_robot(ROBOTS_DIR / f"{name}.toml")
    m = model_of(robot, "c")
    step, rate = m.raw("ik_step"), m.raw("ik_step_rate")
    path, p = task_path(robot, "line"), IKParams().vector(robot.n)
    rng = np.random.default_rng(17)
    for _ in range(200):
        q = robot.random_q(rng, margin=0.1)
        eta_d, eta_d_dot, eta_d_ddot = (x[0] for x in path.evaluate(np.array([rng.uniform(0.0, path.tf)])))
        a = step(q, eta_d, eta_d_dot, p)
        b = rate(q, eta_d, eta_d_dot, eta_d_ddot, p)
        assert np.array_equal(a[0], b[0])  # qdot
        for k in range(1, len(a)):  # eta, e, e_pos, e_rot, w, lambda2, cos_theta, status
            assert np.array_equal(a[k], b[k + 1])


SUMMARY_KEYS = ("max_position_error_m", "max_orientation_error_rad", "max_joint_error_rad", "limit_violations",
                "saturated_steps", "steps")  # the summary.json keys


def _control_cli(*args):
    import subprocess

    from conftest import PYTHON, REPO

    return subprocess.run([PYTHON, "-m", "cobot_casadi.cli", "control", *args], cwd=REPO, capture_output=True, text=True)


def test_cli_control_writes_csv_figures_and_summary(tmp_path):
    import csv
    import json

    out = tmp_path / "run"
    res = _control_cli("robots/cobot7.toml", "--path", "line", "--tf", "2", "--out", str(out))
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert all(k in summary for k in SUMMARY_KEYS)
    assert summary["steps"] == 2000 and summary["limit_violations"] == 0 and summary["saturated_steps"] == 0
    assert summary["max_position_error_m"] <= MAX_POSITION_ERROR_EXACT
    with open(out / "control.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == 1 + 2001  # header + samples k = 0..steps
    for name in ("fig5.png", "torques.png", "control_ros2/control_ros2.mcap", "run.json", "robot.urdf"):
        assert (out / name).stat().st_size > 0, name


@pytest.mark.parametrize("args,words", [
    (["--kp", "nan"], ["--kp", "finite"]),
    (["--kd", "-200"], ["--kd", "> 0"]),
    (["--dt", "0"], ["--dt"]),
    (["--plant", "robots/missing.toml"], ["missing.toml", "cannot read"]),
])
def test_cli_control_bad_input_one_line_exit_2(tmp_path, args, words):
    out = tmp_path / "run"
    res = _control_cli("robots/cobot7.toml", "--path", "line", *args, "--out", str(out))
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert all(w in lines[0] for w in words), lines[0]
    assert not out.exists()


def test_cli_control_unstable_loop_is_reported_not_written(tmp_path):
    """cobot7's controller on the Panda plant (same joint count, another robot) diverges: one line, exit 1."""
    out = tmp_path / "run"
    res = _control_cli("robots/cobot7.toml", "--path", "line", "--tf", "1", "--plant", "robots/panda.toml", "--out", str(out))
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    assert "non-finite" in res.stderr and "nothing written" in res.stderr
    assert not out.exists()


def test_cli_control_uses_the_robots_own_path_orientations(tmp_path):
    """`control robots/panda.toml` tracks the Panda's task orientations η2(0) -> η2(t_f) (robots/tasks/panda.toml), as `ik` does."""
    import csv

    from cobot_casadi.loops.tasks import robot_task

    out = tmp_path / "run"
    res = _control_cli("robots/panda.toml", "--path", "line", "--tf", "1", "--out", str(out))
    assert res.returncode == 0, res.stderr[-2000:]
    with open(out / "control.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    first = [float(rows[0][f"eta_d_{c}"]) for c in ("psi", "theta", "phi")]
    assert np.allclose(first, robot_task(load_robot("panda")).path("line").eta2_start, atol=1e-12)
    assert not np.allclose(first, robot_task(load_robot("cobot7")).path("line").eta2_start)
