"""Generated C vs independent references (plain NumPy, Pinocchio from the robot file and from the
Panda URDF, sympy for eq. 3) and the properties of the dynamics quantities."""
from __future__ import annotations

import numpy as np
import sympy as sp

from cobot_casadi.analysis import reference_pinocchio as pref
from cobot_casadi.analysis.validation import properties, vs_numpy_reference, vs_pinocchio
from conftest import model_of, needs_pinocchio


# eq. (3)'s printed forms (sympy, evaluated in floats) vs the CasADi chain, m: measured 0 (was TOL_INDEPENDENT 1e-9).
TOL_EQ3 = 1e-14
# `validate`'s tiers (TOL_INDEPENDENT 1e-9, TOL_FD 1e-5, TOL_SAME_GRAPH 1e-12) are the generic ones for
# users' robots. On the shipped robots at the seeded states used here (deterministic) every check is also
# held to a shipped tier, ~40-100x its measured worst over cobot7, panda and the Panda URDF (absolute):
SHIPPED_TOL = {
    # kinematics (vs NumPy, vs Pinocchio)
    "FK T": 5e-14, "T": 5e-14,  # measured 9.2e-16 (Panda URDF T), 5.6e-16 (panda vs NumPy)
    "geometric J": 5e-14, "J": 5e-14,  # measured 9.1e-16 (Panda URDF), 7.8e-16 (panda vs NumPy)
    # M and C q̇: O(1) values
    "M": 5e-13,  # measured 4.4e-15 (cobot7 vs Pinocchio), 2.7e-15 (cobot7 vs NumPy)
    "C": 5e-13, "C qd vs NE bias": 5e-13,  # measured 4.4e-15 (cobot7 C q̇ vs NumPy), 3.1e-15 (cobot7 vs Pinocchio, Panda URDF)
    # g and τ: O(1e2) N m
    "g": 2e-12,  # measured 2.8e-14 (cobot7)
    "tau": 2e-12, "tau (RNEA)": 2e-12,  # measured 2.8e-14 (cobot7, Panda URDF)
    # properties (tests' states[:25], seed 3)
    "M symmetric": 1e-14,  # measured 0 (symmetric by construction)
    "M not positive definite (states)": 0.0,  # a count
    "Mdot - 2C skew-symmetric (Mdot by FD)": 2e-7,  # central differences, h = 1e-6: measured 4.5e-9 (cobot7)
    "C qd = NE bias - gravity": 2e-12,  # measured 3.8e-14 (cobot7)
    "J = FD of FK": 1e-8,  # measured 2.2e-10 (cobot7)
    "J_rpy = FD of eta(q)": 2e-8,  # measured 3.6e-10 (cobot7)
    "Q_inv Q = I": 1e-14,  # measured 2.2e-16
    "RPY round trip R(eta2) -> eta2": 1e-14,  # measured 2.2e-16
}


def _assert(checks):
    bad = [c for c in checks if not c.passed]
    assert not bad, "\n".join(f"{c.name}: {c.worst:.3e} > {c.tol:.1e}" for c in bad)
    quantity = {c.name: c.name.split(": ", 1)[-1] for c in checks}
    missing = [c.name for c in checks if quantity[c.name] not in SHIPPED_TOL]
    assert not missing, f"no shipped tier for {missing}"
    tight = [c for c in checks if not c.worst <= SHIPPED_TOL[quantity[c.name]]]
    assert not tight, "\n".join(f"{c.name}: {c.worst:.3e} > {SHIPPED_TOL[quantity[c.name]]:.1e} (shipped tier)" for c in tight)


def test_vs_numpy_reference(robot, c_model, states):
    _assert(vs_numpy_reference(robot, c_model, states))


def test_properties(robot, c_model, states):
    _assert(properties(robot, c_model, states[:25], seed=3))


@needs_pinocchio
def test_vs_pinocchio_from_robot_file(robot, c_model, states):
    _assert(vs_pinocchio(robot, c_model, states))


@needs_pinocchio
def test_vs_pinocchio_panda_urdf(panda, states):
    """The Panda URDF of example-robot-data (hand stripped), 100 seeded states: FK, J, M, C, g, τ."""
    from cobot_casadi.analysis.validation import random_states

    model, frame = pref.panda_arm_from_urdf()
    assert model.nq == 7
    checks = vs_pinocchio(panda, model_of(panda, "c"), random_states(panda, 100, seed=99), model, frame, label="Panda URDF")
    assert len(checks) == 6
    _assert(checks)


def test_eq3_closed_forms_by_sympy(cobot7):
    """r_O1..r_O3 of eq. (3) from the symbolic chain, compared by sympy with the printed forms."""
    import casadi as ca

    from cobot_casadi.symbolic.kinematics import chain

    q = ca.SX.sym("q", 7)
    ch = chain(cobot7, q)
    f = ca.Function("o", [q], [ca.horzcat(*[ch.frames[k][:3, 3] for k in (1, 2, 3)])])
    qs = sp.symbols("q1:8")
    d1, d2, d3 = (cobot7.dh_rows[k].d for k in range(3))
    s1, c1, s2, c2 = sp.sin(qs[0]), sp.cos(qs[0]), sp.sin(qs[1]), sp.cos(qs[1])
    printed = [
        sp.Matrix([0, 0, d1]),
        sp.Matrix([d2 * s1, -d2 * c1, d1]),
        sp.Matrix([d2 * s1 + d3 * c1 * s2, -d2 * c1 + d3 * s1 * s2, d1 - d3 * c2]),
    ]
    # translate the CasADi expression to sympy through its printed form and simplify the difference
    names = {f"q_{k}": qs[k] for k in range(7)}
    out = f(q)
    for k, expected in enumerate(printed):
        for r in range(3):
            expr = sp.sympify(str(out[r, k]).replace("sq(", "sqr("), locals={**names, "sqr": lambda x: x**2})
            assert sp.simplify(expr - expected[r]) == 0, (k + 1, r, expr, expected[r])
    # and numerically at a seeded state
    rng = np.random.default_rng(11)
    qv = cobot7.random_q(rng)
    num = np.array(f(qv))
    subs = dict(zip(qs, qv))
    for k, expected in enumerate(printed):
        assert np.allclose(num[:, k], np.array(expected.subs(subs), dtype=float).ravel(), atol=TOL_EQ3, rtol=0)
