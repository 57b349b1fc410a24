"""The bounded QP step ``<robot>_ik_step_qp`` (cobot_casadi/symbolic/ik_qp.py), its path loop, the
single-pose solve on it (``ik-campaign --method qp``) and the commands: no limit violation on the
paths (also at shrunk limits, a task-infeasible case and a robot with a placed task), eq. (19)
where no bound is active, the tracking accuracy, generated C vs CasADi on stress states, the campaign."""
from __future__ import annotations

import dataclasses
import json

import casadi as ca
import numpy as np
import pytest

from cobot_casadi.analysis import compare
from cobot_casadi.ik import campaign
from cobot_casadi.loops import ik_loop
from cobot_casadi.loops.paths import paper_path
from cobot_casadi.loops.tasks import robot_task
from cobot_casadi.robot import load_robot
from cobot_casadi.spatial.rotations import yaw_pitch_roll_from_rotation
from cobot_casadi.symbolic import ik_qp
from cobot_casadi.symbolic.ik import IKParams
from conftest import REPO, model_of, task_path, with_continuous_joint

# Where no bound is active the QP's q̇ is eq. (19)'s (the same expression): measured 0.0 on every
# sample of the unshrunk paths; the bound.
TOL_EQ19 = 1e-9
# The tracking bound on the circle (RK4, dt = 1 ms; measured 2.4e-13 m, 6.8e-13 rad).
TOL_TRACK_POS = 1e-9
TOL_TRACK_ROT = 1e-9
# Generated C vs CasADi's evaluation of the same graph, relative to max(1, |value|). The shipped C
# (the generator's default --trig auto) calls libm's sin/cos in the IK functions, as CasADi's
# evaluation does: then only the operation order could differ, and it does not: measured 0.0
# (bit-identical) on every output of all 1000 stress states, converged, damped and at the cap, on
# both robots. The bound is 1e-11; the test holds the C to rounding of one operation.
TOL_C_VS_CASADI = 1e-14
# The same C built with --trig inline (the files' own sin/cos, <= 1 ulp from libm's): what that ulp
# becomes depends on the state:
# - converged and undamped: the QP's q̇, y and residual to the 1e-11 (measured <= 8.2e-12;
#   q̇ <= 2.6e-12);
# - everywhere else the IK tier of tests/test_ik.py: near singularities (damped) eq. (19)'s own solve,
#   the same graph as <robot>_ik_step's, amplifies the ulp by its condition number (its qdot_ns
#   output: measured up to 2.2e-10, q̇ 2.1e-10);
# - at the iteration cap the output is an unconverged iterate, not a smooth function of the inputs:
#   only the box is guaranteed (measured up to 6.7e-9 in y, 1.1e-9 in the residual on these states).
TOL_INLINE_QP = 1e-11
TOL_INLINE_IK = 1e-9
TOL_INLINE_CAP = 1e-7
N_STRESS = 1000
# The campaign with --method qp: the success rate, on a seeded subset (the full 10,000
# targets per robot are a measured figure in docs/ik.md).
CAMPAIGN_SUCCESS = 0.995
CAMPAIGN_N = 300


def loop_qp(robot) -> ik_qp.QPParams:
    """The path loop's defaults as a QP: eq. (19)'s K = 20, α = 10, the robot's limits, γ = 20/s."""
    return ik_qp.QPParams(IKParams(K=ik_loop.K_DEFAULT, alpha=ik_loop.ALPHA_DEFAULT))


def limit_violations(q, q_min, q_max) -> int:
    return int(np.count_nonzero(np.any((q < q_min) | (q > q_max), axis=1)))


