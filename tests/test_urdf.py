"""URDF export: urdfdom's check_urdf accepts it, and Pinocchio loading it computes the robot file's
own FK, J, M, g, C (and every link frame) to 1e-12 — for every shipped robot and for variants with
joint offsets, non-right twist angles and base/tool transforms in both DH conventions."""
from __future__ import annotations

import shutil
import subprocess
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from cobot_casadi.cli import main as cli_main
from cobot_casadi.model import Model
from cobot_casadi.robot import ROBOTS_DIR, load_robot, parse_robot, shipped_robots
from cobot_casadi.urdf import link_in_dh_frame, link_name, urdf_text
from cobot_casadi.validation import random_states
from conftest import model_of

# Pinocchio on the URDF vs the generated code: both are double-precision evaluations of the same
# model, differing only in operation order (and in cos(π/2) = 6e-17 from the URDF's rpy text):
# the issue asks for 1e-12 absolute (gravity torques are ~1e2 N·m, so ~1e-14 relative).
TOL_URDF = 1e-12
CHECK_URDF = shutil.which("check_urdf")


def _variant(base_file: str, edit) -> "Robot":  # noqa: F821
    data = tomllib.loads((ROBOTS_DIR / base_file).read_text())
    edit(data)
    return parse_robot(data, source=f"<variant of {base_file}>")


def _standard_variant(d):
    d["name"] = "cobot7_variant"
    d["base"] = {"xyz": [0.1, -0.2, 0.3], "rpy": [0.3, -0.2, 0.9]}
    d["tool"] = {"xyz": [0.02, -0.01, 0.15], "rpy": [-0.4, 0.25, 1.1]}
    for k, (off, alpha, a) in enumerate([(0.3, None, 0.05), (-1.5707963267948966, 1.2, None), (0.7, None, 0.03), (2.0, -0.8, None)]):
        d["joint"][k]["offset"] = off
        if alpha is not None:
            d["joint"][k]["alpha"] = alpha
        if a is not None:
            d["joint"][k]["a"] = a
    d["joint"][6]["a"] = 0.04  # last link off-axis too: the tool joint carries Tx(a_n)
    d["joint"][2]["com"] = [0.01, -0.02, 0.05]
    d["joint"][2]["inertia"] = [0.014, 0.009, 0.008, 0.001, -0.0005, 0.0007]


def _modified_variant(d):
    d["name"] = "panda_variant"
    d["base"] = {"xyz": [-0.3, 0.1, 0.05], "rpy": [0.1, 0.2, -0.6]}
    d["tool"] = {"xyz": [0.0, 0.03, 0.107], "rpy": [0.5, -0.3, 0.2]}
    d["joint"][1]["offset"] = 0.4
    d["joint"][3]["offset"] = -1.5707963267948966
    d["joint"][4]["alpha"] = -1.1
    d["joint"][5]["offset"] = 2.5
    d["joint"][6]["d"] = 0.05


VARIANTS = {"standard": ("cobot7.toml", _standard_variant), "modified": ("panda.toml", _modified_variant)}


@pytest.fixture(scope="module", params=sorted(VARIANTS))
def variant(request):
    return _variant(*VARIANTS[request.param])


def _check_urdf(tmp_path, robot):
    path = tmp_path / f"{robot.name}.urdf"
    path.write_text(urdf_text(robot))
    res = subprocess.run([CHECK_URDF, str(path)], capture_output=True, text=True, timeout=30)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Successfully Parsed XML" in res.stdout
    # the chain check_urdf prints: base -> link0 -> ... -> tool, one child each
    names = [line.split(":")[1].strip() for line in res.stdout.splitlines() if "child(1):" in line]
    assert names == [link_name(i) for i in range(robot.n + 1)] + ["tool"]


@pytest.mark.skipif(CHECK_URDF is None, reason="check_urdf not installed (Debian: apt-get install liburdfdom-tools)")
@pytest.mark.parametrize("path", shipped_robots(), ids=lambda p: p.stem)
def test_check_urdf_accepts_every_shipped_robot(tmp_path, path):
    _check_urdf(tmp_path, load_robot(path))


@pytest.mark.skipif(CHECK_URDF is None, reason="check_urdf not installed (Debian: apt-get install liburdfdom-tools)")
def test_check_urdf_accepts_variants(tmp_path, variant):
    _check_urdf(tmp_path, variant)


