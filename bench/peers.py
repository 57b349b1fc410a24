"""The peers of ``python -m bench --peers``: other routes from a robot model to C, built on the very
model of our generated C, checked equal to it, then counted and timed in our harness.

=========  ==============================================================================================
peer       what
=========  ==============================================================================================
pinsx      Pinocchio templated on ``casadi::SX`` (bench/pin_sx.cpp, the pin wheel's C++ headers): each
           Pinocchio algorithm on SX inputs, saved as a ``casadi.Function``, C by CasADi's code generator
pinsxs     the same on the *snapped* model: every number |x| < 1e-12 of the model set to 0 (the 6e-17 and
           2.2e-16 that rpy = ±π/2 leave in the URDF placements, which CasADi cannot fold)
pinsxj     the derivatives as ``casadi.jacobian`` of pinsx's τ and q̈ (``pinsxsj``: of pinsxs's); the
           plant step's Jacobian as ``casadi.jacobian`` of an RK4 step of pinsx's q̈
adam       ADAM's CasADi backend (PyPI adam-robotics), fixed base (H = I, base velocity 0), gravity the
           robot's; τ = (M + diag(armature)) q̈ + h (ADAM's RNEA is the bias h alone), q̈ = solve(M +
           diag(armature), u − h) (ADAM's ABA is floating-base), C the Christoffel symbols of ADAM's M,
           the derivatives as ``casadi.jacobian``; ADAM has no armature: added as above
cg         Pinocchio's CppADCodeGen route (bench/pin_cg.cpp; PyPI cmeel-cppad, cmeel-cppadcodegen): our
           functions through ``pinocchio::CodeGenBase``, CppADCodeGen's zero-order forward C
           (``cgs``: on the snapped model)
cgn        Pinocchio's own CodeGen classes as shipped (CodeGenCRBA, CodeGenRNEA, CodeGenABA,
           CodeGenRNEADerivatives, CodeGenABADerivatives)
=========  ==============================================================================================

**The same model.** The peers read a URDF, our generator a robot file. The robot file is exported
to URDF (:func:`cobot_casadi.integrations.urdf_export.urdf_text`), cut to the chain root → tool
link, and that URDF is what the peers load (Pinocchio's ``buildModelFromUrdf``; ADAM's own URDF
parser), with gravity and armature from the robot file (URDF has neither). For the shipped panda
the exported URDF is the example-robot-data ``panda.urdf`` without the hand (same joint origins
and inertials): :func:`reference_urdf_check` measures the difference of Pinocchio's outputs on the
two. Each peer's CasADi Function is checked against plain Pinocchio (Python) on the URDF at 20
seeded states, and every compiled peer against our generated C at the benchmark's inputs
(≤ 1e-12, max |Δ| / max(1, max |ref|) per output, as the bench's Pinocchio check).
"""
from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np

from cobot_casadi.analysis import reference_pinocchio as pref
from cobot_casadi.codegen.emit import CODEGEN_OPTIONS, work_sizes
from cobot_casadi.codegen.trig import inline_math
from cobot_casadi.integrations import urdf_export
from cobot_casadi.symbolic.kinematics import dense_function

from . import cxx
from . import pinocchio as pn

try:  # optional: PyPI pin (the peers need it; python -m bench without --peers does not)
    import pinocchio as pin
except ImportError:  # pragma: no cover - depends on the installation
    pin = None
try:  # optional: PyPI adam-robotics[casadi]
    from adam.casadi import KinDynComputations as AdamKinDyn
    from adam.core.constants import Representations as AdamRepresentations
except ImportError:  # pragma: no cover - depends on the installation
    AdamKinDyn = AdamRepresentations = None

HERE = Path(__file__).resolve().parent
# The generators' own compile flags: they run once per robot (well under a second); what is
# timed is the C they write, compiled with the bench's flags. -O0 compiles fastest.
GENERATOR_CXXFLAGS = ("-O0", "-std=c++17")
PEER_HEADERS = (HERE / "peers_model.hpp", HERE / "peers_algos.hpp")


def _casadi_dir() -> Path:
    site = pn._site_dir("casadi")
    if site is None:
        raise pn.PinocchioUnavailable("casadi is not installed")
    return site / "casadi"


def pin_sx_program(cxx_cmd: str = "g++") -> cxx.Program:
    """Pinocchio on casadi::SX: links the casadi wheel's libcasadi (rpath there)."""
    pin_inc, eigen_inc = pn.include_dirs()
    cd = _casadi_dir()
    versions = pn.header_versions(pin_inc, eigen_inc)
    return cxx.Program(
        "pin_sx",
        [cxx_cmd, *GENERATOR_CXXFLAGS, *(f"-D{d}" for d in pn.DEFINES), f"-I{HERE}", f"-I{pin_inc}",
         f"-I{cd / 'include'}", f"-I{eigen_inc}", str(HERE / "pin_sx.cpp")],
        [f"-L{cd}", "-lcasadi", f"-Wl,-rpath,{cd}"],
        [HERE / "pin_sx.cpp", *PEER_HEADERS],
        key_extra=[versions["pinocchio"], versions["eigen"]],
        note="compiling Pinocchio on casadi::SX (one translation unit, several minutes; cached afterwards)",
    )