# ---------------------------------------------------------------------------------------------
# The shipped tasks at the robots' own limits: no bound active, so the QP loop is the null-space loop
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unshrunk_runs(request):
    cache = {}

    def get(robot, path_name):
        key = (robot.name, path_name)
        if key not in cache:
            m = model_of(robot, "c")
            path = task_path(robot, path_name)
            q0, _ = ik_loop.path_start(robot, path, loop_qp(robot).ik, m, seed_q=robot_task(robot).seed_q)
            cache[key] = (ik_loop.run_path(robot, path, loop_qp(robot), q0=q0, model=m),
                          ik_loop.run_path(robot, path, loop_qp(robot).ik, q0=q0, model=m))
        return cache[key]

    return get


@pytest.mark.parametrize("path_name", ["circle", "line"])
def test_qp_loop_on_the_shipped_paths(robot, path_name, unshrunk_runs):
    qp, ns = unshrunk_runs(robot, path_name)
    s = qp.summary()
    assert s["method"] == "qp" and ns.summary()["method"] == "nullspace"
    assert qp.limit_violations() == 0 and s["qp"]["stage_states_outside"] == 0
    assert s["task_infeasible_samples"] == 0 and s["qp"]["bound_active_calls"] == 0 and s["qp_iterations_max"] == 0
    # no bound active: eq. (19) itself, sample by sample, and so the same trajectory
    assert np.max(np.abs(qp.qdot - ns.qdot)) <= TOL_EQ19 and np.max(np.abs(qp.q - ns.q)) <= TOL_EQ19
    assert s["max_position_error_m"] <= TOL_TRACK_POS and s["max_orientation_error_rad"] <= TOL_TRACK_ROT


def test_qp_step_equals_eq19_step_where_no_bound_is_active(cobot7, unshrunk_runs):
    """Call by call on the circle: qdot = qdot_ns = <robot>_ik_step's q̇, with no bound active."""
    qp, _ = unshrunk_runs(cobot7, "circle")
    m = model_of(cobot7, "c")
    p, p19 = loop_qp(cobot7).vector(cobot7), loop_qp(cobot7).ik.vector(cobot7.n)
    for k in range(0, qp.steps + 1, 500):
        eta_d, eta_d_dot, _ = qp.path(qp.t[k])
        out = dict(zip(m.ik_step_qp.out_names, m.ik_step_qp(qp.q[k], eta_d, eta_d_dot, p, qp.q[k], np.zeros(6))))
        qdot19 = m.ik_step(qp.q[k], eta_d, eta_d_dot, p19)[0]
        assert int(out["status"]) & ik_qp.STATUS_BOUND_ACTIVE == 0 and not np.any(out["active"])
        assert np.max(np.abs(out["qdot"] - qdot19)) <= TOL_EQ19 and np.array_equal(out["qdot_ns"], qdot19)
        assert np.max(np.abs(out["task_residual"])) <= 1e-12


# ---------------------------------------------------------------------------------------------
# cobot7's circle at shrunk limits (docs/trajopt.md): the null-space method leaves them at F = 0.57
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shrink", [0.6, 0.57])
def test_qp_keeps_the_shrunk_limits(cobot7, shrink):
    path = task_path(cobot7, "circle")
    limits, _, _, runs = compare.run_loops(cobot7, path, shrink, model=model_of(cobot7, "c"), methods=("nullspace", "qp"),
                                           seed_q=robot_task(cobot7).seed_q)
    qp, ns = runs["qp"], runs["nullspace"]
    s = qp.summary()
    assert limit_violations(qp.q, limits.q_min, limits.q_max) == 0 and s["qp"]["stage_states_outside"] == 0
    assert np.all(np.abs(qp.qdot) <= limits.qd_max)
    assert s["max_position_error_m"] <= TOL_TRACK_POS and s["max_orientation_error_rad"] <= TOL_TRACK_ROT
    assert s["task_infeasible_samples"] == 0 and s["qp"]["iteration_cap_calls"] == 0
    ns_violations = limit_violations(ns.q, limits.q_min, limits.q_max)
    if shrink == 0.6:  # the null-space method holds and no bound becomes active: the same run
        assert ns_violations == 0 and s["qp"]["bound_active_calls"] == 0
        assert np.max(np.abs(qp.q - ns.q)) <= TOL_EQ19
    else:  # the null-space method pushes q4 through its limit (2286 samples); the QP rides it
        assert ns_violations > 2000 and s["qp"]["bound_active_calls"] > 0
        assert np.min(limits.margins(qp.q)) < 1e-6


