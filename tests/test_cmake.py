"""CMake: every generated robot folder is a C library (cobot::<robot>) that another build consumes.

- Installed: generated/<robot>/ configured, built and installed (``cmake --install`` into a
  temporary prefix) for cobot7, panda and a 3-joint robot generated here by ``cobot-casadi generate``,
  in double and in float; the consumer project tests/fixtures/cmake_consumer/ finds the three with
  ``find_package(cobot_<robot>)`` and prints the tool position at a fixed q, compared with
  ``Model(robot, "c").fk(q)``; its own ``0.1 == 0.1f`` stays false in the float build.
- add_subdirectory: tests/fixtures/cmake_consumer_subdir/ adds c_harness (which adds the generated
  folder) in float: the harness's float flags stay PRIVATE, its demos stay off.
- c_harness for a robot without a scenario file (cobot7_heavy): configures, builds and installs
  cobot::ctrl; an installed consumer uses it; the harness also takes the robot from an installed
  package and refuses a float/double mismatch.
- The Cortex-M4F toolchain file: the float libraries with arm-none-eabi-gcc, their size, and the
  loop image run under qemu-system-arm.

Host builds use CMAKE_BUILD_TYPE=Debug (-O0 -g): the generated files compile ~4x faster than at
-O2, and on x86-64 (SSE2, no contraction) -O0 computes the same IEEE doubles. The ARM build is
MinSizeRel (-Os), the Makefile's ARM level.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cobot_casadi import __version__
from cobot_casadi.codegen.emit import robot_files
from cobot_casadi.robot import ROBOTS_DIR, load_robot
from conftest import REPO, model_of

CMAKE = shutil.which("cmake")
pytestmark = pytest.mark.skipif(CMAKE is None, reason="cmake not installed")
GENERATOR = ["-G", "Ninja"] if shutil.which("ninja") else ["-G", "Unix Makefiles"]
JOBS = "-j2"
HOST_BUILD = ["-DCMAKE_BUILD_TYPE=Debug"]
FIXTURES = REPO / "tests" / "fixtures"
C_HARNESS = REPO / "c_harness"
GENERATED = REPO / "generated"
# q_i = 0.2 + 0.15 i, as tests/fixtures/cmake_consumer/main.c
Q_STEP = (0.2, 0.15)
# tool position of the consumer vs Model(robot, "c").fk, double: the same generated C (the consumer's
# Debug build vs the -O2 module), printed with %.17g: measured 0 (the same bits) for cobot7, panda and
# arm3; the bound allows a few ulp of a ~1 m coordinate (issue #12; was 1e-13)
TOL_DOUBLE = 1e-15
# float: q rounded to float, then about 20 float operations per coordinate on a ~1 m arm, each
# within half an ulp (6e-8 m): measured 8.6e-8 m (panda), 5.3e-8 m (cobot7); the bound leaves 10x
TOL_FLOAT = 1e-6
ROBOTS = ("cobot7", "panda", "arm3")

ARM3 = """
# a 3-joint robot of the general form, written by tests/test_cmake.py
name = "arm3"
root = "base"

[[joint]]
name = "yaw"
type = "revolute"
link = "column"
origin = { xyz = [0.0, 0.0, 0.3], rpy = [0.0, 0.0, 0.0] }
axis = [0.0, 0.0, 1.0]
q_min = -3.0
q_max = 3.0
mass = 3.0
com = [0.0, 0.0, 0.1]
inertia = [0.02, 0.02, 0.01, 0.0, 0.0, 0.0]

[[joint]]
name = "lift"
type = "prismatic"
link = "carriage"
origin = { xyz = [0.1, 0.0, 0.2], rpy = [0.0, 0.0, 0.0] }
axis = [0.0, 0.0, 1.0]
q_min = -0.2
q_max = 0.5
mass = 1.5
com = [0.05, 0.0, 0.0]
inertia = [0.004, 0.005, 0.006, 0.0, 0.0, 0.0]

