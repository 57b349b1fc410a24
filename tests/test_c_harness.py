"""The firmware-style C harness (c_harness/): the whole loop in C on the host, in float, on a
Cortex-M4F in QEMU; equal to the Python loops; sanitizers, valgrind, fuzz; sizes.

Everything is built once per session into a temporary folder with the Makefile (the same targets
as ``make -C c_harness host float arm ...``), with a scenario file written from the Python loops'
current defaults, so the C and Python sides run the same parameters. The ARM tests skip only
when arm-none-eabi-gcc or qemu-system-arm is absent (docs/c_harness.md has the apt-get line).
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from cobot_casadi.integrations import c_harness as ch
from cobot_casadi.loops.paths import HalfCirclePath
from cobot_casadi.robot import ROBOTS_DIR, load_robot
from cobot_casadi.symbolic.registry import LIBM_TRIG
from conftest import task_path

N = 7
# Host C vs the Python loop, double: the same generated C, the same operation order, the same libm.
TOL_HOST_VS_PYTHON = 1e-12
# Cortex-M4F (newlib's libm, soft double) vs host (glibc), tf = 1 s: last-bit differences of the
# path's sin/cos and of atan2/sqrt, grown over 1000 ticks; each bound ~100x the measured value.
TOL_QEMU_Q = 1e-13  # q and q_d (rad): measured 8.9e-16 (line), 1.8e-15 (circle q)
TOL_QEMU_QD = 5e-12  # qd and qd_d (rad/s): measured 4.8e-14 (line qd)
TOL_QEMU_U = 2e-9  # u (N m; torques ~1e2 larger than the rates): measured 1.5e-11 (circle)
# cobot_ctrl_step_target with RK4 (the stages from a constant acceleration over the tick) vs the
# path's exact stages: O(dt^3) per tick; measured 1.3e-9 rad on q_d (circle), 100x.
TOL_TARGET_RK4 = 1e-7
# casadi_real = float vs double: tool position difference along the whole path (issue target).
TOL_FLOAT_EE = 1e-4
# C path (eq. 26, line, half circle) vs cobot_casadi/loops/paths.py.
TOL_PATH = 1e-15
FUZZ_CASES = 100_000
# QEMU runs of the loop: the whole path in 1 s (1000 ticks) keeps each run ~15 s on soft double.
QEMU_TF = 1.0
# cobot7's circle with every joint range x 0.57 (docs/ik.md): the null-space method leaves the limits
# there (2286 samples in Python), the QP keeps them with a bound active in 2337 samples.
SHRINK = 0.57
# The float library with the QP linked in is over the 64 KiB flash target (measured 127490 B, twice the
# no-QP library's 58746 B: ik_step_qp alone is 68 KB at -Os): a regression bound, not a target.
QP_FLASH_MAX = 128 * 1024

HAVE_ARM = shutil.which("arm-none-eabi-gcc") is not None and shutil.which("qemu-system-arm") is not None
needs_arm = pytest.mark.skipif(not HAVE_ARM, reason="arm-none-eabi-gcc / qemu-system-arm not installed")
needs_valgrind = pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")


@pytest.fixture(scope="module")
def cobot7():
    return load_robot(ROBOTS_DIR / "cobot7.toml")


@pytest.fixture(scope="module")
def build(tmp_path_factory, cobot7):
    """A build folder with a fresh scenario file; `make(targets)` builds into it."""
    root = tmp_path_factory.mktemp("c_harness")
    scenario = root / "scenario_cobot7.c"
    scenario.write_text(ch.scenario_source(cobot7))
    variables = {"BUILD": str(root / "build"), "SCENARIO": str(scenario), "PYTHON": sys.executable}

    def make(*targets, check=True):
        cmd = ["make", "-C", str(ch.C_HARNESS_DIR), "--no-print-directory", "-j2", *targets]
        cmd += [f"{k}={v}" for k, v in variables.items()]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
        if check and r.returncode != 0:
            raise AssertionError(f"{' '.join(cmd)} failed:\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}")
        return r

    make.dir = root / "build"
    make.root = root
    return make


@pytest.fixture(scope="module")
def panda_build(tmp_path_factory):
    """`make host ROBOT=panda` into its own folder (the Panda loop; compared with Python below)."""
    build_dir = tmp_path_factory.mktemp("c_harness_panda") / "build"
    r = subprocess.run(["make", "-C", str(ch.C_HARNESS_DIR), "--no-print-directory", "-j2", "host", "ROBOT=panda",
                        f"BUILD={build_dir}", f"PYTHON={sys.executable}"], capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stderr[-3000:]
    return build_dir


@pytest.fixture(scope="module")
def python_runs(cobot7):
    from cobot_casadi.loops.control import run_control

    return {name: run_control(cobot7, task_path(cobot7, name)) for name in ("line", "circle")}


def max_diff(a: np.ndarray, b: np.ndarray) -> float:
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.nanmax(np.abs(a - b)))


# ---------------------------------------------------------------------------------------------
# host (double) vs Python
# ---------------------------------------------------------------------------------------------


def test_csv_columns_are_the_python_ones(build, python_runs, tmp_path):
    """The host program's header is exactly the header of analysis.files.write_control_csv and write_ik_csv."""
    from cobot_casadi.analysis.files import csv_header, write_control_csv

    build("host")
    write_control_csv(python_runs["line"], tmp_path / "py.csv")
    py_header = (tmp_path / "py.csv").read_text().splitlines()[0]
    out = subprocess.run([str(build.dir / "host/loop"), "--steps", "2"], capture_output=True, text=True, check=True)
    assert out.stdout.splitlines()[0] == py_header
    out = subprocess.run([str(build.dir / "host/loop"), "--steps", "2", "--csv", "ik"], capture_output=True, text=True,
                         check=True)
    assert out.stdout.splitlines()[0] == ",".join(csv_header(N))


