"""The robot-file loader: every kind of bad file gets one line naming file, joint and field,
exit code 2 from the CLI, no traceback, and nothing written."""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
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
    assert r.n == 2 and r.dh_rows[0].a == 0.3 and r.base.xyz == (0.0, 0.0, 0.0)
    assert r.joints[1].origin.xyz == (0.3, 0.0, 0.1) and r.joints[0].type == "revolute"  # F_1 = Tz(d_1) Tx(a_1)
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
    ("zero joints", lambda s: s.split("[[joint]]")[0] + "joint = []\n", ["top level", "field 'joint'", "one or more"]),
    ("no joints at all", lambda s: s.split("[[joint]]")[0], ["top level", "missing key 'joint'"]),
    ("bad base", lambda s: s.replace('dh = "standard"', 'dh = "standard"\nbase = { xyz = [0, 0], rpy = [0, 0, 0] }', 1), ["base", "field 'xyz'", "expected 3"]),
    ("bad tool key", lambda s: s.replace('dh = "standard"', 'dh = "standard"\ntool = { xzy = [0, 0, 0] }', 1), ["tool", "unknown key 'xzy'", "did you mean 'xyz'"]),
    ("name not an identifier", lambda s: s.replace('name = "arm2"', 'name = "my arm"', 1), ["top level", "field 'name'"]),
    ("not TOML", lambda s: s + "\n[[joint\n", ["not valid TOML"]),
    ("armature negative", lambda s: s.replace("mass = 1.0", "mass = 1.0\narmature = -0.1", 1), ["joint 2", "field 'armature'", ">= 0"]),
    ("armature not a number", lambda s: s.replace("mass = 2.0", "mass = 2.0\narmature = [0.1]", 1), ["joint 1", "field 'armature'", "expected a number"]),
    # values no physical robot has
    ("length 1e308", lambda s: s.replace("a = 0.3", "a = 1e308", 1), ["joint 1", "field 'a'", "within ±100 m"]),
    ("limit 1e308", lambda s: s.replace("q_max = 3.0", "q_max = 1e308", 1), ["joint 1", "field 'q_max'", "within ±6.28"]),
    ("alpha 1.6e6 rad", lambda s: s.replace("alpha = 0.0", "alpha = 1.6e6", 1), ["joint 1", "field 'alpha'", "rad"]),
    ("offset in degrees", lambda s: s.replace("offset = 0.0", "offset = 90.0", 1), ["joint 1", "field 'offset'", "rad"]),
    ("mass 1e9 kg", lambda s: s.replace("mass = 2.0", "mass = 1e9", 1), ["joint 1", "field 'mass'", "at most"]),
    ("huge com", lambda s: s.replace("com = [-0.15, 0.0, 0.0]", "com = [-150.0, 0.0, 0.0]", 1), ["joint 1", "field 'com'", "within ±100 m"]),
    ("huge inertia", lambda s: s.replace("inertia = [0.01, 0.02, 0.02", "inertia = [1e9, 1e9, 1e9", 1), ["joint 1", "field 'inertia'", "within"]),
    ("gravity 1e3", lambda s: s.replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -1e3]", 1), ["top level", "field 'gravity'"]),
    ("qd_max 1e9", lambda s: s.replace("mass = 2.0", "mass = 2.0\nqd_max = 1e9", 1), ["joint 1", "field 'qd_max'", "at most"]),
    ("base rpy in degrees", lambda s: s.replace('dh = "standard"', 'dh = "standard"\nbase = { rpy = [0, 0, 90] }', 1), ["base", "field 'rpy'", "rad"]),
]

GENERAL = """
name = "slider"
root = "floor"

[[joint]]
name = "turn"
type = "continuous"
link = "turntable"
origin = { xyz = [0.0, 0.0, 0.1], rpy = [0.0, 0.0, 0.0] }
axis = [0.0, 0.0, 1.0]
mass = 2.0
com = [0.0, 0.0, 0.05]
inertia = [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]

[[joint]]
name = "slide"
type = "prismatic"
link = "carriage"
origin = { xyz = [0.2, 0.0, 0.1], rpy = [1.5707963267948966, 0.0, 0.0] }
axis = [1.0, 1.0, 0.0]
q_min = -0.3
q_max = 0.3
mass = 1.0
com = [0.0, 0.02, 0.0]
inertia = [0.005, 0.004, 0.003, 0.0001, 0.0, 0.0]
"""

