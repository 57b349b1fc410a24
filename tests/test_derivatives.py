"""The generated derivatives of the dynamics: ∂τ/∂q, ∂τ/∂q̇; ∂q̈/∂q, ∂q̈/∂q̇, M⁻¹; the RK4 step's
Jacobian — against central differences of the generated functions and Pinocchio's analytical
computeRNEADerivatives / computeABADerivatives, through the compiled C."""
from __future__ import annotations

import numpy as np

from cobot_casadi.analysis import reference_pinocchio as pref
from cobot_casadi.analysis.validation import derivatives, random_states
from conftest import model_of, needs_pinocchio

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
