"""Commands ``generate``, ``eval`` and ``validate`` (the foundation: robot file -> C -> proof)."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from .robot import load_robot


def positive_number(flag: str, value: float) -> float:
    """`value` if it is a finite number > 0, else a UsageError naming the flag and value."""
    from .cli import UsageError

    if not (value > 0 and np.isfinite(value)):
        raise UsageError(f"{flag}: must be a finite number > 0, got {value!r}")
    return value


def parse_vector(text: str, n: int, flag: str) -> np.ndarray:
    """'v1,...,vn' -> array of n finite floats, or UsageError naming the flag and value."""
    from .cli import UsageError

    parts = [p for p in text.replace(" ", "").split(",") if p != ""]
    if len(parts) != n:
        raise UsageError(f"{flag}: expected {n} comma-separated numbers, got {len(parts)} in {text!r}")
    try:
        v = np.array([float(p) for p in parts])
    except ValueError:
        raise UsageError(f"{flag}: not a list of numbers: {text!r}") from None
    if not np.all(np.isfinite(v)):
        raise UsageError(f"{flag}: values must be finite, got {text!r}")
    return v


def _rows(a: np.ndarray):
    return np.asarray(a).tolist()


def run_generate(args) -> int:
    from gen.emit import write_robot

    robot = load_robot(args.robot)
    target = write_robot(robot, Path(args.out))
    print(f"{robot.name}: wrote {target}/ ({len(list(target.glob('*.c')))} C files and {robot.name}.h)")
    return 0


def run_eval(args) -> int:
    from .model import Model

    robot = load_robot(args.robot)
    q = parse_vector(args.q, robot.n, "--q")
    m = Model(robot, "c")
    T, J = m.fk_jac(q)
    eta, J_rpy = m.jac_rpy(q)
    out = {
        "robot": robot.name,
        "q": q.tolist(),
        "T": _rows(T),
        "eta2": m.rpy_from_rot(T[:3, :3]).tolist(),
        "J": _rows(J),
        "J_rpy": _rows(J_rpy),
        "M": _rows(m.mass(q)),
        "g": m.gravity(q).tolist(),
    }
    if abs(math.cos(out["eta2"][1])) < 1e-9:
        print("warning: pitch is ±π/2: Q⁻¹ and J_rpy are singular here (section 2.3)", file=sys.stderr)
    if args.qd is not None:
        qd = parse_vector(args.qd, robot.n, "--qd")
        out["qd"] = qd.tolist()
        out["C"] = _rows(m.coriolis(q, qd))
        if args.qdd is not None:
            qdd = parse_vector(args.qdd, robot.n, "--qdd")
            out["qdd"] = qdd.tolist()
            out["tau"] = m.inverse_dynamics(q, qd, qdd).tolist()
    elif args.qdd is not None:
        from .cli import UsageError

        raise UsageError("--qdd needs --qd as well (tau = M qdd + C(q, qd) qd + g)")
    bad = [k for k, v in out.items() if k != "robot" and not np.all(np.isfinite(np.asarray(v, dtype=float)))]
    if bad:
        print(f"error: non-finite values in {', '.join(bad)}", file=sys.stderr)
        return 1
    print(json.dumps(out, indent=2))
    return 0


def run_validate(args) -> int:
    from . import reference_pinocchio as pref
    from .validation import format_table, run_all

    robot = load_robot(args.robot)
    use_pin = pref.available() and not args.no_pinocchio
    if not use_pin and not args.no_pinocchio:
        print("note: Pinocchio (PyPI `pin`) is not installed: its checks are skipped", file=sys.stderr)
    checks = run_all(robot, n_states=args.states, seed=args.seed, pinocchio=use_pin)
    print(f"{robot.name}: {args.states} seeded states (seed {args.seed})")
    print(format_table(checks))
    failed = [c for c in checks if not c.passed]
    print(f"{len(checks) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


def register(sub) -> None:
    p = sub.add_parser("generate", help="generate the C of a robot file into DIR/<robot>/")
    p.add_argument("robot", metavar="ROBOT.toml")
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(run=run_generate)

    p = sub.add_parser("eval", help="evaluate the generated C at a state; prints JSON")
    p.add_argument("robot", metavar="ROBOT.toml")
    p.add_argument("--q", required=True, metavar="v1,...,vn", help="joint positions, rad")
    p.add_argument("--qd", metavar="v1,...,vn", help="joint velocities, rad/s (adds C)")
    p.add_argument("--qdd", metavar="v1,...,vn", help="joint accelerations, rad/s² (adds tau; needs --qd)")
    p.set_defaults(run=run_eval)

    p = sub.add_parser("validate", help="prove generated C = CasADi = NumPy reference = Pinocchio; exit 1 on failure")
    p.add_argument("robot", metavar="ROBOT.toml")
    p.add_argument("--states", type=int, default=100, help="number of seeded random states (default 100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-pinocchio", action="store_true", help="skip the Pinocchio checks")
    p.set_defaults(run=run_validate)