def test_infeasible_task_is_counted_and_the_limits_hold(cobot7):
    """F = 0.55: no motion inside the limits tracks the circle (Ipopt too reports it infeasible)."""
    path = task_path(cobot7, "circle")
    limits, _, _, runs = compare.run_loops(cobot7, path, 0.55, model=model_of(cobot7, "c"), methods=("qp",),
                                           seed_q=robot_task(cobot7).seed_q)
    qp = runs["qp"]
    s = qp.summary()
    assert s["task_infeasible_samples"] > 0 and s["qp"]["task_infeasible_calls"] >= s["task_infeasible_samples"]
    assert s["status"] == "task_infeasible"
    assert limit_violations(qp.q, limits.q_min, limits.q_max) == 0 and s["qp"]["stage_states_outside"] == 0
    assert 0 < s["qp_iterations_max"] <= ik_qp.ITERATIONS
    assert s["max_position_error_m"] < 0.02  # degraded, not lost (measured 5.8 mm)


def test_robot_without_a_task_file(tmp_path):
    """A copy of a robot file is a user's robot: its paths are placed from it (loops/tasks.py)."""
    copy = tmp_path / "my_arm.toml"
    copy.write_text((REPO / "robots" / "panda.toml").read_text())
    robot = load_robot(copy)
    m = model_of(robot, "c")
    task = robot_task(robot, model=m)
    assert task.placement["method"].startswith("placed")
    for name in ("circle", "line"):
        path = paper_path(name, task)
        q0, _ = ik_loop.path_start(robot, path, loop_qp(robot).ik, m, seed_q=task.seed_q)
        run = ik_loop.run_path(robot, path, loop_qp(robot), q0=q0, model=m)
        s = run.summary()
        assert run.limit_violations() == 0 and s["qp"]["stage_states_outside"] == 0, name
        assert s["max_position_error_m"] <= TOL_TRACK_POS and s["task_infeasible_samples"] == 0, name


# ---------------------------------------------------------------------------------------------
# The step itself on stress states: generated C vs CasADi, the box, the status bits
# ---------------------------------------------------------------------------------------------