[[joint]]
name = "wrist"
type = "continuous"
link = "hand"
origin = { xyz = [0.25, 0.0, 0.0], rpy = [1.5707963267948966, 0.0, 0.0] }
axis = [0.0, 1.0, 1.0]
mass = 0.5
com = [0.0, 0.0, 0.05]
inertia = [0.001, 0.001, 0.0005, 0.0001, 0.0, 0.0]
"""


def run(cmd, timeout=900, check=True, **kw) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=timeout, **kw)
    if check and r.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, cmd))} failed ({r.returncode}):\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}")
    return r


def configure(src: Path, build: Path, *args, check=True) -> subprocess.CompletedProcess:
    return run([CMAKE, *GENERATOR, "-S", src, "-B", build, *args], check=check)


def build_targets(build: Path, *targets) -> subprocess.CompletedProcess:
    return run([CMAKE, "--build", build, JOBS, *(["--target", *targets] if targets else [])])


def tool_position(stdout: str) -> np.ndarray:
    m = re.search(r"^tool: (\S+) (\S+) (\S+)$", stdout, re.M)
    assert m, stdout
    return np.array([float(v) for v in m.groups()])


@pytest.fixture(scope="module")
def arm3_dir(tmp_path_factory) -> Path:
    """The folder holding arm3/, written by `cobot-casadi generate ROBOT --out DIR`."""
    root = tmp_path_factory.mktemp("arm3")
    (root / "arm3.toml").write_text(ARM3)
    run([sys.executable, "-m", "cobot_casadi.cli", "generate", root / "arm3.toml", "--out", root / "gen"], cwd=REPO)
    assert (root / "gen" / "arm3" / "CMakeLists.txt").is_file()
    return root


def robot_of(name: str, arm3_dir: Path):
    return load_robot(arm3_dir / "arm3.toml" if name == "arm3" else ROBOTS_DIR / f"{name}.toml")


def expected_tool(name: str, arm3_dir: Path) -> np.ndarray:
    robot = robot_of(name, arm3_dir)
    q = Q_STEP[0] + Q_STEP[1] * np.arange(robot.n)
    return model_of(robot, "c").fk(q)[:3, 3]


def check_consumer_output(stdout: str, name: str, real: str, arm3_dir: Path) -> float:
    """The consumer's lines: its casadi_real, the tool position (returns the error), and its own
    double arithmetic untouched by the library's float build."""
    assert f"casadi_real: {4 if real == 'float' else 8} bytes" in stdout, stdout
    assert "0.1 == 0.1f: false" in stdout and "sin(x) == sinf(xf): false" in stdout and "sizeof(0.1): 8" in stdout, stdout
    err = float(np.max(np.abs(tool_position(stdout) - expected_tool(name, arm3_dir))))
    assert err <= (TOL_FLOAT if real == "float" else TOL_DOUBLE), (name, real, err)
    return err


# ---------------------------------------------------------------------------------------------
# the generated CMake files themselves (no cmake needed)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["cobot7", "panda", "cobot7_heavy"])
def test_generated_cmake_lists_every_source_and_keeps_flags_private(name):
    text = (GENERATED / name / "CMakeLists.txt").read_text(encoding="utf-8")
    assert text.isascii() and (GENERATED / name / f"cobot_{name}Config.cmake.in").read_text().isascii()
    block = re.search(rf"add_library\(cobot_{name} STATIC\n(.*?)\n\)", text, re.S).group(1)
    assert block.split() == sorted(p.name for p in (GENERATED / name).glob("*.c"))
    assert "GLOB" not in text and "CMAKE_C_FLAGS" not in text
    assert f"project(cobot_{name} VERSION {__version__} LANGUAGES C)" in text
    assert "cmake_minimum_required(VERSION 3.13)" in text
    # casadi_real=float is the one PUBLIC definition (the prototypes use it); the flags are PRIVATE
    assert re.search(rf"target_compile_definitions\(cobot_{name} PUBLIC casadi_real=float\)", text)
    lines = [ln for ln in text.splitlines() if "-ffp-contract=off" in ln and not ln.startswith("#")]
    assert lines and all(" PRIVATE " in ln for ln in lines), lines
    # the float build is casadi_real=float and nothing else (constants and math calls in casadi_real)
    code = [ln for ln in text.splitlines() if not ln.startswith("#")]
    assert not any("single-precision" in ln or "-include" in ln for ln in code)


