"""Prototypes (emitter, not adopted): other ways to write the generated C of the same Functions, for
the FK+J targets (issue 16). Each variant rewrites the emitter's output text; the arithmetic is
the same. Prints instructions per call (callgrind, gcc -O3, this folder's _count.py) for the
functions named on the command line (default fk_jac, fk, gravity, inverse_dynamics, mass).

- ``sink-in-w``: every ``if (res[i]!=0) res[i][k]=x;`` becomes ``r_i[k]=x;`` through one pointer
  chosen at entry (res[i], or the work vector w for a NULL output): no test per store.
- ``J,T``: fk_jac with its outputs in the order (J, T) (CasADi orders the evaluation depth first
  from output 0; an interface change, measured only).
- ``quadrant-table``: the quadrant of the files' own sin/cos from a table v = (s, c, −s, −c, NaN)
  indexed by k mod 4 (no branch).

Measured on the code of round 22 (python bench/prototypes/emit_variants.py), cobot7 / panda:

    function           as emitted   sink-in-w        J,T   quadrant-table
    fk_jac              892 / 866   902 / 871  900 / 869        972 / 950
    fk                  691 / 696   718 / 704          -        782 / 778
    gravity             448 / 549   459 / 552          -        485 / 600
    inverse_dynamics  1202 / 1717 1185 / 1687          -      1233 / 1773
    mass               916 / 1198  936 / 1206          -       957 / 1244

None closes FK+J's 869 / 815 against the natural peer; the sink helps τ by 1-2 % and costs the
kinematics and M as much, so it was not adopted either.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

import casadi as ca

sys.path.insert(0, str(Path(__file__).parent))
import _count  # noqa: E402

from cobot_casadi.codegen import emit  # noqa: E402
from cobot_casadi.robot import load_robot  # noqa: E402
from cobot_casadi.symbolic.registry import FUNCTIONS  # noqa: E402

_emitted = emit.function_source
_TAIL = re.compile(r"  \{ /\* the quadrant, k mod 4.*?\n  \}\n\}\n", re.S)
_TABLE = """  {
    /* the quadrant without a branch: sin(x) = v[k mod 4], cos(x) = v[(k+1) mod 4], v = (s, c, -s, -c, NaN) */
    casadi_real v[5];
    const unsigned long q = (unsigned long)k;
    v[0] = s; v[1] = c; v[2] = -s; v[3] = -c; v[4] = (casadi_real)NAN;
    *c_out = v[ok ? (q + 1u) & 3u : 4u];
    return v[ok ? q & 3u : 4u];
  }
}
"""


def sink_in_w(robot, f, builder, trig="inline"):
    src = _emitted(robot, f, builder, trig)
    head, sep, body = src.partition("static int casadi_f0(")
    entry = "  (void)iw; (void)w; (void)mem;\n"
    decl = "".join(f"  casadi_real* const cc_r{i} = res[{i}] ? res[{i}] : w;\n" for i in range(f.n_out()))
    f0, rest_sep, rest = body.partition("\n}\n")
    f0 = re.sub(r"if \(res\[(\d+)\]!=0\) res\[\1\]", r"cc_r\1", f0.replace(entry, entry + decl, 1))
    return head + sep + f0 + rest_sep + rest


def quadrant_table(robot, f, builder, trig="inline"):
    src = _emitted(robot, f, builder, trig)
    return _TAIL.sub(lambda m: _TABLE, src, count=1)


def jt_order(f: ca.Function) -> ca.Function | None:
    if f.name_out() != ["T", "J"]:
        return None
    q = ca.SX.sym("q", f.size1_in(0))
    T, J = f(q)
    return ca.Function(f.name(), [q], [J, T], ["q"], ["J", "T"])


def main(argv=None) -> int:
    suffixes = (argv if argv is not None else sys.argv[1:]) or ["fk_jac", "fk", "gravity", "inverse_dynamics", "mass"]
    builders = dict(FUNCTIONS)
    print(f"{'robot':7s} {'function':18s} {'as emitted':>10s} {'sink-in-w':>10s} {'J,T':>8s} {'quadrant-table':>15s}")
    for name in ("cobot7", "panda"):
        robot = load_robot(name)
        for s in suffixes:
            f = builders[s](robot)
            row = []
            for fn in (_emitted, sink_in_w):
                _count.function_source = fn
                row.append(f"{_count.count(robot, f):10.0f}")
            _count.function_source = _emitted
            g = jt_order(f)
            row.append(f"{_count.count(robot, g):8.0f}" if g is not None else f"{'-':>8s}")
            _count.function_source = quadrant_table
            row.append(f"{_count.count(robot, f):15.0f}")
            print(f"{name:7s} {s:18s} " + " ".join(row), flush=True)
    _count.function_source = _emitted
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
