"""The independent reference of the URDF import (tests/pinocchio_urdf.py, Pinocchio's own URDF parser)
validated against itself, and the random URDF chains it is run on (tests/urdf_random.py) checked for
what they are meant to exercise. These run now; tests/test_urdf_exact.py compares load_urdf with it."""
from __future__ import annotations

import math
import shutil
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from urdf_random import N_RANDOM_CHAINS, random_chain_urdf

pin = pytest.importorskip("pinocchio")
from pinocchio_urdf import EXAMPLE_ROBOTS, UrdfReference, example_robot_urdf, self_check  # noqa: E402

pytestmark = pytest.mark.pinocchio
SEEDS = range(N_RANDOM_CHAINS)

# Bounds of the reference's self-consistency (measured worst over UR5, Panda and seeds 0..49 in the
# commit message of this file): the central difference (h = 1e-5) is good to ~1e-10 (truncation h^2,
# rounding eps/h); the identities between Pinocchio's algorithms hold to rounding (~1e-13; aba_rnea
# carries the condition number of M, up to ~6e4 on these chains). Deterministic (fixed files, seeded
# chains and states): ~100x the measured worst (issue #12).
TOL_FD = 5e-9  # measured 6.4e-11 (J vs central differences of T)
TOL_IDENTITY = 1e-11  # measured 9.8e-14 (aba(rnea(q̈)) vs q̈), 6.6e-14 (C q̇ vs nle - g)
TOL_BASE_CUT = 5e-13  # base below the root vs the same file cut at the base: measured 7.7e-15


def _reference(name_or_seed):
    if isinstance(name_or_seed, str):
        rel, base, tip, locks = EXAMPLE_ROBOTS[name_or_seed]
        return UrdfReference(example_robot_urdf(rel), base, tip, locks), None
    text, base, tip, info = random_chain_urdf(name_or_seed)
    return UrdfReference(text, base, tip, info["locks"]), info


@pytest.mark.parametrize("which", ["ur5", "panda", *SEEDS], ids=str)
def test_reference_self_consistent(which):
    ref, _ = _reference(which)
    count = 100 if isinstance(which, str) else 20
    worst = self_check(ref, ref.random_states(count, seed=7))
    print(f"{which}: n {ref.n}, " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    assert worst["jacobian_fd"] <= TOL_FD, worst
    assert max(worst["coriolis_nle"], worst["rnea_split"], worst["aba_rnea"]) <= TOL_IDENTITY, worst
    assert worst["mass_min_eig"] > 0, worst


def test_example_robots_chains():
    """The UR5 and Panda chains as the URDFs define them: six and seven revolute joints, base = root,
    the Panda's fingers held."""
    ur5, _ = _reference("ur5")
    assert ur5.joint_names == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                               "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    panda, _ = _reference("panda")
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert set(panda.locked_names) == {"panda_finger_joint1", "panda_finger_joint2"}
    # finger 2 mimics finger 1 (Pinocchio's reading of <mimic>), so it is held where finger 1 is
    assert panda.mimics == {"panda_finger_joint2": ("panda_finger_joint1", 1.0, 0.0)} and ur5.mimics == {}
    held = {name: panda.qref_full[panda.full.joints[panda.full.getJointId(name)].idx_q]
            for name in ("panda_finger_joint1", "panda_finger_joint2")}
    assert held == {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02}
    assert ur5.kinds == ["revolute"] * 6 and panda.kinds == ["revolute"] * 7


@pytest.mark.parametrize("which", ["ur5", "panda", *[s for s in SEEDS if s % 3 == 0]], ids=str)
def test_base_at_root_is_identity(which):
    """When the base link is the URDF root, its transform in Pinocchio's world is exactly the identity
    and the gravity handed to Pinocchio is (0, 0, -9.81) unchanged."""
    ref, info = _reference(which)
    assert info is None or info["base_is_root"]
    assert np.array_equal(ref.oMbase.homogeneous, np.eye(4))
    assert np.array_equal(ref.model.gravity.linear, [0.0, 0.0, -9.81])


def _strip_above_base(text: str, base: str) -> str:
    """The same URDF with every link above `base` (and the joints to them) removed: base becomes the root."""
    root = ET.fromstring(text)
    parent_of = {j.find("child").get("link"): j for j in root.findall("joint")}
    link, drop_links, drop_joints = base, set(), set()
    while link in parent_of:
        j = parent_of[link]
        drop_joints.add(j.get("name"))
        link = j.find("parent").get("link")
        drop_links.add(link)
    for el in list(root):
        if (el.tag == "link" and el.get("name") in drop_links) or (el.tag == "joint" and el.get("name") in drop_joints):
            root.remove(el)
    return ET.tostring(root, encoding="unicode")


@pytest.mark.parametrize("seed", [s for s in SEEDS if s % 3 != 0])
def test_base_below_root_same_as_base_as_root(seed):
    """A base hanging below the root (fixed, or through a locked revolute `mount`): T, J, M, g, C, τ and
    q̈ equal those of the same file cut at the base (base = root, identity base transform). This checks
    oMbase^-1 oMtip, the rotation of J into base axes and of gravity into Pinocchio's world."""
    text, base, tip, info = random_chain_urdf(seed)
    assert not info["base_is_root"]
    ref = UrdfReference(text, base, tip, info["locks"])
    cut_locks = {k: v for k, v in info["locks"].items() if k != "mount"}
    cut = UrdfReference(_strip_above_base(text, base), base, tip, cut_locks)
    assert np.array_equal(cut.oMbase.homogeneous, np.eye(4))
    assert not np.allclose(ref.oMbase.homogeneous, np.eye(4))  # the case is not trivial
    worst = 0.0
    for q, qd, qdd, u in ref.random_states(10, seed=3):
        pairs = [(ref.fk(q), cut.fk(q)), (ref.jacobian(q)[1], cut.jacobian(q)[1]), (ref.mass(q), cut.mass(q)),
                 (ref.gravity(q), cut.gravity(q)), (ref.coriolis(q, qd), cut.coriolis(q, qd)),
                 (ref.rnea(q, qd, qdd), cut.rnea(q, qd, qdd)), (ref.aba(q, qd, u), cut.aba(q, qd, u))]
        for a, b in pairs:
            worst = max(worst, float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b))))))
    print(f"seed {seed}: base below root vs cut at base {worst:.1e}")
    assert worst <= TOL_BASE_CUT