def test_c_harness_cmake_has_no_glob_no_flag_override():
    text = (C_HARNESS / "CMakeLists.txt").read_text()
    code = "\n".join(ln.split("#", 1)[0] for ln in text.splitlines())
    assert "GLOB" not in code and "CMAKE_C_FLAGS" not in code and "add_definitions" not in code
    assert f"project(cobot_c_harness VERSION {__version__} LANGUAGES C)" in text
    # PUBLIC: the include directory, the robot macros and cobot::<robot>; never a flag or casadi_real
    public = [ln for ln in code.splitlines() if " PUBLIC" in ln]
    assert public and not any("-f" in ln or "-include" in ln or "casadi_real" in ln for ln in public), public


def test_cmake_files_are_deterministic_and_in_the_drift_check(cobot7):
    a, b = robot_files(cobot7), robot_files(cobot7)
    assert a == b and {"CMakeLists.txt", "cobot_cobot7Config.cmake.in"} <= set(a)
    for name in ("CMakeLists.txt", "cobot_cobot7Config.cmake.in"):
        assert (GENERATED / "cobot7" / name).read_text(encoding="utf-8") == a[name]


# ---------------------------------------------------------------------------------------------
# installed packages and the find_package consumer
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["double", "float"])
def installed(request, tmp_path_factory, arm3_dir):
    """cobot7, panda and arm3 built and installed into one prefix (one per real type)."""
    real = request.param
    root = tmp_path_factory.mktemp(f"cmake-{real}")
    prefix = root / "prefix"
    for name in ROBOTS:
        src = arm3_dir / "gen" / name if name == "arm3" else GENERATED / name
        b = root / f"build-{name}"
        configure(src, b, *HOST_BUILD, f"-DCOBOT_FLOAT={'ON' if real == 'float' else 'OFF'}")
        build_targets(b)
        run([CMAKE, "--install", b, "--prefix", prefix])
    return real, prefix, root


def test_find_package_consumer(installed, arm3_dir):
    """find_package(cobot_<robot>) + cobot::<robot> from the installed prefix: FK = Model(robot, 'c').fk."""
    real, prefix, root = installed
    for name in ROBOTS:
        for f in (f"include/cobot/{name}/{name}.h", f"lib/libcobot_{name}.a", f"lib/cmake/cobot_{name}/cobot_{name}Config.cmake",
                  f"lib/cmake/cobot_{name}/cobot_{name}ConfigVersion.cmake", f"lib/cmake/cobot_{name}/cobot_{name}Targets.cmake"):
            assert (prefix / f).is_file(), f
    b = root / "consumer"
    out = configure(FIXTURES / "cmake_consumer", b, *HOST_BUILD, f"-DCMAKE_PREFIX_PATH={prefix}", f"-DROBOTS={';'.join(ROBOTS)}").stdout
    for name in ROBOTS:
        assert f"cobot_{name} {__version__} from {prefix}/lib/cmake/cobot_{name}: float {'ON' if real == 'float' else 'OFF'}" in out, out
    build_targets(b)
    errs = {name: check_consumer_output(run([b / f"fk_{name}"]).stdout, name, real, arm3_dir) for name in ROBOTS}
    print(f"\n{real}: consumer tool position vs Model(robot, 'c').fk: " + ", ".join(f"{k} {v:.1e} m" for k, v in errs.items()))


def test_package_version_is_checked(installed, tmp_path):
    """ConfigVersion: a consumer asking for another minor version is refused."""
    _, prefix, _ = installed
    src = tmp_path / "src"
    src.mkdir()
    (src / "CMakeLists.txt").write_text("cmake_minimum_required(VERSION 3.13)\nproject(v C)\n"
                                        "find_package(cobot_arm3 99.0 REQUIRED CONFIG)\n")
    r = configure(src, tmp_path / "b", f"-DCMAKE_PREFIX_PATH={prefix}", check=False)
    assert r.returncode != 0 and "cobot_arm3" in r.stderr and "99.0" in r.stderr, r.stderr[-2000:]


