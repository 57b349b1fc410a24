"""Forward dynamics, the computed-torque law (eq. 25) and energy: generated C against the literal
forms built from M, C, g."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


# Same model, different operation order (Newton-Euler vs M y + C q̇ + g; Cholesky vs solve): rounding
# only, deterministic on the shipped robots and seeded states, so ~10-100x the measured worst (issue #12).
# Forward dynamics vs np.linalg.solve(M, ·): rounding amplified by cond(M).
TOL_FORWARD_DYNAMICS = 1e-10  # rad/s²; measured 3.3e-12 (panda), 1.7e-13 (cobot7)
TOL_INVERSE_OF_FORWARD = 1e-11  # N m, τ(q̈(u)) vs u (|u| <= 20); measured 2.7e-13 (panda), 5.7e-14 (cobot7)
TOL_COMPUTED_TORQUE = 1e-11  # N m, eq. (25) vs M y + C q̇ + g (|u| up to ~5e2); measured 1.7e-13 (cobot7), 1.1e-13 (panda)
TOL_LITERAL_SUMS = 1e-12  # M, g, C vs eqs. (21)-(23) as printed; measured 2.8e-14 (cobot7 g), 4.4e-15 (M), 3.1e-15 (panda C)
TOL_KINETIC_REL = 1e-14  # ½ q̇ᵀMq̇, relative to max(1, KE); measured 2.6e-16 (panda)
# Central differences (h = 1e-6) of the potential energy (O(10 J)): rounding eps·V/h dominates.
TOL_GRAVITY_FD = 1e-6  # N m; measured 1.9e-8 (cobot7), 1.6e-8 (panda)
TOL_ARMATURE_M = 1e-14  # M - M_links - diag(armature); measured 1.7e-16 (cobot7)
TOL_ARMATURE_TAU = 1e-13  # N m, τ - τ_links - armature ∘ q̈; measured 1.9e-15 (cobot7)
# C by the link-frame recursion (the generated one) against the world-axes recursion, the literal n³
# Christoffel form of eq. (23), Ṁ − 2C skew (Ṁ = ∂M/∂q q̇ exact, CasADi's jtimes) and C q̇ = the
# Newton-Euler bias τ(q, q̇, 0) − g: the same sums in another order, rounding only; relative to
# max(1, |reference|), worst over cobot7, panda and RANDOM_CHAINS at seeded states (deterministic).
TOL_C_FORMS = 1e-13  # measured 7.4e-15 (chain 16, vs the world form), 5.2e-15 (chain 5, vs literal); 1.5e-15 panda
TOL_C_SKEW = 1e-12  # Ṁ − 2C + (Ṁ − 2C)ᵀ, relative to max(1, |Ṁ|); measured 3.8e-14 (chain 5), 2.8e-15 (panda)
TOL_C_BIAS = 1e-12  # C q̇ vs τ(q, q̇, 0) − g; measured 7.9e-14 (chain 35), 3.0e-14 (cobot7)
# random URDF chains of tests/urdf_random.py: mixed revolute/prismatic joints, arbitrary axes and origins
RANDOM_CHAINS = (5, 9, 15, 16, 18, 29, 35, 47)


def test_forward_dynamics_inverts_inverse_dynamics(robot, c_model, states):
    rng = np.random.default_rng(5)
    for st in states[:40]:
        u = rng.uniform(-20, 20, robot.n)
        qdd = c_model.forward_dynamics(st.q, st.qd, u)
        M, C, g = c_model.mass(st.q), c_model.coriolis(st.q, st.qd), c_model.gravity(st.q)
        assert np.allclose(qdd, np.linalg.solve(M, u - C @ st.qd - g), atol=TOL_FORWARD_DYNAMICS, rtol=0)
        assert np.allclose(c_model.inverse_dynamics(st.q, st.qd, qdd), u, atol=TOL_INVERSE_OF_FORWARD, rtol=0)


def test_computed_torque_equals_literal_eq25(robot, c_model, states):
    rng = np.random.default_rng(6)
    Kp, Kd = np.full(robot.n, 400.0), np.full(robot.n, 40.0)
    for st in states[:40]:
        q_d, qd_d, qdd_d = st.q + rng.uniform(-0.05, 0.05, robot.n), rng.uniform(-1, 1, robot.n), st.qdd
        u = c_model.computed_torque(st.q, st.qd, q_d, qd_d, qdd_d, Kp, Kd)
        y = qdd_d + Kd * (qd_d - st.qd) + Kp * (q_d - st.q)
        literal = c_model.mass(st.q) @ y + c_model.coriolis(st.q, st.qd) @ st.qd + c_model.gravity(st.q)
        assert np.allclose(u, literal, atol=TOL_COMPUTED_TORQUE, rtol=0), np.abs(u - literal).max()


def test_energy_matches_mass_and_gravity(robot, c_model, states):
    """Kinetic = ½ q̇ᵀMq̇; the gradient of the potential (central differences) is g(q) of eq. (22)."""
    h = 1e-6
    for st in states[:20]:
        ke, pe = c_model.energy(st.q, st.qd)
        assert abs(ke - 0.5 * st.qd @ c_model.mass(st.q) @ st.qd) <= TOL_KINETIC_REL * max(1.0, ke)
        grad = np.array([(c_model.energy(st.q + h * e, st.qd)[1] - c_model.energy(st.q - h * e, st.qd)[1]) / (2 * h) for e in np.eye(robot.n)])
        assert np.allclose(grad, c_model.gravity(st.q), atol=TOL_GRAVITY_FD, rtol=0)


def test_armature_adds_to_the_diagonal_and_to_tau(cobot7):
    """cobot7's assumed armature: M = M_links + diag(armature), τ = τ_links + armature ∘ q̈; C, g unchanged."""
    from conftest import model_of
    from cobot_casadi.analysis.validation import random_states

    assert np.all(cobot7.armature > 0)
    bare = cobot7.links_only()
    with_arm, without = model_of(cobot7, "casadi"), model_of(bare, "casadi")
    for st in random_states(cobot7, 10, seed=31):
        assert np.allclose(with_arm.mass(st.q) - without.mass(st.q), np.diag(cobot7.armature), atol=TOL_ARMATURE_M, rtol=0)
        tau_diff = with_arm.inverse_dynamics(st.q, st.qd, st.qdd) - without.inverse_dynamics(st.q, st.qd, st.qdd)
        assert np.allclose(tau_diff, cobot7.armature * st.qdd, atol=TOL_ARMATURE_TAU, rtol=0)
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
            assert np.allclose(g, g_lit, atol=TOL_LITERAL_SUMS, rtol=0), np.abs(g - g_lit).max()
        M_lit = np.array(m_literal(st.q))
        assert np.allclose(c_model.mass(st.q), M_lit, atol=TOL_LITERAL_SUMS, rtol=0), np.abs(c_model.mass(st.q) - M_lit).max()
        C_lit = np.array(c_literal(st.q, st.qd))
        assert np.allclose(c_model.coriolis(st.q, st.qd), C_lit, atol=TOL_LITERAL_SUMS, rtol=0)