@pytest.mark.parametrize("name", ["line", "circle"])
def test_host_loop_equals_python_loop(build, python_runs, name):
    """Host C (double) vs run_control on the paper's path: every joint column <= 1e-12."""
    build("host")
    run = python_runs[name]
    cols, err = ch.run_program(build.dir / "host/loop", ch.loop_args(name, q0=run.q_d[0]))
    assert "faulted ticks 0" in err
    diffs = {
        "q_d (IK, eq. 18-19)": max_diff(ch.stack(cols, "q_d", N), run.q_d),
        "qd_d": max_diff(ch.stack(cols, "qd_d", N), run.qd_d),
        "qdd_d": max_diff(ch.stack(cols, "qdd_d", N), run.qdd_d),
        "q (plant)": max_diff(ch.stack(cols, "q", N), run.q),
        "qd (plant)": max_diff(ch.stack(cols, "qd", N), run.qd),
        "u (eq. 25)": max_diff(ch.stack(cols, "u", N)[:-1], run.u),
    }
    print(f"\n{name}: host C vs Python, max |difference| over {run.steps + 1} samples: "
          + ", ".join(f"{k} {v:.3g}" for k, v in diffs.items()))
    assert np.all(np.isnan(ch.stack(cols, "u", N)[-1]))  # the last row has no command, as in Python
    for key in ("q_d (IK, eq. 18-19)", "qd_d", "q (plant)", "qd (plant)"):
        assert diffs[key] <= TOL_HOST_VS_PYTHON, (key, diffs[key])
    # torques and accelerations are ~1e2 larger in magnitude: the same bound relative to their size
    assert diffs["u (eq. 25)"] <= TOL_HOST_VS_PYTHON * max(1.0, float(np.max(np.abs(run.u))))
    assert diffs["qdd_d"] <= TOL_HOST_VS_PYTHON * max(1.0, float(np.max(np.abs(run.qdd_d))))
    # the path evaluated in C (eq. 26) equals loops/paths.py
    eta_d = np.column_stack([cols[f"eta_d_{c}"] for c in ("x", "y", "z", "psi", "theta", "phi")])
    assert max_diff(eta_d, run.eta_d) <= TOL_PATH


def test_ik_csv_equals_python_ik_loop(build, cobot7):
    """--csv ik: the IK loop columns against ik_loop.run_path (joints and rates <= 1e-12)."""
    from cobot_casadi.loops.ik_loop import run_path

    build("host")
    run = run_path(cobot7, task_path(cobot7, "circle"))
    cols, _ = ch.run_program(build.dir / "host/loop", ch.loop_args("circle", q0=run.q[0]) + ["--csv", "ik"])
    assert max_diff(ch.stack(cols, "q", N), run.q) <= TOL_HOST_VS_PYTHON
    assert max_diff(ch.stack(cols, "qdot", N), run.qdot) <= TOL_HOST_VS_PYTHON
    assert max_diff(cols["e_pos"], run.e_pos) <= 1e-15
    assert np.array_equal(cols["status"].astype(int), run.status.astype(int))


def test_path_is_data_not_code(build):
    """A half circle with another bulge and orientation, given on the command line, equals loops/paths.py."""
    build("host")
    args = ["--path", "circle", "--A", "0.33,-0.45,0.3", "--B", "0.3,-0.25,0.28", "--bulge", "0,1,0.5",
            "--eta2-start", "-1.0,0.2,2.5", "--eta2-end", "-0.8,0.1,2.3", "--tf", "4", "--steps", "4000",
            "--every", "50"]
    r = subprocess.run([str(build.dir / "host/loop"), *args], capture_output=True, text=True)
    assert r.returncode in (0, 1), r.stderr  # the fixed start q0 belongs to another path: faults may be held
    cols = ch.read_csv(r.stdout)
    path = HalfCirclePath(A=(0.33, -0.45, 0.3), B=(0.3, -0.25, 0.28), bulge=(0, 1, 0.5), eta2_start=(-1.0, 0.2, 2.5),
                          eta2_end=(-0.8, 0.1, 2.3), tf=4.0)
    eta, _, _ = path.evaluate(np.round(cols["t"] / 1e-3) * 1e-3)
    # rows of held ticks repeat the paused time: compare each row at its own tick time
    c = np.column_stack([cols[f"eta_d_{k}"] for k in ("x", "y", "z", "psi", "theta", "phi")])
    assert max_diff(c, eta) <= 1e-12


# ---------------------------------------------------------------------------------------------
# float build
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["line", "circle"])
def test_float_build_end_effector_error(build, python_runs, name):
    """casadi_real = float: tool position vs the double loop, reported, <= 1e-4 m."""
    build("host", "float")
    q0 = python_runs[name].q_d[0]
    d, _ = ch.run_program(build.dir / "host/loop", ch.loop_args(name, q0=q0))
    f, _ = ch.run_program(build.dir / "float/loop", ch.loop_args(name, q0=q0))

    def pos(c):
        return np.column_stack([c["eta_x"], c["eta_y"], c["eta_z"]])

    ee = float(np.max(np.linalg.norm(pos(f) - pos(d), axis=1)))
    dq = max_diff(ch.stack(f, "q", N), ch.stack(d, "q", N))
    print(f"\n{name}: float vs double loop: max end-effector distance {ee:.3g} m, max joint difference {dq:.3g} rad, "
          f"float tracking error max {float(np.max(f['e_pos_m'])):.3g} m (double {float(np.max(d['e_pos_m'])):.3g} m)")
    assert ee <= TOL_FLOAT_EE


