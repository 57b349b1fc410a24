"""The Ipopt trajectory optimisation with hard bounds (cobot_casadi/trajopt.py) on small cases, and
the comparison command (cobot_casadi/compare.py, cmd_compare.py) on a short path."""
from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from cobot_casadi.cli.main import main
from cobot_casadi.analysis.compare import METHODS, choose_start, compare, pose_errors_many, write_outputs
from cobot_casadi.ik.solver import IKSolver
from cobot_casadi.spatial.rotations import rotation_from_yaw_pitch_roll, yaw_pitch_roll_from_rotation
from cobot_casadi.symbolic.kinematics import build_fk
from cobot_casadi.robot import ROBOTS_DIR
from cobot_casadi.symbolic.ik import IKParams
from cobot_casadi.analysis.trajopt import (IPOPT_OPTIONS, Limits, StartProblem, TrajOpt, build_pose_residual, orientation_residual,
                                  robot_limits)
from conftest import model_of, task_path, with_continuous_joint

# The pose tolerance at every knot (m and rad): a spec bound, kept.
POSE_TOL = 1e-8
# What Ipopt is asked for on the pose equalities (constr_viol_tol, m and sin ϑ): every solved knot
# meets it too. Measured 6.6e-13 (speed-bounded solve), 2.5e-15 (small / joint-bounded solves), 5.2e-16 (compare).
TOL_KNOT_SOLVED = IPOPT_OPTIONS["constr_viol_tol"]
# Small case: a 1 s line with 8 intervals (each solve takes milliseconds).
TF_SMALL, KNOTS_SMALL = 1.0, 8


@pytest.fixture(scope="module")
def small(cobot7):
    """(robot, path, start q, built TrajOpt) for the small case."""
    path = task_path(cobot7, "line", tf=TF_SMALL)
    res = IKSolver(cobot7, model_of(cobot7, "c")).solve(path(0.0)[0])
    assert res.success
    return cobot7, path, res.q, TrajOpt(cobot7, KNOTS_SMALL)


def knot_errors(robot, opt, path, q):
    return pose_errors_many(build_fk(robot), q, path.evaluate(opt.times(path.tf))[0])


def test_orientation_residual_is_sin_angle_times_axis():
    rng = np.random.default_rng(6)
    Rd = rotation_from_yaw_pitch_roll(rng.uniform(-1, 1, 3))
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    for angle in (0.0, 1e-6, 0.3, 2.0):
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        Re = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K  # Rodrigues: R_dᵀR = Re
        e = np.array(orientation_residual(ca.DM(Rd), ca.DM(Rd @ Re))).ravel()
        assert np.allclose(e, np.sin(angle) * axis, atol=1e-15)


def test_pose_residual_vanishes_at_fk_and_has_full_rank(robot):
    """r(q, η(q)) = 0, and ∂r/∂q has rank 6 there (the equalities are regular at the solution)."""
    r = build_pose_residual(robot)
    fk = build_fk(robot)
    q = ca.SX.sym("q", robot.n)
    eta = ca.SX.sym("eta", 6)
    jac = ca.Function("dr_dq", [q, eta], [ca.jacobian(r(q, eta), q)])
    rng = np.random.default_rng(7)
    for _ in range(5):
        qv = robot.random_q(rng, margin=0.1)
        T = np.array(fk(qv))
        eta_v = np.concatenate([T[:3, 3], yaw_pitch_roll_from_rotation(T[:3, :3])])
        assert np.max(np.abs(np.array(r(qv, eta_v)))) < 1e-14
        assert np.linalg.matrix_rank(np.array(jac(qv, eta_v)), tol=1e-8) == 6


def test_small_solve_holds_pose_and_bounds(small):
    robot, path, q0, opt = small
    lim = robot_limits(robot)
    sol = opt.solve(path, q0, lim)  # warm start: q0 at every knot
    assert sol.status == "Solve_Succeeded" and sol.success
    assert sol.q.shape == (KNOTS_SMALL + 1, robot.n) and np.array_equal(sol.q[0], q0)
    e_pos, e_rot = knot_errors(robot, opt, path, sol.q)
    assert e_pos.max() <= POSE_TOL and e_rot.max() <= POSE_TOL
    assert max(e_pos.max(), e_rot.max()) <= TOL_KNOT_SOLVED, (e_pos.max(), e_rot.max())
    assert np.all(lim.margins(sol.q) >= 0.0)
    assert np.all(np.abs(sol.qdot) <= lim.qd_max)


