"""∂τ/∂q, ∂τ/∂q̇ by the analytical link-frame recursion (:mod:`cobot_casadi.symbolic.rnea_derivatives`,
now the generated form) against CasADi's AD of Newton-Euler (the previous generated form, step 2 of
issue 16). Run: prints the arithmetic operation counts and the old/new instruction counts.
Measured at -O3 (the first version of the recursion): cobot7 11,597 -> 6,465, panda 15,392 -> 7,430."""
from __future__ import annotations

import sys
from collections import Counter

import casadi as ca

from cobot_casadi.robot import Robot, load_robot
from cobot_casadi.symbolic import rnea_derivatives as RD
from cobot_casadi.symbolic.derivatives import inverse_dynamics_derivatives_ad
from cobot_casadi.symbolic.kinematics import dense_function

_OPS = {getattr(ca, k): k for k in dir(ca) if k.startswith("OP_")}


def arithmetic_ops(f: ca.Function) -> int:
    c = Counter(_OPS[f.instruction_id(k)] for k in range(f.n_instructions()))
    return sum(v for k, v in c.items() if k not in ("OP_CONST", "OP_INPUT", "OP_OUTPUT", "OP_PARAMETER"))


def build_analytic(robot: Robot) -> ca.Function:
    q, qd, qdd = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "qdd"))
    _, dq, dqd = RD.rnea_derivatives(robot, q, qd, qdd)
    return dense_function(f"{robot.name}_inverse_dynamics_derivatives", {"q": q, "qd": qd, "qdd": qdd},
                          {"dtau_dq": dq, "dtau_dqd": dqd})


def build_ad(robot: Robot) -> ca.Function:
    """The previous generated form: CasADi's AD of the Newton-Euler graph."""
    q, qd, qdd = (ca.SX.sym(s, robot.n) for s in ("q", "qd", "qdd"))
    dq, dqd = inverse_dynamics_derivatives_ad(robot, q, qd, qdd)
    return dense_function(f"{robot.name}_inverse_dynamics_derivatives", {"q": q, "qd": qd, "qdd": qdd},
                          {"dtau_dq": dq, "dtau_dqd": dqd})


if __name__ == "__main__":
    from bench.prototypes.measure import count
    for name in sys.argv[1:] or ("cobot7", "panda"):
        r = load_robot(name)
        old, new = build_ad(r), build_analytic(r)
        print(name, "ops old", arithmetic_ops(old), "new", arithmetic_ops(new), flush=True)
        print(name, "instr old", count(name, "inverse_dynamics_derivatives", build_ad),
              "new", count(name, "inverse_dynamics_derivatives", build_analytic), flush=True)
