"""The robot-file loader: every kind of bad file gets one line naming file, joint and field,
exit code 2 from the CLI, no traceback, and nothing written."""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

import pytest

from cobot_casadi.robot import ROBOTS_DIR, RobotFileError, load_robot, parse_robot
from conftest import PYTHON

GOOD = """
name = "arm2"
dh = "standard"
gravity = [0.0, 0.0, -9.81]

[[joint]]
a = 0.3
alpha = 0.0
d = 0.1
offset = 0.0
q_min = -3.0
q_max = 3.0
mass = 2.0
com = [-0.15, 0.0, 0.0]
inertia = [0.01, 0.02, 0.02, 0.0, 0.0, 0.0]

[[joint]]
a = 0.25
alpha = 0.0
d = 0.0
offset = 0.0
q_min = -2.5
q_max = 2.5
mass = 1.0
com = [-0.1, 0.0, 0.0]
inertia = [0.005, 0.01, 0.01, 0.0, 0.0, 0.0]
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "robot.toml"
    p.write_text(text)
    return p


def test_good_file_loads(tmp_path):
    r = load_robot(write(tmp_path, GOOD))
    assert r.n == 2 and r.joints[0].a == 0.3 and r.base.xyz == (0.0, 0.0, 0.0)
    assert len(r.source_sha256) == 64


def test_armature_optional_default_zero(tmp_path):
    r = load_robot(write(tmp_path, GOOD.replace("mass = 1.0", "mass = 1.0\narmature = 0.05", 1)))
    assert r.joints[0].armature == 0.0 and r.joints[1].armature == 0.05
    assert list(r.armature) == [0.0, 0.05]


def test_shipped_robots_load():
    names = {load_robot(p).name for p in ROBOTS_DIR.glob("*.toml")}
    assert {"cobot7", "panda"} <= names


# (description, edit of GOOD, words the one-line message must contain)
BAD = [
    ("missing key", lambda s: s.replace("mass = 2.0\n", "", 1), ["joint 1", "missing key 'mass'"]),
    ("unknown key with near miss", lambda s: s.replace("mass = 2.0", "mas = 2.0", 1), ["joint 1", "unknown key 'mas'", "did you mean 'mass'"]),
    ("unknown top-level key", lambda s: s.replace('dh = "standard"', 'dh = "standard"\ngravty = 1', 1), ["top level", "'gravty'", "did you mean 'gravity'"]),
    ("wrong type", lambda s: s.replace("d = 0.1", 'd = "0.1"', 1), ["joint 1", "field 'd'", "expected a number"]),
    ("boolean is not a number", lambda s: s.replace("d = 0.1", "d = true", 1), ["joint 1", "field 'd'"]),
    ("wrong length", lambda s: s.replace("com = [-0.15, 0.0, 0.0]", "com = [-0.15, 0.0]", 1), ["joint 1", "field 'com'", "expected 3 numbers, got 2"]),
    ("wrong inertia length", lambda s: s.replace("inertia = [0.005, 0.01, 0.01, 0.0, 0.0, 0.0]", "inertia = [0.005, 0.01, 0.01]", 1), ["joint 2", "field 'inertia'", "expected 6"]),
    ("NaN", lambda s: s.replace("a = 0.25", "a = nan", 1), ["joint 2", "field 'a'", "finite"]),
    ("inf", lambda s: s.replace("q_max = 2.5", "q_max = inf", 1), ["joint 2", "field 'q_max'", "finite"]),
    ("mass zero", lambda s: s.replace("mass = 1.0", "mass = 0.0", 1), ["joint 2", "field 'mass'", "> 0"]),
    ("mass negative", lambda s: s.replace("mass = 1.0", "mass = -1.0", 1), ["joint 2", "field 'mass'"]),
    ("inertia not positive definite", lambda s: s.replace("inertia = [0.01, 0.02, 0.02", "inertia = [0.01, 0.02, -0.02", 1), ["joint 1", "field 'inertia'", "positive definite"]),
    ("inertia triangle inequality", lambda s: s.replace("inertia = [0.01, 0.02, 0.02", "inertia = [0.05, 0.02, 0.02", 1), ["joint 1", "field 'inertia'", "triangle inequality"]),
    ("q_min >= q_max", lambda s: s.replace("q_min = -2.5", "q_min = 2.5", 1), ["joint 2", "field 'q_min'", "q_max"]),
    ("unknown dh", lambda s: s.replace('dh = "standard"', 'dh = "standrd"', 1), ["top level", "field 'dh'", "did you mean 'standard'"]),
    ("zero joints", lambda s: s.split("[[joint]]")[0] + "joint = []\n", ["top level", "field 'joint'", "at least 2", "got 0"]),
    ("one joint", lambda s: "[[joint]]".join(s.split("[[joint]]")[:2]), ["top level", "field 'joint'", "at least 2", "got 1"]),
    ("no joints at all", lambda s: s.split("[[joint]]")[0], ["top level", "missing key 'joint'"]),
    ("bad base", lambda s: s.replace('dh = "standard"', 'dh = "standard"\nbase = { xyz = [0, 0], rpy = [0, 0, 0] }', 1), ["base", "field 'xyz'", "expected 3"]),
    ("bad tool key", lambda s: s.replace('dh = "standard"', 'dh = "standard"\ntool = { xzy = [0, 0, 0] }', 1), ["tool", "unknown key 'xzy'", "did you mean 'xyz'"]),
    ("name not an identifier", lambda s: s.replace('name = "arm2"', 'name = "my arm"', 1), ["top level", "field 'name'"]),
    ("not TOML", lambda s: s + "\n[[joint\n", ["not valid TOML"]),
    ("armature negative", lambda s: s.replace("mass = 1.0", "mass = 1.0\narmature = -0.1", 1), ["joint 2", "field 'armature'", ">= 0"]),
    ("armature not a number", lambda s: s.replace("mass = 2.0", "mass = 2.0\narmature = [0.1]", 1), ["joint 1", "field 'armature'", "expected a number"]),
]


@pytest.mark.parametrize("desc,edit,words", BAD, ids=[b[0] for b in BAD])
def test_bad_file_one_line_error(tmp_path, desc, edit, words):
    path = write(tmp_path, edit(GOOD))
    with pytest.raises(RobotFileError) as exc:
        load_robot(path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert msg.startswith(str(path))
    for w in words:
        assert w in msg, (w, msg)


@pytest.mark.parametrize("command", ["eval", "generate", "validate"])
def test_cli_bad_file_exit_2_no_traceback(tmp_path, command):
    path = write(tmp_path, GOOD.replace("mass = 1.0", "mass = -1.0", 1))
    out = tmp_path / "out"
    extra = {"eval": ["--q", "0.1,0.2"], "generate": ["--out", str(out)], "validate": []}[command]
    res = subprocess.run([PYTHON, "-m", "cobot_casadi.cli", command, str(path), *extra], capture_output=True, text=True)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "joint 2" in lines[0] and "'mass'" in lines[0]
    assert not out.exists()  # nothing half-written


def test_missing_file_is_one_line(tmp_path):
    res = subprocess.run([PYTHON, "-m", "cobot_casadi.cli", "eval", str(tmp_path / "nope.toml"), "--q", "0"], capture_output=True, text=True)
    assert res.returncode == 2 and "Traceback" not in res.stderr and "nope.toml" in res.stderr


def test_cobot7_encodes_the_paper_tables(cobot7):
    """Table 1 structure, Table 2 limits, Table 3 masses (the assumed values are checked elsewhere)."""
    j = cobot7.joints
    assert [x.alpha for x in j] == [math.pi / 2] * 6 + [0.0]
    assert [x.a != 0 for x in j] == [False] * 5 + [True, False]
    assert all(x.d != 0 for x in j)
    for i, x in enumerate(j):
        lo, hi = (-175, 175) if i % 2 == 0 else (5, 355)
        assert math.isclose(math.degrees(x.q_min), lo) and math.isclose(math.degrees(x.q_max), hi)
    assert [x.mass for x in j] == [4.89, 4.14, 4.12, 2.42, 2.74, 1.74, 0.33]
    printed = [(0.012, 0.01, 0.01), (0.11, 0.1, 0.007), (0.08, 0.007, 0.008), (0.04, 0.04, 0.003),
               (0.067, 0.003, 0.067), (0.00188, 0.00188, 0.00213), (0.000339, 0.000339, 0.000528)]
    for i, (x, (ix, iy, iz)) in enumerate(zip(j, printed)):
        if i in (1, 2):  # adjusted for the triangle inequality (documented in the file and README)
            assert x.inertia[1:3] == (iy, iz) and math.isclose(x.inertia[0], 0.95 * (iy + iz))
        else:
            assert x.inertia[:3] == (ix, iy, iz)
    assert 19.0 < cobot7.total_mass < 21.0


def test_parse_robot_rejects_non_table():
    with pytest.raises(RobotFileError, match="joint 1"):
        parse_robot({"name": "x", "dh": "standard", "gravity": [0, 0, -9.81], "joint": [3, 4]}, source="t.toml")
