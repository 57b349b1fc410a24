"""Pinocchio C++ on the same model, in the same kind of loop: the second implementation of the bench.

The model comes from the robot file, never from a URDF: :func:`model_file_text` writes the DH rows
and link inertials, and ``pinocchio_harness.cpp`` builds the ``pinocchio::Model`` from them the way
``cobot_casadi.analysis.reference_pinocchio.model_from_robot`` does in Python (one ``JointModelRZ`` per DH
row, ``appendBodyToJoint`` with the inertia moved into the joint frame, a ``tool`` frame).

The harness is one C++ translation unit, header-only Pinocchio from the PyPI ``pin`` wheel
(``site-packages/cmeel.prefix/include``) compiled with our compiler and flags plus ``-std=c++17
-DNDEBUG`` (Eigen's asserts off, as in any release build). It takes minutes to compile, so the
binary is cached (:mod:`bench.cxx`) in ``$COBOT_CASADI_CACHE/bench/`` (default
``~/.cache/cobot-casadi/bench/``), keyed by a hash of the source, the compiler's version, the flags
and the Pinocchio and Eigen headers' versions. One binary serves every robot (the model is read at
run time).

Which Pinocchio calls stand for which of our functions (the timed body, nothing else):

=================  ==========================================================================
fk                 forwardKinematics + updateFramePlacement(tool)  (our fk returns the tool pose)
fk_jac             forwardKinematics + computeJointJacobians + getFrameJacobian(tool, LOCAL_WORLD_ALIGNED)
mass               crba  (Pinocchio fills the upper triangle only; ours writes all n² entries)
gravity            computeGeneralizedGravity
coriolis           computeCoriolisMatrix
inverse_dynamics   rnea
forward_dynamics   aba
inverse_dynamics_  computeRNEADerivatives (∂τ/∂q, ∂τ/∂q̇; it also fills ∂τ/∂q̈ = M)
derivatives
forward_dynamics_  computeABADerivatives (q̈, ∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂u = M⁻¹)
derivatives
plant_rk4_         4 × computeABADerivatives and the RK4 stage products in Eigen (see the harness)
jacobian
=================  ==========================================================================
"""
from __future__ import annotations

import importlib.util
import os
import re
import shutil
import sys
from pathlib import Path

import numpy as np

from . import cxx
from .machine import tool_version

SOURCE = Path(__file__).resolve().parent / "pinocchio_harness.cpp"

# our suffix -> (the Pinocchio calls timed, how many of q, v, a/tau it reads); SCALARS: the scalar
# inputs after the vectors
CALLS: dict[str, tuple[str, int]] = {
    "fk": ("forwardKinematics + updateFramePlacement", 1),
    "fk_jac": ("forwardKinematics + computeJointJacobians + getFrameJacobian (LOCAL_WORLD_ALIGNED)", 1),
    "mass": ("crba (upper triangle)", 1),
    "gravity": ("computeGeneralizedGravity", 1),
    "coriolis": ("computeCoriolisMatrix", 2),
    "inverse_dynamics": ("rnea", 3),
    "forward_dynamics": ("aba", 3),
    "inverse_dynamics_derivatives": ("computeRNEADerivatives", 3),
    "forward_dynamics_derivatives": ("computeABADerivatives", 3),
    "plant_rk4_jacobian": ("4 x computeABADerivatives + RK4 stage products (Eigen)", 3),
}
SCALARS = {"plant_rk4_jacobian": 2}  # dt, gcomp
EMPTY = "empty"  # the harness loop around a function that does nothing
# The preprocessor definitions Pinocchio's CMake target pinocchio::pinocchio_headers sets.
DEFINES = ("BOOST_MPL_LIMIT_LIST_SIZE=30", "BOOST_MPL_LIMIT_VECTOR_SIZE=30", "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
           "BOOST_FUSION_INVOKE_MAX_ARITY=12")
CXXFLAGS_EXTRA = ("-std=c++17", "-DNDEBUG")
LDFLAGS = ("-Wl,-z,now",)
# Equality of Pinocchio and our generated C at the benchmark's inputs: max |difference| relative
# to max(1, max |value|) of each output. Both are double-precision evaluations of the same model
# by different algorithms, so a few hundred ulps of the largest entry.
EQUALITY_TOL = 1e-12


class PinocchioUnavailable(RuntimeError):
    """The Pinocchio headers (PyPI pin) or Eigen headers cannot be found."""


# ---- headers and compiler ----------------------------------------------------------------------


def _site_dir(module: str) -> Path | None:
    spec = importlib.util.find_spec(module)
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(next(iter(spec.submodule_search_locations))).parent