def _rel(ours, ref) -> float:
    ref = np.asarray(ref, dtype=float)
    return float(np.max(np.abs(np.asarray(ours, dtype=float).reshape(ref.shape) - ref)) / max(1.0, float(np.max(np.abs(ref)))))


def _coriolis_forms(robot):
    """CasADi Functions q, qd -> C of the link-frame recursion (the generated one), the world-axes
    recursion, the literal eq. (23) and Ṁ (exact) and the Newton-Euler bias τ(q, q̇, 0) − g."""
    import casadi as ca

    from cobot_casadi.symbolic import dynamics as dyn
    from cobot_casadi.symbolic.kinematics import chain

    q, qd = ca.SX.sym("q", robot.n), ca.SX.sym("qd", robot.n)
    ch = chain(robot, q)
    M = dyn.mass_matrix(robot, q)
    bias = dyn.inverse_dynamics(robot, q, qd, ca.SX.zeros(robot.n)) - dyn.gravity_vector(robot, q)
    return {"links": ca.Function("c_links", [q, qd], [dyn.coriolis_matrix(robot, q, qd)]),
            "world": ca.Function("c_world", [q, qd], [dyn.coriolis_matrix_world(robot, ch, dyn.links(robot, ch), qd)]),
            "literal": dyn.build_christoffel_literal(robot),
            "M_dot": ca.Function("m_dot", [q, qd], [ca.jtimes(M, q, qd)]),
            "bias": ca.Function("bias", [q, qd], [bias])}


def _check_coriolis_forms(robot, coriolis, states) -> dict[str, float]:
    """Worst relative error of `coriolis(q, qd)` against every reference of _coriolis_forms."""
    f = _coriolis_forms(robot)
    worst = dict.fromkeys(("links", "world", "literal", "skew", "bias"), 0.0)
    for q, qd in states:
        C = np.asarray(coriolis(q, qd), dtype=float).reshape(robot.n, robot.n)
        worst["links"] = max(worst["links"], _rel(C, f["links"](q, qd)))
        worst["world"] = max(worst["world"], _rel(C, f["world"](q, qd)))
        worst["literal"] = max(worst["literal"], _rel(C, f["literal"](q, qd)))
        M_dot = np.array(f["M_dot"](q, qd))
        N = M_dot - 2 * C
        worst["skew"] = max(worst["skew"], float(np.max(np.abs(N + N.T))) / max(1.0, float(np.max(np.abs(M_dot)))))
        worst["bias"] = max(worst["bias"], _rel(C @ qd, np.ravel(f["bias"](q, qd))))
    return worst


