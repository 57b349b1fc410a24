"""Pinocchio as an independent reference for kinematics and dynamics.

Two ways to get a Pinocchio model:

* :func:`model_from_robot` builds a ``pinocchio.Model`` directly from a robot file's DH table and
  link inertials (one revolute-Z joint per DH row), so that Pinocchio's own algorithms (CRBA,
  RNEA, Coriolis matrix, frame Jacobians) compute exactly the model of the robot file.
* :func:`panda_arm_from_urdf` loads the Franka Panda URDF shipped by PyPI ``example-robot-data``
  (arm only: hand, fingers and TCP removed), which checks that ``robots/panda.toml`` encodes the
  URDF.

Pinocchio is imported lazily, so this module can be imported where ``pin`` is not installed;
:func:`available` says whether it is.  Nothing here is shared with the CasADi builders or with
:mod:`cobot_casadi.reference_numpy`: all transforms are built with Pinocchio's own types.

Conventions: see :mod:`cobot_casadi.robot`.  Jacobians are ``LOCAL_WORLD_ALIGNED``, i.e. rows
[v; ω] in world axes at the frame origin.
"""
from __future__ import annotations

import importlib.metadata
import importlib.util
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..robot import Robot

if TYPE_CHECKING:  # pragma: no cover
    import pinocchio

__all__ = [
    "available",
    "model_from_robot",
    "panda_urdf_path",
    "panda_arm_from_urdf",
    "evaluate",
    "PANDA_URDF_RELPATH",
    "PANDA_REMOVED_LINKS",
    "PANDA_FLANGE_FRAME",
]

PANDA_URDF_RELPATH = Path(
    "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf"
)
# Links of the gripper (and the joints attaching them) removed for the 7-DOF arm.
PANDA_REMOVED_LINKS = ("panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger")
PANDA_FLANGE_FRAME = "panda_link8"


def available() -> bool:
    """True when Pinocchio (PyPI ``pin``) can be imported."""
    return importlib.util.find_spec("pinocchio") is not None


def _pin():
    import pinocchio  # optional (PyPI `pin`): imported only when a Pinocchio check runs

    return pinocchio


# ---------------------------------------------------------------------------------------------
# Model from the robot file
# ---------------------------------------------------------------------------------------------


def _rot(pin, axis: str, angle: float) -> "pinocchio.SE3":
    unit = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0]), "z": np.array([0.0, 0.0, 1.0])}
    return pin.SE3(pin.exp3(unit[axis] * angle), np.zeros(3))


def _trans(pin, x: float, y: float, z: float) -> "pinocchio.SE3":
    return pin.SE3(np.eye(3), np.array([x, y, z], dtype=float))


def _frame_se3(pin, frame) -> "pinocchio.SE3":
    """A robot-file frame (xyz, rpy with R = Rz(yaw) Ry(pitch) Rx(roll)) as a pinocchio.SE3."""
    roll, pitch, yaw = frame.rpy
    return pin.SE3(pin.rpy.rpyToMatrix(roll, pitch, yaw), np.array(frame.xyz, dtype=float))


