"""Section-4 paths: the eq. (26) time law and its derivatives, the line and the half circle."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cobot_casadi.loops import paths
from cobot_casadi.loops.tasks import robot_task
from cobot_casadi.robot import load_robot
from cobot_casadi.robot.shipped import TASKS_DIR
from cobot_casadi.robot.task import load_task

COBOT7_TASK = load_task(TASKS_DIR / "cobot7.toml")

# Central differences with step FD_H on O(1) smooth signals: truncation ~h² ~ 1e-10, rounding ~1e-16/h.
# Deterministic (fixed paths and sample times), so ~40x the measured worst.
FD_H = 1e-5
TOL_FD = 1e-8  # measured 2.3e-10 (the user helix), 1.9e-11 (the paper's line/circle), 1.7e-11 (eq. 26)
# End points and radii are sums of a few O(1) floating-point terms.
TOL_EXACT = 1e-14  # measured 1.1e-16 (eq. 26 as printed), 5.6e-17 (path ends, circle radius)


def fd(f, t):
    return (f(t + FD_H) - f(t - FD_H)) / (2 * FD_H)


def test_time_law_ends_and_derivatives():
    law = paths.TimeLaw(4.0)
    assert [float(x) for x in law(0.0)] == [0.0, 0.0, 0.0]
    assert [float(x) for x in law(4.0)] == [1.0, 0.0, 0.0]
    assert [float(x) for x in law(9.0)] == [1.0, 0.0, 0.0]  # holds its end
    for t in np.linspace(0.1, 3.9, 17):
        s, sd, sdd = law(t)
        assert abs(fd(lambda x: law(x)[0], t) - sd) < TOL_FD
        assert abs(fd(lambda x: law(x)[1], t) - sdd) < TOL_FD
        # eq. (26) as printed, with s_i = 0, s_f = 1
        assert abs(s - (math.pi * t / 4.0 - 0.5 * math.sin(2 * math.pi * t / 4.0)) / math.pi) < TOL_EXACT


@pytest.mark.parametrize("name", ["line", "circle"])
def test_path_ends_rest_and_derivatives(name):
    path = paths.paper_path(name, COBOT7_TASK, tf=5.0)
    A, B = (paths.PAPER_CIRCLE_A, paths.PAPER_CIRCLE_B) if name == "circle" else (paths.PAPER_LINE_A, paths.PAPER_LINE_B)
    eta0, v0, a0 = path(0.0)
    eta1, v1, _ = path(path.tf)
    assert np.max(np.abs(eta0[:3] - A)) < TOL_EXACT and np.max(np.abs(eta1[:3] - B)) < TOL_EXACT
    assert np.max(np.abs(eta0[3:] - path.eta2_start)) < TOL_EXACT and np.max(np.abs(eta1[3:] - path.eta2_end)) < TOL_EXACT
    assert np.max(np.abs(v0)) == 0.0 and np.max(np.abs(v1)) == 0.0  # starts and stops at rest
    for t in np.linspace(0.3, 4.7, 9):
        eta, eta_dot, eta_ddot = path(t)
        assert np.max(np.abs(fd(lambda x: path(x)[0], t) - eta_dot)) < TOL_FD
        assert np.max(np.abs(fd(lambda x: path(x)[1], t) - eta_ddot)) < TOL_FD


def test_circle_geometry():
    c = paths.paper_path("circle", COBOT7_TASK)
    A, B = np.array(paths.PAPER_CIRCLE_A), np.array(paths.PAPER_CIRCLE_B)
    assert round(c.radius, 3) == paths.PAPER_CIRCLE_R  # |AB|/2 = 0.13304: the paper's R to 3 digits
    pts = c.sample(101)[:, :3]
    assert np.max(np.abs(np.linalg.norm(pts - c.center, axis=1) - c.radius)) < TOL_EXACT
    normal = np.cross(A - c.center, pts[50] - c.center)
    assert np.max(np.abs((pts - c.center) @ normal)) < 1e-15  # planar
    mid = pts[50]  # t = tf/2: σ = 1/2, the apex of the arc, bulging up (+z) by R
    assert abs(mid[2] - (c.center[2] + c.radius * np.sqrt(1 - ((B - A)[2] / np.linalg.norm(B - A)) ** 2))) < 1e-12


def test_bulge_and_shift_parameters():
    down = paths.paper_path("circle", COBOT7_TASK, bulge=(0.0, 0.0, -1.0))
    assert down.sample(3)[1, 2] < down.center[2]
    moved = paths.paper_path("line", COBOT7_TASK, shift=(0.1, 0.0, -0.05))
    assert np.allclose(moved(0.0)[0][:3], np.array(paths.PAPER_LINE_A) + [0.1, 0.0, -0.05], atol=TOL_EXACT, rtol=0)
    with pytest.raises(ValueError):
        paths.HalfCirclePath(A=(0, 0, 0), B=(1, 0, 0), bulge=(1, 0, 0), eta2_start=(0, 0, 0), eta2_end=(0, 0, 0), tf=1.0)
    with pytest.raises(ValueError):
        paths.paper_path("spiral", COBOT7_TASK)
    with pytest.raises(ValueError):
        paths.paper_path("line", COBOT7_TASK, bulge=(0.0, 0.0, 1.0))


@pytest.mark.parametrize("name", ["cobot7", "panda"])
def test_shipped_tasks_place_the_papers_points(name):
    """Both shipped tasks put the paths on the paper's points, with the robot's own orientations."""
    task = robot_task(load_robot(name))
    assert task.path("line").A == paths.PAPER_LINE_A and task.path("line").B == paths.PAPER_LINE_B
    assert task.path("circle").A == paths.PAPER_CIRCLE_A and task.path("circle").B == paths.PAPER_CIRCLE_B
    for spec in task.paths:
        assert max(abs(spec.eta2_start[1]), abs(spec.eta2_end[1])) < 1.0  # pitch far from the RPY singularity at ±π/2
    assert task.path("line").eta2_start == ((2.5, 0.0, -2.0) if name == "cobot7" else (0.0, 0.4, -2.5))


def test_user_path_is_a_subclass_with_position_only():
    class Helix(paths.TaskPath):
        def position(self, s):
            a = 2 * math.pi * s
            return (np.stack([0.3 + 0.05 * np.cos(a), -0.4 + 0.05 * np.sin(a), 0.3 + 0.1 * s], axis=1),
                    np.stack([-0.1 * math.pi * np.sin(a), 0.1 * math.pi * np.cos(a), 0.1 + 0 * s], axis=1),
                    np.stack([-0.2 * math.pi ** 2 * np.cos(a), -0.2 * math.pi ** 2 * np.sin(a), 0 * s], axis=1))

    h = Helix(eta2_start=(0.0, 0.0, 0.0), eta2_end=(0.1, 0.2, 0.3), tf=2.0)
    eta, eta_dot, _ = h(1.0)
    assert np.max(np.abs(fd(lambda x: h(x)[0], 1.0) - eta_dot)) < TOL_FD
