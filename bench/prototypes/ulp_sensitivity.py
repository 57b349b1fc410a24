"""How far the generated C is from CasADi's own evaluation, next to how far CasADi moves by itself
when q changes in its last bit: whether a C-vs-CasADi figure is below the function's conditioning.

The C and the CasADi Function evaluate the same expression graph; under the generator's default
trig the C's own sin/cos differ from libm's (which CasADi calls) by at most one ulp, and a function
that solves with M (the forward dynamics and its derivatives) amplifies that by M's condition.
``python -m bench.prototypes.ulp_sensitivity [ROBOT ...] [--function SUFFIX] [--states N]`` prints,
over N seeded states (q, q̇ from :func:`cobot_casadi.analysis.validation.random_states`, u uniform
in ±5 N·m, dt = 1 ms, gcomp = 0 for the RK4 step), per output: the worst C vs CasADi, max |a − b| / max(1, |b|), and the worst change of
CasADi's output when each q_i is scaled by 1 ± 2⁻⁵³ (a half-ulp move, random signs, seeded).
"""
from __future__ import annotations

import argparse

import numpy as np

from cobot_casadi.analysis import validation as V
from cobot_casadi.robot import load_robot
from cobot_casadi.runtime import Model


DT = 1e-3  # s: the plant step's dt (the RK4 functions), a 1 kHz loop's


def measure(robot_name: str, suffix: str, n_states: int, seed: int = 7) -> dict:
    """{output: (worst C vs CasADi, worst CasADi(q(1 ± 2⁻⁵³)) vs CasADi(q))} over n_states."""
    robot = load_robot(robot_name)
    rng = np.random.default_rng(seed)
    f = Model(robot, "casadi").functions[suffix]
    fc = Model(robot, "c").functions[suffix]
    names = f.function.name_in()
    worst: dict = {}
    for st in V.random_states(robot, n_states, 0):
        args = {"q": st.q, "qd": st.qd, "u": rng.uniform(-5.0, 5.0, robot.n), "qdd": st.qdd,
                "dt": DT, "gcomp": 0.0}
        inputs = [args[nm] for nm in names]
        base = f(*inputs)
        moved = f(*[x * (1.0 + rng.choice([-1.0, 1.0], robot.n) * 2.0**-53) if nm == "q" else x
                    for nm, x in zip(names, inputs)])
        ours = fc(*inputs)
        for nm, a, b, p in zip(f.out_names, ours, base, moved):
            c_err, sens = V._worst_relative([(a, b)]), V._worst_relative([(p, b)])
            old = worst.get(nm, (0.0, 0.0))
            worst[nm] = (max(old[0], c_err), max(old[1], sens))
    return worst


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robots", nargs="*", default=["cobot7", "panda"])
    ap.add_argument("--function", default="forward_dynamics_derivatives")
    ap.add_argument("--states", type=int, default=300)
    a = ap.parse_args(argv)
    for name in a.robots:
        for out, (c_err, sens) in measure(name, a.function, a.states).items():
            print(f"{name} {a.function} {out}: C vs CasADi {c_err:.2e}; CasADi at q(1 ± 2^-53) vs at q {sens:.2e}")


if __name__ == "__main__":
    main()