# ---------------------------------------------------------------------------------------------
# Cortex-M4F in QEMU
# ---------------------------------------------------------------------------------------------


def qemu_run(elf, args, timeout=600):
    cmd = ["qemu-system-arm", "-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none",
           "-serial", "none", "-semihosting-config", "enable=on,target=native,"
           + ",".join("arg=" + a.replace(",", ",,") for a in ["loop", *args]),  # QEMU escapes "," as ",,"
           "-kernel", str(elf)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


@needs_arm
@pytest.mark.parametrize("name", ["line", "circle"])
def test_qemu_cortex_m4f_equals_host(build, python_runs, name):
    """The ARM image (double) under qemu-system-arm prints the host's CSV: q, q_d <= 1e-13, qd, qd_d <= 5e-12, u <= 2e-9."""
    build("host", "arm")
    args = ch.loop_args(name, q0=python_runs[name].q_d[0], tf=QEMU_TF)
    r = qemu_run(build.dir / "arm/loop.elf", args)
    assert r.returncode == 0, r.stderr[-2000:]
    arm = ch.read_csv(r.stdout)
    host, _ = ch.run_program(build.dir / "host/loop", args)
    assert list(arm) == list(host)
    assert len(arm["t"]) == int(QEMU_TF / 1e-3) + 1
    dq = {k: max_diff(ch.stack(arm, k, N), ch.stack(host, k, N)) for k in ("q", "qd", "q_d", "qd_d")}
    du = max_diff(ch.stack(arm, "u", N)[:-1], ch.stack(host, "u", N)[:-1])
    print(f"\n{name} (tf = {QEMU_TF} s): Cortex-M4F in QEMU vs host, max |difference|: "
          + ", ".join(f"{k} {v:.3g}" for k, v in dq.items()) + f", u {du:.3g}")
    bounds = {"q": TOL_QEMU_Q, "q_d": TOL_QEMU_Q, "qd": TOL_QEMU_QD, "qd_d": TOL_QEMU_QD}
    for k, v in dq.items():
        assert v <= bounds[k], (k, v, bounds[k])
    assert du <= TOL_QEMU_U, ("u", du, TOL_QEMU_U)


@needs_arm
def test_sizes_within_targets(build):
    """make sizes: the float control library within 64 KiB flash and 8 KiB RAM on the Cortex-M4F."""
    r = build("sizes")
    print("\n" + r.stdout)

    def cells_of(label):
        row = next(ln for ln in r.stdout.splitlines() if ln.startswith(f"| Cortex-M4F, {label} |"))
        return [c.strip() for c in row.strip("|").split("|")]

    cells = cells_of("float, no QP")
    flash, ram = int(cells[6].split()[0]), int(cells[7].split()[0])
    assert 0 < flash <= 64 * 1024
    assert 0 < ram <= 8 * 1024
    assert cells[2] == "0" and cells[3] == "0"  # no .data, no .bss: no writable globals
    # with the QP linked in (the default build): RAM still within 8 KiB, flash over 64 KiB (reported)
    qp = cells_of("float, with QP")
    qp_flash, qp_ram = int(qp[6].split()[0]), int(qp[7].split()[0])
    assert flash < qp_flash <= QP_FLASH_MAX
    assert 0 < qp_ram <= 8 * 1024
    assert qp[2] == "0" and qp[3] == "0"


# ---------------------------------------------------------------------------------------------
# no writable globals, nothing but libm
# ---------------------------------------------------------------------------------------------

# Undefined symbols the library may leave to the toolchain, by group. The generated code computes the
# sin and cos of the joint angles itself (static inline, codegen/trig.py): no sin, cos or sincos in
# its objects; atan2 and sqrt come from libm. The hand-written path (cobot_path.c) calls sin and cos
# (gcc may merge the pair into sincos); cobot_ctrl.c calls only the generated functions and the path.
RUNTIME = r"^(memcpy|memset|memmove)$|^__aeabi_|^_GLOBAL_"
GENERATED_UNDEFINED = re.compile(r"^(atan2|sqrt|fabs|hypot|tan)f?$|" + RUNTIME)
HAND_WRITTEN_UNDEFINED = re.compile(r"^(sin|cos|sincos|atan2|sqrt|fabs|hypot)f?$|" + RUNTIME)
GENERATED_CTRL = ("ik_step", "ik_step_rate", "ik_step_qp", "computed_torque", "gravity")


def library_objects(build_dir, variant):
    """(hand-written, generated) objects of the control library of one build variant."""
    d = build_dir / variant
    return [d / "cobot_path.o", d / "cobot_ctrl.o"], [d / f"cobot7_{g}.o" for g in GENERATED_CTRL]


def nm_symbols(nm, objs):
    """(undefined, defined-global) symbol names of a set of objects."""
    out = subprocess.run([nm, *map(str, objs)], capture_output=True, text=True, check=True).stdout
    undefined = {ln.split()[-1] for ln in out.splitlines() if re.match(r"^\s+U\s", ln)}
    defined = {ln.split()[-1] for ln in out.splitlines() if re.match(r"^\S+\s+[TDRB]\s", ln)}
    return undefined, defined, out


@pytest.mark.parametrize("variant", ["host", "float"] + (["arm", "arm-float"] if HAVE_ARM else []))
def test_library_has_no_writable_globals_and_needs_only_libm(build, variant):
    """No writable globals; undefined symbols: libm and runtime helpers only, checked per group: the
    generated objects call sin/cos/sincos only in the double build of registry.LIBM_TRIG's functions
    (the IK functions here; libm's under --trig auto; the others, and every float build, have their
    own inline trig), the hand-written path may call sin/cos; the float Cortex-M4F library has no
    software-double helper (__aeabi_d*)."""
    nm = "arm-none-eabi-nm" if variant.startswith("arm") else "nm"
    hand, gen = library_objects(build.dir, variant)
    build(*map(str, hand + gen))
    _, defined, out = nm_symbols(nm, hand + gen)
    writable = [ln for ln in out.splitlines() if re.match(r"^\S*\s+[bBdDcCgGsS]\s", ln)]
    assert not writable, writable
    trig = re.compile(r"^(sin|cos|sincos)f?$")
    ik_trig, gen_undefined = set(), set()
    for obj in gen:
        undefined = nm_symbols(nm, [obj])[0] - defined
        gen_undefined |= undefined
        if "float" not in variant and obj.stem[len("cobot7_"):] in LIBM_TRIG:
            ik_trig |= {s for s in undefined if trig.match(s)}
        else:
            assert not {s for s in undefined if trig.match(s)}, (obj.name, sorted(undefined))
    assert bool(ik_trig) == ("float" not in variant), ik_trig  # double: registry.LIBM_TRIG's functions call libm's
    hand_undefined = nm_symbols(nm, hand)[0] - defined
    assert all(GENERATED_UNDEFINED.match(s) or trig.match(s) for s in gen_undefined), sorted(gen_undefined)
    assert all(HAND_WRITTEN_UNDEFINED.match(s) for s in hand_undefined), sorted(hand_undefined)
    if variant == "arm-float":
        soft_double = sorted(s for s in gen_undefined | hand_undefined if s.startswith("__aeabi_d"))
        assert not soft_double, soft_double
    print(f"\n{variant}: generated objects need {sorted(gen_undefined)}, hand-written {sorted(hand_undefined)}")


def test_work_too_small_is_refused_at_init(build, tmp_path):
    """A work struct smaller than <fn>_work() asks for: init returns COBOT_WORK_TOO_SMALL."""
    build("host")
    d = build.dir / "host"
    flags = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O1", f"-I{ch.C_HARNESS_DIR}",
             f"-I{ch.C_HARNESS_DIR.parent / 'generated/cobot7'}", "-DCOBOT_ROBOT=cobot7", "-DCOBOT_ROBOT_UPPER=COBOT7",
             "-DCOBOT_SZ_RES_OVERRIDE=4"]
    objs = []
    for src in ("cobot_ctrl.c", "loop_main.c"):
        o = tmp_path / src.replace(".c", ".o")
        subprocess.run(["cc", *flags, "-c", str(ch.C_HARNESS_DIR / src), "-o", str(o)], check=True)
        objs.append(str(o))
    others = [d / f for f in ("cobot_path.o", "cobot_sim.o", "scenario.o", "cobot7_ik_step.o", "cobot7_ik_step_rate.o",
                              "cobot7_ik_step_qp.o", "cobot7_computed_torque.o", "cobot7_gravity.o", "cobot7_plant_rk4.o", "cobot7_fk.o")]
    exe = tmp_path / "loop_small"
    subprocess.run(["cc", "-o", str(exe), *objs, *map(str, others), "-lm"], check=True)
    r = subprocess.run([str(exe), "--steps", "3"], capture_output=True, text=True)
    assert r.returncode == 2
    assert "work_too_small" in r.stderr and "not_initialised" in r.stderr


