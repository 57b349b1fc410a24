"""Velocity-level IK (eqs. 11-19): the generated step against an independent NumPy eq. (19), the
null-space term, damping, the RPY singularity, C vs CasADi, the loop on the paper's circle, the
single-pose IK and its campaign, and the `ik` command."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cobot_casadi.analysis import files
from cobot_casadi.ik import campaign, solver
from cobot_casadi.loops import ik_loop, paths
from cobot_casadi.spatial import rotations
from cobot_casadi.symbolic import ik
from cobot_casadi.numeric import reference as ref
from cobot_casadi.analysis.validation import random_states
from conftest import model_of, task_path, with_continuous_joint

# Generated C vs CasADi's own evaluation of the same IK graph at near-singular random states
# (manipulability ~2e-3, |q̇| up to ~3e2 rad/s), relative to max(1, |value|). The IK functions'
# C calls libm's sin/cos as CasADi does (--trig auto): measured 0.0 (bit-identical) on both robots;
# the bound allows rounding of one operation. (With the files' own sin/cos, <= 1 ulp from libm's,
# the damped pseudoinverse amplified that ~1e6-fold: 1.6e-12.)
TOL_C_VS_CASADI_IK = 1e-14
# An independent formulation of eq. (19) (NumPy, analytic Jacobian, explicit inverses): rounding of
# a 6x6 solve with condition numbers up to ~1e3 on O(1) values.
TOL_INDEPENDENT = 1e-10  # relative to max(1, |q̇|); measured 2.9e-12 (panda, rotation), 1.5e-13 (cobot7)
# J q̇_null: the null-space projector applied to O(1) vectors, rounding only.
TOL_NULL = 1e-13  # relative to max(1, |z0|); measured 3.9e-15 (cobot7), 3.5e-15 (panda)
# Pose drift of a pure self-motion integrated by RK4 (dt = 5 ms, 400 steps, no feedback): truncation
# only, but deterministic, so ~25x the measured worst.
TOL_SELF_MOTION = 1e-9  # m and rad; measured 4.2e-11 rad (cobot7), 1.3e-11 rad (panda), 1.0e-11 m (cobot7)
# The accuracy demand on the circle (the paper's 1e-10 m), and for the orientation: a spec
# bound, kept as it is.
TOL_CIRCLE_POS = 1e-10
TOL_CIRCLE_ROT = 1e-10
# What the default run measures (RK4, dt = 1 ms, K = 20: truncation and feedback, deterministic), well
# inside the demand: a tracking regression shows here long before it breaks the 1e-10.
TOL_CIRCLE_MEASURED = 1e-11  # m and rad; measured 2.4e-13 m, 1.9e-13 rad (cobot7 circle)
# The C loop's q̇ vs the CasADi step at the same states (absolute, |q̇| ~ 1): the same graph.
TOL_CIRCLE_C_VS_CASADI = 5e-13  # rad/s; measured 8.2e-15 (cobot7 circle, every 250th step)
# Success target of the campaign (the 99.5 %).
CAMPAIGN_SUCCESS = 0.995
CAMPAIGN_N = 300
# Explicit Euler is first order (a truncation bound): measured 3.5e-7 m (cobot7 line, dt = 1 ms, K = 20;
# 1.4e-6 rad in orientation, not asserted).
TOL_EULER = 1e-5
# J_rpy = [J_T; Q⁻¹ J_R] (entries up to ~11 on these states, 1/cos θ): rounding of J_G q̇_null
# amplified by Q⁻¹.
TOL_NULL_RPY = 5e-13  # absolute; measured 1.2e-14 (panda), 4.3e-15 (cobot7)
# Coarse loop runs (dt = 10 ms, RK4) used where only the objective matters, not the accuracy; deterministic.
TOL_COARSE = 1e-7  # m; measured 2.6e-9 (cobot7 circle with the obstacle)
# A self-motion must move the joints by at least this (rad) to be a real test of pose invariance.
MIN_SELF_MOTION = 0.04
# Bounded means well below what a 1/cos θ at |cos θ| < 1e-3 would give (> 1e3 rad/s here).
QDOT_BOUNDED = 10.0
# The obstacle term must gain at least 2 cm of clearance (measured: 7.3 -> 11.5 cm).
MIN_OBSTACLE_GAIN = 0.02


@pytest.fixture(scope="module")
def c7(cobot7):
    return cobot7, model_of(cobot7, "c")


def _wrap(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def _rpy(R):
    return rotations.yaw_pitch_roll_from_rotation(R)


def _Q(eta2):
    psi, th = eta2[0], eta2[1]
    return np.array([[0, -np.sin(psi), np.cos(psi) * np.cos(th)], [0, np.cos(psi), np.sin(psi) * np.cos(th)], [1, 0, -np.sin(th)]])


def _Qinv(eta2):
    psi, th = eta2[0], eta2[1]
    c, s, t, ct = np.cos(psi), np.sin(psi), np.tan(th), np.cos(th)
    return np.array([[c * t, s * t, 1], [-s, c, 0], [c / ct, s / ct, 0]])


def _log(Re):
    v = 0.5 * np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
    th = math.atan2(np.linalg.norm(v), 0.5 * (np.trace(Re) - 1))
    return v * (th / np.sin(th) if th > 1e-8 else 1.0)


def qdot_reference(robot, q, eta_d, eta_d_dot, K, W, c, alpha, mode):
    """Eq. (19) literally: J = [J_T; Q⁻¹(η2) J_R] (eq. 10), J_W⁺ = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ (eq. 12),
    z0 = α ∂Φ/∂q (eqs. 15-16), from the independent NumPy kinematics (mode "rotation": J_G, e_R)."""
    T = ref.tool_transform(robot, q)
    Jg = ref.geometric_jacobian(robot, q)
    eta2 = _rpy(T[:3, :3])
    z0 = alpha * (-c * (q - robot.q_mid) / (robot.q_max - robot.q_min) ** 2)
    Winv = np.diag(1.0 / W)
    if mode == "rpy":
        J = np.vstack([Jg[:3], _Qinv(eta2) @ Jg[3:]])
        e = np.concatenate([eta_d[:3] - T[:3, 3], _wrap(eta_d[3:] - eta2)])
        u = eta_d_dot + K * e
    else:
        J = Jg
        e_R = _log(rotations.rotation_from_yaw_pitch_roll(eta_d[3:]) @ T[:3, :3].T)
        u = np.concatenate([eta_d_dot[:3] + K[:3] * (eta_d[:3] - T[:3, 3]), _Q(eta_d[3:]) @ eta_d_dot[3:] + K[3:] * e_R])
    J_pinv = Winv @ J.T @ np.linalg.inv(J @ Winv @ J.T)
    return J_pinv @ u + (np.eye(robot.n) - J_pinv @ J) @ z0


def _near_target(robot, m, q, rng, scale=0.02):
    T = m.fk(q)
    eta = np.concatenate([T[:3, 3], _rpy(T[:3, :3])])
    return eta + scale * rng.standard_normal(6)


@pytest.mark.parametrize("mode", ["rpy", "rotation"])
def test_step_is_eq19_independent_numpy(robot, c_model, mode):
    rng = np.random.default_rng(3)
    worst = 0.0
    for st in random_states(robot, 20, seed=5):
        K = rng.uniform(1, 30, 6)
        W = rng.uniform(0.5, 2.0, robot.n)
        c = rng.uniform(0.5, 2.0, robot.n)
        alpha = rng.uniform(0, 20)
        eta_d, eta_d_dot = _near_target(robot, c_model, st.q, rng), rng.uniform(-0.3, 0.3, 6)
        p = ik.IKParams(K=tuple(K), W=tuple(W), c=tuple(c), alpha=alpha, mode=mode).vector(robot.n)
        qdot, *_rest, w, lambda2, cos_t, status = c_model.ik_step(st.q, eta_d, eta_d_dot, p)
        if lambda2 > 0:
            continue  # damped: not eq. (12) any more (tested below)
        want = qdot_reference(robot, st.q, eta_d, eta_d_dot, K, W, c, alpha, mode)
        worst = max(worst, np.max(np.abs(qdot - want)) / max(1.0, np.max(np.abs(want))))
    assert worst < TOL_INDEPENDENT, worst


def test_null_space_term_is_in_the_null_space(robot, c_model):
    """J·(I − J⁺J)z0 ≈ 0: at η_d = η(q), η̇_d = 0 the step is the pure null-space motion."""
    for st in random_states(robot, 20, seed=9):
        T, Jg = c_model.fk_jac(st.q)
        eta = np.concatenate([T[:3, 3], _rpy(T[:3, :3])])
        eta_j, J_rpy = c_model.jac_rpy(st.q)
        for mode in ("rpy", "rotation"):
            p = ik.IKParams(K=10.0, alpha=20.0, mode=mode).vector(robot.n)
            q_null = c_model.ik_step(st.q, eta, np.zeros(6), p)[0]
            z0 = 20.0 * (-(st.q - robot.q_mid) / (robot.q_max - robot.q_min) ** 2)
            assert np.max(np.abs(Jg @ q_null)) < TOL_NULL * max(1.0, np.max(np.abs(z0)))
            assert np.max(np.abs(J_rpy @ q_null)) < TOL_NULL_RPY  # eq. (10)'s J
            assert np.max(np.abs(q_null)) > 1e-3 * np.max(np.abs(z0))  # and it is not trivially zero
            # it climbs Φ of eq. (16): dΦ/dt = ∇Φᵀ q̇ > 0
            assert z0 @ q_null > 0


def test_self_motion_leaves_the_pose_unchanged(robot, c_model):
    step = c_model.raw("ik_step")
    p = ik.IKParams(K=0.0, alpha=50.0).vector(robot.n)  # no feedback: any pose change would stay
    dt = 5e-3
    for st in random_states(robot, 3, seed=11):
        T0 = c_model.fk(st.q)
        eta0 = np.concatenate([T0[:3, 3], _rpy(T0[:3, :3])])
        q = st.q.copy()

        def f(x):
            return step(x, eta0, np.zeros(6), p)[0].copy()

        for _ in range(400):
            k1 = f(q)
            k2 = f(q + dt / 2 * k1)
            k3 = f(q + dt / 2 * k2)
            k4 = f(q + dt * k3)
            q = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        e_pos, e_rot = rotations.pose_errors(c_model.fk(q), eta0)
        print(f"{robot.name}: self-motion moved q by {np.max(np.abs(q - st.q)):.3f} rad, pose by {e_pos:.1e} m, {e_rot:.1e} rad")
        assert np.max(np.abs(q - st.q)) > MIN_SELF_MOTION
        assert e_pos < TOL_SELF_MOTION and e_rot < TOL_SELF_MOTION


def test_damping_is_zero_away_from_singularities_and_bounds_qdot_at_one(cobot7, c7):
    robot, m = c7
    p = ik.IKParams(K=20.0, alpha=0.0).vector(robot.n)
    st = random_states(robot, 1, seed=2)[0]
    out = m.ik_step(st.q, _near_target(robot, m, st.q, np.random.default_rng(0)), np.zeros(6), p)
    assert out[5] > ik.W0 and out[6] == 0.0 and int(out[8]) & ik.STATUS_DAMPED == 0
    # cobot7's mid-range is the stretched, doubly singular arm (w ~ 1e-26)
    q = robot.q_mid.copy()
    eta_d = np.array([0.1, 0.0, 1.0, 0.0, 0.0, 0.0])  # 0.2 m from the tool: the arm cannot move there directly
    qdot, eta, e, e_pos, e_rot, w, lambda2, cos_t, status = m.ik_step(q, eta_d, np.zeros(6), p)
    assert w < 1e-12 and int(status) & ik.STATUS_DAMPED
    assert abs(lambda2 - ik.LAMBDA0 ** 2) < 1e-12
    v = 20.0 * np.linalg.norm(e)
    assert np.all(np.isfinite(qdot)) and np.linalg.norm(qdot) <= v / (2 * ik.LAMBDA0)  # DLS bound |v|/(2λ)


def test_rpy_singularity_is_reported_not_nan(c7):
    robot, m = c7
    # a pose with pitch exactly π/2 (tool axis x along -z world): reach it with the singularity-free mode
    target = np.array([0.35, -0.3, 0.35, 0.4, np.pi / 2, 0.1])
    res = solver.IKSolver(robot, m).solve(target)
    assert res.success
    p = ik.IKParams(K=20.0, mode="rpy").vector(robot.n)
    qdot, eta, e, e_pos, e_rot, w, lambda2, cos_t, status = m.ik_step(res.q, target, np.array([0, 0, 0, 0.1, 0.1, 0.1]), p)
    assert cos_t < ik.COS_THETA_MIN and int(status) & ik.STATUS_RPY_SINGULAR
    assert np.all(np.isfinite(qdot)) and np.max(np.abs(qdot)) < QDOT_BOUNDED  # no 1/cos θ blow-up
    # the rotation-matrix mode does not flag it
    p_rot = ik.IKParams(K=20.0, mode="rotation").vector(robot.n)
    assert int(m.ik_step(res.q, target, np.zeros(6), p_rot)[8]) & ik.STATUS_RPY_SINGULAR == 0
    # a path through pitch = π/2 in RPY mode ends with the status, without NaN
    line = paths.LinePath(A=tuple(target[:3]), B=(0.3, -0.35, 0.3), eta2_start=(0.4, 1.3, 0.1), eta2_end=(0.4, 1.7, 0.1), tf=1.0)
    run = ik_loop.run_path(robot, line, ik.IKParams(K=20.0), dt=1e-2, model=m)
    assert run.summary()["status"] == "rpy_singular" and np.all(np.isfinite(run.q))


def test_c_step_equals_casadi_step(robot, c_model, sx_model):
    rng = np.random.default_rng(17)
    worst = {}
    for st in random_states(robot, 15, seed=21):
        eta_d, eta_d_dot = _near_target(robot, c_model, st.q, rng, 0.1), rng.uniform(-0.5, 0.5, 6)
        for mode in ("rpy", "rotation"):
            prm = ik.IKParams(K=tuple(rng.uniform(1, 50, 6)), W=tuple(rng.uniform(0.5, 2, robot.n)), alpha=rng.uniform(0, 20), mode=mode)
            calls = {
                "ik_step": (st.q, eta_d, eta_d_dot, prm.vector(robot.n)),
                "ik_step_obstacle": (st.q, eta_d, eta_d_dot, prm.with_(obstacle=tuple(rng.uniform(-0.5, 0.5, 3)), alpha_obstacle=0.5).vector(robot.n)),
                "ik_solve": (st.q, eta_d, prm.with_(K=1.0).vector(robot.n), solver.SolveSettings().vector()),
            }
            for suffix, args in calls.items():
                a, b = getattr(c_model, suffix)(*args), getattr(sx_model, suffix)(*args)
                d = max(float(np.max(np.abs(np.asarray(x) - np.asarray(y)) / np.maximum(1.0, np.abs(np.asarray(y)))))
                        for x, y in zip(a, b))
                worst[suffix] = max(worst.get(suffix, 0.0), d)
    assert all(v <= TOL_C_VS_CASADI_IK for v in worst.values()), worst


def test_ik_step_is_lean(robot):
    f = ik.build_ik_step(robot)
    assert f.n_instructions() < 2000  # ~0.6 µs in C here; the bench times it


@pytest.fixture(scope="module")
def circle_runs(c7):
    """The issue's default circle run on cobot7 (RK4, dt = 1e-3, K = 20, α = 10) and α = 0 from the same start."""
    robot, m = c7
    path = task_path(robot, "circle")
    run = ik_loop.run_path(robot, path, model=m)
    ref_run = ik_loop.run_path(robot, path, ik.IKParams(K=ik_loop.K_DEFAULT, alpha=0.0), q0=run.q_start, model=m)
    return run, ref_run