BAD_GENERAL = [
    ("unknown type", lambda s: s.replace('type = "prismatic"', 'type = "prismatc"', 1), ["joint 2", "field 'type'", "did you mean 'prismatic'"]),
    ("limits on a continuous joint", lambda s: s.replace('type = "continuous"', 'type = "continuous"\nq_min = -1.0', 1), ["joint 1", "field 'q_min'", "continuous"]),
    ("no limits on a prismatic joint", lambda s: s.replace("q_min = -0.3\n", "", 1), ["joint 2", "missing key 'q_min'"]),
    ("prismatic limit 1e3 m", lambda s: s.replace("q_max = 0.3", "q_max = 1e3", 1), ["joint 2", "field 'q_max'", "m"]),
    ("zero axis", lambda s: s.replace("axis = [1.0, 1.0, 0.0]", "axis = [0.0, 0.0, 0.0]", 1), ["joint 2", "field 'axis'", "non-zero"]),
    ("origin xyz 1e6", lambda s: s.replace("xyz = [0.2, 0.0, 0.1]", "xyz = [1e6, 0.0, 0.1]", 1), ["joint 2: origin", "field 'xyz'"]),
    ("repeated joint name", lambda s: s.replace('name = "slide"', 'name = "turn"', 1), ["top level", "unique", "turn"]),
    ("frame on a missing link", lambda s: s + '\n[[frame]]\nname = "cam"\nlink = 3\n', ["frame 1", "field 'link'", "0..2"]),
]


@pytest.mark.parametrize("desc,edit,words", BAD_GENERAL, ids=[b[0] for b in BAD_GENERAL])
def test_bad_general_file_one_line_error(tmp_path, desc, edit, words):
    path = write(tmp_path, edit(GENERAL))
    with pytest.raises(RobotFileError) as exc:
        load_robot(path)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(str(path))
    for w in words:
        assert w in msg, (w, msg)


def test_general_file_loads(tmp_path):
    r = load_robot(write(tmp_path, GENERAL))
    assert [j.type for j in r.joints] == ["continuous", "prismatic"] and r.dh is None
    assert np.allclose(np.linalg.norm(r.joints[1].axis), 1.0)  # normalised on load
    assert list(r.q_min) == [-math.inf, -0.3] and list(r.continuous) == [True, False]
    assert r.frame_names == ["floor", "turntable", "carriage", "tool"]  # the default frames: root and links
    assert r.skeleton == (0, 1, 2, 3)


def test_one_joint_robot_keeps_array_shapes(tmp_path):
    """A pendulum (n = 1): every Python output keeps its array shape (M 1x1, J 6x1, g of length 1)."""
    from cobot_casadi.runtime import Model

    pendulum = "[[joint]]".join(GOOD.split("[[joint]]")[:2]).replace('name = "arm2"', 'name = "pendulum"')
    robot = load_robot(write(tmp_path, pendulum))
    m = Model(robot, "casadi")
    q, qd = np.array([0.4]), np.array([0.3])
    T, J = m.fk_jac(q)
    assert T.shape == (4, 4) and J.shape == (6, 1)
    assert m.mass(q).shape == (1, 1) and m.gravity(q).shape == (1,) and m.coriolis(q, qd).shape == (1, 1)
    assert m.inverse_dynamics(q, qd, qd).shape == (1,) and m.forward_dynamics(q, qd, qd).shape == (1,)
    ke, pe = m.energy(q, qd)
    assert isinstance(ke, float) and isinstance(pe, float)
    # its axis is vertical (standard DH, z up): gravity does no work, and M is the inertia about the
    # axis, I_zz + m (a/2)² for the CoM half-way along a = 0.3 m
    assert m.gravity(q)[0] == 0.0
    assert abs(m.mass(q)[0, 0] - (0.02 + 2.0 * 0.15 ** 2)) < 1e-15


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
    j, rows = cobot7.joints, cobot7.dh_rows
    assert [x.alpha for x in rows] == [math.pi / 2] * 6 + [0.0]
    assert [x.a != 0 for x in rows] == [False] * 5 + [True, False]
    assert all(x.d != 0 for x in rows)
    for i, x in enumerate(j):
        lo, hi = (-175, 175) if i % 2 == 0 else (5, 355)
        assert math.isclose(math.degrees(x.q_min), lo) and math.isclose(math.degrees(x.q_max), hi)
    assert [x.mass for x in j] == [4.89, 4.14, 4.12, 2.42, 2.74, 1.74, 0.33]
    printed = [(0.012, 0.01, 0.01), (0.11, 0.1, 0.007), (0.08, 0.007, 0.008), (0.04, 0.04, 0.003),
               (0.067, 0.003, 0.067), (0.00188, 0.00188, 0.00213), (0.000339, 0.000339, 0.000528)]
    for i, (x, (ix, iy, iz)) in enumerate(zip(rows, printed)):
        if i in (1, 2):  # adjusted for the triangle inequality (documented in the file and README)
            assert x.inertia[1:3] == (iy, iz) and math.isclose(x.inertia[0], 0.95 * (iy + iz))
        else:
            assert x.inertia[:3] == (ix, iy, iz)
    assert 19.0 < cobot7.total_mass < 21.0


def test_parse_robot_rejects_non_table():
    with pytest.raises(RobotFileError, match="joint 1"):
        parse_robot({"name": "x", "dh": "standard", "gravity": [0, 0, -9.81], "joint": [3, 4]}, source="t.toml")
