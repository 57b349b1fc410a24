"""Synthetic serial arms for the scaling study: seeded random standard-DH chains of n joints.

Each chain is a robot-file table (the same keys as ``robots/*.toml``) validated by
``cobot_casadi.robot.parse_robot``, so it passes the loader's checks (positive masses, inertia
tensors positive definite and obeying the triangle inequality, q_min < q_max).

Parameters, drawn per joint from ``numpy.random.default_rng([seed, n])`` (so chain n does not
change when another n is added):

* a, d uniform in [0.05, 0.3] m; α = ±π/2 (random sign), as in real arms whose consecutive axes
  are perpendicular; offset 0; limits ±0.95π; speed 2 rad/s, torque 100 N·m.
* mass uniform in [0.5, 5] kg; CoM uniform in [-0.05, 0.05]³ m; inertia of a solid box of random
  sides in [0.04, 0.25] m about its centre, turned by a random rotation (so every product of
  inertia is non-zero).

>>> r = chain_robot(7)
>>> r.name, r.n, r.dh
('chain7', 7, 'standard')
"""
from __future__ import annotations

import hashlib
import json
import math

import numpy as np

from cobot_casadi.robot import Robot, parse_robot

# n = 2 ... 30: every n to 10, then sparser (the derivative C grows to megabytes)
N_RANGE = (2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 14, 17, 20, 24, 30)
DEFAULT_SEED = 7


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def chain_table(n: int, seed: int = DEFAULT_SEED) -> dict:
    """The robot-file table (as ``tomllib`` would return it) of the seeded chain of n joints."""
    rng = np.random.default_rng([seed, n])
    joints = []
    for _ in range(n):
        mass = float(rng.uniform(0.5, 5.0))
        sides = rng.uniform(0.04, 0.25, 3)
        principal = mass / 12.0 * np.array([sides[1] ** 2 + sides[2] ** 2, sides[0] ** 2 + sides[2] ** 2,
                                            sides[0] ** 2 + sides[1] ** 2])
        R = _random_rotation(rng)
        I = R @ np.diag(principal) @ R.T
        joints.append({
            "a": float(rng.uniform(0.05, 0.3)),
            "alpha": float(rng.choice([-1.0, 1.0]) * math.pi / 2),
            "d": float(rng.uniform(0.05, 0.3)),
            "offset": 0.0,
            "q_min": -0.95 * math.pi,
            "q_max": 0.95 * math.pi,
            "qd_max": 2.0,
            "tau_max": 100.0,
            "mass": mass,
            "com": [float(x) for x in rng.uniform(-0.05, 0.05, 3)],
            "inertia": [float(I[0, 0]), float(I[1, 1]), float(I[2, 2]), float(I[0, 1]), float(I[0, 2]), float(I[1, 2])],
        })
    return {"name": f"chain{n}", "dh": "standard", "gravity": [0.0, 0.0, -9.81], "joint": joints,
            "description": f"synthetic {n}-joint standard-DH chain (bench/synthetic.py, seed {seed})"}


def chain_robot(n: int, seed: int = DEFAULT_SEED) -> Robot:
    """The seeded chain of n joints as a validated :class:`Robot` (sha256 of its JSON table)."""
    table = chain_table(n, seed)
    digest = hashlib.sha256(json.dumps(table, sort_keys=True).encode()).hexdigest()
    return parse_robot(table, source=f"<bench.synthetic chain n={n} seed={seed}>", sha256=digest)
