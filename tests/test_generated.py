"""The generated C: in sync, deterministic, strict C99 (double and float), math.h only, no
writable globals, dense outputs, exact zeros for right angles, and equal to CasADi."""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cobot_casadi.symbolic.registry import FUNCTIONS, LIBM_TRIG, build_all
from cobot_casadi.analysis.validation import TOL_SAME_GRAPH, c_vs_casadi
from conftest import PYTHON, REPO
from cobot_casadi.codegen.emit import robot_files

GENERATED = REPO / "generated"
# `validate`'s C-vs-CasADi tiers (TOL_SAME_GRAPH 1e-12, TOL_SAME_GRAPH_SOLVE 1e-9) are the generic ones
# for users' robots. On the shipped robots at test_c_equals_casadi's seeded states (deterministic, gcc -O2)
# each function is also held to a shipped tier, ~20-100x its measured worst (relative to max(1, |value|)):
TOL_C_VS_CASADI_SHIPPED = 1e-13  # every function not listed below: measured <= 4.7e-15 (cobot7 computed_torque), 3.0e-15 (panda inverse_dynamics)
TOL_C_VS_CASADI_SHIPPED_BY_FUNCTION = {
    "forward_dynamics": 1e-12,  # measured 1.2e-14 (panda)
    "inverse_dynamics_derivatives": 1e-12,  # measured 1.6e-14 (cobot7)
}
# The IK functions and the forward dynamics' derivatives (registry.LIBM_TRIG) call libm's sin/cos,
# as CasADi's evaluation does (the generator's --trig auto): measured 0.0, bit-identical, so they
# keep the shared 1e-13 (the derivatives with the files' own trig: 1.5e-13, panda, 300 states).
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]


def test_gen_check_passes_on_committed_tree():
    res = subprocess.run([PYTHON, "-m", "gen", "--check"], cwd=REPO, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-3000:]


def test_gen_check_detects_drift(tmp_path, robot):
    """--check must fail on a stale tree: run it against a copy with one byte changed."""
    from cobot_casadi.codegen.main import check

    copy = tmp_path / "generated"
    shutil.copytree(GENERATED / robot.name, copy / robot.name)
    f = copy / robot.name / f"{robot.name}_mass.c"
    f.write_text(f.read_text().replace("casadi_real a0", "casadi_real  a0", 1))
    assert check([robot], copy) == 1
    (copy / robot.name / "stray.c").write_text("/* stray */\n")
    f.unlink()
    assert check([robot], copy) == 1


def _file_hashes(robot) -> dict:
    return {k: hashlib.sha256(v.encode()).hexdigest() for k, v in robot_files(robot).items()}


# a fresh interpreter's _file_hashes of the robot given as JSON: a robot file ("source") or a URDF chain
_HASH_FILES = ("import hashlib, json, sys; from cobot_casadi.robot import load_robot; "
               "from cobot_casadi.robot.urdf_import import load_urdf; "
               "from cobot_casadi.codegen.emit import robot_files; "
               "a = json.loads(sys.argv[1]); "
               "r = load_robot(a['source']) if 'source' in a else load_urdf(a['urdf'], tip=a['tip'], base=a['base'], locks=a['locks']); "
               "print(json.dumps({k: hashlib.sha256(v.encode()).hexdigest() for k, v in robot_files(r).items()}))")


def _file_hashes_in_subprocess(args: dict, env: dict) -> dict:
    out = subprocess.run([PYTHON, "-c", _HASH_FILES, json.dumps(args)], cwd=REPO, capture_output=True, text=True,
                         check=True, env={**os.environ, **env}).stdout
    return json.loads(out)


def test_output_is_deterministic(robot):
    # a fresh interpreter with another hash seed writes the same bytes (no set/dict order leaks in)
    assert _file_hashes_in_subprocess({"source": str(robot.source)}, {"PYTHONHASHSEED": "4242"}) == _file_hashes(robot)


