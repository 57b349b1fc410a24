"""The links' inertial parameters regrouped so that the dynamics need fewer of them, exactly.

A revolute joint j turns link j about its z axis. Take from link j the part of its parameters that
this turn cannot see: a "body" of mass m_j with its centre of mass on the axis (first moment
(0, 0, h_z)) and an inertia about the frame origin diag(A, A, 0). Its kinetic energy depends only
on the velocity of a point on the axis and on ω_x² + ω_y² in link j's axes, and neither changes with
the turn q_j or its rate; its potential energy depends only on where its centre of mass is. So it
adds the same kinetic and potential energy, for every q and q̇, whether it is fixed to link j or
to link j-1 (placed where link j's frame is at q_j = 0): moving it to the parent leaves the
Lagrangian, hence M(q), C(q, q̇), g(q) and τ, unchanged (eqs. 20-23), for any A.

Done from the tip to the root, with A = I_xx of link j (about its origin), every revolute link after
the first ends with m = 0, h_z = 0 and I_xx = 0: 7 parameters instead of 10, the base parameters of
Khalil & Kleinfinger (1986), "Minimum operations and minimum parameters of the dynamic models of tree
structure robots" (their rule zeroes I_yy; zeroing I_xx measured fewer instructions on both shipped
robots). What is moved off link 1 lands on the fixed base and drops out. A prismatic joint's link
keeps its parameters (its slide changes where the mass is), but still receives its child's.
The regrouped sets are not physical bodies (zero mass, I_xx = 0): they are used only by the
recursions that are linear in the parameters (Newton-Euler τ, the composite-body M, C and the
derivatives of τ), never where a body is assumed to be physical (a mass to divide by, a positive
definite tensor).
"""
from __future__ import annotations

import numpy as np

from ..robot import Robot
from ..spatial.inertia import InertiaAboutOrigin, about_origin, added, moved_about_origin


def regrouped(robot: Robot) -> tuple[InertiaAboutOrigin, ...]:
    """Per link, its regrouped (m, h, I_O) in its body frame (:attr:`Robot.bodies`), tip to root as
    in the module docstring; the same M, C, g and τ as the links' own parameters.

    >>> from cobot_casadi.robot import load_robot
    >>> p = regrouped(load_robot("panda"))
    >>> [b.mass for b in p[1:]], [float(b.first_moment[2]) for b in p[1:]], [float(b.inertia[0, 0]) for b in p[1:]]
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    """
    out = [about_origin(b) for b in robot.bodies]
    for j in reversed(range(1, robot.n)):
        body = robot.bodies[j]
        if body.prismatic:
            continue
        own = out[j]
        A = float(own.inertia[0, 0])
        symmetric = InertiaAboutOrigin(own.mass, np.array([0.0, 0.0, own.first_moment[2]]), np.diag([A, A, 0.0]))
        out[j] = InertiaAboutOrigin(0.0, np.array([own.first_moment[0], own.first_moment[1], 0.0]),
                                    own.inertia - symmetric.inertia)
        out[j - 1] = added(out[j - 1], moved_about_origin(symmetric, body.R, body.p))
    return tuple(out)