def cppad_lib_dir() -> Path:
    pin_inc, _ = pn.include_dirs()
    return pin_inc.parent / "lib"


def cppadcg_available() -> str | None:
    """None when CppAD and CppADCodeGen's headers (PyPI cmeel-cppad, cmeel-cppadcodegen) are
    there, else the name of the missing package."""
    pin_inc, _ = pn.include_dirs()
    if not (pin_inc / "cppad" / "cppad.hpp").exists():
        return "cmeel-cppad"
    if not (pin_inc / "cppad" / "cg.hpp").exists():
        return "cmeel-cppadcodegen"
    return None


def pin_cg_program(cxx_cmd: str = "g++") -> cxx.Program:
    """Pinocchio + CppADCodeGen: CppAD 2025 needs its small library (CppAD::local::temp_file)."""
    pin_inc, eigen_inc = pn.include_dirs()
    lib = cppad_lib_dir()
    versions = pn.header_versions(pin_inc, eigen_inc)
    return cxx.Program(
        "pin_cg",
        [cxx_cmd, *GENERATOR_CXXFLAGS, *(f"-D{d}" for d in pn.DEFINES), f"-I{HERE}", f"-I{pin_inc}",
         f"-I{eigen_inc}", str(HERE / "pin_cg.cpp")],
        ["-ldl", f"-L{lib}", "-lcppad_lib", f"-Wl,-rpath,{lib}"],
        [HERE / "pin_cg.cpp", *PEER_HEADERS],
        key_extra=[versions["pinocchio"], versions["eigen"]],
        note="compiling Pinocchio + CppADCodeGen (one translation unit, 10+ minutes and ~6 GB; cached afterwards)",
    )


def log_to_stderr(msg: str) -> None:
    print(f"bench: {msg}", file=sys.stderr, flush=True)


# ---- the peers' model: the robot file's URDF ---------------------------------------------------

PEERS = ("pinsx", "pinsxs", "pinsxj", "pinsxsj", "adam", "cg", "cgs", "cgn")
LABELS = {"pinsx": "Pinocchio-in-SX", "pinsxs": "Pinocchio-in-SX snapped", "pinsxj": "jac(Pinocchio-in-SX)",
          "pinsxsj": "jac(Pinocchio-in-SX snapped)", "adam": "ADAM", "cg": "Pinocchio+CppADCodeGen",
          "cgs": "Pinocchio+CppADCodeGen snapped", "cgn": "CppADCodeGen, Pinocchio's classes"}
# the peers that need a package beyond pin and casadi: (importable module or header check, PyPI name)
REQUIRES = {"adam": (("adam", "adam-robotics[casadi]"), ("liecasadi", "adam-robotics[casadi]")),
            "cg": (), "cgs": (), "cgn": ()}
CPPADCG_PEERS = ("cg", "cgs", "cgn")
# the functions the peers compute (bench/peers_algos.hpp) and the derivative functions built from them
PIN_FUNCTIONS = ("fk_jac", "mass", "gravity", "coriolis", "inverse_dynamics", "forward_dynamics",
                 "inverse_dynamics_derivatives", "forward_dynamics_derivatives")
DERIVATIVES = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives", "plant_rk4_jacobian")
FUNCTIONS = (*PIN_FUNCTIONS, "plant_rk4_jacobian")
INPUTS = {"fk_jac": ("q",), "mass": ("q",), "gravity": ("q",), "coriolis": ("q", "qd"),
          "inverse_dynamics": ("q", "qd", "qdd"), "forward_dynamics": ("q", "qd", "u"),
          "inverse_dynamics_derivatives": ("q", "qd", "qdd"), "forward_dynamics_derivatives": ("q", "qd", "u"),
          "plant_rk4_jacobian": ("q", "qd", "u", "dt", "gcomp")}
OUTPUTS = {"fk_jac": ("T", "J"), "mass": ("M",), "gravity": ("g",), "coriolis": ("C",),
           "inverse_dynamics": ("tau",), "forward_dynamics": ("qdd",),
           "inverse_dynamics_derivatives": ("dtau_dq", "dtau_dqd"),
           "forward_dynamics_derivatives": ("qdd", "dqdd_dq", "dqdd_dqd", "dqdd_du"),
           "plant_rk4_jacobian": ("A", "B")}
SNAP = 1e-12  # |x| below this is set to 0 in the snapped model
EQUALITY_TOL = 1e-12
N_STATES = 20
STATES_SEED = 20251215
JOINT_CODES = {"JointModelRX": "RX", "JointModelRY": "RY", "JointModelRZ": "RZ", "JointModelPX": "PX",
               "JointModelPY": "PY", "JointModelPZ": "PZ", "JointModelRevoluteUnaligned": "RU",
               "JointModelPrismaticUnaligned": "PU"}


class PeersUnavailable(RuntimeError):
    """A peer cannot be built here; the message names what is missing (one line)."""