def model_from_robot(robot: Robot) -> tuple["pinocchio.Model", int]:
    """Build a Pinocchio model of the robot file with Pinocchio's own joint types + a tool frame.

    A general (URDF-style) robot: one Pinocchio joint per joint, placed at its origin (the first
    one also by ``base``), ``JointModelRevoluteUnaligned(axis)`` for revolute and continuous joints
    (one coordinate: the angle), ``JointModelPrismaticUnaligned(axis)`` for prismatic ones, each
    link's inertial in its joint frame (= the link frame, as URDF's); the named frames and the tool.

    A DH table is built from its rows (not from the package's conversion of them), one revolute-Z
    joint per row; each Pinocchio joint frame is chosen so that the joint turns about its z axis by q_i:

    * standard DH, A_i = Rz(θ_i) F_i with F_i = Tz(d_i) Tx(a_i) Rx(α_i):
      joint frame J_i = T_{i-1} Rz(offset_i) Rz(q_i), so DH frame i = J_i F_i;
      placement of joint i in joint i-1 = F_{i-1} Rz(offset_i) (base Rz(offset_1) for joint 1);
      the link inertia, given in DH frame i, is moved into J_i by F_i; the tool frame is
      F_n · tool in J_n.
    * modified DH, A_i = Rx(α_i) Tx(a_i) Rz(θ_i) Tz(d_i) = Rx(α_i) Tx(a_i) Tz(d_i) Rz(offset_i) Rz(q_i)
      (Rz and Tz commute): joint frame J_i = DH frame i;
      placement of joint i = Rx(α_i) Tx(a_i) Tz(d_i) Rz(offset_i) (pre-multiplied by base for
      joint 1); inertia unchanged; the tool frame is ``tool`` in J_n.

    Gravity is ``robot.gravity`` (root link frame) rotated into the world by ``base``. An operational
    frame ``dh<i>`` is added for each DH frame i = 0..n (for checks of the intermediate transforms),
    plus ``tool``.

    Returns:
        (model, tool_frame_id)
    """
    pin = _pin()
    model = pin.Model()
    model.name = robot.name
    base = _frame_se3(pin, robot.base)
    if robot.dh is not None:
        tool_id = _add_dh_chain(pin, model, robot, base)
    else:
        tool_id = _add_general_chain(pin, model, robot, base)
    g_world = robot.base.matrix[:3, :3] @ np.asarray(robot.gravity, dtype=float)  # the file's is in the root frame
    model.gravity = pin.Motion(g_world, np.zeros(3))
    model.armature = robot.armature.copy()  # CRBA and RNEA add it on the diagonal / as armature q̈
    return model, tool_id


def _limits(j) -> tuple:
    inf = np.array([np.inf])
    return (np.array([j.tau_max]) if j.tau_max is not None else inf, np.array([j.qd_max]) if j.qd_max is not None else inf,
            np.array([-np.inf if j.q_min is None else j.q_min]), np.array([np.inf if j.q_max is None else j.q_max]))


def _add_dh_chain(pin, model, robot: Robot, base) -> int:
    """The DH rows (not the package's conversion of them) as revolute-Z joints; returns the tool frame id."""
    model.addFrame(pin.Frame("dh0", 0, base, pin.FrameType.OP_FRAME))
    parent = 0
    after_parent = base  # transform from the parent joint frame to DH frame i-1
    for i, (j, row) in enumerate(zip(robot.joints, robot.dh_rows), start=1):
        if robot.dh == "standard":
            placement = after_parent * _rot(pin, "z", row.offset)
            after_joint = _trans(pin, 0.0, 0.0, row.d) * _trans(pin, row.a, 0.0, 0.0) * _rot(pin, "x", row.alpha)
        else:
            placement = (after_parent * _rot(pin, "x", row.alpha) * _trans(pin, row.a, 0.0, 0.0)
                         * _trans(pin, 0.0, 0.0, row.d) * _rot(pin, "z", row.offset))
            after_joint = pin.SE3.Identity()
        joint_id = model.addJoint(parent, pin.JointModelRZ(), placement, j.name, *_limits(j))
        # link inertia, given in DH frame i, expressed in the joint frame J_i
        xx, yy, zz, xy, xz, yz = row.inertia
        I_dh = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        inertia_dh = pin.Inertia(j.mass, np.array(row.com, dtype=float), I_dh)
        model.appendBodyToJoint(joint_id, after_joint.act(inertia_dh), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"dh{i}", joint_id, after_joint, pin.FrameType.OP_FRAME))
        parent, after_parent = joint_id, after_joint
    return model.addFrame(pin.Frame("tool", parent, after_parent * _frame_se3(pin, robot.dh_tool), pin.FrameType.OP_FRAME))


