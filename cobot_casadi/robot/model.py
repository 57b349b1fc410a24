"""The one frozen robot model shared by generator, library and tests (read by :mod:`.robot_file`).

Units: lengths in m, angles in rad, mass in kg, inertia in kg·m², velocities in rad/s, torques in N·m.

Conventions
-----------
``dh = "standard"``: A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)  (the paper's eq. 1); joint i turns about
the z axis of DH frame i-1.
``dh = "modified"`` (Craig): A_i = Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i); a joint row holds the
a_{i-1}, α_{i-1} printed on it, and joint i turns about the z axis of DH frame i.
In both, θ_i = q_i + offset_i, link i is rigidly attached to DH frame i, and its centre of mass and
inertia (about the CoM, tensor entries as in URDF) are expressed in the axes of DH frame i.
The optional ``armature`` of a joint (kg·m², default 0) is the rotor inertia reflected through the
gearing, N² J_rotor: it adds to the diagonal M_ii and to τ_i as armature_i q̈_i (as Pinocchio's
``model.armature``); the paper's model has none.
``base`` maps world -> DH frame 0, ``tool`` maps DH frame n -> tool frame; each is
``{xyz = [x, y, z], rpy = [roll, pitch, yaw]}`` with R = Rz(yaw) Ry(pitch) Rx(roll).

Example
-------
>>> from cobot_casadi.robot import load_robot
>>> robot = load_robot("cobot7")  # a shipped robot by name, or a path
>>> robot.n, robot.dh, round(robot.total_mass, 2)
(7, 'standard', 20.38)
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, replace

import numpy as np

DH_CONVENTIONS = ("standard", "modified")


@dataclass(frozen=True)
class Joint:
    """One DH row with its link's inertial data (see the module docstring for conventions)."""

    a: float
    alpha: float
    d: float
    offset: float
    q_min: float
    q_max: float
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]  # Ixx, Iyy, Izz, Ixy, Ixz, Iyz
    qd_max: float | None = None
    tau_max: float | None = None
    name: str = ""
    armature: float = 0.0  # kg·m², reflected rotor inertia N² J_rotor, added to M_ii (0: links only)

    @property
    def inertia_matrix(self) -> np.ndarray:
        """3x3 inertia tensor about the CoM in the axes of DH frame i."""
        xx, yy, zz, xy, xz, yz = self.inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


@dataclass(frozen=True)
class Frame:
    """A fixed transform: translation xyz (m) and rpy = [roll, pitch, yaw], R = Rz(yaw)Ry(pitch)Rx(roll)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Robot:
    """The frozen robot model: read once from a robot file, shared by generator, library and tests."""

    name: str
    dh: str
    gravity: tuple[float, float, float]
    joints: tuple[Joint, ...]
    base: Frame
    tool: Frame
    source: str  # path of the robot file it was read from
    source_sha256: str  # hash of the file's bytes, written into the generated provenance header
    home: tuple[float, ...] | None = None  # the file's named start configuration (rad); not in the C

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def model_sha256(self) -> str:
        """Hash of the model's content (every field but the file path and the file hash): what the
        generated C depends on. A robot changed in memory (``dataclasses.replace``) gets a new one."""
        content = (self.name, self.dh, self.gravity, self.joints, self.base, self.tool)
        return hashlib.sha256(repr(content).encode()).hexdigest()

    @property
    def q_min(self) -> np.ndarray:
        return np.array([j.q_min for j in self.joints])

    @property
    def q_max(self) -> np.ndarray:
        return np.array([j.q_max for j in self.joints])

    @property
    def q_mid(self) -> np.ndarray:
        """Joint mid-range, the q̄ of eq. (16)."""
        return 0.5 * (self.q_min + self.q_max)

    @property
    def qd_max(self) -> np.ndarray | None:
        """Joint speed limits, or None unless every joint states one."""
        v = [j.qd_max for j in self.joints]
        return None if any(x is None for x in v) else np.array(v)

    @property
    def tau_max(self) -> np.ndarray | None:
        """Joint torque limits, or None unless every joint states one."""
        v = [j.tau_max for j in self.joints]
        return None if any(x is None for x in v) else np.array(v)

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertias (kg·m²), one per joint; zeros where the file gives none."""
        return np.array([j.armature for j in self.joints])

    def links_only(self) -> "Robot":
        """The same robot with every armature set to 0: the rigid links alone (the paper's model)."""
        return replace(self, joints=tuple(replace(j, armature=0.0) for j in self.joints))

    @property
    def total_mass(self) -> float:
        return float(sum(j.mass for j in self.joints))

    def start_configuration(self) -> np.ndarray:
        """The stated IK start: the robot file's ``home`` when it has one, else the mid-range q̄ of eq. (16)."""
        return np.array(self.home, dtype=float) if self.home is not None else self.q_mid.copy()

    @property
    def reach_bound(self) -> float:
        """An upper bound of |p_tool − o_0| (m): the triangle inequality over the constant link lengths."""
        return float(sum(math.hypot(j.a, j.d) for j in self.joints) + np.linalg.norm(self.tool.xyz))

    def random_q(self, rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
        """A random configuration inside the limits, `margin` (fraction of each range) from them."""
        lo, hi = self.q_min, self.q_max
        span = hi - lo
        return rng.uniform(lo + margin * span, hi - margin * span)