def _openblas_kernels_this_cpu_runs() -> list[str]:
    """OpenBLAS kernels (OPENBLAS_CORETYPE) that this CPU can run: the oldest x86-64 one always, the
    AVX2 and AVX-512 ones where /proc/cpuinfo lists their instructions."""
    try:
        flags = set(Path("/proc/cpuinfo").read_text().split())
    except OSError:
        flags = set()
    kernels = ["Prescott"]
    if {"avx2", "fma"} <= flags:
        kernels.append("Haswell")
    if "avx512f" in flags:
        kernels.append("SkylakeX")
    return kernels


@pytest.mark.parametrize("kernel", _openblas_kernels_this_cpu_runs())
def test_output_does_not_depend_on_the_blas_kernel(tmp_path, kernel):
    """numpy's matrix products go to OpenBLAS, whose kernel is picked per CPU (an AVX-512 machine
    once rounded cobot7's inertias differently in the last bit, so `gen --check` failed there): the
    model's constants are built with spatial.products' fixed-order sums, so every kernel writes the
    same bytes, for a shipped robot and for a random URDF chain."""
    from urdf_random import random_chain_urdf
    from cobot_casadi.robot import load_robot
    from cobot_casadi.robot.urdf_import import load_urdf

    text, base, tip, info = random_chain_urdf(3)
    (tmp_path / "r.urdf").write_text(text)
    cases = [({"source": str(REPO / "robots" / "cobot7.toml")}, load_robot(REPO / "robots" / "cobot7.toml")),
             ({"urdf": str(tmp_path / "r.urdf"), "tip": tip, "base": base, "locks": info["locks"]},
              load_urdf(tmp_path / "r.urdf", tip=tip, base=base, locks=info["locks"]))]
    for args, model in cases:
        assert _file_hashes_in_subprocess(args, {"OPENBLAS_CORETYPE": kernel}) == _file_hashes(model), (kernel, args)


# matmul vs NumPy on O(1) 3x3/3x4 operands: two summation orders of three terms differ by a few ulp
TOL_FIXED_ORDER_PRODUCT = 2e-15  # (measured <= 4.4e-16)


def test_fixed_order_products_match_numpy_and_check_shapes():
    from cobot_casadi.spatial.products import matmul, norm

    rng = np.random.default_rng(16)
    A, B, v = rng.uniform(-1, 1, (3, 3)), rng.uniform(-1, 1, (3, 4)), rng.uniform(-1, 1, 3)
    for got, want in [(matmul(A, B), A @ B), (matmul(A, v), A @ v), (matmul(v, B), v @ B),
                      (matmul(v, v), v @ v), (norm(v), np.linalg.norm(v))]:
        assert np.shape(got) == np.shape(want)
        assert np.max(np.abs(np.asarray(got) - want)) <= TOL_FIXED_ORDER_PRODUCT
    with pytest.raises(ValueError, match="inner dimensions"):
        matmul(A, rng.uniform(size=(4, 2)))


def test_one_file_per_function_index_header_and_cmake(robot):
    files = sorted(p.name for p in (GENERATED / robot.name).iterdir())
    expected = sorted([f"{robot.name}_{s}.c" for s, _ in FUNCTIONS] + [f"{robot.name}.h"]
                      + ["CMakeLists.txt", f"cobot_{robot.name}Config.cmake.in"])  # tests/test_cmake.py
    assert files == expected
    header = (GENERATED / robot.name / f"{robot.name}.h").read_text()
    assert robot.source_sha256 in header and "CasADi 3.8.2" in header
    for s, _ in FUNCTIONS:
        assert f"int {robot.name}_{s}(" in header and f"{robot.name.upper()}_{s.upper()}_SZ_W" in header


