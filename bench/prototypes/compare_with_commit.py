"""Old vs new for issue 16's M, τ and FK+J: instructions per call (callgrind, gcc -O3, the
generator's C with its inline sin/cos) and the largest deviation at seeded random states.

The "old" Functions are built by the package as it was at a git commit (default bf7823f, before
the link-frame rewrites of M and τ and the last Jacobian column), in a subprocess, and loaded from
CasADi's serialisation. Usage, from the worktree:

    PYTHONPATH=. python bench/prototypes/compare_with_commit.py [--commit C] [suffix ...]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _count import count, ops  # noqa: E402

from cobot_casadi.robot import load_robot  # noqa: E402
from cobot_casadi.symbolic.registry import FUNCTIONS  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
_SAVE = """
import sys
from cobot_casadi.robot import load_robot
from cobot_casadi.symbolic.registry import FUNCTIONS
out, robots, suffixes = sys.argv[1], sys.argv[2].split(","), sys.argv[3].split(",")
for name in robots:
    r = load_robot(name)
    for s, b in FUNCTIONS:
        if s in suffixes:
            b(r).save(f"{out}/{name}_{s}.casadi")
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--commit", default="bf7823f")
    ap.add_argument("--robot", action="append")
    ap.add_argument("suffixes", nargs="*", default=["mass", "inverse_dynamics", "fk_jac"])
    args = ap.parse_args(argv)
    robots = args.robot or ["cobot7", "panda"]
    builders = dict(FUNCTIONS)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.commit, "cobot_casadi", "robots"],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive, check=True)
        subprocess.run([sys.executable, "-c", _SAVE, str(tmp), ",".join(robots), ",".join(args.suffixes)],
                       check=True, cwd=tmp, env={"PYTHONPATH": str(tmp), "PATH": "/usr/bin:/bin"})
        for name in robots:
            robot = load_robot(name)
            for suffix in args.suffixes:
                old = ca.Function.load(str(tmp / f"{name}_{suffix}.casadi"))
                new = builders[suffix](robot)
                rng = np.random.default_rng(3)
                rel = 0.0
                for _ in range(200):
                    x = [robot.random_q(rng)] + [rng.uniform(-2.0, 2.0, new.size1_in(i)) for i in range(1, new.n_in())]
                    for a, b in zip(old.call(x), new.call(x)):
                        a, b = np.asarray(a), np.asarray(b)
                        rel = max(rel, float(np.abs(a - b).max() / max(1.0, np.abs(a).max())))
                print(f"{name:7s} {suffix:17s} old {count(robot, old):7.0f}  new {count(robot, new):7.0f} instr/call"
                      f"  max |new − old| / max(1, |old|) = {rel:.1e}  new ops {ops(new)}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
