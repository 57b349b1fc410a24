"""URDF import (issue 13): every bad URDF is one line on stderr with exit code 2 and nothing written;
the lumped chain equals Pinocchio's buildReducedModel (joint placements, inertias, frames, tool,
FK at random q) to 1e-12 for the Panda, TIAGo and UR5 of example-robot-data and to 5e-13 for seeded
random trees; the robot file written parses as TOML, reads back every float exactly and records the sha256."""
from __future__ import annotations

import hashlib
import importlib.metadata
import math
import os
import subprocess
import sys
import sysconfig
import tomllib
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from cobot_casadi.robot import RobotFileError
from cobot_casadi.robot.urdf_import import chain_to_toml, import_urdf, parse_urdf
from cobot_casadi.spatial.inertia import inertia_matrix, joint_motion
from cobot_casadi.spatial.rotations import rotation_from_roll_pitch_yaw as rotation_from_rpy
from conftest import REPO, needs_pinocchio

# The lumped chain vs Pinocchio's buildReducedModel (absolute; rounding only, deterministic: fixed files,
# seeded trees and q). The real robots' worst is a frame far out in the tree (the same 2.1e-13 as
# tests/test_urdf_exact.py's UR5 frames); the seeded random trees stay at ~1e-14.
TOL = 1e-12  # measured 2.1e-13 (TIAGo, UR5: frames and tool), 7.2e-16 (Panda)
TOL_RANDOM_TREES = 5e-13  # measured 7.5e-15 (fk), 4.9e-15 (inertia) over seeds 0..59
ERD_ROBOTS = "cmeel.prefix/share/example-robot-data/robots"


# ----------------------------------------------------------------------------- a small good URDF

def _inertial(mass="1.5", com="0.01 -0.02 0.1", rpy="0 0 0", i=("0.02", "0", "0", "0.03", "0", "0.025")) -> str:
    ixx, ixy, ixz, iyy, iyz, izz = i
    return (f'<inertial><origin xyz="{com}" rpy="{rpy}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial>')


def _joint(name, kind, parent, child, xyz="0 0 0.2", rpy="0 0 0", axis="0 0 1", limit='lower="-2" upper="2" effort="10" velocity="1"',
           extra="") -> str:
    lim = f"<limit {limit}/>" if limit is not None else ""
    ax = f'<axis xyz="{axis}"/>' if axis is not None else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/>{ax}{lim}{extra}</joint>')


def good_urdf(links: dict | None = None, joints: dict | None = None, extra: str = "", head: str = '<robot name="arm2">') -> str:
    """base -j1-> l1 -j2-> l2 -jt(fixed)-> tool, with a side branch l1 -jb-> side; ``links`` /
    ``joints`` replace entries by name (value None removes it), ``extra`` is appended."""
    L = {"base": "", "l1": _inertial(), "l2": _inertial(mass="0.8"), "tool": "", "side": _inertial(mass="0.3")}
    J = {"j1": _joint("j1", "revolute", "base", "l1"),
         "j2": _joint("j2", "revolute", "l1", "l2", xyz="0 0 0.4", rpy="1.5707963267948966 0 0"),
         "jt": _joint("jt", "fixed", "l2", "tool", xyz="0 0 0.1", axis=None, limit=None),
         "jb": _joint("jb", "revolute", "l1", "side", xyz="0.1 0 0", axis="1 0 0")}
    L.update(links or {})
    J.update(joints or {})
    body = "".join(f'<link name="{n}">{v}</link>' for n, v in L.items() if v is not None)
    body += "".join(v for v in J.values() if v is not None)
    return f'<?xml version="1.0"?>\n{head}\n{body}\n{extra}\n</robot>\n'


MIMIC = '<mimic joint="{}" multiplier="1" offset="0"/>'
XACRO_HEAD = '<robot name="arm2" xmlns:xacro="http://www.ros.org/wiki/xacro">'