def _assert_coriolis_forms(label, worst):
    tol = {"links": TOL_C_FORMS, "world": TOL_C_FORMS, "literal": TOL_C_FORMS, "skew": TOL_C_SKEW, "bias": TOL_C_BIAS}
    print(f"{label}: " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    bad = {k: f"{v:.2e} > {tol[k]:.0e}" for k, v in worst.items() if not v <= tol[k]}
    assert not bad, f"{label}: {bad}"


def test_coriolis_link_frames_equals_world_and_literal_forms(robot, c_model, states):
    """The generated C(q, q̇) (link-frame recursion) = the world-axes recursion = eq. (23) from the n³
    Christoffel symbols of M; Ṁ − 2C is skew (Ṁ exact) and C q̇ is the Newton-Euler bias."""
    _assert_coriolis_forms(robot.name, _check_coriolis_forms(robot, c_model.coriolis, [(st.q, st.qd) for st in states[:30]]))


@pytest.mark.parametrize("seed", RANDOM_CHAINS)
def test_coriolis_link_frames_on_random_chains(tmp_path, seed):
    """The same on random URDF chains (prismatic joints, arbitrary axes and origins), CasADi only."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from urdf_random import random_chain_urdf

    from cobot_casadi.robot.urdf_import import load_urdf
    from cobot_casadi.symbolic.dynamics import build_coriolis

    text, base, tip, info = random_chain_urdf(seed)
    path = tmp_path / f"chain_{seed}.urdf"
    path.write_text(text)
    robot = load_urdf(path, base=base, tip=tip, locks=info["locks"])
    rng = np.random.default_rng(100 + seed)
    span = np.where([b.prismatic for b in robot.bodies], 0.3, 3.0)
    states = [(rng.uniform(-span, span), rng.uniform(-2, 2, robot.n)) for _ in range(20)]
    _assert_coriolis_forms(f"chain {seed} (n {robot.n})", _check_coriolis_forms(robot, build_coriolis(robot), states))
# The link-frame recursions' building blocks against their definitions at random tensors, vectors
# and angles (rounding only; relative to max(1, |reference|)).
TOL_BLOCKS = 1e-13  # measured 3.3e-16 (Rz I Rzᵀ), 8.8e-16 (a joint step's parallel-axis move), 2.2e-15 (ω × Iω in Euler's form), 4.2e-16 (K x)


def test_recursion_blocks_equal_their_definitions():
    import casadi as ca

    from cobot_casadi.spatial.inertia import InertiaAboutOrigin, moved_about_origin
    from cobot_casadi.spatial.rotations import rotation_about_axis
    from cobot_casadi.symbolic import dynamics as D
    from cobot_casadi.symbolic import rigid_bodies as RB
    from cobot_casadi.symbolic.kinematics import Step

    def num(v):
        return float(ca.DM(ca.SX(v)))

    rng = np.random.default_rng(11)
    for _ in range(200):
        A = rng.normal(size=(3, 3))
        I = A @ A.T
        q = rng.uniform(-np.pi, np.pi)
        c, s = np.cos(q), np.sin(q)
        keys = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))  # rz_congruence's order
        turned = RB.rz_congruence((ca.SX(s * s), ca.SX(c * s), ca.SX(1 - 2 * s * s)), (ca.SX(c), ca.SX(s)),
                                  *(ca.SX(I[key]) for key in keys))
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        ref = Rz @ I @ Rz.T
        assert max(abs(num(v) - ref[key]) for v, key in zip(turned, keys)) <= TOL_BLOCKS * max(1.0, np.abs(ref).max())
        # one joint step's parallel-axis move against NumPy's (the regrouping's); m = 0 moves an inertia rate
        m = 0.0 if _ % 2 else float(rng.uniform(0.5, 3.0))
        h, p_child, R0 = rng.normal(size=3), rng.normal(size=3), rotation_about_axis(rng.normal(size=3), rng.uniform(-3.0, 3.0))
        moved = RB.move_inertia(Step(ca.SX(R0), ca.SX(p_child), ca.SX(c), ca.SX(s)), RB.Inertia(m, ca.SX(h), ca.SX(I)))
        ref = moved_about_origin(InertiaAboutOrigin(m, h, I), R0 @ Rz, p_child)
        scale = max(1.0, np.abs(ref.inertia).max())
        assert float(ca.DM(ca.SX(moved.m))) == m
        assert np.abs(np.array(ca.DM(moved.h)).ravel() - ref.first_moment).max() <= TOL_BLOCKS * scale
        assert np.abs(np.array(ca.DM(moved.I)) - ref.inertia).max() <= TOL_BLOCKS * scale
        w, dw, x = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        mono = D._monomials([ca.SX(v) for v in w])
        gyro = np.array([num(v) for v in D._gyro(I, mono)])
        ref = np.cross(w, I @ w)
        assert np.abs(gyro - ref).max() <= TOL_BLOCKS * max(1.0, np.abs(ref).max())
        K = D._k_matrix([ca.SX(v) for v in w], [ca.SX(v) for v in dw], mono)
        Kx = np.array([num(v) for v in D._k_times(K, x)])
        ref = np.cross(dw, x) + np.cross(w, np.cross(w, x))
        assert np.abs(Kx - ref).max() <= TOL_BLOCKS * max(1.0, np.abs(ref).max())