def test_circle_meets_the_accuracy_with_joints_inside(circle_runs):
    run, _ = circle_runs
    s = run.summary()
    print(f"circle: max position error {s['max_position_error_m']:.2e} m, orientation {s['max_orientation_error_rad']:.2e} rad, "
          f"min joint margin {s['min_joint_margin']:.3f}")
    assert s["steps"] == 10000 and s["integrator"] == "rk4" and s["dt_s"] == 1e-3
    assert s["max_position_error_m"] <= TOL_CIRCLE_POS
    assert s["max_orientation_error_rad"] <= TOL_CIRCLE_ROT and s["max_rpy_error_rad"] <= TOL_CIRCLE_ROT
    assert max(s["max_position_error_m"], s["max_orientation_error_rad"], s["max_rpy_error_rad"]) <= TOL_CIRCLE_MEASURED, s
    assert s["limit_violations"] == 0 and s["min_joint_margin"] > 0.1 and s["status"] == "ok"


def test_alpha_increases_the_minimum_joint_margin(circle_runs):
    run, ref_run = circle_runs
    with_alpha, without = float(np.min(run.margin)), float(np.min(ref_run.margin))
    print(f"circle, same start: min normalised joint margin α = {run.params.alpha:g}: {with_alpha:.4f}, α = 0: {without:.4f}")
    assert with_alpha > without