@pytest.mark.parametrize("real", ["double", "float"])
def test_strict_c99_compile_and_no_writable_globals(tmp_path, robot, real):
    from concurrent.futures import ThreadPoolExecutor

    def compile_one(src):
        obj = tmp_path / (src.stem + ".o")
        subprocess.run(["gcc", *STRICT, "-O2", f"-Dcasadi_real={real}", "-I", str(src.parent), "-c", str(src), "-o", str(obj)], check=True)
        return obj

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:  # one gcc per core
        objs = list(pool.map(compile_one, sorted((GENERATED / robot.name).glob("*.c"))))
    # the index header compiles on its own and in C++ would be extern "C"
    hdr = tmp_path / "use.c"
    hdr.write_text(f'#include "{robot.name}.h"\nint main(void) {{ return {robot.name.upper()}_N == {robot.n} ? 0 : 1; }}\n')
    subprocess.run(["gcc", *STRICT, f"-Dcasadi_real={real}", "-I", str(GENERATED / robot.name), str(hdr), "-o", str(tmp_path / "use")], check=True)
    nm = {obj: subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout for obj in objs}
    writable = [line for out in nm.values() for line in out.splitlines() if re.match(r"^[0-9a-f]+ [BbDdCcGgSs] ", line)]
    assert writable == [], writable
    # the generated code computes sin and cos itself (static inline), but in the double build of the
    # IK functions and the forward dynamics' derivatives (registry.LIBM_TRIG, --trig auto: libm's,
    # and the sincos gcc makes of a sin and a cos of one angle where the C library has it); only
    # these libm calls remain, and the memset/memcpy gcc may
    # make of a clearing or copying loop (CasADi's casadi_clear in the work-array functions; GCC
    # requires every environment, freestanding included, to provide them)
    compiler_calls = {"memset", "memcpy", "memmove"}
    libm_trig = {"sin", "cos", "sincos", "sinf", "cosf", "sincosf"}
    used_trig = set()
    for obj, out in nm.items():
        undefined = {line.split()[-1] for line in out.splitlines() if re.match(r"^\s+U ", line)}
        allowed = {"tan", "atan2", "sqrt", "fabs", "tanf", "atan2f", "sqrtf", "fabsf"} | compiler_calls
        if real == "double" and obj.stem[len(robot.name) + 1:] in LIBM_TRIG:
            allowed |= libm_trig
            used_trig |= undefined & libm_trig
        assert undefined <= allowed, (obj.name, undefined - allowed)
        assert not any("alloc" in u or "free" in u for u in undefined)
    assert bool(used_trig) == (real == "double"), used_trig  # the float build: every file's own trig


def test_includes_only_math_h(robot):
    for src in (GENERATED / robot.name).glob("*.[ch]"):
        includes = re.findall(r"#include\s*[<\"]([^>\"]+)[>\"]", src.read_text())
        assert set(includes) <= {"math.h"}, (src.name, includes)


def test_outputs_dense(robot):
    for f in build_all(robot).values():
        for i in range(f.n_out()):
            assert f.sparsity_out(i).is_dense(), (f.name(), i)


def test_right_angles_give_exact_zeros(robot):
    """α = ±π/2 must give exact 0/1, not 6e-17: no tiny constants in the code, exact FK entries."""
    for src in (GENERATED / robot.name).glob("*.c"):
        tiny = re.findall(r"\b\d\.\d+e-1[5-7]\b", src.read_text())
        assert tiny == [], (src.name, tiny)
    # at q = 0 every rotation entry of every frame is exactly 0, +1 or -1 (the shipped DH tables have
    # right angles only)
    import casadi as ca

    from cobot_casadi.spatial.rotations import quarter_turns

    assert all(quarter_turns(r.alpha) is not None and quarter_turns(r.offset) is not None for r in robot.dh_rows)
    f = build_all(robot)["fk_frames"]
    T = np.array(f(ca.DM.zeros(robot.n)))
    R = np.hstack([T[:3, 4 * k : 4 * k + 3] for k in range(len(robot.frame_names))])
    assert set(np.unique(R)) <= {-1.0, 0.0, 1.0}


def test_c_equals_casadi(robot, c_model, sx_model, states):
    checks = c_vs_casadi(robot, c_model, sx_model, states[:30], seed=7)
    assert len(checks) == len(FUNCTIONS)
    for chk, suffix in zip(checks, c_model.functions):
        assert chk.name == f"C vs CasADi: {robot.name}_{suffix} (relative)"
        assert chk.passed, chk
        assert chk.worst <= TOL_C_VS_CASADI_SHIPPED_BY_FUNCTION.get(suffix, TOL_C_VS_CASADI_SHIPPED), chk