def _add_general_chain(pin, model, robot: Robot, base) -> int:
    """The URDF-style joints with Pinocchio's own joint types for any axis; returns the tool frame id."""
    parent = 0
    for i, j in enumerate(robot.joints, start=1):
        placement = _frame_se3(pin, j.origin)
        if i == 1:
            placement = base * placement
        axis = np.asarray(j.axis, dtype=float)
        jm = pin.JointModelPrismaticUnaligned(axis) if j.prismatic else pin.JointModelRevoluteUnaligned(axis)
        joint_id = model.addJoint(parent, jm, placement, j.name, *_limits(j))
        inertial = j.inertial
        model.appendBodyToJoint(joint_id, pin.Inertia(inertial.mass, np.array(inertial.com, dtype=float),
                                                      inertial.inertia_matrix), pin.SE3.Identity())
        parent = joint_id
    for f in robot.frames:
        at = base if f.link == 0 else pin.SE3.Identity()
        model.addFrame(pin.Frame(f.name, f.link, at * _frame_se3(pin, f.origin), pin.FrameType.OP_FRAME))
    return model.addFrame(pin.Frame("tool", parent, _frame_se3(pin, robot.tool), pin.FrameType.OP_FRAME))


# ---------------------------------------------------------------------------------------------
# Panda from the example-robot-data URDF
# ---------------------------------------------------------------------------------------------


def _site_dirs() -> list[Path]:
    dirs: list[Path] = []
    try:
        dirs.append(Path(importlib.metadata.distribution("example-robot-data").locate_file("")))
    except importlib.metadata.PackageNotFoundError:
        pass
    for key in ("purelib", "platlib"):
        dirs.append(Path(sysconfig.get_paths()[key]))
    return dirs


def panda_urdf_path() -> Path:
    """Path of ``panda.urdf`` shipped by PyPI example-robot-data (found via the installed packages).

    Raises FileNotFoundError when example-robot-data is not installed.
    """
    tried = []
    for site in _site_dirs():
        path = site / PANDA_URDF_RELPATH
        if path.is_file():
            return path
        tried.append(str(path))
    raise FileNotFoundError("panda.urdf of example-robot-data not found; tried " + ", ".join(tried))


def _strip_hand(urdf_text: str) -> str:
    """The URDF text without the gripper links and every joint touching them."""
    root = ET.fromstring(urdf_text)
    removed = set(PANDA_REMOVED_LINKS)
    for link in root.findall("link"):
        if link.get("name") in removed:
            root.remove(link)
    for joint in root.findall("joint"):
        ends = {joint.find("parent").get("link"), joint.find("child").get("link")}
        if ends & removed:
            root.remove(joint)
    return ET.tostring(root, encoding="unicode")


def panda_arm_from_urdf() -> tuple["pinocchio.Model", int]:
    """The 7-DOF Panda arm from example-robot-data's URDF, hand/fingers/TCP removed.

    The gripper is removed from the XML text before loading, so that no hand or finger inertia
    is merged into link 7.  Gravity is Pinocchio's default [0, 0, -9.81].

    Returns:
        (model, flange_frame_id) with the flange = ``panda_link8`` = DH frame 7 · Tz(0.107).
    """
    pin = _pin()
    xml = _strip_hand(panda_urdf_path().read_text(encoding="utf-8"))
    model = pin.buildModelFromXML(xml)
    if model.nq != 7 or model.nv != 7:
        raise RuntimeError(f"panda arm: expected 7 DOF, got nq={model.nq}, nv={model.nv}")
    if not model.existFrame(PANDA_FLANGE_FRAME):
        raise RuntimeError(f"panda arm: no frame {PANDA_FLANGE_FRAME!r}")
    return model, model.getFrameId(PANDA_FLANGE_FRAME)


# ---------------------------------------------------------------------------------------------
# Evaluation
# ---------------------------------------------------------------------------------------------


