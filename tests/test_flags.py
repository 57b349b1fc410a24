"""The generated C under the optimisation flags a firmware build uses, in double and float.

Every registered function of cobot7 is compiled with each flag set of FLAG_SETS and compared on the
same seeded inputs (a) with its CasADi Function, within the bound stated for that build below, and
(b) with the -O2 build of the same precision: the builds without -ffast-math and without FMA
(-O0, -Os) must give the same bits (the generated sin/cos does not depend on the flags).
docs/example_fk.c is built under every set too: the tool position it prints is the -O2 one
(<= 1e-12 m in double; the README's "Generated C" section quotes the figures).

CI compiles FLAG_FUNCTIONS_CI (every function but the five largest files, whose compilation under
nine extra flag sets would take minutes); those five are compared under every set with
COBOT_CASADI_FLAGS_ALL=1 (measured with it: the figures in the bounds' comments hold for all).
"""
from __future__ import annotations

import ctypes
import os
import subprocess
from types import SimpleNamespace

import numpy as np
import pytest

from cobot_casadi.analysis.validation import _worst_relative, function_inputs, random_states
from cobot_casadi.runtime.compiled import CFLAGS_OBJECT, CFunction, compile_shared, generated_sources
from cobot_casadi.symbolic.ik import param_slices
from cobot_casadi.symbolic.ik_qp import qp_param_fields
from cobot_casadi.symbolic.registry import SUFFIXES
from conftest import REPO, model_of

FLAG_SETS = {
    "O0": ("-O0",),
    "O2": ("-O2",),
    "O3-native": ("-O3", "-march=native"),
    "Os": ("-Os",),
    "O2-fast-math": ("-O2", "-ffast-math"),
    "Ofast": ("-Ofast",),
}
FAST_MATH = ("O2-fast-math", "Ofast")  # may reassociate: compared with CasADi, not bit for bit with -O2
# -march=native on a CPU with FMA: gcc 12 contracts a*b + c by default (-ffp-contract=fast, also in
# -std=c99), which changes last bits (measured: 113 entries of plant_rk4_jacobian, CasADi's
# matrix-product loops, by <= 9.5e-18); the project's own builds pass -ffp-contract=off
MAY_CONTRACT = ("O3-native",)
HEAVY = ("ik_solve", "forward_dynamics_derivatives", "plant_rk4_jacobian", "inverse_dynamics_derivatives", "plant_rk4")
FLAG_FUNCTIONS_CI = tuple(s for s in SUFFIXES if s not in HEAVY)
FLAG_FUNCTIONS = SUFFIXES if os.environ.get("COBOT_CASADI_FLAGS_ALL") == "1" else FLAG_FUNCTIONS_CI
N_STATES = 30
# The QP step's convergence tolerance (its `tol` parameter, m/s and rad/s) in the float build's
# inputs: the default 1e-12 is below float's resolution, so a float build would report the iteration
# cap on every call. Measured on these inputs: status equal to CasADi's on 30 of 30 at 1e-5 and 1e-4,
# 29 of 30 at 1e-6. The double build keeps the default.
QP_TOL_FLOAT = 1e-5
# The float QP step vs CasADi (double), scaled as the other IK steps: its outputs include the dual y
# and the unbounded eq. (19) rate, which at a damped near-singular input (sigma_min 0.27, |y| ~ 6e4)
# carry float's rounding amplified by the conditioning of J W^-1 J^T + mu I. Measured 1.7e-2 (-O2),
# 1.8e-2 (-Ofast), from that input's y; its q-dot differs by 2.3e-3 relative.
TOL_FLOAT_QP_SCALED = 5e-2