def missing_requirements(peers: tuple[str, ...] = PEERS) -> list[str]:
    """The PyPI packages the selected peers need and that are not installed."""
    missing: list[str] = []
    if pn._site_dir("pinocchio") is None:
        missing.append("pin")
    for peer in peers:
        for module, package in REQUIRES.get(peer, ()):
            if importlib.util.find_spec(module) is None and package not in missing:
                missing.append(package)
    if any(p in CPPADCG_PEERS for p in peers) and "pin" not in missing:
        pkg = cppadcg_available()
        if pkg is not None and pkg not in missing:
            missing.append(pkg)
    return missing


def check_requirements(peers: tuple[str, ...] = PEERS) -> None:
    missing = missing_requirements(peers)
    if missing:
        raise PeersUnavailable(
            f"--peers needs the PyPI package(s) {', '.join(missing)} (pip install -e '.[bench]'; "
            "or choose peers with --peer)")


def chain_urdf(robot) -> tuple[str, str]:
    """(the robot file's URDF cut to the chain root -> tool link, the tool link's name): the exported
    DH frames and other named frames off that path are dropped, the joints and inertials stay."""
    text = urdf_export.urdf_text(robot)
    tip = urdf_export.tool_link(robot)
    root = ET.fromstring(text)
    parent_of = {j.find("child").get("link"): j.find("parent").get("link") for j in root.findall("joint")}
    keep, link = {tip}, tip
    while link in parent_of:
        link = parent_of[link]
        keep.add(link)
    for el in list(root):
        if el.tag == "link" and el.get("name") not in keep:
            root.remove(el)
        elif el.tag == "joint" and el.find("child").get("link") not in keep:
            root.remove(el)
    return ET.tostring(root, encoding="unicode"), tip


def pinocchio_model(robot, urdf: str, tip: str):
    """(Pinocchio's model of `urdf` with the robot file's gravity and armature, the tool frame id)."""
    model = pin.buildModelFromXML(urdf)
    if model.nv != robot.n or model.nq != robot.n:
        raise PeersUnavailable(f"{robot.name}: Pinocchio reads nq = {model.nq}, nv = {model.nv} from the URDF "
                               f"(continuous joints are not supported by the peers), the robot has {robot.n} joints")
    model.gravity = pin.Motion(robot.base.matrix[:3, :3] @ np.asarray(robot.gravity, dtype=float), np.zeros(3))
    model.armature = np.asarray(robot.armature, dtype=float).copy()
    return model, model.getFrameId(tip)


