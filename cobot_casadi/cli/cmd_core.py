"""Commands ``robots``, ``generate``, ``eval`` and ``validate`` (robot file -> C ->
proof), and ``bench`` / ``c-harness``, which need a checkout of the repository."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from ..analysis import reference_pinocchio as pref
from ..analysis.validation import format_table, run_all
from ..codegen.emit import write_robot
from ..codegen.trig import TRIG_HELP, TRIG_MODES
from ..robot import load_robot
from ..robot.shipped import checkout_root, shipped_robots, shipped_task_path
from ..runtime import Model
from .common import UsageError, add_robot_argument, parse_vector, robot_of


def _rows(a: np.ndarray):
    return np.asarray(a).tolist()


def run_robots(args) -> int:
    """One line per shipped robot: name, joints, DH convention, mass, task, file."""
    for path in shipped_robots():
        robot = load_robot(path)
        task = shipped_task_path(path)
        form = f"{robot.dh} DH" if robot.dh else "joints"
        print(f"{robot.name:14s} {robot.n:2d} joints  {form:12s} {robot.total_mass:6.2f} kg  "
              f"task: {task.name if task else '-':12s} {path}")
    return 0


def run_generate(args) -> int:
    robot = robot_of(args)
    target = write_robot(robot, Path(args.out), args.trig)
    print(f"{robot.name}: wrote {target}/ ({len(list(target.glob('*.c')))} C files, {robot.name}.h and CMakeLists.txt:"
          f" add_subdirectory({target}) gives cobot::{robot.name})")
    return 0


def run_eval(args) -> int:
    robot = robot_of(args)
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
        raise UsageError("--qdd needs --qd as well (tau = M qdd + C(q, qd) qd + g)")
    bad = [k for k, v in out.items() if k != "robot" and not np.all(np.isfinite(np.asarray(v, dtype=float)))]
    if bad:
        print(f"error: non-finite values in {', '.join(bad)}", file=sys.stderr)
        return 1
    print(json_rows(out))
    return 0


def json_rows(obj, indent: int = 0) -> str:
    """JSON with every vector and every matrix row on one line (what a person reads; still valid JSON).

    >>> print(json_rows({"g": [1.0, 2.0], "M": [[1.0, 0.0], [0.0, 1.0]]}))
    {
      "g": [1.0, 2.0],
      "M": [
        [1.0, 0.0],
        [0.0, 1.0]
      ]
    }
    """
    pad = "  " * indent
    if isinstance(obj, dict):
        items = [f"{pad}  {json.dumps(k)}: {json_rows(v, indent + 1).lstrip()}" for k, v in obj.items()]
        return pad + "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(obj, list) and obj and all(isinstance(x, list) for x in obj):
        return pad + "[\n" + ",\n".join(f"{pad}  {json.dumps(x)}" for x in obj) + "\n" + pad + "]"
    return pad + json.dumps(obj)


def run_validate(args) -> int:
    robot = robot_of(args)
    use_pin = pref.available() and not args.no_pinocchio
    if not use_pin and not args.no_pinocchio:
        print("note: Pinocchio (PyPI `pin`) is not installed: its checks are skipped", file=sys.stderr)
    checks = run_all(robot, n_states=args.states, seed=args.seed, pinocchio=use_pin)
    print(f"{robot.name}: {args.states} seeded states (seed {args.seed})")
    print(format_table(checks))
    failed = [c for c in checks if not c.passed]
    print(f"{len(checks) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


def _checkout_command(what: str, cmd: list[str]) -> int:
    root = checkout_root()
    if root is None:
        print(f"error: {what} is part of the repository, not of the installed package: run it from a checkout "
              "(git clone, then `bash run.sh`)", file=sys.stderr)
        return 2
    return subprocess.run(cmd, cwd=root).returncode


def run_bench(args) -> int:
    return _checkout_command("the benchmark (bench/)", [sys.executable, "-m", "bench", *args.rest])


def run_c_harness(args) -> int:
    return _checkout_command("the C harness (c_harness/)", ["make", "-C", "c_harness", *args.rest])


def register(sub) -> None:
    p = sub.add_parser("robots", help="list the shipped robots (usable by name wherever a ROBOT is asked for)")
    p.set_defaults(run=run_robots)

    p = sub.add_parser("generate", help="generate the C of a robot file into DIR/<robot>/")
    add_robot_argument(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--trig", choices=TRIG_MODES, default="auto",
                   help=TRIG_HELP)
    p.set_defaults(run=run_generate)

    p = sub.add_parser("eval", help="evaluate the generated C at a state; prints JSON (one matrix row per line)")
    add_robot_argument(p)
    p.add_argument("--q", required=True, metavar="v1,...,vn", help="joint positions, rad")
    p.add_argument("--qd", metavar="v1,...,vn", help="joint velocities, rad/s (adds C)")
    p.add_argument("--qdd", metavar="v1,...,vn", help="joint accelerations, rad/s² (adds tau; needs --qd)")
    p.set_defaults(run=run_eval)

    p = sub.add_parser("validate", help="prove generated C = CasADi = NumPy reference = Pinocchio; exit 1 on failure")
    add_robot_argument(p)
    p.add_argument("--states", type=int, default=100, help="number of seeded random states (default 100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-pinocchio", action="store_true", help="skip the Pinocchio checks")
    p.set_defaults(run=run_validate)

    p = sub.add_parser("bench", help="the benchmarks (python -m bench): needs a checkout of the repository")
    p.add_argument("rest", nargs="*", metavar="ARG", help="arguments of python -m bench")
    p.set_defaults(run=run_bench)

    p = sub.add_parser("c-harness", help="make -C c_harness TARGET...: needs a checkout of the repository")
    p.add_argument("rest", nargs="*", metavar="TARGET", help="make targets and variables (host, float, arm, qemu, ...)")
    p.set_defaults(run=run_c_harness)