def test_structure_and_limits(robot):
    root = ET.fromstring(urdf_text(robot))
    links = [el.get("name") for el in root.findall("link")]
    assert links == ["base"] + [link_name(i) for i in range(robot.n + 1)] + ["tool"]
    joints = root.findall("joint")
    revolute = [el for el in joints if el.get("type") == "revolute"]
    assert [el.get("name") for el in revolute] == [j.name for j in robot.joints]
    assert [el.get("type") for el in joints].count("fixed") == 2
    tool = [el for el in joints if el.find("child").get("link") == "tool"]
    assert len(tool) == 1 and tool[0].get("type") == "fixed" and tool[0].find("parent").get("link") == link_name(robot.n)
    for el, j in zip(revolute, robot.joints):
        lim = el.find("limit")
        assert float(lim.get("lower")) == j.q_min and float(lim.get("upper")) == j.q_max
        assert float(lim.get("velocity")) == j.qd_max and float(lim.get("effort")) == j.tau_max
    for i, j in enumerate(robot.joints, start=1):
        link = root.find(f"link[@name='{link_name(i)}']")
        inertial = link.find("inertial")
        assert float(inertial.find("mass").get("value")) == j.mass
        I = inertial.find("inertia")
        assert [float(I.get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")] == list(j.inertia)
        assert len(link.findall("visual")) >= 1  # the joint (plus the segments of non-zero length)


def test_deterministic(robot):
    assert urdf_text(robot) == urdf_text(robot)


def test_missing_speed_and_torque_limits_are_zero_with_a_comment(tmp_path):
    def strip(d):
        for j in d["joint"]:
            j.pop("qd_max"), j.pop("tau_max")

    robot = _variant("cobot7.toml", strip)
    text = urdf_text(robot)
    assert text.count('effort="0" velocity="0"') == robot.n
    assert text.count("effort and velocity not given in the robot file") == robot.n
    if CHECK_URDF:
        _check_urdf(tmp_path, robot)


def test_cli_urdf(tmp_path, capsys):
    out = tmp_path / "sub" / "cobot7.urdf"
    assert cli_main(["urdf", str(ROBOTS_DIR / "cobot7.toml"), "-o", str(out)]) == 0
    assert out.read_text() == urdf_text(load_robot(ROBOTS_DIR / "cobot7.toml"))
    assert cli_main(["urdf", str(tmp_path / "missing.toml")]) == 2
    assert "cannot read" in capsys.readouterr().err


pin = pytest.importorskip("pinocchio")


def _compare(robot, m: Model, n_states: int, seed: int) -> dict[str, float]:
    """Worst |ours - Pinocchio(URDF)| over seeded states, per quantity."""
    from cobot_casadi import reference_pinocchio as pref

    pm = pin.buildModelFromXML(urdf_text(robot))
    pm.gravity = pin.Motion(np.array(robot.gravity, dtype=float), np.zeros(3))
    assert pm.nq == robot.n and pm.nv == robot.n
    tool = pm.getFrameId("tool")
    frame_ids = [pm.getFrameId(link_name(i)) for i in range(robot.n + 1)]
    worst: dict[str, float] = {}

    def upd(key, a, b):
        worst[key] = max(worst.get(key, 0.0), float(np.max(np.abs(np.asarray(a) - np.asarray(b)))))

    for st in random_states(robot, n_states, seed=seed):
        ref = pref.evaluate(pm, tool, st.q, st.qd, st.qdd)
        T, J = m.fk_jac(st.q)
        upd("T", T, ref["T"])
        upd("J", J, ref["J"])
        upd("M", m.mass(st.q), ref["M"])
        upd("g", m.gravity(st.q), ref["g"])
        upd("C", m.coriolis(st.q, st.qd), ref["C"])
        upd("tau", m.inverse_dynamics(st.q, st.qd, st.qdd), ref["tau"])
        data = pm.createData()
        pin.framesForwardKinematics(pm, data, st.q)
        F = m.fk_frames(st.q)
        for i, fid in enumerate(frame_ids):
            upd("link frames", F[:, 4 * i : 4 * i + 4] @ link_in_dh_frame(robot, i), data.oMf[fid].homogeneous)
    # limits as Pinocchio read them
    upd("q limits", pm.lowerPositionLimit, robot.q_min)
    upd("q limits", pm.upperPositionLimit, robot.q_max)
    return worst


def _assert_within(worst, tol):
    bad = {k: v for k, v in worst.items() if not v <= tol}
    assert not bad, ", ".join(f"{k}: {v:.3e} > {tol:.0e}" for k, v in bad.items())


@pytest.mark.parametrize("backend", ["c", "casadi"])
def test_pinocchio_on_urdf_matches_robot_file(robot, backend):
    """FK, J, M, g, C, tau and every link frame, 100 seeded states, vs the generated C and CasADi."""
    _assert_within(_compare(robot, model_of(robot, backend), 100, seed=11), TOL_URDF)


def test_pinocchio_on_urdf_matches_variants(variant):
    """Offsets, twist angles off π/2, a_n != 0, base and tool transforms, both conventions."""
    _assert_within(_compare(variant, Model(variant, "casadi"), 50, seed=12), TOL_URDF)