# ---------------------------------------------------------------------------------------------
# sanitizers, valgrind, fuzz
# ---------------------------------------------------------------------------------------------


def test_sanitizers_and_fuzz(build):
    """ASan + UBSan: both paths and >= 100000 fuzz cases, zero reports, the status contract holds."""
    r = build("sanitize", check=False)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr
    m = re.search(r"fuzz: (\d+) cases, (\d+) steps .* 0 violations", r.stdout)
    assert m and int(m.group(1)) >= FUZZ_CASES, r.stdout[-2000:]
    counts = dict(re.findall(r"(\w+)=(\d+)", r.stdout.split("status bits:")[-1]))
    print(f"\nfuzz under ASan+UBSan: {m.group(1)} cases, {m.group(2)} steps; status counts {counts}")
    # the adversarial classes were reached: every fault kind and every reaction was seen
    for bit in ("damped", "saturated", "gravity_hold", "zero_torque", "held", "q_not_finite", "qd_not_finite",
                "joint_limit", "desired_limit", "rpy_singular", "not_finite", "bad_target", "null_pointer",
                "not_initialised", "no_path", "bad_dt", "bad_gains", "bad_limits", "bad_weights", "bad_path",
                "bad_reaction", "bad_tick", "qp_bound_active", "qp_task_infeasible", "qp_iteration_cap",
                "bad_ik_method"):
        assert int(counts[bit]) > 0, bit
    # each IK method ran a third of the cases; the direct ik_step_qp calls held their contract
    methods = dict(re.findall(r"(nullspace|qp|pinv) (\d+)", r.stdout.split("cases by ik_method:")[-1].splitlines()[0]))
    assert all(int(methods[k]) > FUZZ_CASES // 4 for k in ("nullspace", "qp", "pinv")), methods
    mq = re.search(r"fuzz qp: (\d+) ik_step_qp calls, (\d+) with inputs outside the domain \((\d+) of them refused "
                   r"as not_finite\), (\d+) with invalid parameters, 0 violations; status bits (.*); iterations", r.stdout)
    assert mq and int(mq.group(1)) >= FUZZ_CASES, r.stdout[-2000:]
    qp_bits = dict(re.findall(r"(\w+)=(\d+)", mq.group(5)))
    print(f"fuzz of ik_step_qp: {mq.group(0)}")
    assert int(mq.group(4)) > 0 and int(mq.group(3)) > 0
    for bit in ("damped", "rpy_singular", "bad_params", "iteration_cap", "task_infeasible", "bound_active"):
        assert int(qp_bits[bit]) > 0, bit
    assert r.stderr.count("faulted ticks 0") == 3  # the two paths and the QP's shrunk circle ran clean


@needs_valgrind
def test_valgrind_memcheck(build):
    """valgrind memcheck of the host loop on both paths and of 5000 fuzz cases: zero errors."""
    r = build("valgrind", check=False)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert "ERROR SUMMARY" not in r.stderr or "ERROR SUMMARY: 0 errors" in r.stderr


# ---------------------------------------------------------------------------------------------
# CMake
# ---------------------------------------------------------------------------------------------


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_cmake_build_gives_the_same_loop(build, python_runs, tmp_path):
    """CMake (cobot::cobot7 from generated/cobot7/CMakeLists.txt, cobot::ctrl, cobot_loop; default build
    type Release) builds the loop; its CSV equals the Makefile's (-O2) bit for bit."""
    build("host")
    b = tmp_path / "cmake"
    subprocess.run(["cmake", "-S", str(ch.C_HARNESS_DIR), "-B", str(b),
                    f"-DCOBOT_SCENARIO={build.root / 'scenario_cobot7.c'}"], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(b), "-j2", "--target", "cobot_loop"], check=True,
                   capture_output=True)
    args = ch.loop_args("line", q0=python_runs["line"].q_d[0], steps=500)
    a, _ = ch.run_program(b / "cobot_loop", args)
    m, _ = ch.run_program(build.dir / "host/loop", args)
    assert max(max_diff(a[k], m[k]) for k in a) == 0.0