# C vs CasADi, worst max|c - casadi| / max(1, |casadi|) over the 30 seeded states (measured on cobot7
# with every function, all six sets). Double without fast-math: the -O2 bits (checked separately).
TOL_DOUBLE = 1e-13  # measured <= 3.4e-14 (forward_dynamics_derivatives, -ffast-math), 1.9e-14 without
TOL_DOUBLE_IK_SCALED = 1e-12  # IK steps, error * min(1, sigma_min(J)) as below: measured 1.8e-13 (ik_step_rate, -ffast-math), 1.8e-14 without
# Float: the inputs rounded to float and every operation in float.
TOL_FLOAT = 1e-4  # measured <= 1.8e-5 (forward_dynamics_derivatives, all functions), 1.6e-5 (jac_rpy) in CI's set
# The IK steps' damped pseudo-inverse amplifies rounding by 1/sigma_min(J): near a singularity
# (sigma_min(J) = 0.004 at one seeded state) float q-ddot is off by 6e-3 relative, double under
# -ffast-math by 4e-11. The IK steps' error is therefore compared as error * min(1, sigma_min(J(q)))
# (the error itself wherever sigma_min >= 1), in both precisions.
TOL_FLOAT_IK_SCALED = 1e-3  # measured 1.7e-4 (ik_step_rate, -Ofast), 5.7e-5 without fast-math
# docs/example_fk.c: the printed tool position vs the -O2 double build
TOL_EXAMPLE_DOUBLE = 1e-12  # m; the bound; measured 0 (the same bits) without fast-math, 1.0e-15 with
TOL_EXAMPLE_FLOAT = 1e-6  # m; the float build vs double -O2: measured 2.9e-8, 5.9e-8 with fast-math


def _is_ik(suffix: str) -> bool:
    return suffix.startswith("ik_")


def _bound(real: str, suffix: str) -> float:
    if real == "double":
        return TOL_DOUBLE_IK_SCALED if _is_ik(suffix) else TOL_DOUBLE
    if suffix == "ik_step_qp":
        return TOL_FLOAT_QP_SCALED
    return TOL_FLOAT_IK_SCALED if _is_ik(suffix) else TOL_FLOAT


@pytest.fixture(scope="module")
def reference(cobot7):
    """The CasADi Functions, the seeded inputs of every function and the CasADi outputs on them."""
    sx = model_of(cobot7, "casadi")
    ref = SimpleNamespace(fk=sx.fk, fk_frames=sx.fk_frames)  # the inputs' targets from CasADi, the same for every build
    rng = np.random.default_rng(31)
    inputs, outputs, scale = {}, {}, {}
    for suffix in FLAG_FUNCTIONS:
        fs = sx.functions[suffix]
        inputs[suffix] = [function_inputs(cobot7, ref, suffix, fs.function.name_in(), fs.in_shapes, st, rng)
                          for st in random_states(cobot7, N_STATES, seed=2027)]
        outputs[suffix] = [_as_tuple(fs(*args)) for args in inputs[suffix]]
        if suffix == "ik_step_qp":  # the float build's inputs: a tolerance float can reach
            key = (suffix, "float")
            inputs[key] = [_with_qp_tol(cobot7, fs.function.name_in(), args, QP_TOL_FLOAT) for args in inputs[suffix]]
            outputs[key] = [_as_tuple(fs(*args)) for args in inputs[key]]
        # min(1, sigma_min(J(q))) at each input's q (the first input of every IK step)
        scale[suffix] = [min(1.0, float(np.linalg.svd(sx.fk_jac(args[0])[1], compute_uv=False)[-1])) if _is_ik(suffix) else 1.0
                         for args in inputs[suffix]]
    return SimpleNamespace(inputs=inputs, outputs=outputs, scale=scale)


def _with_qp_tol(robot, names, args, tol: float) -> list:
    """`args` of <robot>_ik_step_qp with the `tol` entry of its parameter vector p set to `tol`."""
    args = list(args)
    p = np.array(args[names.index("p")], dtype=float).ravel().copy()
    p[param_slices(qp_param_fields(robot.n))["tol"]] = tol
    args[names.index("p")] = p
    return args


def _key(suffix: str, real: str, table: dict):
    """The key of `suffix`'s inputs and outputs for a `real` build (its own where it has one)."""
    return (suffix, real) if (suffix, real) in table else suffix


def _as_tuple(out):
    return out if isinstance(out, tuple) else (out,)


_builds: dict = {}