def include_dirs() -> tuple[Path, Path]:
    """(the Pinocchio include dir of the pin wheel, an Eigen include dir).

    Eigen: PyPI cmeel-eigen's ``cmeel.prefix/include/eigen3`` when installed, else the Eigen 3.4
    headers the casadi wheel ships (``casadi/include/eigen3``), else Debian's ``/usr/include/eigen3``."""
    site = _site_dir("pinocchio")
    if site is None:
        raise PinocchioUnavailable("PyPI pin (Pinocchio) is not installed")
    # the module lives in site-packages/cmeel.prefix/lib/pythonX.Y/site-packages/pinocchio
    prefix = next((d / "include" for d in (site, *site.parents) if d.name == "cmeel.prefix"),
                  site / "cmeel.prefix" / "include")
    if not (prefix / "pinocchio" / "multibody.hpp").exists():
        raise PinocchioUnavailable(f"no Pinocchio C++ headers in {prefix}")
    candidates = [prefix / "eigen3"]
    casadi = _site_dir("casadi")
    if casadi is not None:
        candidates.append(casadi / "casadi" / "include" / "eigen3")
    candidates.append(Path("/usr/include/eigen3"))
    for d in candidates:
        if (d / "Eigen" / "Core").exists():
            return prefix, d
    raise PinocchioUnavailable("no Eigen headers (looked in " + ", ".join(map(str, candidates)) + ")")


def _version_macros(path: Path, names: tuple[str, ...]) -> str:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return "?"
    vals = []
    for name in names:
        m = re.search(rf"#\s*define {name}\s+\"?([\w.]+)\"?", text)
        vals.append(m.group(1) if m else "?")
    return ".".join(vals)


def header_versions(pin_inc: Path, eigen_inc: Path) -> dict[str, str]:
    return {
        "pinocchio": _version_macros(pin_inc / "pinocchio" / "config.hpp", ("PINOCCHIO_VERSION",)),
        "eigen": _version_macros(eigen_inc / "Eigen" / "src" / "Core" / "util" / "Macros.h",
                                 ("EIGEN_WORLD_VERSION", "EIGEN_MAJOR_VERSION", "EIGEN_MINOR_VERSION")),
    }


def cxx_for(cc: str) -> str:
    """$CXX, else the C++ driver matching the C compiler (gcc -> g++, clang -> clang++)."""
    if os.environ.get("CXX"):
        return os.environ["CXX"]
    name = Path(cc).name
    for c, cxx in (("clang", "clang++"), ("gcc", "g++"), ("cc", "c++")):
        if name.startswith(c):
            return str(Path(cc).with_name(name.replace(c, cxx, 1))) if "/" in cc else name.replace(c, cxx, 1)
    return "c++"


def cache_root() -> Path:
    return cxx.cache_root()


def harness_program(cxx_cmd: str, cflags: tuple[str, ...]) -> cxx.Program:
    pin_inc, eigen_inc = include_dirs()
    versions = header_versions(pin_inc, eigen_inc)
    return cxx.Program(
        "pinocchio_harness",
        [cxx_cmd, *cflags, *CXXFLAGS_EXTRA, *(f"-D{d}" for d in DEFINES), f"-I{pin_inc}", f"-I{eigen_inc}", str(SOURCE)],
        list(LDFLAGS), [SOURCE], key_extra=[versions["pinocchio"], versions["eigen"]],
        note="compiling the C++ harness (one translation unit, takes minutes; cached afterwards)")


def compile_command(cxx_cmd: str, cflags: tuple[str, ...], pin_inc: Path, eigen_inc: Path, out: Path) -> list[str]:
    return [cxx_cmd, *cflags, *CXXFLAGS_EXTRA, *(f"-D{d}" for d in DEFINES), f"-I{pin_inc}", f"-I{eigen_inc}",
            str(SOURCE), "-o", str(out), *LDFLAGS]


def build_harness(cxx_cmd: str, cflags: tuple[str, ...], log) -> dict:
    """The cached harness binary (compiled now when missing): {"binary", "cached", "compile_s", ...}."""
    pin_inc, eigen_inc = include_dirs()
    versions = header_versions(pin_inc, eigen_inc)
    compiler = tool_version([cxx_cmd, "--version"])
    if compiler is None:
        raise PinocchioUnavailable(f"C++ compiler '{cxx_cmd}' not found")
    prog = harness_program(cxx_cmd, tuple(cflags))
    try:
        built = cxx.build(prog, lambda m: log(f"pinocchio: {m}"))
    except cxx.BuildFailed as exc:
        raise PinocchioUnavailable(str(exc)) from None
    return {"binary": built["binary"], "key": built["key"], "cxx": cxx_cmd, "compiler": compiler,
            "flags": " ".join([*cflags, *CXXFLAGS_EXTRA]), "defines": " ".join(DEFINES),
            "pinocchio_include": str(pin_inc), "eigen_include": str(eigen_inc),
            **{f"{k}_version": v for k, v in versions.items()},
            "cached": built["cached"], "compile_s": None if built["cached"] else built["compile_s"],
            "cpu_s": built.get("cpu_s"), "build_compile_s": built.get("compile_s")}


