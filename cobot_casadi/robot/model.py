"""The one frozen robot model shared by generator, library and tests (read by :mod:`.robot_file`,
:mod:`.urdf_import` or built from DH rows by :mod:`.dh`).

Units: lengths in m, angles in rad, mass in kg, inertia in kg·m², velocities in rad/s (m/s for a
prismatic joint), torques in N·m (forces in N).

Conventions (URDF's)
--------------------
A serial chain of n moving joints from the root link (link 0) to the last link (link n). Joint i
has a type (``revolute``, ``continuous`` = revolute without position limits, ``prismatic``), an
``origin``: the pose of its joint frame in the frame of link i−1 at q = 0, and a unit ``axis`` in
that joint frame; the frame of link i is the joint frame turned by q_i about the axis (or moved by
q_i along it). Link i's ``inertial`` (mass, centre of mass, inertia tensor about the CoM) is given
in link i's frame. Every pose is ``{xyz, rpy}``, rpy = [roll, pitch, yaw] with
R = Rz(yaw) Ry(pitch) Rx(roll). ``gravity`` is given in the root link's frame; ``base`` places the
root link in the world frame in which poses are reported; ``tool`` is the tool frame in link n.
``frames`` are named frames rigidly attached to links (the URDF's link frames, links folded into a
moving link, a DH table's frames); ``<robot>_fk_frames`` returns them in order, then the tool.
The optional ``armature`` of a joint (kg·m²) is the rotor inertia reflected through the gearing,
N² J_rotor: it adds to M_ii and armature_i q̈_i to τ_i (as Pinocchio's ``model.armature``).

A robot read from a DH table keeps the rows (``dh``, ``dh_rows``) for reports and for the
independent NumPy reference; its joints are the exact conversion (:mod:`.dh`).

Example
-------
>>> from cobot_casadi.robot import load_robot
>>> robot = load_robot("cobot7")  # a shipped robot by name, or a path
>>> robot.n, robot.dh, round(robot.total_mass, 2), robot.joints[1].type
(7, 'standard', 20.38, 'revolute')
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ..spatial.products import matmul, norm
from ..spatial.rotations import axis_alignment, homogeneous, snap_unit_entries, transform_from_xyz_rpy

JOINT_TYPES = ("revolute", "continuous", "prismatic")
DH_CONVENTIONS = ("standard", "modified")
# A continuous joint has no position limits; where a range is needed (random states, the IK's
# wrapping window) it is one turn around 0.
CONTINUOUS_RANGE = (-math.pi, math.pi)


@dataclass(frozen=True)
class Frame:
    """A fixed pose: translation xyz (m), then rotation rpy = [roll, pitch, yaw], R = Rz(yaw)Ry(pitch)Rx(roll)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def matrix(self) -> np.ndarray:
        """The 4x4 transform, exact at right angles."""
        return transform_from_xyz_rpy(self.xyz, self.rpy)