# ---------------------------------------------------------------------------------------------
# add_subdirectory: the harness inside another project, in float
# ---------------------------------------------------------------------------------------------


def test_add_subdirectory_harness_float_does_not_leak(tmp_path, arm3_dir):
    """A parent project adds c_harness (COBOT_FLOAT=ON) for a robot of its own: cobot::ctrl and
    cobot::arm3 build, the parent's main.c computes in double, the demos are not added."""
    b = tmp_path / "b"
    configure(FIXTURES / "cmake_consumer_subdir", b, *HOST_BUILD, f"-DGENERATED_DIR={arm3_dir / 'gen'}", "-DROBOT=arm3",
              "-DCOBOT_FLOAT=ON", f"-DHARNESS_DIR={C_HARNESS}")
    build_targets(b, "fk_arm3", "cobot_ctrl")
    check_consumer_output(run([b / "fk_arm3"]).stdout, "arm3", "float", arm3_dir)
    assert not list(b.rglob("*cobot_loop*")) and not list(b.rglob("install_manifest*"))


def test_add_subdirectory_generated_folder(tmp_path, arm3_dir):
    """add_subdirectory(DIR/arm3) alone, double, COBOT_INSTALL OFF: the build tree is a package too."""
    b = tmp_path / "b"
    configure(FIXTURES / "cmake_consumer_subdir", b, *HOST_BUILD, f"-DGENERATED_DIR={arm3_dir / 'gen'}", "-DROBOT=arm3")
    build_targets(b, "fk_arm3")
    check_consumer_output(run([b / "fk_arm3"]).stdout, "arm3", "double", arm3_dir)
    assert (b / "cobot_arm3" / "cobot_arm3Targets.cmake").is_file() and (b / "cobot_arm3" / "cobot_arm3Config.cmake").is_file()


# ---------------------------------------------------------------------------------------------
# c_harness for any robot
# ---------------------------------------------------------------------------------------------


def test_c_harness_for_a_robot_without_scenario(tmp_path):
    """cobot7_heavy has no scenario_cobot7_heavy.c: c_harness configures (the demos are skipped with
    a message saying how to write one), builds and installs cobot::ctrl; a consumer finds it."""
    name = "cobot7_heavy"
    assert not (C_HARNESS / f"scenario_{name}.c").exists()
    b, prefix = tmp_path / "b", tmp_path / "prefix"
    r = configure(C_HARNESS, b, *HOST_BUILD, f"-DCOBOT_ROBOT={name}")
    message = " ".join(r.stderr.split())  # CMake wraps warnings
    assert f"demos skipped: no scenario file {C_HARNESS}/scenario_{name}.c" in message, message
    assert f"`python -m cobot_casadi.integrations.c_harness scenario --robot {name}`" in message, message
    r = configure(C_HARNESS, b, "-DCOBOT_BUILD_DEMOS=OFF")  # demos off: no message
    assert "scenario" not in r.stderr, r.stderr
    build_targets(b, "cobot_ctrl")
    run([CMAKE, "--install", b, "--prefix", prefix])
    headers = sorted(p.name for p in (prefix / "include" / "cobot" / f"ctrl_{name}").iterdir())
    assert headers == ["cobot_ctrl.h", "cobot_path.h", "cobot_robot.h", "cobot_status.h"], headers
    assert (prefix / "lib" / f"libcobot_ctrl_{name}.a").is_file() and (prefix / "lib" / f"libcobot_{name}.a").is_file()

    # an installed consumer of cobot::ctrl: its headers and robot macros come with the target
    c = tmp_path / "consumer"
    configure(FIXTURES / "cmake_consumer", c, *HOST_BUILD, f"-DCMAKE_PREFIX_PATH={prefix}", "-DROBOTS=", f"-DCTRL_ROBOT={name}")
    build_targets(c, "ctrl_use")
    assert run([c / "ctrl_use"]).stdout.strip() == "ctrl: 7 joints"

    # the harness on the installed robot package (no generated folder), and a float/double mismatch refused
    h = tmp_path / "h"
    r = configure(C_HARNESS, h, *HOST_BUILD, f"-DCOBOT_ROBOT={name}", f"-DCOBOT_GENERATED_DIR={tmp_path / 'none'}",
                  f"-DCMAKE_PREFIX_PATH={prefix}", "-DCOBOT_BUILD_DEMOS=OFF")
    assert f"cobot::{name}: package {prefix}/lib/cmake/cobot_{name}" in r.stdout, r.stdout
    build_targets(h, "cobot_ctrl")
    r = configure(C_HARNESS, h, "-DCOBOT_FLOAT=ON", check=False)
    assert r.returncode != 0 and "use the same COBOT_FLOAT" in r.stderr, r.stderr[-2000:]