# ---------------------------------------------------------------------------------------------
# other robots: the committed scenarios, and the Panda (modified DH) through the same harness
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["cobot7", "panda"])
def test_committed_scenario_is_up_to_date(name):
    """c_harness/scenario_<robot>.c is what `python -m cobot_casadi.integrations.c_harness scenario` writes."""
    robot = load_robot(ROBOTS_DIR / f"{name}.toml")
    assert ch.scenario_path(robot).read_text() == ch.scenario_source(robot), "run python -m cobot_casadi.integrations.c_harness scenario"


def test_panda_host_loop_equals_python_loop(panda_build):
    """The harness is not cobot7-specific: `make host ROBOT=panda` = run_control on the Panda, line path."""
    from cobot_casadi.loops.control import run_control

    panda = load_robot(ROBOTS_DIR / "panda.toml")
    run = run_control(panda, task_path(panda, "line"))
    cols, err = ch.run_program(panda_build / "host/loop", ch.loop_args("line", q0=run.q_d[0]))
    assert "faulted ticks 0" in err
    for key, ref in (("q_d", run.q_d), ("qd_d", run.qd_d), ("q", run.q), ("qd", run.qd)):
        assert max_diff(ch.stack(cols, key, panda.n), ref) <= TOL_HOST_VS_PYTHON, key


# ---------------------------------------------------------------------------------------------
# the setpoint interface: cobot_ctrl_step = the path + cobot_ctrl_step_setpoint
# ---------------------------------------------------------------------------------------------


def loop_stdout(exe, args):
    r = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "faulted ticks 0" in r.stderr
    return r.stdout


@pytest.mark.parametrize("variant", ["host", "float"])
@pytest.mark.parametrize("name", ["line", "circle"])
def test_step_setpoint_with_the_paths_values_is_step(build, name, variant):
    """The closed loop driven through cobot_ctrl_step_setpoint with the path's own eta_d, eta_d_dot,
    eta_d_ddot (and its RK4 stage values), evaluated by the caller, prints byte for byte the CSV of
    cobot_ctrl_step (every column, every tick); so does cobot_ctrl_step_target with Euler (which
    needs only the values at t_k). With RK4, step_target's constant-acceleration stages differ by
    O(dt^3) per tick: reported and bounded."""
    build(variant)
    exe = build.dir / variant / "loop"
    path = loop_stdout(exe, ["--path", name])
    assert loop_stdout(exe, ["--path", name, "--drive", "setpoint"]) == path
    euler = loop_stdout(exe, ["--path", name, "--integrator", "euler"])
    assert loop_stdout(exe, ["--path", name, "--integrator", "euler", "--drive", "setpoint"]) == euler
    assert loop_stdout(exe, ["--path", name, "--integrator", "euler", "--drive", "target"]) == euler
    target = ch.read_csv(loop_stdout(exe, ["--path", name, "--drive", "target"]))
    exact = ch.read_csv(path)
    diffs = {k: max_diff(ch.stack(target, k, N), ch.stack(exact, k, N)) for k in ("q_d", "qd_d", "q")}
    print(f"\n{name} ({variant}): step_target (RK4, constant-acceleration stages) vs step: "
          + ", ".join(f"{k} {v:.3g}" for k, v in diffs.items()))
    if variant == "host":
        assert 0 < diffs["q_d"] <= TOL_TARGET_RK4


