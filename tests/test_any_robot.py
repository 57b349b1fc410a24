"""Any robot: an imported URDF through the whole toolchain (import, IK on the circle and tracking on
the line with tasks placed from the robot, URDF export and re-import), and what a placed task is."""
from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest

from cobot_casadi.integrations.c_harness import loop_args, run_program
from cobot_casadi.integrations.urdf_export import urdf_text
from cobot_casadi.loops.tasks import SIZE_FRACTION, TaskNotReachable, check_reachable, place_task
from cobot_casadi.robot import load_robot
from cobot_casadi.robot.urdf_import import load_urdf
from cobot_casadi.runtime import Model
from conftest import PYTHON, REPO, model_of
from urdf_random import random_chain_urdf
from pinocchio_urdf import example_robot_urdf

UR5 = ("ur_description/urdf/ur5_robot.urdf", "world", "tool0")
C_HARNESS_UR5_POSITION = 1e-6  # m, the C loop's computed-torque tracking on the placed line (the Python loop's bound)


def _cli(*args, cwd):
    """The CLI of this checkout run in `cwd` (PYTHONPATH: this checkout, also when another is installed)."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([PYTHON, "-m", "cobot_casadi.cli", *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=1800, env=env)


@pytest.fixture(scope="module")
def ur5_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("ur5")
    res = _cli("import-urdf", example_robot_urdf(UR5[0]), "--base", UR5[1], "--tip", UR5[2], "-o", d / "ur5.toml", cwd=d)
    assert res.returncode == 0, res.stderr
    assert "6 moving joints world -> tool0" in res.stdout and "dropped (fixed to the world): 1" in res.stdout
    return d / "ur5.toml"


def test_imported_ur5_ik_circle_and_control_line_end_to_end(ur5_file):
    d = ur5_file.parent
    res = _cli("ik", ur5_file, "--path", "circle", "--out", d / "ik", cwd=d)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "paths placed from the robot" in res.stderr
    s = json.loads((d / "ik" / "summary.json").read_text())
    assert s["task"]["placement"]["size_fraction"] == SIZE_FRACTION and s["limit_violations"] == 0
    assert s["max_position_error_m"] < 1e-9 and s["max_orientation_error_rad"] < 1e-9
    assert {p.name for p in (d / "ik").glob("fig4*.png")} >= {"fig4.png", "fig4a_motion.png"}
    res = _cli("control", ur5_file, "--path", "line", "--out", d / "ctl", cwd=d)
    assert res.returncode == 0, res.stderr[-3000:]
    s = json.loads((d / "ctl" / "summary.json").read_text())
    assert s["limit_violations"] == 0 and s["max_position_error_m"] < 1e-6
    assert (d / "ctl" / "fig5.png").is_file() and (d / "ctl" / "torques.png").is_file()


def test_imported_ur5_runs_in_the_c_harness(ur5_file):
    """A robot of the user's own in the firmware-style C loop: its generated folder and scenario
    file outside the repository (make -C c_harness ROBOT=ur5 GEN=... SCENARIO=...)."""
    d = ur5_file.parent
    res = _cli("generate", ur5_file, "--out", d / "gen", cwd=d)
    assert res.returncode == 0, res.stderr
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    res = subprocess.run([PYTHON, "-m", "cobot_casadi.integrations.c_harness", "scenario", "--robot", str(ur5_file),
                          "--out", str(d / "scenario_ur5.c")], cwd=d, capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr
    build = d / "harness-build"
    subprocess.run(["make", "-s", "-C", str(REPO / "c_harness"), "host", "ROBOT=ur5", f"GEN={d / 'gen' / 'ur5'}",
                    f"SCENARIO={d / 'scenario_ur5.c'}", f"BUILD={build}"], check=True, capture_output=True)
    cols, err = run_program(build / "host" / "loop", loop_args("line"))
    assert "faulted ticks 0" in err, err
    assert np.max(cols["e_pos_m"]) < C_HARNESS_UR5_POSITION, np.max(cols["e_pos_m"])


def test_commands_take_the_urdf_directly(ur5_file, tmp_path):
    """eval on ROBOT.urdf --base --tip equals eval on the imported file."""
    q = "0.3,-0.8,1.2,-0.5,0.9,0.2"
    a = _cli("eval", example_robot_urdf(UR5[0]), "--base", UR5[1], "--tip", UR5[2], "--q", q, cwd=tmp_path)
    b = _cli("eval", ur5_file, "--q", q, cwd=tmp_path)
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    ja, jb = json.loads(a.stdout), json.loads(b.stdout)
    assert ja["T"] == jb["T"] and ja["M"] == jb["M"]
    res = _cli("eval", example_robot_urdf(UR5[0]), "--q", q, cwd=tmp_path)
    assert res.returncode == 2 and "--tip LINK" in res.stderr and "Traceback" not in res.stderr


@pytest.mark.parametrize("seed", [3, 7, 16])
def test_export_of_an_imported_robot_reimports_to_the_same_model(tmp_path, seed):
    text, base, tip, _ = random_chain_urdf(seed)
    (tmp_path / "a.urdf").write_text(text)
    first = load_urdf(tmp_path / "a.urdf", tip=tip, base=base)
    (tmp_path / "b.urdf").write_text(urdf_text(first))
    again = load_urdf(tmp_path / "b.urdf", tip=tip, base=first.root, name=first.name)
    assert [j.name for j in again.joints] == [j.name for j in first.joints]
    assert [f.name for f in again.frames] == [f.name for f in first.frames]
    for a, b in zip(first.joints, again.joints):
        assert a.type == b.type and a.link == b.link and (a.q_min, a.q_max) == (b.q_min, b.q_max)
        assert np.allclose(a.origin.matrix, b.origin.matrix, atol=1e-15, rtol=0) and np.allclose(a.axis, b.axis, atol=1e-15)
        assert a.inertial.mass == b.inertial.mass
        assert np.allclose(a.inertial.com, b.inertial.com, atol=1e-15) and np.allclose(a.inertial.inertia, b.inertial.inertia, atol=1e-15)
    assert np.allclose(first.tool.matrix, again.tool.matrix, atol=1e-15)
    ma, mb = Model(first, "casadi"), Model(again, "casadi")
    q = first.random_q(np.random.default_rng(seed))
    assert np.allclose(ma.fk_frames(q), mb.fk_frames(q), atol=1e-14, rtol=0)
    assert np.allclose(ma.mass(q), mb.mass(q), atol=1e-14, rtol=0)


def test_placed_task_is_stated_and_reachability_is_checked(panda):
    """A robot without a task file gets the paths placed from itself; a placed path it cannot track is
    one TaskNotReachable line (the CLI's exit 1) that suggests --task."""
    import dataclasses

    robot = dataclasses.replace(panda, source="mine.toml")  # not the shipped file: no shipped task
    m = model_of(panda, "c")
    task = place_task(robot, m)
    assert task.placement["start"] == "home" and np.allclose(task.seed_q, panda.home)
    line = task.path("line")
    assert np.isclose(np.linalg.norm(np.subtract(line.B, line.A)), SIZE_FRACTION * panda.reach_bound)
    assert np.allclose(line.A, m.fk(np.array(panda.home))[:3, 3], atol=1e-15)
    check_reachable(robot, task, "line", m)
    far = dataclasses.replace(task, paths=tuple(dataclasses.replace(p, B=(5.0, 0.0, 0.5)) for p in task.paths))
    with pytest.raises(TaskNotReachable, match="pass --task FILE"):
        check_reachable(robot, far, "line", m)


def test_shipped_robot_file_is_not_a_user_copy(tmp_path):
    """A copy of a shipped robot file is a user's robot (placed task), the shipped file gets its task."""
    from cobot_casadi.loops.tasks import robot_task

    copy = tmp_path / "cobot7.toml"
    copy.write_text((REPO / "robots" / "cobot7.toml").read_text())
    assert robot_task(load_robot("cobot7")).source.endswith("tasks/cobot7.toml")
    assert robot_task(load_robot(copy)).placement["method"].startswith("placed")