def _outputs(robot, flags: str, real: str, reference) -> dict[str, list[tuple]]:
    """The outputs of the `flags`/`real` build of every function of FLAG_FUNCTIONS on the reference inputs."""
    key = (flags, real)
    if key not in _builds:
        src = generated_sources(robot)
        cflags = FLAG_SETS[flags] + tuple(f for f in CFLAGS_OBJECT if not f.startswith("-O"))
        lib = ctypes.CDLL(str(compile_shared([src / f"{robot.name}_{s}.c" for s in FLAG_FUNCTIONS],
                                             defines=("casadi_real=float",) if real == "float" else (), cflags=cflags)))
        out = {}
        for suffix in FLAG_FUNCTIONS:
            fc = CFunction(lib, f"{robot.name}_{suffix}", real)
            out[suffix] = [tuple(np.copy(o) for o in _as_tuple(fc(*args)))
                           for args in reference.inputs[_key(suffix, real, reference.inputs)]]
        _builds[key] = out
    return _builds[key]


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("flags", list(FLAG_SETS))
def test_generated_c_equals_casadi_under_flags(cobot7, reference, flags, real):
    got = _outputs(cobot7, flags, real, reference)
    worst = {s: max(_worst_relative(zip(g, r)) * k
                    for g, r, k in zip(got[s], reference.outputs[_key(s, real, reference.outputs)], reference.scale[s]))
             for s in FLAG_FUNCTIONS}
    top = sorted(worst.items(), key=lambda kv: -kv[1])[:3]
    ik = max(v for s, v in worst.items() if _is_ik(s))
    rest = max(v for s, v in worst.items() if not _is_ik(s))
    print(f"\n{real} {' '.join(FLAG_SETS[flags])}: non-IK {rest:.1e}, IK (scaled) {ik:.1e}; worst "
          + ", ".join(f"{s} {v:.1e}" for s, v in top))
    failed = {s: v for s, v in worst.items() if not (np.isfinite(v) and v <= _bound(real, s))}
    assert failed == {}, {s: (f"{v:.2e}", _bound(real, s)) for s, v in failed.items()}


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("flags", [f for f in FLAG_SETS if f not in FAST_MATH + MAY_CONTRACT + ("O2",)])
def test_builds_without_fast_math_give_the_O2_bits(cobot7, reference, flags, real):
    got, base = _outputs(cobot7, flags, real, reference), _outputs(cobot7, "O2", real, reference)
    differ = [s for s in FLAG_FUNCTIONS if any(not np.array_equal(a, b) for ga, gb in zip(got[s], base[s]) for a, b in zip(ga, gb))]
    assert differ == []


def _example_position(tmp_path, flags: tuple[str, ...], real: str) -> np.ndarray:
    exe = tmp_path / f"example-{'_'.join(flags)}-{real}"
    gen = REPO / "generated" / "cobot7"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", *flags, f"-Dcasadi_real={real}", "-I", str(gen),
                    str(REPO / "docs" / "example_fk.c"), str(gen / "cobot7_fk_jac.c"), "-lm", "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    return np.array([float(v) for v in out.splitlines()[0].split(":")[1].split()])


@pytest.mark.parametrize("real", ["double", "float"])
def test_example_fk_prints_the_O2_tool_position_under_every_flag_set(tmp_path, cobot7, real):
    """docs/example_fk.c under -O2 -ffast-math, -Ofast, ...: the tool position of the -O2 build
    (before the integer-rounding trig, -O2 -ffast-math printed 0.520 -0.110 0.700)."""
    base = _example_position(tmp_path, ("-O2",), "double")
    q = np.array([0.3, 2.2, -0.4, 2.0, 0.5, 1.9, -0.6])  # as in docs/example_fk.c
    assert np.max(np.abs(base - model_of(cobot7, "casadi").fk(q)[:3, 3])) <= TOL_EXAMPLE_DOUBLE
    errs = {f: float(np.max(np.abs(_example_position(tmp_path, fl, real) - base))) for f, fl in FLAG_SETS.items()}
    print(f"\n{real}: example_fk vs -O2 double: " + ", ".join(f"{f} {e:.1e} m" for f, e in errs.items()))
    tol = TOL_EXAMPLE_DOUBLE if real == "double" else TOL_EXAMPLE_FLOAT
    assert all(e <= tol for e in errs.values()), errs
