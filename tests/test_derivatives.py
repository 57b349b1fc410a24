"""The generated derivatives of the dynamics: ∂τ/∂q, ∂τ/∂q̇; ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹; the RK4 step's
Jacobian — against central differences of the generated functions and Pinocchio's analytical
computeRNEADerivatives / computeABADerivatives, through the compiled C."""
from __future__ import annotations

import numpy as np
import pytest

from cobot_casadi.analysis import reference_pinocchio as pref
from cobot_casadi.analysis.validation import derivatives, random_states
from conftest import needs_pinocchio

# Central differences (h = 1e-6) of the generated functions: measured ≤ 8.6e-9 relative on the
# shipped robots (truncation and cancellation); the bound is 1e-6.
TOL_FD_SHIPPED = 1e-6
# Pinocchio's analytical derivatives: measured ≤ 1.2e-13 relative (different operation order of
# the same model); ~100x.
TOL_PINOCCHIO_SHIPPED = 1e-11


def test_derivatives_equal_central_differences(robot, c_model):
    checks = derivatives(robot, c_model, random_states(robot, 10, seed=41))
    assert len(checks) == 3
    for chk in checks:
        assert chk.worst <= TOL_FD_SHIPPED, chk


@needs_pinocchio
def test_derivatives_equal_pinocchio(robot, c_model):
    model = pref.model_from_robot(robot)[0]
    checks = derivatives(robot, c_model, random_states(robot, 20, seed=42), model)
    for chk in checks[3:]:
        assert chk.worst <= TOL_PINOCCHIO_SHIPPED, chk


def test_forward_dynamics_derivatives_are_consistent(robot, c_model):
    """q̈ of the derivative function is forward_dynamics' q̈, and ∂q̈/∂u is M⁻¹ (M · it = I)."""
    for st in random_states(robot, 5, seed=43):
        u = c_model.inverse_dynamics(st.q, st.qd, st.qdd)
        qdd, _, _, Minv = c_model.forward_dynamics_derivatives(st.q, st.qd, u)
        assert np.allclose(qdd, st.qdd, atol=1e-10, rtol=0)
        assert np.allclose(c_model.mass(st.q) @ Minv, np.eye(robot.n), atol=1e-12, rtol=0)


# ---- the analytical recursion and the block composition against the AD forms they replace --------
# Both sides are CasADi Functions of the same model (the generated C is checked above), so these are
# rounding-level comparisons of different operation orders.

# inverse_dynamics_derivatives (analytical link-frame recursion) vs CasADi's AD of the Newton-Euler
# graph: measured 7.1e-16 (cobot7), 8.7e-16 (panda) relative; ~100x.
TOL_ANALYTIC_VS_AD = 1e-13
# the same on the random URDF chains (revolute, continuous and prismatic joints, arbitrary axes and
# origins; 54 prismatic joints), with τ and M (eq. 21) of the same recursion: measured 3.1e-15
# (seeds 0..29; 3.5e-15 with the CoM inertias made diagonal); ~30x.
TOL_ANALYTIC_VS_AD_CHAINS = 1e-13
# forward_dynamics_derivatives vs the AD-based form (M⁻¹ by L⁻ᵀL⁻¹ vs solves, cond(M) carried):
# measured 1.6e-14 (panda), 3.4e-15 (cobot7) relative; ~30x.
TOL_FD_DERIVATIVES_VS_AD = 5e-13
# plant_rk4_jacobian vs CasADi's AD of the unrolled RK4 step (plant_rk4's graph): measured
# 6.0e-15 (panda), 1.2e-15 (cobot7) relative; ~80x.
TOL_RK4_VS_AD = 5e-13
N_CHAINS = 30


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


def _sx(n):
    import casadi as ca
    return [ca.SX.sym(s, n) for s in ("q", "qd", "x")]


def _worst_pairs(f_new, f_ref, args_list) -> float:
    worst = 0.0
    for args in args_list:
        for a, b in zip(f_new(*args), f_ref(*args)):
            worst = max(worst, _rel(a, b))
    return worst


def test_inverse_dynamics_derivatives_equal_ad(robot):
    import casadi as ca
    from cobot_casadi.symbolic.derivatives import build_inverse_dynamics_derivatives, inverse_dynamics_derivatives_ad
    q, qd, qdd = _sx(robot.n)
    ref = ca.Function("ref", [q, qd, qdd], list(inverse_dynamics_derivatives_ad(robot, q, qd, qdd)))
    states = random_states(robot, 20, seed=44)
    worst = _worst_pairs(build_inverse_dynamics_derivatives(robot), ref, [(s.q, s.qd, s.qdd) for s in states])
    print(f"{robot.name}: analytical vs AD {worst:.1e}")
    assert worst <= TOL_ANALYTIC_VS_AD