# ---------------------------------------------------------------------------------------------
# the IK method: the QP (<robot>_ik_step_qp) against the Python loop with --method qp
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def python_loops(cobot7):
    """analysis.compare.run_loops (null space and QP, the QP with the robot's speed limits, gamma 20/s):
    {(path, F): (limits, q_start, {method: PathRun})}."""
    from cobot_casadi.analysis.compare import run_loops

    out = {}
    for name, F in (("circle", SHRINK), ("line", 1.0)):
        limits, q0, _, runs = run_loops(cobot7, task_path(cobot7, name), shrink=F, methods=("nullspace", "qp"))
        out[(name, F)] = (limits, q0, runs)
    return out


def loop_run(exe, args):
    r = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600)
    assert r.returncode in (0, 1), r.stderr[-2000:]
    return (ch.read_csv(r.stdout) if r.stdout.strip() else None), r.stderr.strip().splitlines()[-1], r.returncode


def outside(q, lo, hi) -> int:
    return int(np.count_nonzero(np.any((q < lo) | (q > hi), axis=1)))


@pytest.mark.parametrize("name, F", [("circle", SHRINK), ("line", 1.0)])
def test_qp_loop_equals_python_qp_loop(build, python_loops, name, F):
    """--ik-method qp (--shrink-limits F: the ranges x F, c_i / F^2, as analysis.compare) vs
    ik_loop.run_path with the QPParams of analysis.compare.loop_params: q and q-dot <= 1e-12 (the
    same generated C, operation order and warm-start chain), status bits 1|2 identical, the bound
    active on the same ticks; the C loop (closed, with the plant) has no faulted tick (no measured
    or desired joint outside the limits) and no desired joint outside; the null-space method leaves
    the shrunk limits in Python and faults on the same number of ticks in C."""
    build("host")
    limits, q0, runs = python_loops[(name, F)]
    py = runs["qp"]
    args = ch.loop_args(name, q0=q0) + ["--csv", "ik", "--ik-method", "qp"] + (["--shrink-limits", repr(F)] if F < 1 else [])
    cols, summary, rc = loop_run(build.dir / "host/loop", args)
    dq = max_diff(ch.stack(cols, "q", N), py.q)
    dqd = max_diff(ch.stack(cols, "qdot", N), py.qdot)
    active = int(np.count_nonzero(py.status.astype(int) & 32))
    py_out = outside(py.q, limits.q_min, limits.q_max)
    print(f"\n{name}, ranges x {F}: C QP loop vs Python --method qp: max |q| diff {dq:.3g} rad, |q-dot| {dqd:.3g} rad/s; "
          f"Python QP samples outside {py_out}, bound active {active}, stage states outside "
          f"{py.qp_stats['stage_states_outside']}; C: {summary}")
    assert dq <= TOL_HOST_VS_PYTHON and dqd <= TOL_HOST_VS_PYTHON
    assert np.array_equal(cols["status"].astype(int), py.status.astype(int) & 3)
    assert rc == 0 and "faulted ticks 0, q_d outside 0" in summary
    assert py_out == 0 and py.qp_stats["stage_states_outside"] == 0
    assert outside(ch.stack(cols, "q", N), limits.q_min, limits.q_max) == 0
    m = re.search(r"qp_bound_active (\d+)", summary)
    assert (int(m.group(1)) if m else 0) >= active  # the C counts every QP call of a tick, Python k1's
    if F < 1:
        assert active > 0
        ns = runs["nullspace"]
        ns_out = outside(ns.q, limits.q_min, limits.q_max)
        _, ns_summary, ns_rc = loop_run(build.dir / "host/loop", ch.loop_args(name, q0=q0) + [
            "--no-rows", "--ik-method", "nullspace", "--shrink-limits", repr(F)])
        faulted = int(re.search(r"faulted ticks (\d+)", ns_summary).group(1))
        print(f"null space, ranges x {F}: Python samples outside {ns_out}; C: {ns_summary}")
        assert ns_out > 0 and ns_rc == 1 and "desired_limit" in ns_summary
        assert faulted == ns_out  # C refuses (holds) exactly where Python leaves the limits


@pytest.mark.parametrize("variant", ["host", "float"])
def test_qp_without_active_bound_is_the_nullspace_loop(build, variant):
    """On the paper's line at the robot's limits no QP bound becomes active: the closed loop with
    --ik-method qp prints the null-space loop's CSV byte for byte (the QP's q-dot is eq. (19)'s to the
    bit, qdd_d is ik_step_rate's in both); --ik-method pinv differs (alpha = 0)."""
    build(variant)
    exe = build.dir / variant / "loop"
    ns = loop_stdout(exe, ["--path", "line", "--tf", "2", "--ik-method", "nullspace"])
    assert loop_stdout(exe, ["--path", "line", "--tf", "2", "--ik-method", "qp"]) == ns
    assert loop_stdout(exe, ["--path", "line", "--tf", "2", "--ik-method", "pinv"]) != ns


def test_qp_closed_loop_shrunk_limits_float(build):
    """casadi_real = float, circle with the ranges x 0.57: the QP keeps every desired and measured
    joint inside (no faulted tick), its calls converge (qp_tol 1e-6 in float: no iteration cap)."""
    build("float")
    r = subprocess.run([str(build.dir / "float/loop"), "--path", "circle", "--no-rows", "--ik-method", "qp",
                        "--shrink-limits", repr(SHRINK)], capture_output=True, text=True, timeout=600)
    print("\n" + r.stderr.strip().splitlines()[-1])
    assert r.returncode == 0 and "faulted ticks 0, q_d outside 0" in r.stderr
    assert "qp_bound_active" in r.stderr and "qp_iteration_cap" not in r.stderr