# The forward dynamics' derivatives (in registry.LIBM_TRIG) on the states where the files' own trig
# put panda's dqdd_dq 1.5e-13 from CasADi (bench/prototypes/ulp_sensitivity.py: 300 states, u
# uniform in +-5 N m): with libm's sin/cos the C is CasADi's evaluation bit for bit.
TOL_LIBM_TRIG_VS_CASADI = 1e-14  # measured 0.0 on every output (both robots); --trig inline: 1.5e-13


def test_libm_trig_dynamics_equal_casadi_on_the_conditioning_states(robot, c_model, sx_model):
    from cobot_casadi.analysis.validation import _worst_relative, random_states

    suffix = "forward_dynamics_derivatives"
    assert suffix in LIBM_TRIG
    rng = np.random.default_rng(7)
    fc, fs = c_model.functions[suffix], sx_model.functions[suffix]
    worst = 0.0
    for st in random_states(robot, 300, 0):
        args = (st.q, st.qd, rng.uniform(-5.0, 5.0, robot.n))
        worst = max(worst, _worst_relative(zip(fc(*args), fs(*args))))
    assert worst <= TOL_LIBM_TRIG_VS_CASADI, worst


# Today's C vs the C generated before the general joint model (ed90983, DH matrices), on the seeded
# inputs stored by tests/fixtures/dh_golden.py: only the grouping of the same arithmetic changed.
TOL_DH_UNCHANGED = 1e-13  # measured <= 1.5e-14 (cobot7 forward_dynamics), 1.0e-14 (cobot7 computed_torque)
# The forward dynamics since the regrouped inertial parameters (other arithmetic, not just another
# grouping), rounding amplified by cond(M): measured 1.0e-13 (panda), 1.5e-14 (cobot7). Against
# Pinocchio's aba at the same inputs today's C is the closer one: 2.7e-14 (panda; the old C 7.5e-14).
TOL_DH_UNCHANGED_FD = 1e-12
# The IK functions solve with J W^-1 J^T, which amplifies the <= 1 ulp between the old C's own
# sin/cos and libm's, which today's IK C calls (--trig auto; the symbolic model is unchanged, next
# test): measured 4.0e-13 (cobot7 ik_step_rate), 4.4e-13 (panda ik_solve), 1.4e-12 (panda ik_step_rate).
TOL_DH_UNCHANGED_IK = 2e-11


def _worst_against_golden(name: str, call, key: str) -> dict[str, float]:
    """Per function of tests/fixtures/dh_golden_<name>.npz: the worst relative difference of
    call(suffix, *inputs) (flat, column-major outputs) from the stored `key` outputs ("out": the old
    C, "sx": the old CasADi Functions) over the stored inputs."""
    from cobot_casadi.analysis.validation import _worst_relative

    golden = np.load(REPO / "tests" / "fixtures" / f"dh_golden_{name}.npz")
    suffixes = sorted({k.split("/")[0] for k in golden.files if "/" in k})
    assert len(suffixes) == 19  # every function of the DH-only generator
    worst = {}
    for s in suffixes:
        n_in = sum(k.startswith(f"{s}/in") for k in golden.files)
        n_out = sum(k.startswith(f"{s}/{key}") for k in golden.files)
        w = 0.0
        for k in range(golden[f"{s}/in0"].shape[0]):
            res = call(s, *[golden[f"{s}/in{i}"][k] for i in range(n_in)])
            res = res if isinstance(res, (list, tuple)) else (res,)
            w = max(w, _worst_relative([(np.array(res[i], dtype=float).ravel(order="F"), np.ravel(golden[f"{s}/{key}{i}"][k], order="F"))
                                        for i in range(n_out)]))
        worst[s] = w
    return worst


@pytest.mark.parametrize("name", ["cobot7", "panda"])
def test_dh_robots_compute_what_they_computed_before_the_general_model(name):
    from conftest import model_of
    from cobot_casadi.robot import load_robot

    model = model_of(load_robot(name), "c")
    worst = _worst_against_golden(name, lambda s, *args: model.functions[s](*args), "out")
    tol = {s: TOL_DH_UNCHANGED_IK if s.startswith("ik_") else TOL_DH_UNCHANGED_FD if s == "forward_dynamics" else TOL_DH_UNCHANGED
           for s in worst}
    bad = {s: w for s, w in worst.items() if w > tol[s]}
    assert bad == {}, bad