def test_bound_becomes_active_on_resolve(small):
    """Re-solving the built program with a bound cutting into the unconstrained motion of a joint (the
    first, by travel, for which the redundancy allows it): the bound holds and is active, the pose
    still holds, and the same Function was used (no rebuild)."""
    robot, path, q0, opt = small
    lim = robot_limits(robot)
    solver = opt.solver
    free = opt.solve(path, q0, lim)
    dev = free.q - q0
    for i in np.argsort(-np.abs(dev).max(axis=0)):
        k = int(np.argmax(np.abs(dev[:, i])))
        q_min, q_max = lim.q_min.copy(), lim.q_max.copy()
        cut = q0[i] + 0.8 * dev[k, i]  # 20 % of the way back from the unconstrained extreme
        if dev[k, i] > 0:
            q_max[i] = cut
        else:
            q_min[i] = cut
        tight = Limits(q_min=q_min, q_max=q_max, qd_max=lim.qd_max)
        sol = opt.solve(path, q0, tight, free.q)
        if sol.success:
            break
    else:
        pytest.fail("no joint's travel could be cut by 20 %")
    assert opt.solver is solver
    assert np.all(tight.margins(sol.q) >= 0.0)
    assert np.min(tight.margins(sol.q)[:, i]) < 1e-6  # the bound is active
    e_pos, e_rot = knot_errors(robot, opt, path, sol.q)
    assert e_pos.max() <= POSE_TOL and e_rot.max() <= POSE_TOL
    assert max(e_pos.max(), e_rot.max()) <= TOL_KNOT_SOLVED, (e_pos.max(), e_rot.max())


def test_speed_bound_is_enforced(small):
    """A speed limit below the unconstrained peak of the fastest joint (where the redundancy allows
    it) is met, with the pose still exact."""
    robot, path, q0, opt = small
    lim = robot_limits(robot)
    free = opt.solve(path, q0, lim)
    peak = np.abs(free.qdot).max(axis=0)
    for i in np.argsort(-peak):
        qd = lim.qd_max.copy()
        qd[i] = 0.9 * peak[i]
        sol = opt.solve(path, q0, Limits(lim.q_min, lim.q_max, qd), free.q)
        if sol.success:
            break
    else:
        pytest.fail("no joint's speed could be lowered by 10 %")
    assert np.all(np.abs(sol.qdot) <= qd + 1e-12)
    assert np.abs(sol.qdot[:, i]).max() > 0.9 * qd[i]  # active (or nearly)
    e_pos, e_rot = knot_errors(robot, opt, path, sol.q)
    assert e_pos.max() <= POSE_TOL and e_rot.max() <= POSE_TOL
    assert max(e_pos.max(), e_rot.max()) <= TOL_KNOT_SOLVED, (e_pos.max(), e_rot.max())


def test_margin_term_moves_joints_towards_mid_range(small):
    robot, path, q0, opt = small
    lim = robot_limits(robot)
    plain = opt.solve(path, q0, lim, w_margin=0.0)
    pulled = opt.solve(path, q0, lim, plain.q, w_margin=10.0)
    assert pulled.success

    def phi(q):  # −Φ of eq. (16), c_i = 1, summed over the knots after the start
        return float(np.sum(((q[1:] - lim.q_mid) / lim.span) ** 2))

    assert phi(pulled.q) < phi(plain.q)


def test_start_problem_finds_a_start_inside_shrunk_limits(cobot7):
    path = task_path(cobot7, "line", tf=TF_SMALL)
    eta0 = path(0.0)[0]
    q_ik = IKSolver(cobot7, model_of(cobot7, "c")).solve(eta0).q
    margins = robot_limits(cobot7).margins(q_ik)
    F = 1.0 - 2.0 * float(np.min(margins))  # shrunk so that q_ik is on the limit ...
    F = F - 0.05  # ... and a bit more: q_ik lies outside
    lim = robot_limits(cobot7, F)
    assert np.min(lim.margins(q_ik)) < 0.0
    q, s, status = StartProblem(cobot7).solve(eta0, lim, q_ik)
    assert status == "Solve_Succeeded" and s > 0.0
    assert np.min(lim.margins(q)) == pytest.approx(s, abs=1e-9)
    e_pos, e_rot = pose_errors_many(build_fk(cobot7), q[None, :], eta0[None, :])
    assert e_pos[0] <= POSE_TOL and e_rot[0] <= POSE_TOL
    assert max(e_pos[0], e_rot[0]) <= TOL_KNOT_SOLVED, (e_pos[0], e_rot[0])