def configuration(model: "pinocchio.Model", q) -> np.ndarray:
    """Pinocchio's configuration vector of our joint values q (one per joint, in the model's joint
    order): a joint with two coordinates (URDF continuous: revolute unbounded) gets (cos q, sin q)."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if model.nq == model.nv:
        return q
    out = np.zeros(model.nq)
    for jm in list(model.joints)[1:]:
        if jm.nq == 2:
            out[jm.idx_q], out[jm.idx_q + 1] = np.cos(q[jm.idx_v]), np.sin(q[jm.idx_v])
        else:
            out[jm.idx_q : jm.idx_q + jm.nq] = q[jm.idx_v : jm.idx_v + jm.nv]
    return out


def position_limits(model: "pinocchio.Model") -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) per velocity coordinate (one per joint); ±inf for two-coordinate joints."""
    lo, hi = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
    for jm in list(model.joints)[1:]:
        if jm.nq == jm.nv:
            lo[jm.idx_v : jm.idx_v + jm.nv] = model.lowerPositionLimit[jm.idx_q : jm.idx_q + jm.nq]
            hi[jm.idx_v : jm.idx_v + jm.nv] = model.upperPositionLimit[jm.idx_q : jm.idx_q + jm.nq]
    return lo, hi


def evaluate(
    model: "pinocchio.Model",
    frame_id: int,
    q,
    qd=None,
    qdd=None,
) -> dict[str, Any]:
    """Evaluate the reference quantities with Pinocchio.

    Returns a dict with
        ``T``   4x4 world -> frame ``frame_id``,
        ``J``   6 x nv frame Jacobian, LOCAL_WORLD_ALIGNED: rows [v; ω] in world axes,
        ``M``   joint-space inertia (CRBA, symmetrised from its upper triangle),
        ``g``   generalised gravity,
    at our joint values q (one per joint; mapped by :func:`configuration`),
    and, when ``qd`` is given, ``C`` (computeCoriolisMatrix, so that C @ qd is the bias); when
    ``qdd`` is given as well, ``tau`` (RNEA with gravity).
    """
    pin = _pin()
    data = model.createData()
    q = configuration(model, q)

    pin.framesForwardKinematics(model, data, q)
    out: dict[str, Any] = {"T": data.oMf[frame_id].homogeneous.copy()}
    out["J"] = pin.computeFrameJacobian(
        model, data, q, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    ).copy()
    m_upper = np.triu(pin.crba(model, data, q))
    out["M"] = m_upper + np.triu(m_upper, 1).T
    out["g"] = pin.computeGeneralizedGravity(model, data, q).copy()
    if qd is not None:
        qd = np.asarray(qd, dtype=float).reshape(-1)
        out["C"] = pin.computeCoriolisMatrix(model, data, q, qd).copy()
        if qdd is not None:
            qdd = np.asarray(qdd, dtype=float).reshape(-1)
            out["tau"] = pin.rnea(model, data, q, qd, qdd).copy()
    return out


def derivatives(model: "pinocchio.Model", q, qd, qdd, u) -> dict[str, np.ndarray]:
    """Pinocchio's analytical derivatives at our joint values: ∂τ/∂q, ∂τ/∂q̇ (computeRNEADerivatives
    at q̈) and ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹ (computeABADerivatives at u). For a model with one coordinate
    per joint (model_from_robot)."""
    pin = _pin()
    data = model.createData()
    q, qd, qdd, u = (np.asarray(x, dtype=float).reshape(-1) for x in (q, qd, qdd, u))
    dtau_dq, dtau_dv, _ = pin.computeRNEADerivatives(model, data, q, qd, qdd)
    out = {"dtau_dq": np.array(dtau_dq), "dtau_dv": np.array(dtau_dv)}
    data = model.createData()
    dqdd_dq, dqdd_dv, minv = pin.computeABADerivatives(model, data, q, qd, u)
    minv = np.array(minv)
    out.update(dqdd_dq=np.array(dqdd_dq), dqdd_dv=np.array(dqdd_dv), Minv=np.triu(minv) + np.triu(minv, 1).T)
    return out