# Today's CasADi Functions vs the DH-only commit's own (both evaluated by CasADi with libm's sin/cos),
# on the same stored inputs: the symbolic model alone. Measured <= 4.6e-14 (cobot7 ik_step_rate), panda
# <= 2.1e-14 (forward_dynamics); the bound.
TOL_DH_MODEL_UNCHANGED = 1e-13
# The IK functions: since the Jacobian's last linear column is R_n (e_z × t) (exactly zero for a tool
# on the last axis, where the cross product of world vectors left rounding), their J W^-1 J^T solves
# amplify that rounding: measured 2.2e-13 (panda ik_solve), 1.0e-13 (panda ik_step_rate).
TOL_DH_MODEL_UNCHANGED_IK = 1e-11


@pytest.mark.parametrize("name", ["cobot7", "panda"])
def test_dh_robots_symbolic_model_is_the_one_before_the_general_model(name):
    """The C-vs-C comparison above includes issue 14's new sin/cos (<= 1 ulp apart from the old,
    amplified by the IK solves); without it, every function of the DH robots is what it was to 1e-13
    (the IK ones to their rounding-level bound, TOL_DH_MODEL_UNCHANGED_IK)."""
    from cobot_casadi.robot import load_robot
    from cobot_casadi.symbolic.registry import build_all

    functions = build_all(load_robot(name))
    worst = _worst_against_golden(name, lambda s, *args: functions[s](*args), "sx")
    assert {s: w for s, w in worst.items() if w > (TOL_DH_MODEL_UNCHANGED_IK if s.startswith("ik_") else TOL_DH_MODEL_UNCHANGED)} == {}


