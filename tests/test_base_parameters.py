"""The regrouped inertial parameters (cobot_casadi/symbolic/base_parameters.py) against their
definition, independently of the recursions that use them: the same kinetic energy at every state
and the same potential energy up to a constant, summed link by link in NumPy world axes. (The
recursions built on them are compared with the literal sums and Pinocchio elsewhere.)"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from cobot_casadi.robot import load_robot
from cobot_casadi.spatial.inertia import about_origin
from cobot_casadi.symbolic.base_parameters import regrouped

# The energies by two parameter sets whose moved parts cancel only in exact arithmetic: rounding of
# sums of O(1-10 J) terms. Deterministic (shipped robots, seeded chains and states).
TOL_ENERGY = 1e-12  # J, relative to max(1, |E|); measured 2.3e-15 (kinetic), 3.8e-14 (potential)
RANDOM_CHAINS = range(0, 40, 4)


def _rot_z(q):
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _energies(robot, params, q, qd):
    """Kinetic Σ ½ m|v|² + v·(ω × R h) + ½ ωᵀ R I_O Rᵀ ω and potential −Σ g·(m o + R h), each link's
    (m, h, I_O) about its origin o, the root link at rest (world = root link frame)."""
    R, o, w, v = np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3)
    g = np.asarray(robot.gravity, dtype=float)
    kinetic = potential = 0.0
    for i, (body, b) in enumerate(zip(robot.bodies, params)):
        R0, p = np.asarray(body.R, dtype=float), np.asarray(body.p, dtype=float)
        if body.prismatic:
            p = p + q[i] * R0[:, 2]
            R_i = R @ R0
        else:
            R_i = R @ R0 @ _rot_z(q[i])
        lever = R @ p
        o, v = o + lever, v + np.cross(w, lever)
        if body.prismatic:
            v = v + qd[i] * R_i[:, 2]
        else:
            w = w + qd[i] * R_i[:, 2]
        R = R_i
        h, I = R @ b.first_moment, R @ b.inertia @ R.T
        kinetic += 0.5 * b.mass * v @ v + v @ np.cross(w, h) + 0.5 * w @ I @ w
        potential -= g @ (b.mass * o + h)
    return kinetic, potential


def _robots():
    sys.path.insert(0, str(Path(__file__).parent))
    from urdf_random import random_chain_urdf

    from cobot_casadi.robot.urdf_import import load_urdf

    yield "cobot7", load_robot("cobot7")
    yield "panda", load_robot("panda")
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        for seed in RANDOM_CHAINS:
            text, base, tip, info = random_chain_urdf(seed)
            path = Path(d) / f"chain_{seed}.urdf"
            path.write_text(text)
            yield f"chain {seed}", load_urdf(path, base=base, tip=tip, locks=info["locks"])


@pytest.mark.parametrize("label,robot", list(_robots()), ids=lambda x: x if isinstance(x, str) else "")
def test_regrouped_parameters_keep_the_energies(label, robot):
    own = [about_origin(b) for b in robot.bodies]
    new = regrouped(robot)
    rng = np.random.default_rng(7)
    span = np.where([b.prismatic for b in robot.bodies], 0.3, 3.0)
    # structure: every revolute link after the first keeps no mass, no h_z and no I_xx
    for j in range(1, robot.n):
        if not robot.bodies[j].prismatic:
            assert new[j].mass == 0.0 and new[j].first_moment[2] == 0.0 and new[j].inertia[0, 0] == 0.0, (label, j)
    assert sum(b.mass for b in new) == pytest.approx(sum(b.mass for b in own), rel=1e-15)
    worst_k = worst_v = 0.0
    q_ref = rng.uniform(-span, span)
    v_ref = _energies(robot, own, q_ref, np.zeros(robot.n))[1] - _energies(robot, new, q_ref, np.zeros(robot.n))[1]
    for _ in range(20):
        q, qd = rng.uniform(-span, span), rng.uniform(-2.0, 2.0, robot.n)
        k0, v0 = _energies(robot, own, q, qd)
        k1, v1 = _energies(robot, new, q, qd)
        worst_k = max(worst_k, abs(k1 - k0) / max(1.0, abs(k0)))
        worst_v = max(worst_v, abs((v0 - v1) - v_ref) / max(1.0, abs(v0)))
        assert k0 > 0.0
    assert worst_k <= TOL_ENERGY and worst_v <= TOL_ENERGY, (label, worst_k, worst_v)