def test_c_step_agrees_with_casadi_along_the_circle(circle_runs, c7):
    """Step-by-step: the CasADi step at the states the C loop visited gives the same q̇."""
    run, _ = circle_runs
    robot, _m = c7
    sx = model_of(robot, "casadi")
    p = run.params.vector(robot.n)
    worst = 0.0
    for k in range(0, run.steps + 1, 250):
        qdot = sx.ik_step(run.q[k], run.eta_d[k], run.path(run.t[k])[1], p)[0]
        worst = max(worst, float(np.max(np.abs(qdot - run.qdot[k]))))
    assert worst <= TOL_CIRCLE_C_VS_CASADI, worst


def test_euler_as_in_the_paper_also_tracks(c7):
    robot, m = c7
    run = ik_loop.run_path(robot, task_path(robot, "line"), integrator="euler", model=m)
    assert run.summary()["max_position_error_m"] < TOL_EULER and run.limit_violations() == 0


def test_obstacle_objective_climbs_the_distance(c7):
    robot, m = c7
    import casadi as ca

    from cobot_casadi.symbolic.kinematics import chain

    q_sym = ca.SX.sym("q", robot.n)
    o = ca.SX.sym("o", 3)
    dist = ca.Function("d", [q_sym, o], [ik.obstacle_distance(robot, chain(robot, q_sym), q_sym, o)])
    for st in random_states(robot, 5, seed=4):
        T = m.fk(st.q)
        eta = np.concatenate([T[:3, 3], _rpy(T[:3, :3])])
        F = m.fk_frames(st.q)
        obst = 0.5 * (F[:3, 4 * 3 + 3] + F[:3, 4 * 4 + 3]) + 0.05  # near the elbow
        p = ik.IKParams(K=10.0, alpha=0.0, obstacle=tuple(obst), alpha_obstacle=1.0).vector(robot.n)
        q_null = m.ik_step_obstacle(st.q, eta, np.zeros(6), p)[0]
        d0, d1 = float(dist(st.q, obst)), float(dist(st.q + 1e-4 * q_null, obst))
        assert d1 > d0  # moving along q̇ increases the closest distance (eq. 17)
        assert float(dist(st.q, obst)) <= np.linalg.norm(0.05 * np.ones(3)) + 1e-12


