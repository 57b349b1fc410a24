"""Prototype (emitter, not adopted): the NULL checks of CasADi's C hoisted out of the arithmetic.

CasADi writes every output entry as ``if (res[i]!=0) res[i][k]=x;`` and reads every input entry as
``arg[i]? arg[i][k] : 0``: a compare and a branch per entry, and the compiler cannot merge them (a
store through res[i][k] may alias res). Here each is resolved once at the top of casadi_f0: a NULL
output is written to a local scratch array, a NULL input reads a static array of zeros (the same
results and the same API). Prints instructions per call (callgrind, gcc -O3) as emitted and with
the checks hoisted, for the functions named on the command line (default: fk_jac, mass,
inverse_dynamics)."""
from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import _count  # noqa: E402

from cobot_casadi.codegen import emit  # noqa: E402
from cobot_casadi.robot import load_robot  # noqa: E402
from cobot_casadi.symbolic.registry import FUNCTIONS  # noqa: E402

_emitted = emit.function_source


def hoisted(robot, f, builder, trig="inline"):
    src = _emitted(robot, f, builder, trig)
    head, sep, body = src.partition("static int casadi_f0(")
    entry = "  (void)iw; (void)w; (void)mem;\n"
    decl = []
    for i in range(f.n_in()):
        n = f.nnz_in(i)
        decl.append(f"  static const casadi_real cc_zero{i}[{max(n, 1)}] = {{0}};\n"
                    f"  const casadi_real* const cc_a{i} = arg[{i}] ? arg[{i}] : cc_zero{i};\n")
    for i in range(f.n_out()):
        n = f.nnz_out(i)
        decl.append(f"  casadi_real cc_sink{i}[{max(n, 1)}];\n"
                    f"  casadi_real* const cc_r{i} = res[{i}] ? res[{i}] : cc_sink{i};\n")
    f0, rest_sep, rest = body.partition("\n}\n")
    f0 = f0.replace(entry, entry + "".join(decl), 1)
    f0 = re.sub(r"if \(res\[(\d+)\]!=0\) res\[\1\]", r"cc_r\1", f0)
    f0 = re.sub(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0", r"cc_a\1[\2]", f0)
    return head + sep + f0 + rest_sep + rest


def main(argv=None) -> int:
    suffixes = (argv if argv is not None else sys.argv[1:]) or ["fk_jac", "mass", "inverse_dynamics"]
    builders = dict(FUNCTIONS)
    for name in ("cobot7", "panda"):
        robot = load_robot(name)
        for s in suffixes:
            f = builders[s](robot)
            _count.function_source = _emitted
            a = _count.count(robot, f)
            _count.function_source = hoisted
            b = _count.count(robot, f)
            print(f"{name:7s} {s:30s} as emitted {a:8.0f}   checks hoisted {b:8.0f}", flush=True)
    _count.function_source = _emitted
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