@pytest.mark.parametrize("inertia", ["file", "diagonal"])
def test_analytic_derivatives_on_random_chains(tmp_path, inertia):
    """τ, ∂τ/∂q, ∂τ/∂q̇ and M of the recursion on general chains (prismatic joints, any axis); with
    the links' CoM inertias made diagonal too (a DH file's), where the recursion takes its CoM forms."""
    import dataclasses

    import casadi as ca
    from urdf_random import random_chain_urdf
    from cobot_casadi.robot.urdf_import import load_urdf
    from cobot_casadi.symbolic import rnea_derivatives as rd
    from cobot_casadi.symbolic.derivatives import inverse_dynamics_derivatives_ad
    from cobot_casadi.symbolic.dynamics import inverse_dynamics, mass_matrix
    worst, prismatic = 0.0, 0
    for seed in range(N_CHAINS):
        text, base, tip, info = random_chain_urdf(seed)
        path = tmp_path / f"chain{seed}.urdf"
        path.write_text(text, encoding="utf-8")
        r = load_urdf(path, tip=tip, base=base, locks=info.get("locks"))
        if inertia == "diagonal":  # the model's joint-aligned bodies with I_C's diagonal only (both sides)
            r.__dict__["bodies"] = tuple(dataclasses.replace(b, inertia=np.diag(np.diag(b.inertia))) for b in r.bodies)
        prismatic += sum(b.prismatic for b in r.bodies)
        q, qd, qdd = _sx(r.n)
        new = ca.Function("new", [q, qd, qdd], list(rd.rnea_derivatives(r, q, qd, qdd, with_mass=True)))
        ref = ca.Function("ref", [q, qd, qdd], [inverse_dynamics(r, q, qd, qdd), *inverse_dynamics_derivatives_ad(r, q, qd, qdd),
                                                mass_matrix(r, q)])
        worst = max(worst, _worst_pairs(new, ref, [(s.q, s.qd, s.qdd) for s in random_states(r, 5, seed=seed)]))
    print(f"random chains ({inertia} inertia): analytical vs AD {worst:.1e} ({prismatic} prismatic joints)")
    assert prismatic > 0
    assert worst <= TOL_ANALYTIC_VS_AD_CHAINS


def test_forward_dynamics_derivatives_equal_ad(robot):
    import casadi as ca
    from cobot_casadi.symbolic.derivatives import build_forward_dynamics_derivatives, forward_dynamics_derivatives_ad
    q, qd, u = _sx(robot.n)
    ref = ca.Function("ref", [q, qd, u], list(forward_dynamics_derivatives_ad(robot, q, qd, u)))
    rng = np.random.default_rng(45)
    args = [(s.q, s.qd, rng.uniform(-20.0, 20.0, robot.n)) for s in random_states(robot, 20, seed=45)]
    worst = _worst_pairs(build_forward_dynamics_derivatives(robot), ref, args)
    print(f"{robot.name}: fd derivatives vs AD form {worst:.1e}")
    assert worst <= TOL_FD_DERIVATIVES_VS_AD


def test_rk4_jacobian_equals_ad_of_the_step(robot):
    """The block-structured backward composition is the Jacobian of plant_rk4's unrolled graph."""
    import casadi as ca
    from cobot_casadi.symbolic.derivatives import build_plant_rk4_jacobian
    from cobot_casadi.symbolic.dynamics import build_plant_rk4
    q, qd, u = _sx(robot.n)
    dt, gc = ca.SX.sym("dt"), ca.SX.sym("gcomp")
    q_next, qd_next = build_plant_rk4(robot)(q, qd, u, dt, gc)
    y = ca.vertcat(q_next, qd_next)
    ref = ca.Function("ref", [q, qd, u, dt, gc], [ca.jacobian(y, ca.vertcat(q, qd)), ca.jacobian(y, u)])
    rng = np.random.default_rng(46)
    args = [(s.q, s.qd, rng.uniform(-20.0, 20.0, robot.n), h, g)
            for s in random_states(robot, 5, seed=46) for h in (1e-3, 2e-2) for g in (0.0, 1.0)]
    worst = _worst_pairs(build_plant_rk4_jacobian(robot), ref, args)
    print(f"{robot.name}: RK4 Jacobian vs AD of the step {worst:.1e}")
    assert worst <= TOL_RK4_VS_AD
