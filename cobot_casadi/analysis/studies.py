"""Small reproducible studies whose tables go into the README: ``python -m cobot_casadi.analysis.studies NAME``.

  control-periods   computed-torque line tracking on cobot7: max errors vs control period
                    (4, 2, 1, 0.5 ms), exact model and +10 % plant masses
  energy            plant energy drift over 2 s (u = 0 from rest; u = g cancelling gravity)
                    for RK4 at 1 ms and 0.5 ms, on seeded starts; cobot7 with and without its
                    assumed armature, panda
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from ..loops.control import KD_DEFAULT, KP_DEFAULT, energy_drift, run_control
from ..loops.paths import paper_path
from ..loops.tasks import robot_task
from ..robot import load_robot
from ..runtime import Model


def control_periods() -> str:
    robot = load_robot("cobot7")
    heavy = load_robot("cobot7_heavy")
    line = paper_path("line", robot_task(robot))
    rows = ["| control period | plant | max position error [m] | max orientation error [rad] | max joint error [rad] | limit violations | wall time [s] |",
            "|---|---|---|---|---|---|---|"]
    for dt in (4e-3, 2e-3, 1e-3, 5e-4):
        for plant in (robot, heavy):
            s = run_control(robot, line, plant=plant, dt=dt).summary()
            label = "exact model" if plant is robot else "masses +10 %"
            rows.append(f"| {dt * 1e3:g} ms | {label} | {s['max_position_error_m']:.2e} | {s['max_orientation_error_rad']:.2e} | "
                        f"{s['max_joint_error_rad']:.2e} | {s['limit_violations']} | {s['wall_time_s']:.2f} |")
            print(rows[-1], file=sys.stderr)
    return f"line path, K_p = {KP_DEFAULT:g} 1/s², K_d = {KD_DEFAULT:g} 1/s, plant RK4 at the control period, torque held over the period\n\n" + "\n".join(rows)


def energy(n_starts: int = 10, seed: int = 7) -> str:
    rows = ["| robot | start | u | drift 1 ms | drift 0.5 ms | ratio |", "|---|---|---|---|---|---|"]
    cobot7 = load_robot("cobot7")
    for name, robot in (("cobot7", cobot7), ("cobot7 links only (armature 0)", cobot7.links_only()),
                        ("panda", load_robot("panda"))):
        m = Model(robot, "c")
        rng = np.random.default_rng(seed)
        for s in range(n_starts):
            q0 = robot.random_q(rng, margin=0.1)
            for gcomp in (False, True):
                qd0 = rng.uniform(-1, 1, robot.n) if gcomp else np.zeros(robot.n)
                drifts = [energy_drift(m, q0, qd0, dt, 2.0, gcomp) for dt in (1e-3, 5e-4)]
                u = "g(q) (KE only)" if gcomp else "0 (free fall from rest)"
                rows.append(f"| {name} | seed {seed}:{s} | {u} | {drifts[0]:.2e} | {drifts[1]:.2e} | {drifts[0] / drifts[1]:.1f} |")
                print(rows[-1], file=sys.stderr)
    return "\n".join(rows)


STUDIES = {"control-periods": control_periods, "energy": energy}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cobot_casadi.analysis.studies", description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=sorted(STUDIES))
    args = ap.parse_args(argv)
    print(STUDIES[args.study]())
    return 0


if __name__ == "__main__":
    sys.exit(main())
