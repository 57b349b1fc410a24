"""The registry of generated functions: one pure builder per CasADi Function, in emission order.

The generator (``python -m gen``), the compiled-C loader and the tests all read this list, so a
function added here is generated, loaded and checked everywhere.

>>> [suffix for suffix, _ in FUNCTIONS][:3]
['fk', 'fk_frames', 'fk_jac']
"""
from __future__ import annotations

from typing import Callable

import casadi as ca

from ..robot import Robot
from . import derivatives, dynamics, ik, ik_qp, kinematics

Builder = Callable[[Robot], ca.Function]

# (suffix, builder): the C function is named "<robot>_<suffix>".
FUNCTIONS: list[tuple[str, Builder]] = [
    ("fk", kinematics.build_fk),
    ("fk_frames", kinematics.build_fk_frames),
    ("fk_jac", kinematics.build_fk_jac),
    ("rpy_from_rot", kinematics.build_rpy_from_rot),
    ("rpy_q", kinematics.build_rpy_q),
    ("rpy_qinv", kinematics.build_rpy_qinv),
    ("jac_rpy", kinematics.build_jac_rpy),
    ("mass", dynamics.build_mass_matrix),
    ("gravity", dynamics.build_gravity),
    ("coriolis", dynamics.build_coriolis),
    ("inverse_dynamics", dynamics.build_inverse_dynamics),
    ("forward_dynamics", dynamics.build_forward_dynamics),
    ("computed_torque", dynamics.build_computed_torque),
    ("energy", dynamics.build_energy),
    ("plant_rk4", dynamics.build_plant_rk4),
    ("inverse_dynamics_derivatives", derivatives.build_inverse_dynamics_derivatives),
    ("forward_dynamics_derivatives", derivatives.build_forward_dynamics_derivatives),
    ("plant_rk4_jacobian", derivatives.build_plant_rk4_jacobian),
]

# Inverse kinematics (eqs. 11-19): the step, its eq. (17) obstacle variant, the single-pose solve,
# the step with its time derivative, and the step as a QP with hard joint bounds.
FUNCTIONS += [
    ("ik_step", ik.build_ik_step),
    ("ik_step_obstacle", ik.build_ik_step_obstacle),
    ("ik_solve", ik.build_ik_solve),
    ("ik_step_rate", ik.build_ik_step_rate),
    ("ik_step_qp", ik_qp.build_ik_step_qp),
]

SUFFIXES = tuple(s for s, _ in FUNCTIONS)

# The functions whose generated C calls libm's sin and cos under the generator's default
# (``--trig auto``): the IK steps and the solve (eqs. 11-19), and the forward dynamics' derivatives.
# The IK's damped solves, and the QP's iterations at its cap, amplify a 1-ulp difference in sin(q),
# cos(q) by up to ~1e7 (measured with the files' own sin/cos: 8.9e-10 relative at the QP's iteration
# cap, 1.3e-11 in eq. (19)'s q-dot); ∂q̈/∂q = −M⁻¹ ∂τ/∂q amplifies it by M's condition (panda: 1.5e-13
# over 300 seeded states, above the 1e-13 the C is held to; ``bench/prototypes/ulp_sensitivity.py``).
# With libm's they equal CasADi's own evaluation, which calls libm, bit for bit. Every other
# function keeps the files' own sin/cos (within 3.1e-14 of CasADi there, the same bits under every
# flag set, no libm call in the kinematics and dynamics).
LIBM_TRIG = frozenset({"ik_step", "ik_step_obstacle", "ik_solve", "ik_step_rate", "ik_step_qp",
                       "forward_dynamics_derivatives"})

# How the Python API returns each output (by its name), whatever its size: a matrix stays 2-D and
# a vector 1-D also for a 1-joint robot (M is 1x1, J is 6x1 there); the outputs named here as
# scalars are floats; every other output is a vector.
MATRIX_OUTPUTS = frozenset({"T", "J", "J_rpy", "T_frames", "Q", "Q_inv", "M", "C", "dtau_dq", "dtau_dqd", "dqdd_dq",
                            "dqdd_dqd", "dqdd_du", "A", "B"})
SCALAR_OUTPUTS = frozenset({"e_pos", "e_rot", "w", "lambda2", "cos_theta", "status", "iterations", "kinetic", "potential"})


def build_all(robot: Robot) -> dict[str, ca.Function]:
    """Every registered Function of `robot`, keyed by suffix."""
    out = {}
    for suffix, builder in FUNCTIONS:
        f = builder(robot)
        assert f.name() == f"{robot.name}_{suffix}", (f.name(), suffix)
        out[suffix] = f
    return out