def test_urdf_text_and_path_agree(tmp_path):
    rel, base, tip, locks = EXAMPLE_ROBOTS["ur5"]
    path = example_robot_urdf(rel)
    a, b = UrdfReference(path, base, tip, locks), UrdfReference(path.read_text(), base, tip, locks)
    q = np.array([0.3, -0.7, 1.1, 0.4, -0.2, 0.9])
    assert np.array_equal(a.fk(q), b.fk(q)) and np.array_equal(a.mass(q), b.mass(q))


def test_continuous_joints_by_angle():
    """Our q of a continuous joint is its angle: q and q + 2π give the same T and M, and Pinocchio's
    configuration holds (cos q, sin q) for it."""
    seed = next(s for s in SEEDS if "continuous" in random_chain_urdf(s)[3]["types"])
    ref, info = _reference(seed)
    i = info["types"].index("continuous")
    q = ref.random_states(1, seed=1)[0][0]
    q2 = q.copy()
    q2[i] += 2 * math.pi
    assert np.allclose(ref.fk(q), ref.fk(q2), rtol=0, atol=1e-13)
    assert np.allclose(ref.mass(q), ref.mass(q2), rtol=0, atol=1e-13)
    jm = ref.model.joints[ref.ids[i]]
    assert jm.nq == 2 and np.array_equal(ref.q_pin(q)[jm.idx_q:jm.idx_q + 2], [math.cos(q[i]), math.sin(q[i])])


def test_locks_are_applied():
    """A non-zero lock of an off-chain joint moves the body it carries: M differs from the lock at 0."""
    seed = next(s for s in SEEDS if "finger_joint" in random_chain_urdf(s)[3]["locks"])
    text, base, tip, info = random_chain_urdf(seed)
    q = UrdfReference(text, base, tip, info["locks"]).random_states(1, seed=1)[0][0]
    a = UrdfReference(text, base, tip, info["locks"]).mass(q)
    b = UrdfReference(text, base, tip, {k: v for k, v in info["locks"].items() if k != "finger_joint"}).mass(q)
    assert np.max(np.abs(a - b)) > 1e-6


