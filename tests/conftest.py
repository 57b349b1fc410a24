"""Shared fixtures: the shipped robots, their compiled-C and CasADi models, seeded states."""
from __future__ import annotations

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