def test_no_start_inside_tiny_limits_is_a_clear_error(cobot7):
    path = task_path(cobot7, "line", tf=TF_SMALL)
    lim = robot_limits(cobot7, 0.05)
    with pytest.raises(ValueError, match="choose a larger F"):
        choose_start(cobot7, path, lim, IKParams(K=20.0, alpha=10.0), model_of(cobot7, "c"))


def test_joints_without_bounds_keep_both_programs_finite(small):
    """A continuous joint (±inf bounds, 1/span = 0) drops out of the margin terms: its mid-range was
    NaN (inf − inf), and Ipopt stopped at once with Invalid_Number_Detected."""
    robot, path, q0, _ = small
    arm = with_continuous_joint(robot, 6)
    lim = robot_limits(arm)
    assert not lim.limited[6] and lim.limited[:6].all() and lim.q_mid[6] == 0.0
    opt = TrajOpt(arm, KNOTS_SMALL)
    res = opt.solve(path, q0, lim)
    assert res.success, res.status
    e_pos, e_rot = knot_errors(arm, opt, path, res.q)
    assert max(e_pos.max(), e_rot.max()) <= TOL_KNOT_SOLVED
    # the start problem, with limits shrunk until q0 lies outside them (as in the test above)
    F = 1.0 - 2.0 * float(np.min(lim.margins(q0))) - 0.05
    shrunk = robot_limits(arm, F)
    assert np.min(shrunk.margins(q0)) < 0.0
    q, s, status = StartProblem(arm).solve(path(0.0)[0], shrunk, q0)
    assert status == "Solve_Succeeded" and s > 0.0
    assert np.min(shrunk.margins(q)) == pytest.approx(s, abs=1e-9)


def test_compare_figure_of_a_robot_with_a_continuous_joint(cobot7, tmp_path):
    """No limit lines for a joint without limits (matplotlib warned of NaN from ±inf spans)."""
    import warnings

    arm = with_continuous_joint(cobot7, 6)
    cmp = compare(arm, task_path(arm, "line", tf=1.0), knots=8, model=model_of(arm, "c"))
    assert cmp.results["ipopt"]["ipopt_status"] == "Solve_Succeeded"
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        files = write_outputs(cmp, tmp_path)
    assert (tmp_path / "compare.png") in files


def test_robot_limits_shrink_about_the_middle(panda):
    lim = robot_limits(panda, 0.5)
    assert np.allclose(lim.q_mid, panda.q_mid, atol=1e-15)
    assert np.allclose(lim.span, 0.5 * (panda.q_max - panda.q_min), atol=1e-15)
    for bad in (0.0, -0.1, 1.5):
        with pytest.raises(ValueError):
            robot_limits(panda, bad)


def test_compare_short_path_outputs(cobot7, tmp_path):
    cmp = compare(cobot7, task_path(cobot7, "circle", tf=2.0), knots=10, model=model_of(cobot7, "c"))
    assert set(cmp.results) == set(METHODS)
    for m in METHODS:
        r = cmp.results[m]
        for key in ("max_position_error_m", "max_orientation_error_rad", "min_joint_margin", "max_abs_qdot_rad_s",
                    "limit_violations", "wall_time_s", "wall_time_per_knot_s", "ipopt_status", "ipopt_iterations"):
            assert key in r, (m, key)
    ip = cmp.results["ipopt"]
    assert ip["ipopt_status"] == "Solve_Succeeded" and ip["limit_violations"] == 0
    assert ip["max_position_error_m"] <= POSE_TOL and ip["max_orientation_error_rad"] <= POSE_TOL
    assert max(ip["max_position_error_m"], ip["max_orientation_error_rad"]) <= TOL_KNOT_SOLVED, ip
    assert cmp.results["pinv"]["ipopt_status"] is None
    files = write_outputs(cmp, tmp_path)
    data = json.loads((tmp_path / "compare.json").read_text())
    assert list(data) == list(METHODS)
    png = tmp_path / "compare.png"
    assert png in files and 0 < png.stat().st_size < 200_000
    assert "| ipopt" in cmp.table()


@pytest.mark.parametrize("option, value", [("--shrink-limits", "0"), ("--shrink-limits", "1.2"), ("--knots", "0"),
                                           ("--eta2-start", "1,2")])
def test_cli_rejects_bad_values_in_one_line(option, value, tmp_path, capsys):
    rc = main(["compare", str(ROBOTS_DIR / "cobot7.toml"), "--path", "line", option, value, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("error: ") and err.count("\n") == 1 and option in err
