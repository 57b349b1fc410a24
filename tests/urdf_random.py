"""Seeded random URDF serial chains, written as URDF text with ElementTree, for the tests that compare
the URDF import against Pinocchio's own URDF parser (tests/test_urdf_exact.py).

``random_chain_urdf(seed) -> (urdf_text, base_link, tip_link, info)``. Seed ``s`` has
``n = 1 + s % 10`` free moving joints on the base -> tip chain (seeds 0..49 give every n from 1 to 10
five times) and ``s % 3`` picks how the base hangs in the file:

* 0: the base link is the URDF root;
* 1: a root link ``world`` carries the base through a fixed joint with an arbitrary origin;
* 2: ``world`` carries a ``pedestal`` through a revolute ``mount`` joint (locked at a random angle, given
  in ``info["locks"]``) and the pedestal carries the base through a fixed joint; so the base is neither
  the root nor at the identity in the root frame, and everything above it must be dropped.

Every moving chain link has a mass (0.1-10 kg), an off-axis CoM and a full inertia tensor (principal
moments from positive second moments, so they satisfy the triangle inequality, turned by a random
rotation), given in an ``<inertial>`` frame with a non-zero rpy. Joint types are mixed revolute /
continuous / prismatic; axes are random unit vectors or (about a third) exact +-x/+-y/+-z; origins have
xyz within +-0.4 m and rpy anywhere in (-pi, pi] with some components exactly +-pi/2, pi or 0. Fixed
joints sit between moving joints (their links carry mass or none) and at the end (the tool link).
Variants, drawn from the seed: the tip is the tool link, an intermediate ``flange`` (the tool beyond
it then hangs off the chain) or the last moving link (ditto); a fixed ``camera`` on some chain link;
a ``finger`` joint (revolute, continuous or prismatic, sometimes with a fixed ``fingertip``) off the
chain, locked at 0 or at a value in ``info["locks"]``; a ``base_camera`` on the base (dropped); for
``s % 8 == 5`` one more moving joint on the chain, locked through ``info["locks"]``; and the elements
shuffled in document order. Every number is written with ``repr`` so both parsers read the same double.

The robots are well conditioned: no zero-length links (origins are random in the box), a positive
mass and inertia on every moving link, principal moments no smaller than a tenth of the largest.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

__all__ = ["random_chain_urdf", "random_rotation", "N_RANDOM_CHAINS"]

N_RANDOM_CHAINS = 50  # the seeds the exact test runs: 0 .. N_RANDOM_CHAINS - 1
_STREAM = 13_2024  # the generator's own stream, so seed s here is independent of other seeded draws

HALF_PI = math.pi / 2
AXES = [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)]
MOVING_TYPES = ("revolute", "continuous", "prismatic")


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (unit quaternion from four normal draws)."""
    w, x, y, z = (lambda u: u / np.linalg.norm(u))(rng.normal(size=4))
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _angle(rng: np.random.Generator) -> float:
    """An rpy component in (-pi, pi]: sometimes exactly +-pi/2, pi or 0."""
    r = rng.random()
    if r < 0.15:
        return HALF_PI if rng.random() < 0.5 else -HALF_PI
    if r < 0.20:
        return math.pi
    if r < 0.28:
        return 0.0
    return float(math.pi - rng.uniform(0.0, 2 * math.pi))  # (-pi, pi]


def _origin(rng: np.random.Generator, reach: float = 0.4) -> tuple[tuple, tuple]:
    xyz = tuple(float(v) for v in rng.uniform(-reach, reach, 3))
    rpy = tuple(_angle(rng) for _ in range(3))
    return xyz, rpy


def _axis(rng: np.random.Generator) -> tuple:
    if rng.random() < 0.35:
        return AXES[rng.integers(len(AXES))]
    a = rng.normal(size=3)
    return tuple(float(v) for v in a / np.linalg.norm(a))


def _inertial(rng: np.random.Generator, mass: float | None = None) -> dict:
    """A random rigid body: mass 0.1-10 kg, CoM within 0.15 m, a full tensor about the CoM (principal
    moments I1 = b + c, I2 = a + c, I3 = a + b from second moments a, b, c > 0: the triangle inequality
    holds strictly), given in an inertial frame with a random non-zero rpy."""
    m = float(rng.uniform(0.1, 10.0)) if mass is None else mass
    size = rng.uniform(0.03, 0.15)
    a, b, c = m * size**2 * rng.uniform(0.1, 1.0, 3)
    principal = np.diag([b + c, a + c, a + b])
    rot = random_rotation(rng)
    inertia = rot @ principal @ rot.T
    rpy = tuple(float(v) for v in rng.uniform(-math.pi, math.pi, 3))
    return {"mass": m, "xyz": tuple(float(v) for v in rng.uniform(-0.15, 0.15, 3)), "rpy": rpy,
            "inertia": inertia}