def _snap(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a[np.abs(a) < SNAP] = 0.0
    return a


def snapped_model(model):
    """The model with every placement and inertia entry |x| < SNAP set to 0."""
    m = model.copy()
    for i in range(1, m.njoints):
        M = m.jointPlacements[i]
        m.jointPlacements[i] = pin.SE3(_snap(M.rotation), _snap(M.translation))
        I = m.inertias[i]
        m.inertias[i] = pin.Inertia(I.mass, _snap(I.lever), _snap(I.inertia))
    for k in range(len(m.frames)):
        fr = m.frames[k]
        fr.placement = pin.SE3(_snap(fr.placement.rotation), _snap(fr.placement.translation))
        m.frames[k] = fr
    return m


def _nums(xs) -> str:
    return " ".join(repr(float(x)) for x in np.asarray(xs, dtype=float).ravel())


def _se3_text(M) -> str:
    return _nums(M.rotation.ravel()) + " " + _nums(M.translation)  # R row-major, then p


def model_text(model, tip_id: int, note: str = "") -> str:
    """The model in the format of bench/peers_model.hpp."""
    lines = [f"# {note}".rstrip(), "gravity " + _nums(model.gravity.linear)]
    for i in range(1, model.njoints):
        jm = model.joints[i]
        code = JOINT_CODES.get(jm.shortname())
        if code is None or jm.nq != 1:
            raise PeersUnavailable(f"joint {model.names[i]}: {jm.shortname()} is not supported by the peers")
        axis = np.asarray(jm.extract().axis) if code in ("RU", "PU") else np.zeros(3)
        I = model.inertias[i]
        Ic = I.inertia
        lines.append(" ".join(["joint", model.names[i], code, str(model.parents[i]), _nums(axis),
                               _se3_text(model.jointPlacements[i]), repr(float(I.mass)), _nums(I.lever),
                               _nums([Ic[0, 0], Ic[0, 1], Ic[1, 1], Ic[0, 2], Ic[1, 2], Ic[2, 2]]),
                               repr(float(model.armature[model.idx_vs[i]]))]))
    fr = model.frames[tip_id]
    lines.append(f"tip {fr.parentJoint} {_se3_text(fr.placement)}")
    return "\n".join(lines) + "\n"


def states(robot, n: int = N_STATES, seed: int = STATES_SEED) -> list[dict[str, np.ndarray]]:
    """Seeded states: q inside the limits (10 % margin), q̇ up to the speed limits, q̈ in [-5, 5],
    u up to 30 % of the torque limits."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.q_range
    span = hi - lo
    vmax = robot.qd_max if robot.qd_max is not None else np.ones(robot.n)
    tmax = robot.tau_max if robot.tau_max is not None else 10.0 * np.ones(robot.n)
    return [{"q": rng.uniform(lo + 0.1 * span, hi - 0.1 * span), "qd": rng.uniform(-vmax, vmax),
             "qdd": rng.uniform(-5.0, 5.0, robot.n), "u": rng.uniform(-0.3 * tmax, 0.3 * tmax)} for _ in range(n)]


def reference(model, tip_id: int, suffix: str, s: dict[str, np.ndarray]) -> list[np.ndarray]:
    """Plain Pinocchio (Python) outputs of `suffix` at state s, laid out as our function's outputs."""
    d = model.createData()
    q, v = s["q"], s["qd"]
    if suffix == "fk_jac":
        J = pin.computeFrameJacobian(model, d, q, tip_id, pin.LOCAL_WORLD_ALIGNED)
        pin.framesForwardKinematics(model, d, q)
        return [d.oMf[tip_id].homogeneous.copy(), np.array(J)]
    if suffix == "mass":
        M = np.triu(pin.crba(model, d, q))
        return [M + np.triu(M, 1).T]
    if suffix == "gravity":
        return [pin.computeGeneralizedGravity(model, d, q).copy()]
    if suffix == "coriolis":
        return [pin.computeCoriolisMatrix(model, d, q, v).copy()]
    if suffix == "inverse_dynamics":
        return [pin.rnea(model, d, q, v, s["qdd"]).copy()]
    if suffix == "forward_dynamics":
        return [pin.aba(model, d, q, v, s["u"]).copy()]
    if suffix == "inverse_dynamics_derivatives":
        dq, dv, _ = pin.computeRNEADerivatives(model, d, q, v, s["qdd"])
        return [np.array(dq), np.array(dv)]
    if suffix == "forward_dynamics_derivatives":
        dq, dv, minv = pin.computeABADerivatives(model, d, q, v, s["u"])
        minv = np.triu(np.array(minv))
        return [d.ddq.copy(), np.array(dq), np.array(dv), minv + np.triu(minv, 1).T]
    raise KeyError(suffix)


def rel_error(got: list[np.ndarray], ref: list[np.ndarray]) -> float:
    """max over outputs of max |got − ref| / max(1, max |ref|): the bench's equality metric."""
    worst = 0.0
    for g, r in zip(got, ref):
        r = np.asarray(r, dtype=float)
        g = np.asarray(g, dtype=float).reshape(-1, order="F")
        if g.size != r.size:
            return float("inf")
        r = r.reshape(-1, order="F")
        worst = max(worst, float(np.max(np.abs(g - r))) / max(1.0, float(np.max(np.abs(r)))))
    return worst


def reference_urdf_check(robot, model, tip_id: int, n_states: int = 5) -> dict | None:
    """For the shipped panda: worst difference of Pinocchio's outputs on the exported URDF and on
    example-robot-data's panda.urdf without the hand (flange panda_link8), every Pinocchio function
    of the peers, over a few seeded states. None for other robots or without example-robot-data."""
    if robot.name != "panda" or robot.n != 7:
        return None
    try:
        ref_model, ref_tip = pref.panda_arm_from_urdf()
    except (FileNotFoundError, RuntimeError) as exc:
        return {"error": str(exc)}
    ref_model.armature = model.armature.copy()
    ref_model.gravity = model.gravity
    worst = {}
    for s in states(robot, n_states, seed=STATES_SEED + 1):
        for suffix in PIN_FUNCTIONS:
            e = rel_error([np.asarray(x).reshape(-1, order="F") for x in reference(model, tip_id, suffix, s)],
                          reference(ref_model, ref_tip, suffix, s))
            worst[suffix] = max(worst.get(suffix, 0.0), e)
    return {"urdf": "example-robot-data panda_description/urdf/panda.urdf, hand removed, flange panda_link8",
            "max_rel_diff": worst}


# ---- the peers' functions ----------------------------------------------------------------------


def _name(peer: str, robot, suffix: str) -> str:
    return f"{peer}_{robot.name}_{suffix}"


def _symbols(robot, suffix: str, kind=ca.SX) -> list:
    return [kind.sym(nm, robot.n if nm not in ("dt", "gcomp") else 1) for nm in INPUTS[suffix]]


def _function(peer: str, robot, suffix: str, ins: list, outs: list) -> ca.Function:
    """A peer's Function with our function's input and output names, dense outputs, CSE (as ours)."""
    return dense_function(_name(peer, robot, suffix), dict(zip(INPUTS[suffix], ins)), dict(zip(OUTPUTS[suffix], outs)))


def pinsx_functions(binary: Path, model_file: Path, peer: str, robot, work: Path) -> dict[str, ca.Function]:
    """Run bench/pin_sx.cpp's program on the model file: {suffix: Function} for PIN_FUNCTIONS."""
    work.mkdir(parents=True, exist_ok=True)
    for old in work.glob("*.casadi"):
        old.unlink()
    proc = subprocess.run([str(binary), str(model_file), str(work), peer], capture_output=True, text=True)
    if proc.returncode != 0:
        raise PeersUnavailable(f"pin_sx failed on {model_file.name}: {proc.stderr.strip()[-500:]}")
    out = {}
    for suffix in PIN_FUNCTIONS:
        f = ca.Function.load(str(work / f"{suffix}.casadi"))
        ins = _symbols(robot, suffix)
        out[suffix] = _function(peer, robot, suffix, ins, f.call(ins))
    return out


def rk4_step(robot, fd: ca.Function, grav: ca.Function, q, qd, u, dt, gcomp):
    """(q_next, qd_next) of one RK4 step of q̈ = fd(q, q̇, u + gcomp g(q)), u held (as
    ``<robot>_plant_rk4``)."""
    def f(xq, xqd):
        return xqd, fd(xq, xqd, u + gcomp * grav(xq))

    k1q, k1v = f(q, qd)
    k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
    k3q, k3v = f(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
    k4q, k4v = f(q + dt * k3q, qd + dt * k3v)
    return (q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


def rk4_jacobian_composed(peer: str, robot, fdd: ca.Function, grav: ca.Function) -> ca.Function:
    """The RK4 step's Jacobian composed stage by stage from a peer's forward-dynamics derivatives
    (q̈, ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹) and gravity, as ``<robot>_plant_rk4_jacobian`` composes ours: K_i =
    A_i (I + c_i dt K_(i−1)), Φ = I + dt/6 (K1 + 2K2 + 2K3 + K4); the stage is one generated
    function called four times."""
    n = robot.n
    q, qd, uc = (ca.SX.sym(s, n) for s in ("q", "qd", "uc"))
    g = grav(q)
    stage = ca.Function(f"{_name(peer, robot, 'plant_rk4_jacobian')}_stage", [q, qd, uc], fdd.call([q, qd, uc]),
                        {"cse": True})
    gravity = ca.Function(f"{_name(peer, robot, 'plant_rk4_jacobian')}_gravity", [q], [g, ca.jacobian(g, q)],
                          {"cse": True})
    Q, QD, U = (ca.MX.sym(s, n) for s in ("q", "qd", "u"))
    DT, GC = ca.MX.sym("dt"), ca.MX.sym("gcomp")
    I2 = ca.MX.eye(2 * n)

    def derivatives(xq, xqd):
        gq, dg = gravity(xq)
        qdd, dq, dqd, Minv = stage(xq, xqd, U + GC * gq)
        A = ca.vertcat(ca.horzcat(ca.MX.zeros(n, n), ca.MX.eye(n)), ca.horzcat(dq + GC * (Minv @ dg), dqd))
        return ca.vertcat(xqd, qdd), A, ca.vertcat(ca.MX.zeros(n, n), Minv)

    x = ca.vertcat(Q, QD)
    f, A, B = derivatives(Q, QD)
    ks, Ks, Kus = [f], [A], [B]
    for c in (0.5, 0.5, 1.0):
        xs = x + c * DT * ks[-1]
        f, A, B = derivatives(xs[:n], xs[n:])
        ks.append(f)
        Ks.append(A @ (I2 + c * DT * Ks[-1]))
        Kus.append(A @ (c * DT * Kus[-1]) + B)
    A_step = I2 + DT / 6 * (Ks[0] + 2 * Ks[1] + 2 * Ks[2] + Ks[3])
    B_step = DT / 6 * (Kus[0] + 2 * Kus[1] + 2 * Kus[2] + Kus[3])
    return ca.Function(_name(peer, robot, "plant_rk4_jacobian"), [Q, QD, U, DT, GC],
                       [ca.densify(A_step), ca.densify(B_step)], list(INPUTS["plant_rk4_jacobian"]), ["A", "B"])


def jacobian_functions(peer: str, robot, src: dict[str, ca.Function]) -> dict[str, ca.Function]:
    """The derivatives as casadi.jacobian of a peer's τ and q̈ expressions, and of an RK4 step of its q̈."""
    out = {}
    q, qd, qdd = _symbols(robot, "inverse_dynamics_derivatives")
    tau = src["inverse_dynamics"](q, qd, qdd)
    out["inverse_dynamics_derivatives"] = _function(peer, robot, "inverse_dynamics_derivatives", [q, qd, qdd],
                                                    [ca.jacobian(tau, q), ca.jacobian(tau, qd)])
    q, qd, u = _symbols(robot, "forward_dynamics_derivatives")
    a = src["forward_dynamics"](q, qd, u)
    out["forward_dynamics_derivatives"] = _function(peer, robot, "forward_dynamics_derivatives", [q, qd, u],
                                                    [a, ca.jacobian(a, q), ca.jacobian(a, qd), ca.jacobian(a, u)])
    q, qd, u, dt, gcomp = _symbols(robot, "plant_rk4_jacobian")
    qn, qdn = rk4_step(robot, src["forward_dynamics"], src["gravity"], q, qd, u, dt, gcomp)
    y, x = ca.vertcat(qn, qdn), ca.vertcat(q, qd)
    out["plant_rk4_jacobian"] = _function(peer, robot, "plant_rk4_jacobian", [q, qd, u, dt, gcomp],
                                          [ca.jacobian(y, x), ca.jacobian(y, u)])
    return out


def adam_functions(peer: str, robot, urdf_path: Path, joint_names: list[str], tip: str,
                   gravity: np.ndarray) -> dict[str, ca.Function]:
    """ADAM's CasADi backend on the URDF, fixed base (see the module docstring)."""
    if AdamKinDyn is None:
        raise PeersUnavailable("the adam peer needs PyPI adam-robotics[casadi]")
    kd = AdamKinDyn(str(urdf_path), list(joint_names), gravity=np.array([*gravity, 0.0, 0.0, 0.0]))
    kd.set_frame_velocity_representation(AdamRepresentations.MIXED_REPRESENTATION)
    n = robot.n
    H = ca.SX(ca.DM.eye(4))
    q, qd, qdd, u = (ca.SX.sym(nm, n) for nm in ("q", "qd", "qdd", "u"))
    arm = ca.diag(ca.DM(np.asarray(robot.armature, dtype=float)))
    M = kd.mass_matrix(H, q)[6:, 6:]
    Ma = M + arm  # ADAM has no armature: added as a URDF user must
    g = kd.gravity_term(H, q)[6:]
    h = kd.bias_force(H, q, ca.SX.zeros(6), qd)[6:]  # C(q, q̇) q̇ + g(q)
    dM = [ca.jacobian(M[:, j], q) for j in range(n)]  # dM[j][i, k] = ∂M_ij/∂q_k
    C = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = 0.5 * sum((dM[j][i, k] + dM[k][i, j] - dM[k][j, i]) * qd[k] for k in range(n))
    tau = Ma @ qdd + h
    a = ca.solve(Ma, u - h)
    fs = {
        "fk_jac": _function(peer, robot, "fk_jac", [q], [kd.forward_kinematics(tip, H, q), kd.jacobian(tip, H, q)[:, 6:]]),
        "mass": _function(peer, robot, "mass", [q], [Ma]),
        "gravity": _function(peer, robot, "gravity", [q], [g]),
        "coriolis": _function(peer, robot, "coriolis", [q, qd], [C]),
        "inverse_dynamics": _function(peer, robot, "inverse_dynamics", [q, qd, qdd], [tau]),
        "forward_dynamics": _function(peer, robot, "forward_dynamics", [q, qd, u], [a]),
        "inverse_dynamics_derivatives": _function(peer, robot, "inverse_dynamics_derivatives", [q, qd, qdd],
                                                  [ca.jacobian(tau, q), ca.jacobian(tau, qd)]),
        "forward_dynamics_derivatives": _function(peer, robot, "forward_dynamics_derivatives", [q, qd, u],
                                                  [a, ca.jacobian(a, q), ca.jacobian(a, qd), ca.jacobian(a, u)]),
    }
    return fs


def check_functions(model, tip_id: int, fs: dict[str, ca.Function], robot) -> dict[str, float]:
    """{suffix: worst rel_error over the seeded states} of each Function (CasADi's VM) against plain
    Pinocchio on the URDF model (the functions Pinocchio has; the RK4 Jacobians are checked against
    our C by the compiled-C check)."""
    out = {}
    sts = states(robot)
    for suffix, f in fs.items():
        if suffix not in PIN_FUNCTIONS:
            continue
        worst = 0.0
        for s in sts:
            got = f.call([ca.DM(s[nm]) for nm in INPUTS[suffix]])
            worst = max(worst, rel_error([np.array(x).reshape(-1, order="F") for x in got],
                                         reference(model, tip_id, suffix, s)))
        out[suffix] = worst
    return out


def cg_sources(binary: Path, model_file: Path, prefix: str, work: Path, native: bool = False) -> dict[str, dict]:
    """Run bench/pin_cg.cpp's program: {name: {"source": forward_zero .c, "nx", "ny", "seconds"}}."""
    work = Path(work).resolve()  # the program runs in `work`: relative paths would point elsewhere
    work.mkdir(parents=True, exist_ok=True)
    cmd = [str(binary), str(Path(model_file).resolve()), str(work), prefix] + (["--native"] if native else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=work)
    if proc.returncode != 0:
        raise PeersUnavailable(f"pin_cg failed on {model_file.name}: {proc.stderr.strip()[-500:]}")
    out = {}
    for line in proc.stdout.splitlines():
        if line.startswith("fn "):
            _, name, nx, ny, secs = line.split()
            out[name] = {"source": work / name / f"{name}_forward_zero.c", "nx": int(nx), "ny": int(ny),
                         "seconds": float(secs)}
    return out


# ---- the peers' C ------------------------------------------------------------------------------

VARIANTS = ("natural", "sametrig")
CG_HEAD = """/* CppADCodeGen's zero-order forward C of {name} (Pinocchio {what}), with a CasADi-style entry point
 * (bench/peers.py): arg[0] = x (all inputs, contiguous), res[0] = y (all outputs, contiguous) */
#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int int
#endif
"""
CG_ENTRY = """
int {name}(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem) {{
  struct LangCAtomicFun atomic = {{0, 0, 0}}; /* no atomic functions in these models */
  (void)iw; (void)w; (void)mem;
  {name}_forward_zero(arg, res, atomic);
  return 0;
}}
"""
_CG_TRIG = re.compile(r"=\s+(sin|cos)\(")
_CG_ANCHOR = "#ifndef casadi_int"


@dataclass
class Unit:
    """One peer's C function as the harness calls it (CasADi's calling convention)."""

    peer: str
    suffix: str
    name: str  # the C symbol
    source: str  # the natural C (libm trig)
    inputs: list[tuple[str, int, int]]  # (name, rows, cols) as the index header lists them
    outputs: list[tuple[str, int, int]]
    sizes: tuple[int, int, int, int]  # sz_arg, sz_res, sz_iw, sz_w
    kind: str  # "casadi" or "cg"
    unpack: Callable[[np.ndarray], dict[str, np.ndarray]]  # dumped outputs -> {our output name: flat, column-major}
    info: dict = field(default_factory=dict)

    def source_of(self, variant: str) -> str:
        """The C of `variant`: "natural" as the peer writes it, "sametrig" with every sin/cos call
        replaced by our generated files' inline sin/cos (cobot_casadi.codegen.trig.inline_math)."""
        if variant == "natural":
            return self.source
        if self.kind == "casadi":
            return inline_math(self.source, self.name, "inline")
        # CppADCodeGen writes "v[3] = cos(x[0]);": the same pass after one normalisation; its
        # <math.h> comes after the anchor where the inline sin/cos go, which use NAN: included first
        return "#include <math.h>\n" + inline_math(_CG_TRIG.sub(r"=\1(", self.source), self.name, "inline")

    def header_lines(self) -> list[str]:
        up = self.name.upper()
        lines = [f"#define {up}_SZ_{k} {v}" for k, v in zip(("ARG", "RES", "IW", "W"), self.sizes)]
        lines += [f"#define {up}_IN_{nm.upper()} {i}  /* {r}x{c} */" for i, (nm, r, c) in enumerate(self.inputs)]
        lines += [f"#define {up}_OUT_{nm.upper()} {i}  /* {r}x{c} */" for i, (nm, r, c) in enumerate(self.outputs)]
        lines.append(f"int {self.name}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);")
        return lines


def casadi_unit(peer: str, suffix: str, f: ca.Function) -> Unit:
    cg = ca.CodeGenerator(f.name(), CODEGEN_OPTIONS)
    cg.add(f)
    src = cg.dump()
    ins = [(f.name_in(i), *f.size_in(i)) for i in range(f.n_in())]
    outs = [(f.name_out(i), *f.size_out(i)) for i in range(f.n_out())]
    sizes = [0]
    for _, r, c in outs:
        sizes.append(sizes[-1] + r * c)

    def unpack(flat: np.ndarray) -> dict[str, np.ndarray]:
        return {nm: flat[sizes[k]:sizes[k + 1]] for k, (nm, _, _) in enumerate(outs)}

    return Unit(peer, suffix, f.name(), src, ins, outs, work_sizes(src), "casadi", unpack,
                {"n_nodes": int(f.n_nodes()), "n_instructions": int(f.n_instructions())})


def _rowmajor(flat: np.ndarray, n: int) -> np.ndarray:
    return flat.reshape(n, n).reshape(-1, order="F")


def cg_unit(peer: str, suffix: str, name: str, meta: dict, n: int, native: str | None = None) -> Unit:
    """A CppADCodeGen function: `native` is Pinocchio's class name (its own output layout) or None
    (ours: the outputs of OUTPUTS[suffix] one after the other, column-major)."""
    body = Path(meta["source"]).read_text(encoding="utf-8")
    what = f"CodeGen class {native}" if native else "on AD<CG<double>> through CodeGenBase"
    src = CG_HEAD.format(name=name, what=what) + body + CG_ENTRY.format(name=name)
    nx, ny = meta["nx"], meta["ny"]
    if native is None:
        sizes = {"fk_jac": [16, 6 * n]}.get(suffix) or [n * n if o in ("M", "C") or o.startswith("d") else n
                                                        for o in OUTPUTS[suffix]]
        bounds = np.cumsum([0, *sizes])

        def unpack(flat):
            return {o: flat[bounds[k]:bounds[k + 1]] for k, o in enumerate(OUTPUTS[suffix])}
    elif native == "crba":
        def unpack(flat):
            M, k = np.zeros((n, n)), 0
            for i in range(n):
                for j in range(i, n):
                    M[i, j] = M[j, i] = flat[k]
                    k += 1
            return {"M": M.reshape(-1, order="F")}
    elif native in ("rnea", "aba"):
        def unpack(flat):
            return {OUTPUTS[suffix][0]: flat[:n]}
    else:  # partial_rnea, partial_aba: three row-major blocks
        keys = ("dtau_dq", "dtau_dqd") if native == "partial_rnea" else ("dqdd_dq", "dqdd_dqd", "dqdd_du")

        def unpack(flat):
            return {k: _rowmajor(flat[i * n * n:(i + 1) * n * n], n) for i, k in enumerate(keys)}
    return Unit(peer, suffix, name, src, [("x", nx, 1)], [("y", ny, 1)], (1, 1, 0, 0), "cg", unpack,
                {"native_class": native, "generation_s": meta["seconds"]})


NATIVE = {"crba": "mass", "rnea": "inverse_dynamics", "aba": "forward_dynamics",
          "partial_rnea": "inverse_dynamics_derivatives", "partial_aba": "forward_dynamics_derivatives"}


# ---- one robot's peers ---------------------------------------------------------------------------


@dataclass
class PeerSet:
    """Every selected peer of one robot: its C units and how they were made."""

    robot_name: str
    units: list[Unit]
    info: dict


def build_peer_set(robot, peers: tuple[str, ...], work: Path, log: Callable[[str], None] = log_to_stderr,
                   cxx_cmd: str = "g++") -> PeerSet:
    """Build the peers' functions of `robot` (flag-independent: the C is compiled per flag set by
    bench/peer_bench.py) and check each against plain Pinocchio on the URDF."""
    check_requirements(peers)
    work.mkdir(parents=True, exist_ok=True)
    urdf, tip = chain_urdf(robot)
    urdf_path = work / "chain.urdf"
    urdf_path.write_text(urdf, encoding="utf-8")
    model, tip_id = pinocchio_model(robot, urdf, tip)
    snapped = snapped_model(model)
    files = {"model": work / "model.txt", "snapped": work / "model_snapped.txt"}
    files["model"].write_text(model_text(model, tip_id, f"{robot.name}: {urdf_path.name}"), encoding="utf-8")
    files["snapped"].write_text(model_text(snapped, tip_id, f"{robot.name}: {urdf_path.name}, |x| < {SNAP:g} set to 0"),
                                encoding="utf-8")
    info: dict = {"urdf": f"robot file {Path(robot.source).name} exported by cobot_casadi.integrations.urdf_export, "
                          f"cut to the chain {urdf_export.urdf_root(robot)} -> {tip}",
                  "tip": tip, "joints": list(model.names)[1:], "peers": list(peers), "generation_s": {},
                  "equality_python": {}, "builds": {}, "reference_urdf": reference_urdf_check(robot, model, tip_id)}
    functions: dict[str, dict[str, ca.Function]] = {}
    units: list[Unit] = []
    want_sx = [p for p in ("pinsx", "pinsxs") if p in peers or p + "j" in peers]
    if want_sx:
        built = cxx.build(pin_sx_program(cxx_cmd), log)
        info["builds"]["pin_sx"] = _build_info(built)
        for peer in want_sx:
            t0 = time.perf_counter()
            fs = pinsx_functions(built["binary"], files["snapped" if peer == "pinsxs" else "model"], peer, robot,
                                 work / peer)
            fs["plant_rk4_jacobian"] = rk4_jacobian_composed(peer, robot, fs["forward_dynamics_derivatives"],
                                                             fs["gravity"])
            info["generation_s"][peer] = time.perf_counter() - t0
            functions[peer] = fs
            if peer + "j" in peers:
                t0 = time.perf_counter()
                functions[peer + "j"] = jacobian_functions(peer + "j", robot, fs)
                info["generation_s"][peer + "j"] = time.perf_counter() - t0
    if "adam" in peers:
        t0 = time.perf_counter()
        functions["adam"] = adam_functions("adam", robot, urdf_path, info["joints"], tip, model.gravity.linear)
        info["generation_s"]["adam"] = time.perf_counter() - t0
    for peer, fs in functions.items():
        if peer not in peers:
            continue
        log(f"[{robot.name}] {LABELS[peer]}: checking {len(fs)} functions against Pinocchio (Python) at {N_STATES} states")
        info["equality_python"][peer] = check_functions(snapped if peer.startswith("pinsxs") else model, tip_id, fs, robot)
        for suffix, f in fs.items():
            units.append(casadi_unit(peer, suffix, f))
    want_cg = [p for p in CPPADCG_PEERS if p in peers]
    if want_cg:
        built = cxx.build(pin_cg_program(cxx_cmd), log)
        info["builds"]["pin_cg"] = _build_info(built)
        for peer in want_cg:
            t0 = time.perf_counter()
            prefix = f"{peer}_{robot.name}"
            mf = files["snapped" if peer == "cgs" else "model"]
            metas = cg_sources(built["binary"], mf, prefix, work / peer, native=peer == "cgn")
            for name, meta in metas.items():
                key = name[len(prefix) + 1:]
                suffix = NATIVE[key] if peer == "cgn" else key
                units.append(cg_unit(peer, suffix, name, meta, robot.n, native=key if peer == "cgn" else None))
            info["generation_s"][peer] = time.perf_counter() - t0
    bad = {(p, s): e for p, errs in info["equality_python"].items() for s, e in errs.items() if e > EQUALITY_TOL}
    for (p, s), e in bad.items():
        log(f"[{robot.name}] WARNING: {LABELS[p]} {s} differs from Pinocchio (Python) by {e:.1e} > {EQUALITY_TOL:g}")
    return PeerSet(robot.name, units, info)


def _build_info(built: dict) -> dict:
    return {k: built.get(k) for k in ("command", "compile_s", "cpu_s", "max_rss_mb", "cached")}