def stress_states(robot, n: int, seed: int = 0) -> list[dict]:
    """Seeded inputs of the QP step, six kinds in turn: inside the limits; limits shrunk by F in
    [0.5, 0.9] (joints outside); 1-3 joints exactly on a limit; 1-3 beyond one by up to 0.2 rad; near
    the stretched, doubly singular mid-range arm (damped); a fast task with speed limits × 0.05-0.5
    (often infeasible). Random W, α ∈ {0, 10}, both orientation modes, γ ∈ {10, 50, 500}, cold or
    warm (from a random y)."""
    rng = np.random.default_rng(seed)
    fk = model_of(robot, "c").fk
    mid, half = robot.q_mid, 0.5 * (robot.q_max - robot.q_min)
    out = []
    for k in range(n):
        kind, F, qd = k % 6, 1.0, robot.qd_max.copy()
        if kind == 0:
            q = robot.random_q(rng, 0.05)
        elif kind == 1:
            F, q = rng.uniform(0.5, 0.9), robot.random_q(rng, 0.05)
        elif kind in (2, 3):
            F = rng.uniform(0.55, 1.0)
            lo, hi = mid - F * half, mid + F * half
            q = rng.uniform(lo + 0.02 * F * half, hi - 0.02 * F * half)
            for j in rng.choice(robot.n, size=rng.integers(1, 4), replace=False):
                d = 0.0 if kind == 2 else rng.uniform(1e-6, 0.2)
                q[j] = lo[j] - d if rng.integers(2) == 0 else hi[j] + d
        elif kind == 4:
            q, F = mid + rng.normal(0.0, rng.choice([0.02, 0.1, 0.3]), robot.n), rng.choice([1.0, 0.8])
        else:
            F, q, qd = rng.uniform(0.6, 1.0), robot.random_q(rng, 0.1), qd * rng.uniform(0.05, 0.5)
        T = fk(q)
        eta_d = np.concatenate([T[:3, 3], yaw_pitch_roll_from_rotation(T[:3, :3])])
        eta_d = eta_d + np.concatenate([rng.normal(0, 0.01, 3), rng.normal(0, 0.02, 3)])
        eta_d_dot = (5.0 if kind == 5 else 1.0) * np.concatenate([rng.normal(0, 0.1, 3), rng.normal(0, 0.2, 3)])
        W = np.ones(robot.n) if rng.uniform() < 0.7 else rng.uniform(0.5, 2.0, robot.n)
        ikp = IKParams(K=20.0, alpha=float(rng.choice([0.0, 10.0])), W=tuple(W), c=tuple(np.full(robot.n, 1 / F ** 2)),
                       mode=("rpy", "rotation")[int(rng.integers(2))])
        warm = bool(rng.integers(2))
        box = ik_qp.QPParams(ikp, q_min=mid - F * half, q_max=mid + F * half, qd_max=qd,
                             gamma=float(rng.choice([10.0, 50.0, 500.0])), warm=warm)
        out.append({"q": q, "eta_d": eta_d, "eta_d_dot": eta_d_dot, "p": box.vector(robot), "q_ref": q,
                    "y_warm": rng.normal(0.0, 0.1, 6) if warm else np.zeros(6), "box": box})
    return out


def bounds_of(robot, st) -> tuple[np.ndarray, np.ndarray]:
    q_min, q_max, qd = st["box"].bounds(robot)
    g = st["box"].gamma
    lo = np.minimum(np.maximum(-qd, g * (q_min - st["q_ref"])), qd)
    hi = np.maximum(np.minimum(qd, g * (q_max - st["q_ref"])), -qd)
    return lo, hi


def casadi_outputs(f: ca.Function, states: list[dict]) -> list[dict[str, np.ndarray]]:
    """The CasADi Function's outputs (flat, column-major) at every state, evaluated as one map."""
    batch = f.map(len(states))(*[np.column_stack([st[k] for st in states]) for k in f.name_in()])
    widths = [f.size_out(i)[1] for i in range(f.n_out())]
    return [{name: np.array(batch[i][:, j * w:(j + 1) * w]).ravel(order="F") for i, (name, w) in enumerate(zip(f.name_out(), widths))}
            for j in range(len(states))]