# id: (urdf text, extra CLI arguments, substrings the one error line must contain)
BAD = {
    "mimic-on-chain": (good_urdf(joints={"j2": _joint("j2", "revolute", "l1", "l2", extra=MIMIC.format("j1"))}), [],
                       ["joint 'j2'", "mimic"]),
    "mimic-carried-follows-chain": (good_urdf(joints={"jb": _joint("jb", "revolute", "l1", "side", extra=MIMIC.format("j2"))}),
                                    [], ["joint 'jb'", "mimics the moving chain joint 'j2'"]),
    "floating-on-chain": (good_urdf(joints={"j2": _joint("j2", "floating", "l1", "l2", limit=None)}), [],
                          ["joint 'j2'", "floating joint on the chain"]),
    "planar-on-chain": (good_urdf(joints={"j2": _joint("j2", "planar", "l1", "l2", limit=None)}), [],
                        ["joint 'j2'", "planar joint on the chain"]),
    "floating-carried": (good_urdf(joints={"jb": _joint("jb", "floating", "l1", "side", limit=None)}), [],
                         ["joint 'jb'", "floating", "carried by link 'l1'"]),
    "tip-not-below-base": (good_urdf(), ["--base", "l2", "--tip", "side"], ["tip 'side'", "not below the base 'l2'"]),
    "unknown-base": (good_urdf(), ["--base", "bse"], ["base 'bse'", "unknown link", "did you mean 'base'"]),
    "unknown-tip": (good_urdf(), ["--tip", "tol"], ["tip 'tol'", "unknown link", "did you mean 'tool'"]),
    "missing-inertial": (good_urdf(links={"l2": ""}), [], ["link 'l2' (child of joint 'j2')", "missing <inertial>"]),
    "massless-moving-link": (good_urdf(links={"l2": _inertial(mass="0")}), [], ["link 'l2' (child of joint 'j2')", "mass 0"]),
    "point-mass-only": (good_urdf(links={"l2": "", "tool": _inertial(i=("0",) * 6)}), [],
                        ["link 'l2'", "not positive definite"]),
    "triangle-inequality": (good_urdf(links={"l2": _inertial(i=("0.01", "0", "0", "0.01", "0", "0.05"))}), [],
                            ["link 'l2'", "triangle inequality"]),
    "negative-mass": (good_urdf(links={"side": _inertial(mass="-1")}), [], ["link 'side'", "<mass>", "must be >= 0"]),
    "xacro-element": (good_urdf(head=XACRO_HEAD, extra='<xacro:property name="L" value="0.4"/>'), [],
                      ["<xacro:property>", "run xacro first"]),
    "xacro-unbound-prefix": (good_urdf(extra='<xacro:macro name="m"/>'), [], ["xacro markup", "run xacro first"]),
    "xacro-substitution": (good_urdf(joints={"j1": _joint("j1", "revolute", "base", "l1", xyz="0 0 ${L}")}), [],
                           ["attribute 'xyz'", "xacro markup", "run xacro first"]),
    "malformed-xml": ('<?xml version="1.0"?>\n<robot name="a">\n  <link name="b">\n</robot>\n', [],
                      ["line 4:3", "malformed XML", "mismatched tag"]),
    "not-a-robot": ('<?xml version="1.0"?>\n<sdf version="1.6"/>\n', [], ["<sdf>", "<robot>"]),
    "non-finite-number": (good_urdf(joints={"j1": _joint("j1", "revolute", "base", "l1", xyz="0 nan 0.3")}), [],
                          ["joint 'j1': <origin>", "attribute 'xyz'", "must be finite"]),
    "non-finite-overflow": (good_urdf(links={"l1": _inertial(mass="1e999")}), [], ["link 'l1'", "'value'", "must be finite"]),
    "unparsable-number": (good_urdf(joints={"j2": _joint("j2", "revolute", "l1", "l2", limit='lower="-2" upper="2x"')}), [],
                          ["joint 'j2': <limit>", "attribute 'upper'", "not a number"]),
    "wrong-count": (good_urdf(joints={"j2": _joint("j2", "revolute", "l1", "l2", rpy="0 0")}), [],
                    ["joint 'j2': <origin>", "attribute 'rpy'", "expected 3 numbers"]),
    "revolute-without-limit": (good_urdf(joints={"jb": _joint("jb", "revolute", "l1", "side", limit=None)}), [],
                               ["joint 'jb'", "missing <limit>"]),
    "chain-joint-without-lower": (good_urdf(joints={"j2": _joint("j2", "prismatic", "l1", "l2", limit='upper="0.3" effort="1" velocity="1"')}),
                                  [], ["joint 'j2': <limit>", "missing attribute 'lower'"]),
    "lower-above-upper": (good_urdf(joints={"j1": _joint("j1", "revolute", "base", "l1", limit='lower="1" upper="-1"')}), [],
                          ["joint 'j1': <limit>", "lower must be < upper"]),
    "unknown-link": (good_urdf(joints={"j2": _joint("j2", "revolute", "l1", "l22")}), [],
                     ["joint 'j2': <child>", "unknown link 'l22'", "did you mean"]),
    "two-parents": (good_urdf(extra=_joint("jx", "fixed", "base", "side", axis=None, limit=None)), [],
                    ["joint 'jx'", "link 'side' has two parents"]),
    "zero-axis": (good_urdf(joints={"j1": _joint("j1", "continuous", "base", "l1", axis="0 0 0", limit=None)}), [],
                  ["joint 'j1': <axis>", "zero-length axis"]),
    "unknown-joint-type": (good_urdf(joints={"jb": _joint("jb", "revolut", "l1", "side")}), [],
                           ["joint 'jb'", "unknown joint type", "did you mean 'revolute'"]),
    "no-moving-joint": (good_urdf(), ["--base", "l2", "--tip", "tool"], ["no moving joint"]),
    "lock-unknown-joint": (good_urdf(), ["--lock", "jbb=0.2"], ["lock 'jbb'", "unknown joint", "did you mean 'jb'"]),
    "lock-mimic-joint": (good_urdf(extra='<link name="s2"/>' + _joint("jm", "revolute", "l1", "s2", extra=MIMIC.format("jb"))),
                         ["--lock", "jm=0.1"], ["lock 'jm'", "lock 'jb' instead"]),
    "lock-fixed-joint": (good_urdf(), ["--lock", "jt=0.1"], ["lock 'jt'", "fixed"]),
    "lock-syntax": (good_urdf(), ["--lock", "jb"], ["--lock", "JOINT=VALUE"]),
    "lock-not-finite": (good_urdf(), ["--lock", "jb=inf"], ["--lock jb", "finite"]),
    "bad-name": (good_urdf(), ["--name", "my-arm"], ["--name", "C identifier"]),
    "missing-file": (None, [], ["cannot read the file"]),
}


