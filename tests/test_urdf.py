"""URDF export: urdfdom's check_urdf accepts it, and Pinocchio loading it computes the robot file's
own FK, J, M, g, C (and every link frame) to 1e-12 — for every shipped robot and for variants with
joint offsets, non-right twist angles and base/tool transforms in both DH conventions."""
from __future__ import annotations

import shutil
import tomllib
import xml.etree.ElementTree as ET

import pytest

from cobot_casadi.cli.main import main as cli_main
from cobot_casadi.runtime import Model
from cobot_casadi.robot import ROBOTS_DIR, Robot, load_robot, parse_robot, shipped_robots
from cobot_casadi.integrations.urdf_export import (TOL_URDF, check_urdf, compare_with_pinocchio, frame_links, link_names,
                                                   tool_link, urdf_root, urdf_text)
from conftest import model_of, needs_pinocchio

CHECK_URDF = shutil.which("check_urdf")


def _variant(base_file: str, edit) -> Robot:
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
    ok, out = check_urdf(urdf_text(robot))
    assert ok, out
    # the tree check_urdf prints: the chain's links in order, each frame link and the tool hanging off them
    printed = [line.split(":")[1].strip() for line in out.splitlines() if line.strip().startswith("child(")]
    root = urdf_root(robot)
    assert f"root Link: {root} has" in out
    assert [name for name in printed if name in link_names(robot)] == [x for x in link_names(robot) if x != root]
    assert set(printed) == (set(link_names(robot)) | set(frame_links(robot))) - {root}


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
    assert links == link_names(robot) + [f"dh{i}" for i in range(robot.n + 1)] + ["tool"]  # a DH robot's frames
    joints = root.findall("joint")
    moving = [el for el in joints if el.get("type") != "fixed"]
    assert [el.get("name") for el in moving] == [j.name for j in robot.joints]
    assert [el.get("type") for el in joints].count("fixed") == robot.n + 2  # dh0..dhn and the tool
    tool = [el for el in joints if el.find("child").get("link") == tool_link(robot)]
    assert len(tool) == 1 and tool[0].get("type") == "fixed" and tool[0].find("parent").get("link") == link_names(robot)[-1]
    for el, j in zip(moving, robot.joints):
        lim = el.find("limit")
        assert float(lim.get("lower")) == j.q_min and float(lim.get("upper")) == j.q_max
        assert float(lim.get("velocity")) == j.qd_max and float(lim.get("effort")) == j.tau_max
    for name, j in zip(link_names(robot)[1:], robot.joints):
        link = root.find(f"link[@name='{name}']")
        inertial = link.find("inertial")
        assert float(inertial.find("mass").get("value")) == j.mass
        I = inertial.find("inertia")
        assert [float(I.get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")] == list(j.inertial.inertia)
        assert len(link.findall("visual")) >= 1  # the joint (plus the segments of non-zero length)


def test_deterministic_across_processes(robot):
    """The same text from a fresh interpreter with another hash seed (no dict/set order leaks in)."""
    import subprocess

    from conftest import PYTHON, REPO

    code = (f"from cobot_casadi.robot import load_robot; from cobot_casadi.integrations.urdf_export import urdf_text; "
            f"import sys; sys.stdout.write(urdf_text(load_robot({robot.source!r})))")
    out = subprocess.run([PYTHON, "-c", code], cwd=REPO, capture_output=True, text=True, check=True,
                         env={**__import__("os").environ, "PYTHONHASHSEED": "12345"}).stdout
    assert out == urdf_text(robot)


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


# TOL_URDF (1e-12, absolute) is the `urdf --check` bound for any robot; on the shipped robots and the
# variants below (deterministic: seeded states) each quantity is also held to ~30-100x its measured worst.
TOL_URDF_SHIPPED = {
    "T": 5e-14,  # measured 9.4e-16 (shipped), 1.6e-15 (variants)
    "J": 5e-14,  # measured 8.5e-16 (shipped), 1.7e-15 (variants)
    "link frames": 5e-14,  # measured 9.4e-16 (shipped), 1.7e-15 (variants)
    "M": 5e-13,  # measured 3.6e-15 (shipped), 4.4e-15 (variants)
    "C": 5e-13,  # measured 5.8e-15 (shipped), 1.2e-14 (variants)
    "g": TOL_URDF,  # N m, values ~1e2: measured 2.8e-14 (shipped), 8.5e-14 (variants)
    "tau": TOL_URDF,  # N m: measured 2.8e-14 (shipped), 1.3e-13 (variants)
    "q limits": 0.0,  # the limits are written with repr and read back: measured 0
}


def _assert_within(worst, tol):
    tol_of = tol if isinstance(tol, dict) else dict.fromkeys(worst, tol)
    bad = {k: v for k, v in worst.items() if not v <= tol_of[k]}
    assert not bad, ", ".join(f"{k}: {v:.3e} > {tol_of[k]:.0e}" for k, v in bad.items())


@needs_pinocchio
@pytest.mark.parametrize("backend", ["c", "casadi"])
def test_pinocchio_on_urdf_matches_robot_file(robot, backend):
    """FK, J, M, g, C, tau and every link frame, 100 seeded states, vs the generated C and CasADi."""
    worst = compare_with_pinocchio(robot, model_of(robot, backend), 100, seed=11)
    _assert_within(worst, TOL_URDF)
    _assert_within(worst, TOL_URDF_SHIPPED)


@needs_pinocchio
def test_pinocchio_on_urdf_matches_variants(variant):
    """Offsets, twist angles off π/2, a_n != 0, base and tool transforms, both conventions."""
    worst = compare_with_pinocchio(variant, Model(variant, "casadi"), 50, seed=12)
    _assert_within(worst, TOL_URDF)
    _assert_within(worst, TOL_URDF_SHIPPED)


@needs_pinocchio
def test_cli_urdf_check(tmp_path, capsys):
    """`cobot-casadi urdf --check`: check_urdf (if installed) and the Pinocchio comparison, exit 0."""
    out = tmp_path / "panda.urdf"
    assert cli_main(["urdf", str(ROBOTS_DIR / "panda.toml"), "-o", str(out), "--check", "--states", "5"]) == 0
    text = capsys.readouterr().out
    assert "Pinocchio on the URDF vs generated C, 5 seeded states" in text and "FAILED" not in text
    if CHECK_URDF:
        assert "check_urdf: accepted" in text