def test_single_pose_ik_api(c7, panda):
    robot, m = c7
    rng = np.random.default_rng(8)
    q_true = robot.random_q(rng)
    T = m.fk(q_true)
    res = solver.IKSolver(robot, m).solve(T)  # a 4x4 target, from the stated start
    assert res.success and res.reason == "converged"
    tol = solver.SolveSettings().tol_pos  # the solver's own convergence tolerance
    assert res.position_error <= tol and res.orientation_error <= tol
    assert np.all(res.q >= robot.q_min) and np.all(res.q <= robot.q_max)
    assert max(rotations.pose_errors(m.fk(res.q), solver.IKSolver(robot, m).target_eta(T))) <= 2 * tol  # re-measured in NumPy
    assert np.allclose(panda.start_configuration()[:2], [0.0, -0.785398163397])  # panda's home


@pytest.mark.parametrize("target", [[2.0, 0.0, 0.5, 0.0, 0.0, 0.0], [0.0, 0.0, 1.2, 0.0, 0.0, 0.0], [0.3, math.nan, 0.3, 0.0, 0.0, 0.0]])
def test_out_of_reach_target_is_a_reported_failure(c7, target):
    """Beyond the reach bound, just beyond the real reach (1.16 m straight up) though inside the
    bound, and a NaN target: a reason, finite q, no exception."""
    robot, m = c7
    res = solver.IKSolver(robot, m, settings=solver.SolveSettings(max_restarts=3)).solve(target)
    assert not res.success and res.reason in solver.REASONS and res.reason != "converged"
    assert np.all(np.isfinite(res.q))
    print(target, res.reason, res.iterations, res.position_error)


