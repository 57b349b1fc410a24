"""Generated C vs independent references (plain NumPy, Pinocchio from the robot file and from the
Panda URDF, sympy for eq. 3) and the properties of the dynamics quantities."""
from __future__ import annotations

import numpy as np
import sympy as sp

from cobot_casadi.analysis import reference_pinocchio as pref
from cobot_casadi.analysis.validation import TOL_INDEPENDENT, properties, vs_numpy_reference, vs_pinocchio
from conftest import model_of, needs_pinocchio


def _assert(checks):
    bad = [c for c in checks if not c.passed]
    assert not bad, "\n".join(f"{c.name}: {c.worst:.3e} > {c.tol:.1e}" for c in bad)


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
        assert np.allclose(num[:, k], np.array(expected.subs(subs), dtype=float).ravel(), atol=TOL_INDEPENDENT, rtol=0)