def compare_on_stress_states(robot, c, states) -> dict:
    """The generated step `c` against CasADi's evaluation on `states`: the box holds exactly (also at
    the cap), the active set and the iteration count equal CasADi's; returns the worst relative
    difference per output and class (converged, damped, cap), the count of each solver branch and the
    states whose convergence verdict differs (at ‖∇d‖∞ within rounding of tol)."""
    f = ik_qp.build_ik_step_qp(robot)
    names, outs = f.name_in(), f.name_out()
    reference = casadi_outputs(f, states)
    worst = {"converged": {}, "damped": {}, "cap": {}}
    kinds = {"cap": 0, "infeasible": 0, "active": 0, "damped": 0}
    flips = []
    for j, st in enumerate(states):
        oc = dict(zip(c.out_names, c(*[st[k] for k in names])))
        os_ = reference[j]
        lo, hi = bounds_of(robot, st)
        assert np.all(oc["qdot"] >= lo) and np.all(oc["qdot"] <= hi), j  # exactly, also at the cap
        status, status_sx = int(oc["status"]), int(os_["status"][0])
        assert bool(status & ik_qp.STATUS_BOUND_ACTIVE) == bool(np.any(oc["active"])), j
        assert np.array_equal(oc["active"], os_["active"]) and oc["iterations"] == os_["iterations"][0], j
        if status != status_sx:  # only the convergence verdict, at ‖∇d‖∞ within rounding of tol
            assert status ^ status_sx == ik_qp.STATUS_ITERATION_CAP and oc["iterations"] == ik_qp.ITERATIONS, j
            flips.append(j)
        cls = "cap" if (status | status_sx) & ik_qp.STATUS_ITERATION_CAP else ("damped" if status & 1 else "converged")
        for name in outs:
            if name == "status":
                continue
            a, b = np.ravel(oc[name]), os_[name]
            e = float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))
            worst[cls][name] = max(worst[cls].get(name, 0.0), e)
        for key, bit in (("cap", ik_qp.STATUS_ITERATION_CAP), ("infeasible", ik_qp.STATUS_TASK_INFEASIBLE),
                         ("active", ik_qp.STATUS_BOUND_ACTIVE), ("damped", 1)):
            kinds[key] += bool(status & bit)
    print(json.dumps({"robot": robot.name, **kinds, "status_flips": flips,
                      **{k: {n: f"{v:.1e}" for n, v in d.items() if v > 0} for k, d in worst.items()}}))
    assert min(kinds.values()) >= 10  # every branch of the solver was exercised
    return {"worst": worst, "kinds": kinds, "flips": flips}


def test_generated_c_equals_casadi_and_stays_in_the_box(robot):
    """The shipped C (libm's sin/cos in the IK functions, --trig auto) on the 1000 stress states: the
    same statuses as CasADi's evaluation and every output equal to rounding, also where the state is
    damped or the iterations stop at the cap."""
    r = compare_on_stress_states(robot, model_of(robot, "c").ik_step_qp, stress_states(robot, N_STRESS, seed=0))
    assert r["flips"] == []
    for cls, d in r["worst"].items():
        assert max(d.values(), default=0.0) <= TOL_C_VS_CASADI, (cls, d)


def test_generated_c_with_inline_trig_on_the_stress_states(robot, tmp_path):
    """Built with the files' own sin/cos (--trig inline) the step still holds the box exactly and
    reports CasADi's active sets and iteration counts; its values differ by the ulp of sin/cos times
    the state's conditioning (the tiers above), which is why --trig auto gives the IK functions libm's."""
    import ctypes

    from cobot_casadi.codegen.emit import write_robot
    from cobot_casadi.runtime.compiled import CFunction, compile_shared

    folder = write_robot(robot, tmp_path, trig="inline")
    lib = ctypes.CDLL(str(compile_shared([folder / f"{robot.name}_ik_step_qp.c"])))
    c = CFunction(lib, f"{robot.name}_ik_step_qp")
    r = compare_on_stress_states(robot, c, stress_states(robot, N_STRESS, seed=0))
    worst = r["worst"]
    assert len(r["flips"]) <= 2
    for name in ("qdot", "y", "task_residual", "eta", "e", "e_pos", "e_rot", "w", "lambda2", "cos_theta"):
        assert worst["converged"][name] <= TOL_INLINE_QP, name
    assert max(worst["converged"].values()) <= TOL_INLINE_IK  # qdot_ns: eq. (19) as <robot>_ik_step
    assert max(worst["damped"].values(), default=0.0) <= TOL_INLINE_IK
    assert max(worst["cap"].values()) <= TOL_INLINE_CAP