def test_campaign_meets_the_target(robot):
    res = campaign.run_campaign(robot, n=CAMPAIGN_N, seed=1)
    print(json.dumps({k: res[k] for k in ("success_rate", "limit_violations", "median_iterations", "p99_iterations", "failures_by_reason")}))
    assert res["success_rate"] >= CAMPAIGN_SUCCESS and res["limit_violations"] == 0
    assert res["max_position_error_m"] <= campaign.CAMPAIGN_TOL_POS and res["max_orientation_error_rad"] <= campaign.CAMPAIGN_TOL_ROT


def test_ik_command_writes_the_promised_files(tmp_path, capsys):
    from cobot_casadi.cli.main import main

    out = tmp_path / "run"
    rc = main(["ik", "robots/cobot7.toml", "--path", "line", "--dt", "1e-2", "--tf", "2", "--alpha", "5", "--out", str(out)])
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    summary = json.loads((out / "summary.json").read_text())
    for key in files.SUMMARY_KEYS:
        assert key in summary and key in printed
    assert summary["steps"] == 200 and "alpha0_min_joint_margin" in summary
    header = (out / "ik.csv").read_text().splitlines()[0].split(",")
    assert header == files.csv_header(7) and len((out / "ik.csv").read_text().splitlines()) == 202
    for name in ("fig4a_motion", "fig4b_joints", "fig4c_desired_position", "fig4d_position_error", "fig4e_desired_rpy",
                 "fig4f_orientation_error", "fig4"):
        assert (out / f"{name}.png").stat().st_size > 10_000