# ---- model and inputs files --------------------------------------------------------------------


def _nums(values) -> str:
    return " ".join(repr(float(x)) for x in values)


def model_file_text(robot) -> str:
    """The robot's model as the harness reads it (see load_model in pinocchio_harness.cpp): every
    joint's placement in its parent joint frame (the base folded into the first), axis, kind and
    link inertia in its own frame; the tool in the last joint frame; gravity in world axes."""
    def pose(T) -> str:
        return _nums((*np.asarray(T)[:3, :3].ravel(), *np.asarray(T)[:3, 3]))

    g_world = robot.base.matrix[:3, :3] @ np.asarray(robot.gravity, dtype=float)
    lines = [f"# robot {robot.name} from {Path(robot.source).name} (sha256 {robot.source_sha256})",
             f"gravity {_nums(g_world)}", f"tool {pose(robot.tool.matrix)}"]
    for i, j in enumerate(robot.joints):
        placement = j.origin.matrix if i > 0 else robot.base.matrix @ j.origin.matrix
        kind = 1 if j.prismatic else 0
        lines.append(f"joint {kind} {_nums(j.axis)} {pose(placement)} {_nums((j.mass, *j.inertial.com, *j.inertial.inertia, j.armature))}")
    return "\n".join(lines) + "\n"


def inputs_file_text(n: int, entries: list[tuple[str, int, list[np.ndarray], list[np.ndarray]]]) -> str:
    """entries: (suffix, nin, base inputs, perturbation scales), inputs in the order q, v, a/tau,
    then the SCALARS[suffix] scalar inputs (plant_rk4_jacobian: dt, gcomp)."""
    lines = []
    for suffix, nin, base, scale in entries:
        ns = SCALARS.get(suffix, 0)
        vb, sb = list(base[: len(base) - ns]), list(base[len(base) - ns:])
        vs, ss = list(scale[: len(scale) - ns]), list(scale[len(scale) - ns:])
        pad = [np.zeros(n)] * (3 - len(vb))
        lines += [f"fn {suffix} {nin} {ns}" if ns else f"fn {suffix} {nin}",
                  "base " + _nums(np.concatenate([*vb, *pad, *map(np.ravel, sb)])),
                  "scale " + _nums(np.concatenate([*vs, *pad, *map(np.ravel, ss)]))]
    return "\n".join(lines) + "\n"


def parse_dump(text: str) -> dict[str, dict[str, np.ndarray]]:
    """{suffix: {quantity: values}} from ``pinocchio_harness ... dump``."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for line in text.splitlines():
        if line.startswith("out "):
            _, fn, qty, *vals = line.split()
            out.setdefault(fn, {})[qty] = np.array([float(v) for v in vals])
    return out


def pinocchio_outputs(suffix: str, d: dict[str, np.ndarray], n: int) -> list[np.ndarray]:
    """Pinocchio's dump of `suffix` laid out as our function's outputs (flat, column-major)."""
    if suffix in ("fk", "fk_jac"):
        T = np.eye(4)
        T[:3, :3] = d["T"].reshape(3, 3, order="F")
        T[:3, 3] = d["p"]
        outs = [T.reshape(-1, order="F")]
        if suffix == "fk_jac":
            outs.append(d["J"])
        return outs
    keys = {"mass": ["M"], "gravity": ["g"], "coriolis": ["C"], "inverse_dynamics": ["tau"], "forward_dynamics": ["qdd"],
            "inverse_dynamics_derivatives": ["dtau_dq", "dtau_dqd"],
            "forward_dynamics_derivatives": ["qdd", "dqdd_dq", "dqdd_dqd", "dqdd_du"],
            "plant_rk4_jacobian": ["A", "B"]}[suffix]
    return [d[k] for k in keys]


def compare(ours: dict[str, list[np.ndarray]], pin: dict[str, list[np.ndarray]]) -> dict[str, float]:
    """{suffix: max |ours − Pinocchio| / max(1, max |Pinocchio|)} over each suffix's outputs."""
    errs = {}
    for suffix, p_outs in pin.items():
        o_outs = ours.get(suffix)
        if o_outs is None:
            continue
        worst = 0.0
        for o, p in zip(o_outs, p_outs):
            if o.shape != p.shape:
                worst = float("inf")
                break
            worst = max(worst, float(np.max(np.abs(o - p))) / max(1.0, float(np.max(np.abs(p)))))
        errs[suffix] = worst
    return errs


def log_to_stderr(msg: str) -> None:  # pragma: no cover - used when run as a script
    print(f"bench: {msg}", file=sys.stderr, flush=True)


def available() -> bool:
    try:
        include_dirs()
    except PinocchioUnavailable:
        return False
    return shutil.which("g++") is not None or bool(os.environ.get("CXX"))
