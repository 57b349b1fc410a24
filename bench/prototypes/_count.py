"""Instructions per call (callgrind, gcc -O3) of a CasADi Function emitted as the generator does
(cobot_casadi.codegen.emit.function_source, inline sin/cos), for the prototypes in this folder."""
from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from cobot_casadi.codegen.emit import function_source

_HARNESS = r"""
#include <stdio.h>
#include <stdlib.h>
typedef double casadi_real;
typedef long long casadi_int;
int NAME(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);
%(decl)s
int main(int argc, char** argv) {
  int k = atoi(argv[1]);
  const casadi_real* arg[%(nin)d] = {%(args)s};
  casadi_real* res[%(nout)d] = {%(ress)s};
  static casadi_real w[100000]; static casadi_int iw[1000];
  volatile casadi_real sink = 0;
  for (int i = 0; i < k; ++i) { NAME(arg, res, iw, w, 0); sink += %(sink)s; }
  return sink == 12345.0;
}
"""


def _arr(name, vals):
    return f"static casadi_real {name}[{max(len(vals), 1)}] = {{{', '.join(repr(float(v)) for v in vals) or '0'}}};"


def count(robot, f: ca.Function, seed: int = 1, calls: int = 200, keep: str | None = None) -> float:
    """Instructions per call of f's generated C at -O3 (callgrind, inclusive cost of the calls)."""
    rng = np.random.default_rng(seed)
    src = function_source(robot, f, count)
    with tempfile.TemporaryDirectory() as d:
        d = Path(keep) if keep else Path(d)
        d.mkdir(exist_ok=True)
        (d / "f.c").write_text(src)
        decl, args, ress = [], [], []
        for i in range(f.n_in()):
            vals = rng.uniform(-2.0, 2.0, f.size1_in(i) * f.size2_in(i))
            decl.append(_arr(f"in{i}", vals))
            args.append(f"in{i}")
        for i in range(f.n_out()):
            decl.append(f"static casadi_real out{i}[{f.size1_out(i) * f.size2_out(i)}];")
            ress.append(f"out{i}")
        h = _HARNESS.replace("NAME", f.name()) % dict(decl="\n".join(decl), nin=f.n_in(), args=", ".join(args),
                                                      nout=f.n_out(), ress=", ".join(ress), sink="out0[0]")
        (d / "h.c").write_text(h)
        subprocess.run(["gcc", "-O3", "-o", str(d / "h"), str(d / "h.c"), str(d / "f.c"), "-lm"], check=True)
        outs = []
        for k in (calls, 2 * calls):
            cg = d / f"cg{k}.out"
            subprocess.run(["valgrind", "--tool=callgrind", "-q", f"--callgrind-out-file={cg}",
                            f"--toggle-collect={f.name()}", str(d / "h"), str(k)], check=True)
            text = cg.read_text()
            m = re.search(r"^summary:\s*(\d+)", text, re.M) or re.search(r"^totals:\s*(\d+)", text, re.M)
            outs.append(int(m.group(1)))
        return (outs[1] - outs[0]) / calls


def ops(f: ca.Function) -> dict:
    """Counts of the SX algorithm's operations by kind (mul, add/sub, sin/cos, ...)."""
    names = {getattr(ca, k): k[3:] for k in dir(ca) if k.startswith("OP_")}
    out: dict = {}
    for i in range(f.n_instructions()):
        k = names.get(f.instruction_id(i), "?")
        out[k] = out.get(k, 0) + 1
    for k in ("CONST", "INPUT", "OUTPUT", "PARAMETER"):
        out.pop(k, None)
    return out