def test_invalid_parameters_and_continuous_joints(cobot7):
    m = model_of(cobot7, "c")
    q = cobot7.q_mid + 0.3
    T = m.fk(q)
    eta = np.concatenate([T[:3, 3], yaw_pitch_roll_from_rotation(T[:3, :3])])
    for bad in ({"qd_max": -1.0}, {"gamma": 0.0}, {"lambda_task": 0.0}, {"ik": IKParams(W=(1, 1, 1, 0, 1, 1, 1))}):
        p = loop_qp(cobot7).with_(**bad).vector(cobot7)
        out = dict(zip(m.ik_step_qp.out_names, m.ik_step_qp(q, eta, np.full(6, 0.1), p, q, np.zeros(6))))
        assert int(out["status"]) & 4 and not np.any(out["qdot"]), bad
    with pytest.raises(ValueError, match="qd_max"):
        ik_qp.QPParams().vector(dataclasses.replace(cobot7, joints=tuple(dataclasses.replace(j, qd_max=None)
                                                                          for j in cobot7.joints)))
    with pytest.raises(ValueError, match="γ·dt"):
        ik_loop.run_path(cobot7, task_path(cobot7, "line"), loop_qp(cobot7).with_(gamma=2000.0), model=m)
    # a continuous joint has only its speed bound: far outside the old range it moves freely
    arm = with_continuous_joint(cobot7, 6)
    f = ik_qp.build_ik_step_qp(arm)
    q7 = q.copy()
    q7[6] = 40.0
    T = m.fk(q7)
    eta = np.concatenate([T[:3, 3], yaw_pitch_roll_from_rotation(T[:3, :3])])
    p = ik_qp.QPParams(IKParams(K=20.0, alpha=10.0)).vector(arm)
    out = f(q=q7, eta_d=eta, eta_d_dot=np.full(6, 0.05), p=p, q_ref=q7, y_warm=np.zeros(6))
    assert int(out["active"][6]) == 0 and not (int(out["status"]) & ik_qp.STATUS_BOUND_ACTIVE)
    assert np.max(np.abs(np.array(out["qdot"]) - np.array(out["qdot_ns"]))) == 0.0


# ---------------------------------------------------------------------------------------------
# The single-pose solve on the QP step, and the commands
# ---------------------------------------------------------------------------------------------


def test_campaign_with_the_qp_solve(robot):
    res = campaign.run_campaign(robot, n=CAMPAIGN_N, seed=1, method="qp")
    print(json.dumps({k: res[k] for k in ("method", "success_rate", "limit_violations", "median_iterations",
                                          "qp_iterations_max", "task_infeasible_samples", "failures_by_reason")}))
    assert res["method"] == "qp" and res["success_rate"] >= CAMPAIGN_SUCCESS and res["limit_violations"] == 0
    assert res["max_position_error_m"] <= campaign.CAMPAIGN_TOL_POS and 0 < res["qp_iterations_max"] <= ik_qp.ITERATIONS


def test_ik_and_campaign_commands_take_the_method(tmp_path, capsys):
    from cobot_casadi.cli.main import main

    out = tmp_path / "qp"
    assert main(["ik", "cobot7", "--path", "line", "--tf", "1", "--method", "qp", "--no-figures", "--no-compare",
                 "--out", str(out)]) == 0
    printed = json.loads(capsys.readouterr().out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "qp" and printed["task_infeasible_samples"] == 0
    assert summary["qp_iterations_max"] is not None and summary["limit_violations"] == 0
    assert main(["ik", "cobot7", "--path", "line", "--tf", "1", "--dt", "1e-2", "--method", "pinv", "--no-figures",
                 "--out", str(tmp_path / "pinv")]) == 0
    capsys.readouterr()
    assert json.loads((tmp_path / "pinv" / "summary.json").read_text())["alpha"] == 0.0
    assert main(["ik", "cobot7", "--method", "pinv", "--alpha", "3", "--out", str(tmp_path / "x")]) == 2
    assert main(["ik", "cobot7", "--method", "qp", "--gamma", "2000", "--out", str(tmp_path / "x")]) == 2
    capsys.readouterr()
    assert main(["ik-campaign", "cobot7", "--n", "20", "--seed", "3", "--method", "qp", "--quiet"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["method"] == "qp" and res["limit_violations"] == 0 and "task_infeasible_samples" in res
    assert compare.METHODS == ("pinv", "nullspace", "qp", "ipopt")  # the keys of compare.json, in order