def test_ik_figures_of_a_robot_with_a_continuous_joint(cobot7, tmp_path):
    """A joint without limits is plotted without limit lines (its ±inf limits made matplotlib fail:
    "Axis limits cannot be NaN or Inf")."""
    from cobot_casadi.analysis.plots import ik_figures

    arm = with_continuous_joint(cobot7, 6)
    m = model_of(arm, "c")
    run = ik_loop.run_path(arm, task_path(arm, "line", tf=1.0), dt=0.05, model=m)
    written = ik_figures(run, tmp_path, model=m)
    assert (tmp_path / "fig4b_joints.png") in written and all(p.stat().st_size > 10_000 for p in written)


def test_ik_campaign_command_prints_the_keys(capsys):
    from cobot_casadi.cli.main import main

    assert main(["ik-campaign", "robots/panda.toml", "--n", "20", "--seed", "3", "--quiet"]) == 0
    res = json.loads(capsys.readouterr().out)
    for key in ("success_rate", "limit_violations", "median_iterations", "p99_iterations", "failures_by_reason"):
        assert key in res


def test_bad_values_are_one_line_errors(capsys, tmp_path):
    from cobot_casadi.cli.main import main

    out = tmp_path / "x"  # a folder of the test's own (not a fixed /tmp/x that parallel runs share)
    assert main(["ik", "robots/cobot7.toml", "--path", "line", "--dt", "0.3", "--tf", "1", "--out", str(out)]) == 2
    assert "whole number" in capsys.readouterr().err
    assert main(["ik", "robots/cobot7.toml", "--path", "line", "--eta2-start", "1,2", "--out", str(out)]) == 2
    assert not out.exists()  # nothing written


def test_obstacle_run_keeps_farther_from_the_point(c7):
    """Eq. (17) in the loop: a point 8 cm above the elbow at mid-path; α_o = 2 keeps the arm farther."""
    robot, m = c7
    path = task_path(robot, "circle")
    base = ik_loop.run_path(robot, path, dt=1e-2, model=m)
    o = ik_loop.link_points(robot, m.fk_frames(base.q[len(base.q) // 2]))[4] + [0.0, 0.0, 0.08]
    near = ik_loop.run_path(robot, path, dt=1e-2, q0=base.q_start, model=m, obstacle=(o, 0.0)).summary()
    far = ik_loop.run_path(robot, path, dt=1e-2, q0=base.q_start, model=m, obstacle=(o, 2.0)).summary()
    print(f"closest distance to the obstacle: α_o = 0: {near['min_obstacle_distance_m']:.3f} m, α_o = 2: {far['min_obstacle_distance_m']:.3f} m")
    assert far["min_obstacle_distance_m"] > near["min_obstacle_distance_m"] + MIN_OBSTACLE_GAIN
    assert far["max_position_error_m"] < TOL_COARSE and far["limit_violations"] == 0