@pytest.mark.parametrize("args", [["--gamma", "1000"], ["--gamma", "0"], ["--gamma", "nan"], ["--gamma", "-5"]])
def test_qp_bad_parameters_are_refused_at_init(build, args):
    """ik_method qp with gamma dt >= 1 (the frozen box could leave the limits), gamma <= 0 or NaN:
    init refuses with bad_ik_method | not_initialised (the loop exits 2); nullspace ignores gamma."""
    build("host")
    r = subprocess.run([str(build.dir / "host/loop"), "--steps", "2", "--no-rows", "--ik-method", "qp", *args],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "bad_ik_method" in r.stderr and "not_initialised" in r.stderr, r.stderr
    r = subprocess.run([str(build.dir / "host/loop"), "--steps", "2", "--no-rows", *args], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@needs_arm
def test_qemu_qp_equals_host(build):
    """The ARM image (double) with --ik-method qp, circle, ranges x 0.57, tf = 1 s (a bound active on 338
    ticks): the host's CSV within the QEMU tolerances, no faulted tick."""
    build("host", "arm")
    args = ["--path", "circle", "--tf", repr(QEMU_TF), "--ik-method", "qp", "--shrink-limits", repr(SHRINK)]
    r = qemu_run(build.dir / "arm/loop.elf", args)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "faulted ticks 0, q_d outside 0" in r.stderr and "qp_bound_active" in r.stderr
    arm = ch.read_csv(r.stdout)
    host, _ = ch.run_program(build.dir / "host/loop", args)
    dq = {k: max_diff(ch.stack(arm, k, N), ch.stack(host, k, N)) for k in ("q", "qd", "q_d", "qd_d")}
    du = max_diff(ch.stack(arm, "u", N)[:-1], ch.stack(host, "u", N)[:-1])
    print(f"\nQP, circle x {SHRINK} (tf = {QEMU_TF} s): Cortex-M4F in QEMU vs host: "
          + ", ".join(f"{k} {v:.3g}" for k, v in dq.items()) + f", u {du:.3g}; {r.stderr.strip().splitlines()[-1]}")
    bounds = {"q": TOL_QEMU_Q, "q_d": TOL_QEMU_Q, "qd": TOL_QEMU_QD, "qd_d": TOL_QEMU_QD}
    for k, v in dq.items():
        assert v <= bounds[k], (k, v, bounds[k])
    assert du <= TOL_QEMU_U


# ---------------------------------------------------------------------------------------------
# fault reactions
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["host", "float"])
def test_fault_reactions_give_their_torque(build, variant):
    """c_harness/fault_check.c: for gravity hold (the default), zero torque and hold-last, a NaN / Inf
    measured q, a NaN qd, a measured joint over its limit (and far over it, where g(q) is NaN), a NaN
    setpoint and a NULL measurement give exactly (memcmp) g(q) of the generated <robot>_gravity at
    the measured q (0 when q is not finite), exactly 0, exactly the last command; the status is the
    fault's bit plus the reaction's; q_d and k do not move; the next good tick runs."""
    exe = build.dir / variant / "fault_check"
    build(str(exe))
    r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    print("\n" + "\n".join(ln for ln in r.stdout.splitlines() if "next good tick" not in ln))
    assert r.returncode == 0, r.stdout[-4000:]
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("fault_check: reaction")]
    assert lines and all(ln.endswith(": ok") for ln in lines)
    assert re.search(r"fault_check: 47 cases, 0 failed", r.stdout)

    def line(reaction, fault):
        return next(ln for ln in lines if f"reaction {reaction}, fault {fault}:" in ln and "next good" not in ln)

    # the torque each reaction must give, for a NaN measurement and a limit crossing
    assert "(zero_torque|q_not_finite)" in line("gravity", "q_nan") and "u == 0 " in line("gravity", "q_nan")
    assert "(gravity_hold|qd_not_finite)" in line("gravity", "qd_nan")
    assert "u == g(q) of the generated gravity" in line("gravity", "joint_limit")
    assert "(gravity_hold|joint_limit)" in line("gravity", "joint_limit")
    for fault in ("q_nan", "joint_limit"):
        assert "u == 0 " in line("zero", fault) and "zero_torque" in line("zero", fault)
        assert "u == the last command" in line("hold", fault) and "held" in line("hold", fault)
    assert "gives gravity hold: ok" in r.stdout  # the default


# ---------------------------------------------------------------------------------------------
# robot-prefixed symbols: two robots in one program; the build's defines
# ---------------------------------------------------------------------------------------------


def test_two_robots_link_into_one_program(build, panda_build):
    """make two-robots: cobot7's and the Panda's control libraries (+ plant, scenario), each compiled
    with its own COBOT_ROBOT, link into one program; every external symbol of each carries its
    robot's prefix; the two interleaved closed loops each reproduce their robot's own loop program."""
    r = build("two-robots")
    steps = 500
    out = subprocess.run([str(build.dir / "two/two_robots"), "--steps", str(steps)], capture_output=True, text=True,
                         check=True, timeout=300).stdout
    for robot in ("cobot7", "panda"):
        objs = sorted((build.dir / "two" / robot).glob("*.o"))
        assert len(objs) >= 10, objs
        nm = subprocess.run(["nm", "-g", "--defined-only", *map(str, objs)], capture_output=True, text=True,
                            check=True).stdout
        names = {ln.split()[-1] for ln in nm.splitlines() if len(ln.split()) == 3}
        assert {f"{robot}_ctrl_init", f"{robot}_ctrl_step", f"{robot}_ctrl_step_target", f"{robot}_path_eval",
                f"{robot}_status_name", f"{robot}_gravity"} <= names
        unprefixed = sorted(n for n in names if not n.startswith(f"{robot}_"))
        assert not unprefixed, unprefixed
        m = re.search(rf"^{robot}: joints 7, steps {steps}, faulted ticks 0, t [\d.]+, q_d (.*), q (.*)$", out, re.M)
        assert m, out
        loop = (build.dir / "host/loop") if robot == "cobot7" else (panda_build / "host/loop")
        cols, _ = ch.run_program(loop, ["--path", "line", "--steps", str(steps)])
        assert np.array_equal(np.array(m.group(1).split(), dtype=float), ch.stack(cols, "q_d", N)[-1]), robot
        assert np.array_equal(np.array(m.group(2).split(), dtype=float), ch.stack(cols, "q", N)[-1]), robot
    print("\n" + out + r.stdout[-300:])


