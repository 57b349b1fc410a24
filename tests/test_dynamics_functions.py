"""Forward dynamics, the computed-torque law (eq. 25) and energy: generated C against the literal
forms built from M, C, g."""
from __future__ import annotations

import numpy as np

from cobot_casadi.analysis.validation import TOL_SAME_GRAPH

# Same model, different operation order (Newton-Euler vs M y + C q̇ + g; Cholesky vs solve).
TOL_REFORMULATION = 1e-10


def test_forward_dynamics_inverts_inverse_dynamics(robot, c_model, states):
    rng = np.random.default_rng(5)
    for st in states[:40]:
        u = rng.uniform(-20, 20, robot.n)
        qdd = c_model.forward_dynamics(st.q, st.qd, u)
        M, C, g = c_model.mass(st.q), c_model.coriolis(st.q, st.qd), c_model.gravity(st.q)
        assert np.allclose(qdd, np.linalg.solve(M, u - C @ st.qd - g), atol=TOL_REFORMULATION, rtol=0)
        assert np.allclose(c_model.inverse_dynamics(st.q, st.qd, qdd), u, atol=TOL_REFORMULATION, rtol=0)


def test_computed_torque_equals_literal_eq25(robot, c_model, states):
    rng = np.random.default_rng(6)
    Kp, Kd = np.full(robot.n, 400.0), np.full(robot.n, 40.0)
    for st in states[:40]:
        q_d, qd_d, qdd_d = st.q + rng.uniform(-0.05, 0.05, robot.n), rng.uniform(-1, 1, robot.n), st.qdd
        u = c_model.computed_torque(st.q, st.qd, q_d, qd_d, qdd_d, Kp, Kd)
        y = qdd_d + Kd * (qd_d - st.qd) + Kp * (q_d - st.q)
        literal = c_model.mass(st.q) @ y + c_model.coriolis(st.q, st.qd) @ st.qd + c_model.gravity(st.q)
        assert np.allclose(u, literal, atol=TOL_REFORMULATION * 100, rtol=TOL_REFORMULATION), np.abs(u - literal).max()


def test_energy_matches_mass_and_gravity(robot, c_model, states):
    """Kinetic = ½ q̇ᵀMq̇; the gradient of the potential (central differences) is g(q) of eq. (22)."""
    h = 1e-6
    for st in states[:20]:
        ke, pe = c_model.energy(st.q, st.qd)
        assert abs(ke - 0.5 * st.qd @ c_model.mass(st.q) @ st.qd) <= TOL_SAME_GRAPH * max(1.0, ke)
        grad = np.array([(c_model.energy(st.q + h * e, st.qd)[1] - c_model.energy(st.q - h * e, st.qd)[1]) / (2 * h) for e in np.eye(robot.n)])
        assert np.allclose(grad, c_model.gravity(st.q), atol=1e-6, rtol=0)  # FD of O(10 J) values, h = 1e-6


def test_armature_adds_to_the_diagonal_and_to_tau(cobot7):
    """cobot7's assumed armature: M = M_links + diag(armature), τ = τ_links + armature ∘ q̈; C, g unchanged."""
    from conftest import model_of
    from cobot_casadi.analysis.validation import random_states

    assert np.all(cobot7.armature > 0)
    bare = cobot7.links_only()
    with_arm, without = model_of(cobot7, "casadi"), model_of(bare, "casadi")
    for st in random_states(cobot7, 10, seed=31):
        assert np.allclose(with_arm.mass(st.q) - without.mass(st.q), np.diag(cobot7.armature), atol=TOL_SAME_GRAPH, rtol=0)
        tau_diff = with_arm.inverse_dynamics(st.q, st.qd, st.qdd) - without.inverse_dynamics(st.q, st.qd, st.qdd)
        assert np.allclose(tau_diff, cobot7.armature * st.qdd, atol=TOL_SAME_GRAPH * 100, rtol=0)
        assert np.array_equal(with_arm.coriolis(st.q, st.qd), without.coriolis(st.q, st.qd))
        assert np.array_equal(with_arm.gravity(st.q), without.gravity(st.q))


def test_fast_forms_equal_the_papers_literal_sums(robot, c_model, states):
    """M by the link-frame composite recursion = eq. (21) as printed (Σ J_Tᵀ m J_T + J_Rᵀ R I Rᵀ J_R);
    g by the link-frame first-moment recursion = eq. (22) as printed (−Σ J_Tᵀ m g⁽⁰⁾) and = the exact
    gradient of the potential energy (CasADi's symbolic derivative);
    C from per-link closed forms = eq. (23) from the n³ Christoffel symbols of that literal M."""
    import casadi as ca

    from cobot_casadi.symbolic.dynamics import (build_christoffel_literal, gravity_vector_literal, links,
                                                mass_matrix_literal, potential_energy)
    from cobot_casadi.symbolic.kinematics import chain

    q = ca.SX.sym("q", robot.n)
    ch = chain(robot, q)
    lk = links(robot, ch)
    m_literal = ca.Function("m_literal", [q], [mass_matrix_literal(robot, ch, lk)])
    g_literal = ca.Function("g_literal", [q], [gravity_vector_literal(robot, ch, lk), ca.gradient(potential_energy(robot, lk), q)])
    c_literal = build_christoffel_literal(robot)
    for st in states[:20]:
        g = c_model.gravity(st.q)
        for g_lit in map(np.ravel, map(np.array, g_literal(st.q))):
            assert np.allclose(g, g_lit, atol=TOL_REFORMULATION, rtol=0), np.abs(g - g_lit).max()
        M_lit = np.array(m_literal(st.q))
        assert np.allclose(c_model.mass(st.q), M_lit, atol=TOL_REFORMULATION, rtol=0), np.abs(c_model.mass(st.q) - M_lit).max()
        C_lit = np.array(c_literal(st.q, st.qd))
        assert np.allclose(c_model.coriolis(st.q, st.qd), C_lit, atol=TOL_REFORMULATION, rtol=0)