def _cli(args, cwd=REPO, env=None):
    return subprocess.run([sys.executable, "-m", "cobot_casadi.cli", "import-urdf", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120, env=env)


@pytest.fixture(scope="module")
def bad_runs(tmp_path_factory):
    """Every BAD case through the CLI, run concurrently (each is a fresh interpreter)."""
    def run(case):
        text, extra, _ = BAD[case]
        folder = tmp_path_factory.mktemp(case)
        urdf = folder / "robot.urdf"
        if text is not None:
            urdf.write_text(text)
        out = folder / "out.toml"
        args = [str(urdf), "-o", str(out)]
        if "--tip" not in extra:
            args += ["--tip", "tool"]
        return case, (urdf, folder, _cli(args + extra))

    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(pool.map(run, BAD))


@pytest.mark.parametrize("case", list(BAD))
def test_bad_urdf_is_one_line_exit_2_nothing_written(bad_runs, case):
    urdf, folder, res = bad_runs[case]
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in res.stderr, res.stderr
    if not lines[0].startswith("error: --"):  # a command-line value: named by its flag instead of the file
        assert str(urdf) in lines[0], lines[0]
    for part in BAD[case][2]:
        assert part in lines[0], (part, lines[0])
    assert sorted(p.name for p in folder.iterdir()) == (["robot.urdf"] if BAD[case][0] is not None else []), "something was written"


def test_good_urdf_of_the_bad_cases_imports():
    """The base text of BAD imports (so each case fails for its one edit), and the xacro namespace
    declaration alone (xacro leaves it in its output) is no xacro markup."""
    for head in ('<robot name="arm2">', XACRO_HEAD):
        chain = parse_urdf(good_urdf(head=head), tip="tool", source="good.urdf")
        assert [j.name for j in chain.joints] == ["j1", "j2"]
        assert chain.lumped == ("side -> l1 (held: jb = 0.0)",)
        assert [(f.name, f.link) for f in chain.frames] == [("base", 0), ("l1", 1), ("l2", 2), ("tool", 2)]


def test_moving_link_without_own_inertial_takes_the_lumped_bodies():
    """Rule: a moving link without <inertial> is accepted when bodies rigidly attached to it give it
    a positive-definite inertia (with a warning); with nothing attached it is an error."""
    chain = parse_urdf(good_urdf(links={"l2": "", "tool": _inertial(mass="0.7", com="0.1 0 0")}), tip="tool")
    mass, com, _ = chain.joints[1].inertial
    assert mass == 0.7 and np.allclose(com, [0.1, 0, 0.1], atol=1e-15)
    assert any("'l2' has no <inertial>" in w for w in chain.warnings)
    with pytest.raises(RobotFileError, match=r"link 'l2' \(child of joint 'j2'\): missing <inertial>"):
        parse_urdf(good_urdf(links={"l2": ""}), tip="l2")


def test_right_angles_are_exact_and_gimbal_lock_accurate():
    """rpy = π/2 printed to 16 digits composes to exact 0/±1 entries; a pitch of 1.57079632679
    (5e-12 from π/2, as in TIAGo's URDF) is kept to rounding, not snapped to the gimbal-lock branch."""
    text = good_urdf(joints={"jt": _joint("jt", "fixed", "l2", "tool", rpy="1.5707963267948966 0 1.5707963267948966",
                                          axis=None, limit=None)})
    text = text.replace('<link name="tool"></link>', '<link name="tool"></link><link name="t2"></link>')
    text = text.replace("</robot>", _joint("jt2", "fixed", "tool", "t2", xyz="0 0 0", rpy="-1.5707963267948966 0 0",
                                           axis=None, limit=None) + "</robot>")
    chain = parse_urdf(text, tip="t2")
    R = rotation_from_rpy(chain.tool.rpy)
    assert set(np.unique(R)) <= {-1.0, 0.0, 1.0}
    near = (1.57079632679, -1.57079632679, 0.0)
    chain = parse_urdf(good_urdf(joints={"jt": _joint("jt", "fixed", "l2", "tool", rpy=" ".join(map(repr, near)), axis=None,
                                                      limit=None)}), tip="tool")
    assert np.abs(rotation_from_rpy(chain.tool.rpy) - rotation_from_rpy(near)).max() < 1e-15


def test_dropped_parts_may_hold_anything_and_locks_without_effect_warn():
    """Floating joints and mimic followers of chain joints hanging from the base are dropped with
    their bodies, no error; a lock that holds nothing of the chain and one outside the joint's
    limits are warnings."""
    extra = ('<link name="free">' + _inertial() + '</link><link name="m">' + _inertial() + "</link>"
             + _joint("jf", "floating", "base", "free", limit=None)
             + _joint("jm", "revolute", "base", "m", extra=MIMIC.format("j1")))
    chain = parse_urdf(good_urdf(extra=extra), tip="tool", locks={"jb": 2.5})
    assert chain.dropped == ("free (carried by the base 'base', 1.5 kg)", "m (carried by the base 'base', 1.5 kg)")
    assert any("'jb' held at 2.5, outside its limits" in w for w in chain.warnings)
    chain = parse_urdf(good_urdf(extra=extra), tip="tool", locks={"j1": 0.3}, base="l1")
    assert [j.name for j in chain.joints] == ["j2"] and any("lock 'j1': holds nothing" in w for w in chain.warnings)


def test_mimic_follower_held_at_its_leaders_value():
    extra = '<link name="s2">' + _inertial(mass="0.2", com="0 0.05 0") + "</link>" + _joint(
        "jm", "prismatic", "l1", "s2", xyz="0 0 0", axis="0 1 0", extra='<mimic joint="jb" multiplier="-2" offset="0.01"/>')
    chain = parse_urdf(good_urdf(extra=extra), tip="tool", locks={"jb": 0.05})
    assert dict(chain.locked) == {"jb": 0.05, "jm": -2 * 0.05 + 0.01}


# ----------------------------------------------------------------------------- Pinocchio's reduced model

def erd_robot(relpath: str) -> Path:
    dirs = []
    try:
        dirs.append(Path(importlib.metadata.distribution("example-robot-data").locate_file("")))
    except importlib.metadata.PackageNotFoundError:
        pass
    dirs += [Path(sysconfig.get_paths()[k]) for k in ("purelib", "platlib")]
    for d in dirs:
        if (d / ERD_ROBOTS / relpath).is_file():
            return d / ERD_ROBOTS / relpath
    pytest.skip(f"example-robot-data's {relpath} not installed")


def held_values(urdf_text: str, locks: dict) -> dict[str, float]:
    """Every joint's held value as the test reads the URDF: the lock, else 0; a mimic follower
    multiplier * leader + offset."""
    root = ET.fromstring(urdf_text)
    out = {}
    for j in root.findall("joint"):
        m = j.find("mimic")
        if m is None:
            out[j.get("name")] = locks.get(j.get("name"), 0.0)
    for j in root.findall("joint"):
        m = j.find("mimic")
        if m is not None:
            out[j.get("name")] = float(m.get("multiplier", 1)) * out[m.get("joint")] + float(m.get("offset", 0))
    return out


def _se3(pin, pose):
    return pin.SE3(rotation_from_rpy(pose.rpy), np.array(pose.xyz))


def _q_of(pin, model, values: dict, default) -> np.ndarray:
    q = pin.neutral(model)
    for jid in range(1, model.njoints):
        jm = model.joints[jid]
        v = values.get(model.names[jid], default)
        if jm.nq == 2:
            q[jm.idx_q:jm.idx_q + 2] = (math.cos(v), math.sin(v))
        elif jm.nq == 1:
            q[jm.idx_q] = v
    return q


def compare_with_pinocchio(urdf_text: str, chain, locks: dict, rng) -> dict[str, float]:
    """The worst differences between ``chain`` and Pinocchio's full URDF model reduced by locking
    every joint not in ``chain`` at the test's held values."""
    import pinocchio as pin  # optional (PyPI `pin`): only the tests marked `pinocchio` use it

    full = pin.buildModelFromXML(urdf_text)
    values = held_values(urdf_text, locks)
    names = [j.name for j in chain.joints]
    q_ref = _q_of(pin, full, values, 0.0)
    lock_ids = [jid for jid in range(1, full.njoints) if full.names[jid] not in names]
    red = pin.buildReducedModel(full, lock_ids, q_ref)
    assert list(red.names)[1:] == names
    data = full.createData()
    pin.framesForwardKinematics(full, data, q_ref)
    oMb = data.oMf[full.getFrameId(chain.root, pin.FrameType.BODY)]
    err = dict.fromkeys(("placement", "mass", "com", "inertia", "frames", "tool", "fk"), 0.0)
    for k, j in enumerate(chain.joints, start=1):
        ours = _se3(pin, j.origin) if k > 1 else oMb * _se3(pin, j.origin)
        err["placement"] = max(err["placement"], np.abs(red.jointPlacements[k].homogeneous - ours.homogeneous).max())
        I = red.inertias[k]
        mass, com, six = j.inertial
        err["mass"] = max(err["mass"], abs(I.mass - mass) / max(1.0, I.mass))
        err["com"] = max(err["com"], np.abs(I.lever - np.array(com)).max())
        err["inertia"] = max(err["inertia"], np.abs(I.inertia - inertia_matrix(six)).max())
    for f in chain.frames:
        fr = red.frames[red.getFrameId(f.name, pin.FrameType.BODY)]
        assert fr.parentJoint == f.link, (f.name, fr.parentJoint, f.link)
        ours = _se3(pin, f.origin) if f.link > 0 else oMb * _se3(pin, f.origin)
        err["frames"] = max(err["frames"], np.abs(fr.placement.homogeneous - ours.homogeneous).max())
    tip = red.frames[red.getFrameId(chain.tip, pin.FrameType.BODY)]
    assert tip.parentJoint == chain.n
    err["tool"] = np.abs(tip.placement.homogeneous - _se3(pin, chain.tool).homogeneous).max()
    # FK of every joint frame at random q: the axes and joint types too
    rdata = red.createData()
    for _ in range(5):
        qv = {j.name: rng.uniform(-2.0, 2.0) for j in chain.joints}
        pin.forwardKinematics(red, rdata, _q_of(pin, red, qv, 0.0))
        T = oMb.homogeneous
        for k, j in enumerate(chain.joints, start=1):
            R, p = joint_motion(j.type, j.axis, qv[j.name])
            M = np.eye(4)
            M[:3, :3], M[:3, 3] = R, p
            T = T @ _se3(pin, j.origin).homogeneous @ M
            err["fk"] = max(err["fk"], np.abs(rdata.oMi[k].homogeneous - T).max())
    return {k: float(v) for k, v in err.items()}


REAL_ROBOTS = {
    # the hand and both fingers (finger 2 mimics finger 1) beyond the tip are carried by link 7
    "panda": ("panda_description/urdf/panda.urdf", "panda_link0", "panda_link8", {"panda_finger_joint1": 0.013}, 7, 3),
    # the head (two revolute joints) rides on the lift column, the 5-finger hand on link 7
    "tiago": ("tiago_description/robots/tiago.urdf", "base_link", "arm_tool_link", {"head_1_joint": 0.4, "head_2_joint": -0.3,
                                                                                    "hand_index_joint": 0.5}, 8, 50),
    "tiago-from-lift": ("tiago_description/robots/tiago.urdf", "torso_lift_link", "arm_7_link", {"torso_lift_joint": 0.2}, 7, 42),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "world", "tool0", {}, 6, 0),
}