@pytest.mark.parametrize("defines, macro", [([], "COBOT_ROBOT"), (["-DCOBOT_ROBOT=cobot7"], "COBOT_ROBOT_UPPER")])
def test_missing_robot_define_is_one_clear_error(defines, macro):
    """Compiling a harness file without COBOT_ROBOT (or without COBOT_ROBOT_UPPER) stops at one #error
    that names the missing macro (and nothing after it but the stop of the compilation)."""
    r = subprocess.run(["cc", "-std=c99", "-fsyntax-only", *defines, f"-I{ch.C_HARNESS_DIR}",
                        f"-I{ch.C_HARNESS_DIR.parent / 'generated/cobot7'}", str(ch.C_HARNESS_DIR / "cobot_ctrl.c")],
                       capture_output=True, text=True)
    assert r.returncode != 0
    errors = [ln for ln in r.stderr.splitlines() if " error: " in ln]
    print("\n" + r.stderr)
    assert f'#error "define {macro} (' in errors[0], r.stderr
    assert len(errors) == 2 and "cobot_robot_stop.h" in errors[1], r.stderr  # the stop, nothing else


# ---------------------------------------------------------------------------------------------
# portability: ASCII sources, the float clock over the whole tick range
# ---------------------------------------------------------------------------------------------


def non_ascii(files):
    bad = {}
    for f in files:
        data = f.read_bytes()
        lines = sorted({data.count(b"\n", 0, i) + 1 for i, b in enumerate(data) if b > 0x7F})
        if lines:
            bad[str(f.relative_to(ch.C_HARNESS_DIR.parent))] = lines[:5]
    return bad


def test_harness_sources_are_ascii():
    """Every byte of the hand-written harness (c_harness/*.[ch], arm/, the Makefile, the scenarios) is ASCII."""
    d = ch.C_HARNESS_DIR
    files = sorted(d.glob("*.[ch]")) + sorted((d / "arm").glob("*")) + [d / "Makefile"]
    assert len(files) > 20
    assert non_ascii(files) == {}


def test_generated_sources_are_ascii():
    """Every byte of generated/*/* is ASCII (the generator transliterates its docstrings)."""
    files = sorted(ch.C_HARNESS_DIR.parent.glob("generated/*/*"))
    assert files
    assert non_ascii(files) == {}


def test_float_clock_near_tick_max(build):
    """casadi_real = float at the end of the tick range: a controller reset to tick COBOT_TICK_MAX - 6
    (24.8 days at 1 kHz) ticks on with the time k dt exact to the period (2^31 ticks are far beyond
    float's 2^24; the log's t = k dt from the tick), the path at its end exactly (eta_d = B), no fault;
    at COBOT_TICK_MAX the clock
    stops. A path longer than 2^24 ticks, whose times float could not hold, is refused in float
    (bad_path) and accepted in double."""
    build("host", "float")
    tick_max = 2147483646
    ik, _ = ch.run_program(build.dir / "host/loop", ["--path", "line", "--csv", "ik"])
    q_end = ch.stack(ik, "q", N)[-1]  # the desired joints at the path's end
    k0, steps = tick_max - 6, 8
    args = ["--path", "line", "--start-tick", str(k0), "--steps", str(steps), "--q0", ",".join(repr(float(x)) for x in q_end)]
    cols, err = ch.run_program(build.dir / "float/loop", args + ["--csv", "ik"])
    assert "faulted ticks 0" in err and "casadi_real = float" in err
    dt = float(np.float32(1e-3))  # the float build's period
    k = np.minimum(np.arange(k0, k0 + steps + 1), tick_max)
    t_want = k.astype(np.float64) * dt
    assert np.max(np.abs(cols["t"] - t_want)) <= 1e-9 * t_want[0]  # printed with 17 digits
    assert np.all(np.diff(cols["t"])[:6] > 0.5 * dt) and np.all(np.diff(cols["t"])[6:] == 0)
    B = np.float32([0.2586, -0.3318, 0.2256])  # the line's end point (scenario_cobot7.c)
    eta_d = np.column_stack([cols[f"eta_d_{c}"] for c in ("x", "y", "z")])
    assert np.array_equal(eta_d.astype(np.float32), np.tile(B, (steps + 1, 1)))  # 9 digits: a float exactly
    # the desired joints start where the path left them (and move on by the null-space term of eq. 19 only)
    assert max_diff(ch.stack(cols, "q", N)[:1], q_end[None, :]) <= 1e-6
    # the longest float path: 2^24 ticks
    r = subprocess.run([str(build.dir / "float/loop"), "--tf", "16777.3", "--steps", "2"], capture_output=True,
                       text=True)
    assert r.returncode == 2 and "bad_path" in r.stderr and "not_initialised" in r.stderr, r.stderr
    r = subprocess.run([str(build.dir / "float/loop"), "--tf", "16777.2", "--steps", "2", "--no-rows"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([str(build.dir / "host/loop"), "--tf", "16777.3", "--steps", "2", "--no-rows"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