class _Writer:
    def __init__(self, name: str, rng: np.random.Generator):
        self.root = ET.Element("robot", name=name)
        self.rng = rng
        self.links: list[ET.Element] = []
        self.joints: list[ET.Element] = []

    def link(self, name: str, inertial: dict | None) -> None:
        el = ET.Element("link", name=name)
        if inertial is not None:
            ine = ET.SubElement(el, "inertial")
            ET.SubElement(ine, "origin", xyz=_vec(inertial["xyz"]), rpy=_vec(inertial["rpy"]))
            ET.SubElement(ine, "mass", value=_num(inertial["mass"]))
            i = inertial["inertia"]
            ET.SubElement(ine, "inertia", ixx=_num(i[0, 0]), ixy=_num(i[0, 1]), ixz=_num(i[0, 2]),
                          iyy=_num(i[1, 1]), iyz=_num(i[1, 2]), izz=_num(i[2, 2]))
        if self.rng.random() < 0.3:  # geometry both parsers must ignore
            for tag in ("visual", "collision"):
                g = ET.SubElement(el, tag)
                ET.SubElement(g, "origin", xyz=_vec(self.rng.uniform(-0.1, 0.1, 3)), rpy="0 0 0")
                ET.SubElement(ET.SubElement(g, "geometry"), "box", size=_vec(self.rng.uniform(0.01, 0.1, 3)))
        self.links.append(el)

    def joint(self, name: str, jtype: str, parent: str, child: str, origin, axis=None, limits=None) -> None:
        el = ET.Element("joint", name=name, type=jtype)
        ET.SubElement(el, "origin", xyz=_vec(origin[0]), rpy=_vec(origin[1]))
        ET.SubElement(el, "parent", link=parent)
        ET.SubElement(el, "child", link=child)
        if axis is not None:
            ET.SubElement(el, "axis", xyz=_vec(axis))
        if jtype != "fixed":
            attrs = {"effort": _num(self.rng.uniform(5.0, 200.0)), "velocity": _num(self.rng.uniform(0.5, 5.0))}
            if limits is not None:
                attrs = {"lower": _num(limits[0]), "upper": _num(limits[1]), **attrs}
            ET.SubElement(el, "limit", attrs)
        self.joints.append(el)

    def moving(self, name: str, jtype: str, parent: str, child: str, rng) -> tuple | None:
        """A moving joint with a random origin and axis; returns its limits (None when continuous)."""
        if jtype == "revolute":
            limits = (-float(rng.uniform(0.5, 3.0)), float(rng.uniform(0.5, 3.0)))
        elif jtype == "prismatic":
            limits = (-float(rng.uniform(0.05, 0.5)), float(rng.uniform(0.05, 0.5)))
        else:
            limits = None
        self.joint(name, jtype, parent, child, _origin(rng), _axis(rng), limits)
        return limits

    def text(self, shuffle: bool) -> str:
        elements = self.links + self.joints
        if shuffle:
            elements = [elements[i] for i in self.rng.permutation(len(elements))]
        self.root.extend(elements)
        ET.indent(self.root)
        return '<?xml version="1.0"?>\n' + ET.tostring(self.root, encoding="unicode") + "\n"


def _lock_value(rng, jtype: str, limits) -> float:
    if limits is None:
        return float(math.pi - rng.uniform(0.0, 2 * math.pi))
    return float(rng.uniform(*limits))