@pytest.mark.parametrize("seed", SEEDS)
def test_random_chain_matches_its_info(seed):
    """Pinocchio reads the chain the generator meant: the free joints by name and type, base to tip;
    every other moving joint locked; the sampled states inside the limits and away from q = 0."""
    text, base, tip, info = random_chain_urdf(seed)
    assert random_chain_urdf(seed)[0] == text  # deterministic
    ref = UrdfReference(text, base, tip, info["locks"])
    assert ref.n == info["n"] == 1 + seed % 10
    assert ref.joint_names == info["joints"] and ref.kinds == info["types"]
    assert set(ref.locked_names) == set(info["off_chain_joints"]) | set(info["locked_chain"])
    for i, lim in enumerate(info["limits"]):
        if lim is None:
            assert ref.continuous[i]
        else:
            assert (ref.q_min[i], ref.q_max[i]) == lim
    for q, *_ in ref.random_states(100, seed=2024 + seed):
        assert np.all(np.abs(q) >= 0.05)
        assert np.all((q >= ref.q_min) & (q <= ref.q_max))
        assert np.all(np.abs(q[ref.continuous]) <= math.pi)


def _float(el, attr):
    return [float(v) for v in el.get(attr).split()]


def test_random_chains_cover_the_cases():
    """Across seeds 0..49: every chain length 1-10, all three joint types, exact and oblique axes, rpy
    exactly ±π/2, fixed joints inside the chain and at its end, every tip mode, the base at the root and
    below it, camera and finger branches, locks at non-zero values (off and on the chain); every
    inertia symmetric positive definite with its principal moments obeying the triangle inequality."""
    seen = {"types": set(), "n": set(), "tip_mode": set(), "base_mode": set()}
    flags = dict.fromkeys(["exact_axis", "oblique_axis", "half_pi", "pi", "mid_fixed", "camera", "finger",
                           "fingertip", "locked_chain", "inertial_rpy", "no_inertial"], False)
    for seed in SEEDS:
        text, base, tip, info = random_chain_urdf(seed)
        root = ET.fromstring(text)
        seen["types"] |= set(info["types"])
        seen["n"].add(info["n"])
        seen["tip_mode"].add(info["tip_mode"])
        seen["base_mode"].add(seed % 3)
        flags["locked_chain"] |= bool(info["locked_chain"])
        for j in root.findall("joint"):
            if j.find("axis") is not None:
                a = _float(j.find("axis"), "xyz")
                assert abs(np.linalg.norm(a) - 1.0) < 1e-15
                exact = sorted(abs(x) for x in a) == [0.0, 0.0, 1.0]
                flags["exact_axis" if exact else "oblique_axis"] = True
            rpy = _float(j.find("origin"), "rpy")
            assert all(-math.pi < r <= math.pi for r in rpy)
            flags["half_pi"] |= any(abs(r) == math.pi / 2 for r in rpy)
            flags["pi"] |= math.pi in rpy
            assert max(abs(x) for x in _float(j.find("origin"), "xyz")) <= 1.0
            name = j.get("name")
            flags["mid_fixed"] |= name.startswith("fixed")
            for key in ("camera", "finger", "fingertip"):
                flags[key] |= name == f"{key}_joint"
        for link in root.findall("link"):
            ine = link.find("inertial")
            if ine is None:
                flags["no_inertial"] = True
                continue
            flags["inertial_rpy"] |= any(r != 0 for r in _float(ine.find("origin"), "rpy"))
            m = float(ine.find("mass").get("value"))
            assert 0.1 <= m <= 10.0
            i = {k: float(v) for k, v in ine.find("inertia").attrib.items()}
            tensor = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]])
            p = np.linalg.eigvalsh(tensor)
            assert p[0] > 0 and p[2] <= p[0] + p[1], (seed, link.get("name"), p)
        for name in info["joints"]:  # every moving chain link has a mass
            child = root.find(f"joint[@name='{name}']/child").get("link")
            assert root.find(f"link[@name='{child}']/inertial") is not None
    assert seen == {"types": {"revolute", "continuous", "prismatic"}, "n": set(range(1, 11)),
                    "tip_mode": {"tool", "flange", "link"}, "base_mode": {0, 1, 2}}
    assert all(flags.values()), flags


@pytest.mark.skipif(shutil.which("check_urdf") is None, reason="check_urdf not installed (Debian: liburdfdom-tools)")
def test_random_chains_pass_check_urdf(tmp_path):
    """urdfdom's check_urdf accepts every generated file, and sees the tip as one of its links."""
    for seed in SEEDS:
        text, base, tip, _ = random_chain_urdf(seed)
        path = tmp_path / f"chain{seed}.urdf"
        path.write_text(text)
        res = subprocess.run([shutil.which("check_urdf"), str(path)], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0 and "Successfully Parsed XML" in res.stdout, (seed, res.stdout, res.stderr)
        assert f"child(1):  {tip}" in res.stdout or f"{tip}\n" in res.stdout, (seed, res.stdout)