def test_generate_command_for_user_robot(tmp_path, robot):
    out = tmp_path / "out"
    res = subprocess.run([PYTHON, "-m", "cobot_casadi.cli", "generate", robot.source, "--out", str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    for p in (GENERATED / robot.name).iterdir():
        assert (out / robot.name / p.name).read_bytes() == p.read_bytes()


def test_readme_c_example_compiles_and_matches(tmp_path, cobot7, sx_model):
    """docs/example_fk.c (shown in the README) builds with the strict flags and prints the FK."""
    if sx_model.robot.name != "cobot7":
        pytest.skip("cobot7 only")
    exe = tmp_path / "example"
    subprocess.run(["gcc", *STRICT, "-O2", "-I", str(GENERATED / "cobot7"), str(REPO / "docs/example_fk.c"),
                    str(GENERATED / "cobot7/cobot7_fk_jac.c"), "-lm", "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    xyz = [float(v) for v in out.splitlines()[0].split(":")[1].split()]
    T = sx_model.fk(np.array([0.3, 2.2, -0.4, 2.0, 0.5, 1.9, -0.6]))
    assert np.allclose(xyz, T[:3, 3], atol=1e-13, rtol=0)  # printed with 15 decimals; measured <= 5e-16


def test_robot_changed_in_memory_gets_its_own_c(cobot7):
    """A Robot edited with dataclasses.replace keeps the file's hash but not its model: the loader
    must not reuse the committed C (it keys on the model's content hash in the index header)."""
    import dataclasses

    from cobot_casadi.runtime import Model

    j = cobot7.joints[1]
    j0 = dataclasses.replace(j, inertial=dataclasses.replace(j.inertial, mass=2.0 * j.mass))
    edited = dataclasses.replace(cobot7, joints=(cobot7.joints[0], j0, *cobot7.joints[2:]))
    assert edited.source_sha256 == cobot7.source_sha256 and edited.model_sha256 != cobot7.model_sha256
    q = cobot7.random_q(np.random.default_rng(31))
    m_edited = Model(edited, "c").mass(q)
    assert np.allclose(m_edited, Model(edited, "casadi").mass(q), atol=TOL_SAME_GRAPH, rtol=0)
    assert not np.allclose(m_edited, Model(cobot7, "c").mass(q), atol=1e-6, rtol=0)


# A one-joint robot: its generated C is quick to write (the cache tests below).
PENDULUM = """name = "pend"
dh = "standard"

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
"""


def _write_first_meanwhile(monkeypatch, out_dir_of):
    """Make emit.robot_files also do what a second process generating the same robot does meanwhile:
    rename its complete folder (the same files, plus a marker) into out_dir_of()/<robot>/ first."""
    from cobot_casadi.codegen import emit

    real = emit.robot_files

    def robot_files_and_the_other_process(robot, trig="inline"):
        files = real(robot, trig)
        other = out_dir_of() / robot.name
        other.mkdir(parents=True)
        for name, text in files.items():
            (other / name).write_text(text, encoding="utf-8")
        (other / "written-first").write_text("the other process")
        return files

    monkeypatch.setattr(emit, "robot_files", robot_files_and_the_other_process)


def test_write_robot_without_replace_keeps_the_folder_written_first(tmp_path, monkeypatch):
    """write_robot(replace=False) (a cache shared by parallel processes): the folder another process
    renamed into place first stays, this one's copy goes, nothing else is left; replace=True (the
    default, `generate` and `python -m gen`) swaps in its own copy."""
    from cobot_casadi.codegen.emit import write_robot
    from cobot_casadi.robot import load_robot

    (tmp_path / "pend.toml").write_text(PENDULUM)
    robot = load_robot(tmp_path / "pend.toml")
    out = tmp_path / "out"
    _write_first_meanwhile(monkeypatch, lambda: out)
    got = write_robot(robot, out, replace=False)
    assert got == out / "pend" and (got / "written-first").is_file()
    assert sorted(p.name for p in out.iterdir()) == ["pend"]  # no temporary folder left
    out = tmp_path / "out2"
    got = write_robot(robot, out)
    assert got == out / "pend" and not (got / "written-first").exists() and (got / "pend.h").is_file()
    assert sorted(p.name for p in out.iterdir()) == ["pend"]


def test_cache_folder_written_by_a_parallel_process_is_kept(tmp_path, monkeypatch):
    """Two processes (pytest -n workers) that need the same robot's C generated into the shared cache
    both write it: the second must keep the first's folder (which the first may be compiling from)
    rather than move it away, and the C compiled from it is the robot's."""
    from cobot_casadi.robot import load_robot
    from cobot_casadi.runtime import Model, compiled

    monkeypatch.setenv("COBOT_CASADI_CACHE", str(tmp_path / "cache"))
    (tmp_path / "pend.toml").write_text(PENDULUM)
    robot = load_robot(tmp_path / "pend.toml")
    where = {}
    real_write = compiled.write_robot

    def write_robot(robot, out_dir, *args, **kw):
        where["out"] = Path(out_dir)
        return real_write(robot, out_dir, *args, **kw)

    monkeypatch.setattr(compiled, "write_robot", write_robot)
    _write_first_meanwhile(monkeypatch, lambda: where["out"])
    src = compiled.generated_sources(robot)
    assert src == where["out"] / "pend" and (src / "written-first").is_file()
    assert sorted(p.name for p in where["out"].iterdir()) == ["pend"]
    q = np.array([0.7])
    assert np.allclose(Model(robot, "c").mass(q), Model(robot, "casadi").mass(q), atol=TOL_SAME_GRAPH, rtol=0)


def test_parallel_processes_compile_a_library_once(tmp_path):
    """Two processes (pytest -n workers) that need the same library at once: one compiles it, the
    other waits for it (compile_shared's lock) and loads the same file, instead of compiling its own
    copy (a fresh cache: every shipped robot's library was compiled by each worker)."""
    log, cc = tmp_path / "cc.log", tmp_path / "cc"
    cc.write_text(f'#!/bin/sh\necho "$@" >> "{log}"\nsleep 2\nexec cc "$@"\n')  # logs, and is slow
    cc.chmod(0o755)
    src = tmp_path / "twice.c"
    src.write_text("double twice(double x) { return 2.0 * x; }\n")
    code = ("import sys; from pathlib import Path; from cobot_casadi.runtime.compiled import compile_shared; "
            "print(compile_shared([Path(sys.argv[1])]))")
    env = dict(os.environ, CC=str(cc), COBOT_CASADI_CACHE=str(tmp_path / "cache"), PYTHONPATH=str(REPO))
    procs = [subprocess.Popen([PYTHON, "-c", code, str(src)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err[-2000:] for _, err in outs]
    assert outs[0][0].strip() == outs[1][0].strip() and Path(outs[0][0].strip()).is_file()
    compiles = [line for line in log.read_text().splitlines() if " -c " in f" {line} "]
    assert len(compiles) == 1, compiles


def test_gen_check_of_one_robot_checks_only_that_robot():
    """`python -m gen --check robots/cobot7.toml` must not call the other robots' folders extra."""
    res = subprocess.run([PYTHON, "-m", "gen", "--check", "robots/cobot7.toml"], cwd=REPO, capture_output=True, text=True)
    assert res.returncode == 0 and "up to date (1 robot(s))" in res.stdout, res.stdout[-3000:]


# The generated sin/cos (gen/emit.py) against libm. Away from the zeros of sin/cos (|value| >= 1e-3)
# the error is counted in ulp of the value; everywhere in absolute terms (near a zero of sin(kπ)
# the finite precision of the π/2 split leaves ~1e-23 absolute, many ulp of a ~1e-16 value).
MAX_ULP_DOUBLE_JOINTS = 1.0  # |x| <= 7 rad: fdlibm's kernel polynomials are within 1 ulp
MAX_ULP_DOUBLE_LARGE = 2.0  # |x| up to 1e5 rad: plus the rounding of k·(π/2 tail) in the reduction
MAX_ABS_DOUBLE = 2.3e-16  # one double epsilon
MAX_ULP_FLOAT_JOINTS = 1.5  # |x| <= 7 rad, in float ulp of the exact value (double libm): measured 1.29
MAX_ABS_FLOAT_LARGE = 2.0e-7  # |x| up to 1e5 rad in float: k up to 6e4 times the split's residue; measured 6e-8
# flag sets that may reassociate: the generated sin/cos must give the -O2 bits under them too
FAST_MATH_SETS = (("-O2", "-ffast-math"), ("-Ofast",), ("-O2", "-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math"))


def _trig_program(tmp_path, real, opt=("-O2",)):
    src = GENERATED / "cobot7" / "cobot7_fk.c"
    assert "=sin(" not in src.read_text() and "=cos(" not in src.read_text()
    prog = tmp_path / "trig.c"
    prog.write_text(f'#include "{src}"\n#include <stdio.h>\n'
                    "int main(void) { double x; while (scanf(\"%lf\", &x) == 1) { casadi_real c, s = cobot7_fk_sincos((casadi_real)x, &c);"
                    " printf(\"%.17g %.17g\\n\", (double)s, (double)c); }\n"
                    "  { volatile double zero = 0.0; casadi_real c, s = cobot7_fk_sincos((casadi_real)(zero / zero), &c);"
                    " printf(\"nan: %d %d\\n\", s != s, c != c); }\n  return 0; }\n")
    flags = ["-Dcasadi_real=float"] if real == "float" else []
    exe = tmp_path / ("trig" + "".join(opt))
    subprocess.run(["gcc", "-std=c99", *opt, "-ffp-contract=off", *flags, str(prog), "-o", str(exe), "-lm"], check=True)

    def run(xs):
        out = subprocess.run([str(exe)], input="\n".join(repr(float(x)) for x in xs) + "\n", capture_output=True,
                             text=True, check=True).stdout.splitlines()
        if "-ffast-math" not in opt and "-Ofast" not in opt:  # -ffinite-math-only: no NaN promised
            assert out[-1] == "nan: 1 1"  # NaN in, NaN out
        return np.array([[float(v) for v in line.split()] for line in out[:-1]])

    return run


@pytest.mark.parametrize("real", ["double", "float"])
def test_inline_sincos_matches_libm(tmp_path, real):
    """Every generated sin/cos call goes to the file's own helper; compare it with libm over joint
    ranges, large angles, multiples of π/4 and tiny values; NaN for NaN, ±inf and |x| >= 1e6 rad."""
    run = _trig_program(tmp_path, real)
    rng = np.random.default_rng(8)
    joints = np.concatenate([rng.uniform(-7, 7, 4000), np.arange(-8, 9) * np.pi / 4,
                             10.0 ** rng.uniform(-300, 0, 500) * rng.choice([-1, 1], 500), [0.0, -0.0]])
    large = np.concatenate([rng.uniform(-1e5, 1e5, 2000), np.arange(-400, 401) * np.pi / 4, [1e5, -1e5]])
    fdt = np.float32 if real == "float" else np.float64
    worst = {}
    for name, xs in (("joint ranges", joints), ("large", large)):
        x = xs.astype(fdt).astype(np.float64)  # the float build sees x rounded to float
        ref, got = np.column_stack([np.sin(x), np.cos(x)]), run(xs)
        err = np.abs(got - ref)
        away = np.abs(ref) >= 1e-3
        worst[name] = (float(err.max()), float(np.max(err[away] / np.spacing(np.abs(ref[away]).astype(fdt)))))
    outside = run([1e6, -1e6, 3e7, -1e12, float("inf"), float("-inf")])  # outside |x| < 1e6: NaN, not a wrong number
    assert np.all(np.isnan(outside))
    print(f"{real}: " + "; ".join(f"{k}: abs {a:.2e}, {u:.2f} ulp away from zeros" for k, (a, u) in worst.items()))
    if real == "double":
        assert worst["joint ranges"][1] <= MAX_ULP_DOUBLE_JOINTS and worst["large"][1] <= MAX_ULP_DOUBLE_LARGE
        assert max(a for a, _ in worst.values()) <= MAX_ABS_DOUBLE
    else:
        assert worst["joint ranges"][1] <= MAX_ULP_FLOAT_JOINTS
        assert worst["large"][0] <= MAX_ABS_FLOAT_LARGE


@pytest.mark.parametrize("real", ["double", "float"])
@pytest.mark.parametrize("opt", FAST_MATH_SETS, ids=lambda o: " ".join(o))
def test_inline_sincos_gives_the_O2_bits_under_fast_math(tmp_path, real, opt):
    """-ffast-math, -Ofast and -fassociative-math may reassociate: the reduction (kept by
    <f>_KEEP) and the integer k make the generated sin/cos give the -O2 bits all the same (the
    former 1.5*2^52 rounding was folded away: the FK example printed 0.520 -0.110 0.700)."""
    rng = np.random.default_rng(9)
    xs = np.concatenate([rng.uniform(-7, 7, 3000), rng.uniform(-1e5, 1e5, 1000), np.arange(-40, 41) * np.pi / 4])
    base, fast = _trig_program(tmp_path, real)(xs), _trig_program(tmp_path, real, opt)(xs)
    assert np.array_equal(base, fast), int(np.sum(base != fast))


def test_sin_and_cos_of_one_angle_are_one_call():
    """codegen/trig.py pair_sin_cos: the first of sin(v)/cos(v) gives both, the second reads it, unless
    v is written in between or a statement other than CasADi's plain assignments and stores intervenes."""
    from cobot_casadi.codegen.trig import pair_sin_cos

    body = ("static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem) {\n"
            "  a1=p_cos(a0);\n  a2=(a1*a1);\n  if (res[0]!=0) res[0][0]=a2;\n  a0=p_sin(a0);\n"  # paired
            "  a3=p_sin(a4);\n  a4=(a3+a3);\n  a5=p_cos(a4);\n"  # a4 written in between: not paired
            "  a6=p_sin(a7);\n  for (i=0; i<2; ++i) a8+=w[i];\n  a7=p_cos(a7);\n"  # a loop in between: not paired
            "  return 0;\n}\n")
    out = pair_sin_cos(body, "p")
    assert "  casadi_real p_t0;\n" in out and "p_t1" not in out
    assert "  a1=p_cossin(a0, &p_t0);\n" in out and "  a0=p_t0;\n" in out
    assert "  a3=p_sin(a4);\n" in out and "  a5=p_cos(a4);\n" in out and "  a6=p_sin(a7);\n" in out and "  a7=p_cos(a7);\n" in out
    generated = (GENERATED / "panda" / "panda_inverse_dynamics.c").read_text()
    assert "panda_inverse_dynamics_cossin(" in generated and not re.search(r"=panda_inverse_dynamics_(sin|cos)\(", generated)