def random_chain_urdf(seed: int) -> tuple[str, str, str, dict]:
    """The URDF text of random chain `seed`, its base and tip links, and ``info``: ``n`` (free chain
    joints), ``joints``/``types``/``limits`` (of those, base to tip; limits None when continuous),
    ``locked_chain`` (chain joints locked), ``off_chain_joints`` (moving joints off the chain),
    ``locks`` (joint -> value to pass to the importer and the reference; a lock not listed is 0),
    ``root``, ``base_is_root``, ``tip_mode`` ("tool" | "flange" | "link")."""
    rng = np.random.default_rng([_STREAM, seed])
    n = 1 + seed % 10
    base_mode = seed % 3
    w = _Writer(f"random_chain_{seed}", rng)
    locks: dict[str, float] = {}
    off_chain: list[str] = []

    base = "base"
    if base_mode == 0:
        root = base
    else:
        root = "world"
        w.link("world", _inertial(rng) if rng.random() < 0.5 else None)
        if base_mode == 1:
            w.joint("world_to_base", "fixed", "world", base, _origin(rng, 1.0))
        else:
            w.link("pedestal", _inertial(rng))
            lim = (-float(rng.uniform(0.5, 3.0)), float(rng.uniform(0.5, 3.0)))
            w.joint("mount", "revolute", "world", "pedestal", _origin(rng, 1.0), _axis(rng), lim)
            locks["mount"] = _lock_value(rng, "revolute", lim)
            off_chain.append("mount")
            w.joint("pedestal_to_base", "fixed", "pedestal", base, _origin(rng))
    w.link(base, _inertial(rng))
    if rng.random() < 0.3:
        w.link("base_camera", _inertial(rng))
        w.joint("base_camera_joint", "fixed", base, "base_camera", _origin(rng))

    # the chain: moving joints 1..n (plus maybe one locked), fixed joints and links between them
    types = [MOVING_TYPES[i] for i in rng.choice(3, size=n, p=[0.5, 0.2, 0.3])]
    locked_at = int(rng.integers(n + 1)) if (seed % 8 == 5) else None
    names, kinds, limits_of, locked_chain = [], [], [], []
    chain_links = []  # links rigidly moving with some chain joint (candidates for branches)
    moving_links = []
    parent = base
    k = 0
    slots = list(range(n + 1)) if locked_at is not None else list(range(n))
    for slot in slots:
        if rng.random() < (0.3 if slot == slots[0] else 0.35):
            mid = f"mid{slot + 1}"
            w.link(mid, _inertial(rng) if rng.random() < 0.7 else None)
            w.joint(f"fixed{slot + 1}", "fixed", parent, mid, _origin(rng))
            if parent != base:
                chain_links.append(mid)
            parent = mid
        if slot == locked_at:
            jtype = MOVING_TYPES[int(rng.integers(3))]
            name, child = "locked_joint", "locked_link"
            w.link(child, _inertial(rng))
            lim = w.moving(name, jtype, parent, child, rng)
            locks[name] = _lock_value(rng, jtype, lim)
            locked_chain.append(name)
        else:
            k += 1
            jtype = types[k - 1]
            name, child = f"joint{k}", f"link{k}"
            w.link(child, _inertial(rng))
            lim = w.moving(name, jtype, parent, child, rng)
            names.append(name)
            kinds.append(jtype)
            limits_of.append(lim)
            moving_links.append(child)
        chain_links.append(child)
        parent = child

    # the end: the tool link, through one or two fixed joints
    r = rng.random()
    tip_mode = "tool" if r < 0.6 else ("flange" if r < 0.8 else "link")
    last = parent
    if tip_mode == "flange" or rng.random() < 0.4:
        w.link("flange", _inertial(rng, float(rng.uniform(0.1, 1.0))) if rng.random() < 0.5 else None)
        w.joint("flange_joint", "fixed", parent, "flange", _origin(rng))
        parent = "flange"
        chain_links.append("flange")
    w.link("tool", _inertial(rng, float(rng.uniform(0.1, 1.0))) if rng.random() < 0.6 else None)
    w.joint("tool_joint", "fixed", parent, "tool", _origin(rng))
    chain_links.append("tool")
    tip = {"tool": "tool", "flange": "flange", "link": last}[tip_mode]

    # off-chain branches on chain links
    if rng.random() < 0.5:
        host = chain_links[int(rng.integers(len(chain_links)))]
        w.link("camera", _inertial(rng, float(rng.uniform(0.1, 2.0))))
        w.joint("camera_joint", "fixed", host, "camera", _origin(rng))
    if rng.random() < 0.5:
        host = moving_links[int(rng.integers(len(moving_links)))]
        jtype = MOVING_TYPES[int(rng.integers(3))]
        w.link("finger", _inertial(rng, float(rng.uniform(0.1, 2.0))))
        lim = w.moving("finger_joint", jtype, host, "finger", rng)
        off_chain.append("finger_joint")
        if rng.random() < 0.5:
            locks["finger_joint"] = _lock_value(rng, jtype, lim)
        if rng.random() < 0.5:
            w.link("fingertip", _inertial(rng, float(rng.uniform(0.1, 1.0))))
            w.joint("fingertip_joint", "fixed", "finger", "fingertip", _origin(rng))

    info = {
        "n": n, "joints": names, "types": kinds, "limits": limits_of, "locked_chain": locked_chain,
        "off_chain_joints": off_chain, "locks": locks, "root": root, "base_is_root": root == base,
        "tip_mode": tip_mode,
    }
    return w.text(shuffle=rng.random() < 0.5), base, tip, info
