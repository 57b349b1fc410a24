"""Prototype (a measurement, not a formulation): what panda's dynamics cost because of its links'
mass distributions, the part of the missed targets against templated Pinocchio C++ (M ≤ 0.15,
τ ≤ 0.2, fd ≤ 0.15) that no rearrangement of the same arithmetic removes.

The same builders (regrouped parameters, cobot_casadi/symbolic/base_parameters.py) on four models
of one kinematic chain, panda's: its own inertials; the products of inertia about each CoM set to
zero; each CoM moved onto its link's z axis; both. Pinocchio's C++ costs the same for all four (it
does not look at the values); ours falls only with both: the recursions use each link's tensor
about its origin, I_C + m(|c|² E − c cᵀ), which an off-axis CoM fills as much as the products do.
So a principal-axis body frame (I_C diagonal, the idea noted last round) would at best reach the
second row, no gain, before paying for its non-right-angle rotation. Prints instructions per call
(callgrind, gcc -O3, this folder's _count.py) and the SX operation counts.

Measured on this commit (python bench/prototypes/structure_cost.py; targets vs Pinocchio C++
-O3 6,819 / 6,648 / 16,189 instructions: τ ≤ 1,364, M ≤ 997, fd ≤ 2,428):

    model                       tau       M      fd
    panda                      1,717   1,175   2,857
    no products of inertia     1,717   1,189   2,855
    CoMs on the joint axes     1,626   1,108   2,667
    both                       1,282   1,035   2,253
"""
from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import _count  # noqa: E402

from cobot_casadi.robot import load_robot  # noqa: E402
from cobot_casadi.symbolic.dynamics import build_forward_dynamics, build_inverse_dynamics, build_mass_matrix  # noqa: E402


def _with(robot, products=True, com_on_axis=False):
    def inertial(i):
        six = i.inertia if products else (*i.inertia[:3], 0.0, 0.0, 0.0)
        com = (0.0, 0.0, i.com[2]) if com_on_axis else i.com
        return replace(i, inertia=six, com=com)
    return replace(robot, joints=tuple(replace(j, inertial=inertial(j.inertial)) for j in robot.joints))


def variants(robot):
    yield "panda", robot
    yield "no products of inertia", _with(robot, products=False)
    yield "CoMs on the joint axes", _with(robot, com_on_axis=True)
    yield "both", _with(robot, products=False, com_on_axis=True)


def main() -> int:
    robot = load_robot("panda")
    print(f"{'model':26s} {'tau':>7s} {'M':>7s} {'fd':>7s}   (instructions per call, gcc -O3; SX operations)")
    for label, r in variants(robot):
        fs = [build_inverse_dynamics(r), build_mass_matrix(r), build_forward_dynamics(r)]
        counts = [_count.count(r, f) for f in fs]
        print(f"{label:26s} " + " ".join(f"{c:7,.0f}" for c in counts) + "   (" + ", ".join(str(f.n_instructions()) for f in fs) + ")", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