def test_c_harness_without_generated_code_says_how(tmp_path):
    r = configure(C_HARNESS, tmp_path / "b", "-DCOBOT_ROBOT=nosuchbot", f"-DCOBOT_GENERATED_DIR={tmp_path}", check=False)
    assert r.returncode != 0 and "no generated code for robot 'nosuchbot'" in r.stderr and "cobot-casadi generate" in r.stderr


# ---------------------------------------------------------------------------------------------
# Cortex-M4F through the toolchain file
# ---------------------------------------------------------------------------------------------


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="arm-none-eabi-gcc not installed")
def test_arm_toolchain_float_libraries(tmp_path):
    """c_harness/arm/arm-none-eabi.cmake: cobot::cobot7 and cobot::ctrl in float for the Cortex-M4F,
    their size (arm-none-eabi-size), the demo images, and the loop image under qemu-system-arm."""
    b = tmp_path / "arm"
    configure(C_HARNESS, b, f"-DCMAKE_TOOLCHAIN_FILE={C_HARNESS / 'arm' / 'arm-none-eabi.cmake'}", "-DCMAKE_BUILD_TYPE=MinSizeRel",
              "-DCOBOT_FLOAT=ON", "-DCOBOT_BUILD_DEMOS=ON")
    compiler = next((b / "CMakeFiles").rglob("CMakeCCompiler.cmake")).read_text()
    assert re.search(r'set\(CMAKE_C_COMPILER "[^"]*arm-none-eabi-gcc"\)', compiler), compiler[:500]
    build_targets(b)  # everything: both libraries and the three demo images (loop, fuzz, bench) in float
    out = build_targets(b, "cobot_size").stdout
    assert all((b / f"cobot_{p}.elf").is_file() for p in ("loop", "fuzz", "bench"))
    sizes = {}
    for lib in ("cobot7/libcobot_cobot7.a", "libcobot_ctrl_cobot7.a"):
        text = run(["arm-none-eabi-size", "--totals", b / ("generated/" + lib if "/" in lib else lib)]).stdout
        sizes[lib.split("/")[-1]] = [int(v) for v in re.search(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+\s+\w+\s+\(TOTALS\)", text, re.M).groups()]
    assert "(TOTALS)" in out
    print("\nCortex-M4F float, -Os (text, data, bss of every object): " + ", ".join(f"{k} {v}" for k, v in sizes.items()))
    assert all(v[1] == 0 and v[2] == 0 for v in sizes.values()), sizes  # no writable globals
    flags = run(["arm-none-eabi-readelf", "-A", b / "libcobot_ctrl_cobot7.a"]).stdout
    assert "Tag_ABI_VFP_args: VFP registers" in flags and "Tag_CPU_name: \"7E-M\"" in flags, flags[:1500]
    if shutil.which("qemu-system-arm") is None:
        return
    r = run(["qemu-system-arm", "-machine", "mps2-an386", "-cpu", "cortex-m4", "-nographic", "-monitor", "none", "-serial", "none",
             "-semihosting-config", "enable=on,target=native,arg=loop,arg=--path,arg=line,arg=--steps,arg=50,arg=--no-rows",
             "-kernel", b / "cobot_loop.elf"], timeout=300)
    assert "casadi_real = float" in r.stderr and "faulted ticks 0" in r.stderr, r.stderr[-2000:]
