"""Shared fixtures: the shipped robots, their compiled-C and CasADi models, seeded states."""
from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
# COBOT_CASADI_WITHOUT_PINOCCHIO=1: run as if PyPI `pin` were not installed (tests/test_layers.py uses
# it to show that every test not marked `pinocchio` runs without it); sys.modules[name] = None makes
# both `import pinocchio` and importlib.util.find_spec("pinocchio") fail.
if os.environ.get("COBOT_CASADI_WITHOUT_PINOCCHIO") == "1":
    sys.modules["pinocchio"] = None
REPO = Path(__file__).resolve().parent.parent
PYTHON = sys.executable

from cobot_casadi.analysis import reference_pinocchio as pref  # noqa: E402
from cobot_casadi.analysis.validation import random_states  # noqa: E402
from cobot_casadi.loops.paths import paper_path  # noqa: E402
from cobot_casadi.loops.tasks import robot_task  # noqa: E402
from cobot_casadi.robot import ROBOTS_DIR, load_robot  # noqa: E402
from cobot_casadi.runtime import Model  # noqa: E402

ROBOT_NAMES = ("cobot7", "panda")

HAVE_PINOCCHIO = pref.available()


def needs_pinocchio(test):
    """Mark a test that needs Pinocchio (PyPI `pin`): marked `pinocchio`, skipped without it; every
    other test in the same file still runs."""
    return pytest.mark.pinocchio(pytest.mark.skipif(not HAVE_PINOCCHIO, reason="Pinocchio (PyPI `pin`) not installed")(test))


@pytest.fixture(scope="session", params=ROBOT_NAMES)
def robot(request):
    return load_robot(ROBOTS_DIR / f"{request.param}.toml")


@pytest.fixture(scope="session")
def cobot7():
    return load_robot(ROBOTS_DIR / "cobot7.toml")


@pytest.fixture(scope="session")
def panda():
    return load_robot(ROBOTS_DIR / "panda.toml")


_models: dict = {}


def with_continuous_joint(robot, i: int):
    """`robot` with joint i (0-based) continuous: no position limits, the same kinematics and dynamics."""
    joints = list(robot.joints)
    joints[i] = dataclasses.replace(joints[i], type="continuous", q_min=None, q_max=None)
    return dataclasses.replace(robot, joints=tuple(joints))


def model_of(robot, backend: str) -> Model:
    key = (robot.name, robot.model_sha256, backend)
    if key not in _models:
        _models[key] = Model(robot, backend)
    return _models[key]


@pytest.fixture(scope="session")
def c_model(robot):
    return model_of(robot, "c")


@pytest.fixture(scope="session")
def sx_model(robot):
    return model_of(robot, "casadi")


@pytest.fixture(scope="session")
def states(robot):
    return random_states(robot, 100, seed=2024)


def task_path(robot, name: str, **kw):
    """The section-4 path `name` of `robot`'s shipped task (keywords as for paper_path)."""
    return paper_path(name, robot_task(robot), **kw)


# ---------------------------------------------------------------------------------------------
# pytest-xdist (`bash run.sh test` runs `pytest -n auto --dist loadgroup`): a module-scoped fixture
# is built once per worker that runs a test using it. The tests of a module that share one of its
# costly module-scoped fixtures (a build folder, a venv, a simulated run, a browser) are therefore
# put in one xdist_group (one worker, the fixture built once); every other test is scheduled on its
# own. Tests sharing two such fixtures join their groups (connected sets of tests and fixtures).
# ---------------------------------------------------------------------------------------------
XDIST_SHARED_FIXTURES = {
    "test_any_robot.py": ("ur5_file",),  # the UR5 imported by the CLI
    "test_c_harness.py": ("build", "panda_build", "python_runs", "python_loops"),  # make into one folder, Python loops
    "test_cmake.py": ("arm3_dir", "installed"),  # cmake builds and installs
    "test_flags.py": ("reference",),  # CasADi outputs on the seeded inputs of every function
    "test_ik.py": ("circle_runs",),
    "test_ik_qp.py": ("unshrunk_runs",),
    "test_install.py": ("installed",),  # a venv with the wheel installed
    "test_ros2_outputs.py": ("ik_dir", "control_dir", "browser"),  # CLI runs, headless Chromium
    "test_trajopt.py": ("small",),
    "test_urdf_import.py": ("bad_runs",),  # every bad URDF through the CLI
    "test_urdf_exact.py": ("_summary",),  # its summary: the worst error over every robot of the module
}


def pytest_collection_modifyitems(config, items):
    if not config.pluginmanager.hasplugin("xdist"):
        return
    by_module: dict[str, list] = {}
    for item in items:
        by_module.setdefault(item.path.name, []).append(item)
    for module, shared in XDIST_SHARED_FIXTURES.items():
        parent: dict = {}  # union-find over fixture names

        def find(x):
            while parent.setdefault(x, x) != x:
                x = parent[x]
            return x

        uses = []
        for item in by_module.get(module, []):
            names = [f for f in shared if f in getattr(item, "fixturenames", ())]
            for f in names:
                find(f)
            for a, b in zip(names, names[1:]):
                parent[find(a)] = find(b)
            uses.append((item, names))
        for item, names in uses:
            if names:
                members = sorted(f for f in parent if find(f) == find(names[0]))
                item.add_marker(pytest.mark.xdist_group(f"{module.removesuffix('.py')}:{'+'.join(members)}"))


def show_after_the_tests(config, text: str) -> None:
    """Print `text` on the terminal even under capture: at once in a plain run; from a pytest-xdist
    worker (whose output is not shown) it travels to the controller, which prints it in the summary
    after the tests (the two hooks below)."""
    if hasattr(config, "workeroutput"):
        config.workeroutput.setdefault("cobot_casadi_shown", []).append(text)
        return
    capture = config.pluginmanager.getplugin("capturemanager")
    with capture.global_and_fixture_disabled():
        print("\n" + text)


_shown_by_workers: list[str] = []


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    _shown_by_workers.extend(getattr(node, "workeroutput", {}).get("cobot_casadi_shown", []))


def pytest_terminal_summary(terminalreporter):
    for text in _shown_by_workers:
        terminalreporter.write_line(text)
