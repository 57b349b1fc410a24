"""Shared fixtures: the shipped robots, their compiled-C and CasADi models, seeded states."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
REPO = Path(__file__).resolve().parent.parent
PYTHON = sys.executable

from cobot_casadi.model import Model  # noqa: E402
from cobot_casadi.robot import ROBOTS_DIR, load_robot  # noqa: E402
from cobot_casadi.validation import random_states  # noqa: E402

ROBOT_NAMES = ("cobot7", "panda")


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