@dataclass(frozen=True)
class Inertial:
    """One link's mass (kg), centre of mass (m, link frame) and inertia tensor about the CoM
    [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg·m², link-frame axes, tensor entries as URDF's)."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]

    @property
    def inertia_matrix(self) -> np.ndarray:
        xx, yy, zz, xy, xz, yz = self.inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


@dataclass(frozen=True)
class DHRow:
    """A DH table's row as the file gives it (``dh = "standard"``: A_i = Rz(θ_i) Tz(d_i) Tx(a_i)
    Rx(α_i); ``"modified"``: A_i = Rx(α) Tx(a) Rz(θ_i) Tz(d_i) with the a, α printed on row i);
    θ_i = q_i + offset_i; com and inertia in DH frame i."""

    a: float
    alpha: float
    d: float
    offset: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Joint:
    """Joint i and its child link i (see the module docstring for the conventions)."""

    name: str
    type: str
    origin: Frame
    axis: tuple[float, float, float]
    inertial: Inertial
    link: str = ""
    q_min: float | None = None  # rad or m; None for a continuous joint
    q_max: float | None = None
    qd_max: float | None = None  # rad/s or m/s
    tau_max: float | None = None  # N·m or N
    armature: float = 0.0  # kg·m² (kg for prismatic), reflected rotor inertia, added to M_ii

    @property
    def mass(self) -> float:
        return self.inertial.mass

    @property
    def continuous(self) -> bool:
        return self.type == "continuous"

    @property
    def prismatic(self) -> bool:
        return self.type == "prismatic"


@dataclass(frozen=True)
class LinkFrame:
    """A named frame rigidly attached to link `link` (0 = the root link, i = the child link of joint i)."""

    name: str
    link: int
    origin: Frame = Frame()


@dataclass(frozen=True)
class Body:
    """One moving link as the symbolic algorithms see it, in a frame of its own whose z axis is
    its joint's axis (the link frame turned by the axis alignment, exact for coordinate axes):

    ``R``, ``p``: the pose of that frame at q = 0 in the parent body's frame (the root link's frame
    for body 1); the joint then turns it by Rz(q) (revolute, continuous) or moves it by Tz(q)
    (prismatic). ``mass``, ``com`` (m), ``inertia`` (3x3 about the CoM): the link in this frame."""

    prismatic: bool
    R: np.ndarray
    p: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class Robot:
    """The frozen robot model: read once, shared by generator, library and tests."""

    name: str
    gravity: tuple[float, float, float]  # m/s², in the root link's frame
    joints: tuple[Joint, ...]
    base: Frame  # world -> root link
    tool: Frame  # link n -> tool frame
    frames: tuple[LinkFrame, ...]  # named frames, sorted by link; fk_frames returns them, then the tool
    source: str  # the file it was read from
    source_sha256: str  # hash of the file's bytes, written into the generated provenance header
    root: str = "base"  # the root link's name
    home: tuple[float, ...] | None = None  # the file's named start configuration; not in the C
    dh: str | None = None  # "standard" or "modified" for a robot read from a DH table
    dh_rows: tuple[DHRow, ...] = field(default=(), repr=False)
    dh_tool: Frame | None = None  # a DH table's tool, in DH frame n (``tool`` is the same frame in link n)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def model_sha256(self) -> str:
        """Hash of the model's content (every field the generated C depends on; not the file path,
        the file hash or ``home``). A robot changed in memory (``dataclasses.replace``) gets a new one."""
        content = (self.name, self.gravity, self.joints, self.base, self.tool, self.frames)
        return hashlib.sha256(repr(content).encode()).hexdigest()

    # ---- limits ---------------------------------------------------------------------------

    @property
    def continuous(self) -> np.ndarray:
        """True for the joints without position limits."""
        return np.array([j.continuous for j in self.joints], dtype=bool)

    @property
    def q_min(self) -> np.ndarray:
        """Lower position limits (rad or m); −inf for continuous joints."""
        return np.array([-math.inf if j.continuous else j.q_min for j in self.joints], dtype=float)

    @property
    def q_max(self) -> np.ndarray:
        """Upper position limits; +inf for continuous joints."""
        return np.array([math.inf if j.continuous else j.q_max for j in self.joints], dtype=float)

    @property
    def q_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Finite (lower, upper) per joint: the limits, and one turn around 0 for continuous joints."""
        lo, hi = self.q_min.copy(), self.q_max.copy()
        lo[self.continuous], hi[self.continuous] = CONTINUOUS_RANGE
        return lo, hi

    @property
    def q_mid(self) -> np.ndarray:
        """Joint mid-range, the q̄ of eq. (16) (0 for continuous joints)."""
        lo, hi = self.q_range
        return 0.5 * (lo + hi)

    @property
    def qd_max(self) -> np.ndarray | None:
        """Joint speed limits, or None unless every joint states one."""
        v = [j.qd_max for j in self.joints]
        return None if any(x is None for x in v) else np.array(v)

    @property
    def tau_max(self) -> np.ndarray | None:
        """Joint torque (force) limits, or None unless every joint states one."""
        v = [j.tau_max for j in self.joints]
        return None if any(x is None for x in v) else np.array(v)

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertias, one per joint; zeros where the file gives none."""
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
        """An upper bound of |p_tool − o_root| (m): the triangle inequality over the constant offsets
        and the prismatic joints' largest extensions."""
        total = sum(norm(j.origin.xyz) for j in self.joints) + norm(self.tool.xyz)
        total += sum(max(abs(j.q_min), abs(j.q_max)) for j in self.joints if j.prismatic)
        return total

    def joint_margins(self, q) -> np.ndarray:
        """min(q − q_min, q_max − q)/(q_max − q_min) per joint (rows of q); negative outside the
        limits, +inf for a continuous joint (it has none)."""
        q = np.asarray(q, dtype=float)
        lo, hi, cont = self.q_min, self.q_max, self.continuous
        span = np.where(cont, 1.0, hi - lo)
        margin = np.minimum(q - np.where(cont, 0.0, lo), np.where(cont, 0.0, hi) - q) / span
        return np.where(cont, math.inf, margin)

    def random_q(self, rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
        """A random configuration inside the limits, `margin` (fraction of each range) from them
        (continuous joints: anywhere in one turn)."""
        lo, hi = self.q_range
        span = hi - lo
        return rng.uniform(lo + margin * span, hi - margin * span)

    # ---- the chain as the symbolic algorithms see it ----------------------------------------

    @cached_property
    def bodies(self) -> tuple[Body, ...]:
        """The moving links in joint-aligned frames (:class:`Body`), root to tip."""
        out, prev_align = [], np.eye(3)
        for j in self.joints:
            align = axis_alignment(j.axis)
            X = j.origin.matrix
            R = snap_unit_entries(matmul(matmul(prev_align.T, X[:3, :3]), align))
            p = matmul(prev_align.T, X[:3, 3])
            com = matmul(align.T, j.inertial.com)
            inertia = matmul(matmul(align.T, j.inertial.inertia_matrix), align)
            out.append(Body(prismatic=j.prismatic, R=R, p=p, mass=j.mass, com=com, inertia=0.5 * (inertia + inertia.T)))
            prev_align = align
        return tuple(out)

    def in_body_frame(self, link: int, pose: Frame) -> np.ndarray:
        """The 4x4 pose of a frame given in link `link`'s frame, in that link's body frame
        (:attr:`bodies`; the root link's frame for link 0)."""
        align = np.eye(3) if link == 0 else axis_alignment(self.joints[link - 1].axis)
        return homogeneous(snap_unit_entries(matmul(align.T, pose.matrix[:3, :3])), matmul(align.T, pose.matrix[:3, 3]))

    @cached_property
    def tool_in_body(self) -> np.ndarray:
        """The tool frame in the last body's frame (4x4)."""
        return self.in_body_frame(self.n, self.tool)

    @property
    def frame_names(self) -> list[str]:
        """Names of the columns of ``<robot>_fk_frames`` (4 columns each): the named frames, then ``tool``."""
        return [f.name for f in self.frames] + ["tool"]

    @property
    def skeleton(self) -> tuple[int, ...]:
        """The arm as a polyline: indices into :attr:`frame_names` of the frames it joins, root to
        tool: a DH table's frames 0..n, else the root link and every joint's link frame; then the
        tool. Stick figures and the obstacle distance of eq. (17) use it."""
        links = {self.root} | {j.link for j in self.joints}
        keep = [k for k, f in enumerate(self.frames)
                if self.dh is not None or (f.name in links and f.origin == Frame())]
        return tuple(keep) + (len(self.frames),)