@needs_pinocchio
@pytest.mark.parametrize("case", list(REAL_ROBOTS))
def test_lumping_equals_pinocchio_reduced_model(case):
    rel, base, tip, locks, n, n_lumped = REAL_ROBOTS[case]
    path = erd_robot(rel)
    chain = import_urdf(path, tip=tip, base=base, locks=locks)
    assert (chain.n, len(chain.lumped)) == (n, n_lumped), chain.lumped
    err = compare_with_pinocchio(path.read_text(), chain, locks, np.random.default_rng(13))
    assert max(err.values()) < TOL, err


# ----------------------------------------------------------------------------- seeded random trees

class RandomTree:
    """A random URDF: an optional part above the base (moving joints too), a chain of 1-6 moving
    joints with fixed (and sometimes a locked revolute) joints in between and after it, and branches
    of fixed/revolute/continuous/prismatic joints (one sometimes a mimic) hanging from every part;
    arbitrary axes and origins, off-axis CoMs, full inertia tensors."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)
        self.links: dict[str, str] = {}
        self.joints: list[str] = []
        self.kinds: dict[str, str] = {}
        self.locks: dict[str, float] = {}
        self._n = 0
        self.build()

    def num(self, lo, hi, k=1) -> str:
        return " ".join(repr(float(x)) for x in self.rng.uniform(lo, hi, k))

    def rpy(self) -> str:
        r = self.rng.random()
        if r < 0.3:
            return " ".join(self.rng.choice(["0", "1.5707963267948966", "-1.5707963267948966", "3.141592653589793"], 3))
        return "0 0 0" if r < 0.4 else self.num(-math.pi, math.pi, 3)

    def axis(self) -> str:
        if self.rng.random() < 0.4:
            return self.rng.choice(["1 0 0", "0 1 0", "0 0 1", "0 0 -1", "0 -1 0"])
        return self.num(-1.0, 1.0, 3)

    def inertial(self) -> str:
        a, b = self.rng.uniform(0.005, 0.05, 2)
        c = self.rng.uniform(abs(a - b) + 1e-3, a + b - 1e-3)
        R = rotation_from_rpy(self.rng.uniform(-math.pi, math.pi, 3))
        I = R @ np.diag([a, b, c]) @ R.T
        i = {"ixx": I[0, 0], "ixy": I[0, 1], "ixz": I[0, 2], "iyy": I[1, 1], "iyz": I[1, 2], "izz": I[2, 2]}
        return (f'<inertial><origin xyz="{self.num(-0.1, 0.1, 3)}" rpy="{self.rpy()}"/>'
                f'<mass value="{self.num(0.1, 3.0)}"/><inertia ' + " ".join(f'{k}="{float(v)!r}"' for k, v in i.items()) + "/></inertial>")

    def link(self, name: str, p_inertial: float) -> str:
        self.links[name] = self.inertial() if self.rng.random() < p_inertial else ""
        return name

    def joint(self, kind: str, parent: str, child: str, prefix="j", mimic: str | None = None) -> str:
        self._n += 1
        name = f"{prefix}{self._n}_{kind[:3]}"
        limit = ""
        if kind in ("revolute", "prismatic"):
            lo, hi = (-2.5, 2.5) if kind == "revolute" else (-0.3, 0.3)
            limit = f'<limit lower="{lo}" upper="{hi}" effort="{self.num(1, 100)}" velocity="{self.num(0.5, 3)}"/>'
        elif kind == "continuous":
            limit = f'<limit effort="{self.num(1, 100)}" velocity="{self.num(0.5, 3)}"/>'
        extra = f'<mimic joint="{mimic}" multiplier="{self.num(-2, 2)}" offset="{self.num(-0.1, 0.1)}"/>' if mimic else ""
        ax = f'<axis xyz="{self.axis()}"/>' if kind != "fixed" and self.rng.random() < 0.9 else ""  # else URDF's default x
        self.joints.append(f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                           f'<origin xyz="{self.num(-0.3, 0.3, 3)}" rpy="{self.rpy()}"/>{ax}{limit}{extra}</joint>')
        self.kinds[name] = kind
        return name

    def branch(self, parent: str, tag: str) -> None:
        for d in range(int(self.rng.integers(1, 4))):
            kind = self.rng.choice(["fixed", "revolute", "continuous", "prismatic"])
            child = self.link(f"{tag}_b{self._n}_{d}", 0.7)
            jn = self.joint(kind, parent, child, prefix="b")
            if kind != "fixed":
                self.branch_joints.append(jn)
            if kind != "fixed" and self.rng.random() < 0.7:
                hi = 0.3 if kind == "prismatic" else 2.5
                self.locks[jn] = float(self.rng.uniform(-hi, hi))
            parent = child

    def build(self) -> None:
        rng = self.rng
        self.branch_joints: list[str] = []
        parts = [self.link("world", 0.5)]
        self.base = "world"
        if rng.random() < 0.6:  # something above the base
            pre = self.link("pre", 0.8)
            kind = rng.choice(["fixed", "revolute", "prismatic"])
            above = self.joint(kind, "world", pre, prefix="a")
            if kind != "fixed":  # held off zero: the base then sits at a non-trivial pose in Pinocchio's world
                self.locks[above] = float(rng.uniform(-0.3, 0.3))
            self.base = self.link("base", 0.8)
            self.joint("fixed", pre, self.base, prefix="a")
            parts += [pre, self.base]
        cur = self.base
        for i in range(int(rng.integers(1, 7))):
            for k in range(int(rng.integers(0, 3))):
                f = self.link(f"c{i}_f{k}", 0.5)
                self.joint("fixed", cur, f)
                parts.append(f)
                cur = f
            if rng.random() < 0.15:  # a revolute chain joint the import is asked to lock
                f = self.link(f"c{i}_locked", 0.5)
                self.locks[self.joint("revolute", cur, f)] = float(rng.uniform(-2, 2))
                parts.append(f)
                cur = f
            child = self.link(f"L{i + 1}", 0.85)
            self.joint(rng.choice(["revolute", "continuous", "prismatic"]), cur, child)
            if not self.links[child]:  # no inertial of its own: a body rigidly attached gives it one
                self.joint("fixed", child, self.link(f"L{i + 1}_mass", 1.0))
            parts.append(child)
            cur = child
        for k in range(int(rng.integers(0, 3))):
            f = self.link(f"tip_f{k}", 0.5)
            self.joint("fixed", cur, f)
            parts.append(f)
            cur = f
        self.tip = cur
        for part in parts:
            if rng.random() < 0.5:
                self.branch(part, part)
        movers = [j for j in self.branch_joints if j not in self.locks]
        leaders = [j for j in self.branch_joints if j in self.locks]
        if movers and leaders and rng.random() < 0.6:  # a mimic follower of another branch joint
            follower = movers[0]
            leader = leaders[int(rng.integers(len(leaders)))]
            if follower != leader:
                for k, text in enumerate(self.joints):
                    if f'name="{follower}"' in text:
                        mimic = f'<mimic joint="{leader}" multiplier="{self.num(-2, 2)}" offset="{self.num(-0.1, 0.1)}"/>'
                        self.joints[k] = text.replace("</joint>", mimic + "</joint>")

    def text(self) -> str:
        order = list(self.links.items())
        self.rng.shuffle(order)  # the file order of links does not matter
        body = "".join(f'<link name="{n}">{v}</link>' for n, v in order) + "".join(self.joints)
        return f'<?xml version="1.0"?>\n<robot name="random">\n{body}\n</robot>\n'


SEEDS = range(60)


@needs_pinocchio
def test_random_trees_equal_pinocchio_reduced_model():
    worst = dict.fromkeys(("placement", "mass", "com", "inertia", "frames", "tool", "fk"), 0.0)
    n_lumped = n_held = n_mimic = 0
    for seed in SEEDS:
        tree = RandomTree(seed)
        text = tree.text()
        chain = parse_urdf(text, tip=tree.tip, base=tree.base, locks=tree.locks, source=f"random-{seed}.urdf")
        err = compare_with_pinocchio(text, chain, tree.locks, np.random.default_rng(seed))
        assert max(err.values()) < TOL_RANDOM_TREES, (seed, err)
        worst = {k: max(worst[k], err[k]) for k in worst}
        n_lumped += len(chain.lumped)
        n_held += len(chain.locked)
        n_mimic += sum(1 for j in tree.joints if "<mimic" in j and j.split('"')[1] in dict(chain.locked))
    # the trees do exercise lumping, held joints and held mimic followers
    assert n_lumped > 3 * len(SEEDS) and n_held > len(SEEDS) and n_mimic > 5, (n_lumped, n_held, n_mimic)
    print(f"random trees: worst |Pinocchio - import| {worst}")


# ----------------------------------------------------------------------------- the robot file

def test_chain_to_toml_reads_back_exactly(tmp_path):
    path = tmp_path / "robot.urdf"
    tree = RandomTree(7)
    path.write_text(tree.text())
    chain = import_urdf(path, tip=tree.tip, base=tree.base, locks=tree.locks)
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    assert chain.sha256 == sha
    text = chain_to_toml(chain, "random7", str(path), sha)
    data = tomllib.loads(text)
    assert f"# sha256: {sha}" in text.splitlines()[:4] and f"# source: {path}" in text
    assert data["name"] == "random7" and data["root"] == chain.root
    assert [j["name"] for j in data["joint"]] == [j.name for j in chain.joints]
    for t, j in zip(data["joint"], chain.joints):
        assert (tuple(t["origin"]["xyz"]), tuple(t["origin"]["rpy"]), tuple(t["axis"])) == (j.origin.xyz, j.origin.rpy, j.axis)
        assert (t["mass"], tuple(t["com"]), tuple(t["inertia"])) == j.inertial  # exact: repr() floats
        assert (t.get("q_min"), t.get("q_max"), t.get("qd_max"), t.get("tau_max")) == (j.q_min, j.q_max, j.qd_max, j.tau_max)
    assert [(f["name"], f["link"], tuple(f["origin"]["xyz"]), tuple(f["origin"]["rpy"])) for f in data["frame"]] == \
           [(f.name, f.link, f.origin.xyz, f.origin.rpy) for f in chain.frames]
    assert (tuple(data["tool"]["xyz"]), tuple(data["tool"]["rpy"])) == chain.tool


def test_cli_writes_the_robot_file(tmp_path):
    """Default output NAME.toml in the current folder (NAME: the URDF's robot name as a C identifier),
    the joint list and the lumped bodies printed."""
    path = tmp_path / "two arm.urdf"
    path.write_text(good_urdf().replace('name="arm2"', 'name="arm-2"'))
    env = dict(os.environ, PYTHONPATH=str(REPO))
    res = _cli([str(path), "--tip", "tool", "--lock", "jb=0.25"], cwd=tmp_path, env=env)
    assert res.returncode == 0, res.stderr
    out = tmp_path / "arm_2.toml"
    assert out.is_file()
    text = out.read_text()
    chain = import_urdf(path, tip="tool", locks={"jb": 0.25})
    assert text == chain_to_toml(chain, "arm_2", str(path), hashlib.sha256(path.read_bytes()).hexdigest())
    assert "side -> l1 (held: jb = 0.25)" in res.stdout and "j2" in res.stdout and "wrote" in res.stdout
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask  # as open() would create it, not mkstemp's 0600
