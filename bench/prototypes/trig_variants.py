"""The files' own sin/cos in three other shapes, measured in the whole generated functions whose
targets are missed (FK+J: about half of it is its 7 sin/cos pairs; M, g, τ, C, fd: 7 pairs each).
Tried for FK+J's natural target (≤ 869 / 815 instructions, cobot7 / panda); not adopted.

* ``simd``: the sine's and the cosine's polynomials of one angle side by side in one SSE2 register
  (a GNU C vector of two doubles, ``__SSE2__`` only, the scalar code elsewhere): the same operations
  in the same order on each lane, so the same bits (checked below: 0 angles differ), 10 packed
  multiply-adds for 20 scalar ones. In a loop of 7 angles alone (measured by hand with callgrind)
  it took 431 instructions against 490; inside the functions the packing and unpacking around the
  polynomials and the compiler's choice of registers take nearly all of it back.
* ``short`` / ``shorter``: each polynomial one / two terms shorter (sine r + r z P(z), cosine
  1 − z/2 + z² Q(z), z = r², with 5 / 4 coefficients each instead of fdlibm's 6), refitted on
  |r| ≤ π/4 by Lawson's reweighted least squares (:func:`fit`; this fit's largest relative error:
  sine 5.2e-15 / 5.2e-12, cosine 1.0e-16 / 1.2e-13): two multiply-adds fewer per angle and term.
  They show what a shorter kernel buys and what accuracy it costs.

``python -m bench.prototypes.trig_variants [--robot R ...] [--variant V ...]`` generates every
function of each robot with each variant's helper (the generator itself, ``codegen.trig._TRIG``
patched in memory), counts the functions of the missed targets through the bench's harness
(callgrind, gcc -O3, as ``python -m bench --no-pinocchio``), and measures the accuracy: the helper
against libm over 400,000 seeded angles (|x| < 7 rad and < 1e5 rad) and the C of every function
against its CasADi Function on ``validate``'s 100 seeded states (relative to max(1, |value|), as
``validate``). Measured on this commit (gcc 12.2, -O3; 1.5 min for both robots):

    instructions per call (-O3)    shipped     simd    short  shorter
    cobot7 fk_jac                      911      903      886      858
    cobot7 mass                        916      888      900      878
    cobot7 gravity                     444      451      424      406
    cobot7 inverse_dynamics          1,210    1,174    1,201    1,167
    cobot7 forward_dynamics          2,140    2,119    2,121    2,090
    cobot7 coriolis                  2,664    2,662    2,653    2,627
    panda fk_jac                       870      864      845      817
    panda mass                       1,182    1,151    1,178    1,157
    panda gravity                      557      578      534      511
    panda inverse_dynamics           1,719    1,693    1,693    1,682
    panda forward_dynamics           2,853    2,844    2,829    2,806
    panda coriolis                   3,634    3,597    3,607    3,576
    helper vs libm (ulp)              1.00     1.00    39.00   42,209
    angles unlike shipped (of 4e5)       0        0  391,764  399,756
    C vs CasADi, worst own-trig    1.5e-14  1.5e-14  2.3e-13  1.6e-10   (cobot7)
                                   3.1e-14  3.1e-14  2.9e-13  4.0e-10   (panda)

``simd`` moves each function by -37 to +21 instructions (the same bits) and closes none of the
missed targets (FK+J 903 / 864 against 869 / 815; panda's τ 1,693, M 1,151, fd 2,844 against
1,364, 997, 2,718); a GNU C path beside the scalar one is not worth that. ``short`` leaves FK+J 17 /
30 instructions from the targets at 39 times the error and breaks the accuracy target (C vs CasADi
≤ 1e-13: 2.3e-13 / 2.9e-13). ``shorter`` (4 coefficients each: the sine within 5e-12, the cosine
within 1.2e-13) is what the natural FK+J target asks of the trig: cobot7's 858 meets its 869,
panda's 817 still misses its 815, at 4e-10 from CasADi.
"""
from __future__ import annotations

import argparse
import math
import subprocess
import tempfile
from pathlib import Path
from unittest import mock

import numpy as np

from bench import measure as bm
from cobot_casadi.analysis import validation
from cobot_casadi.codegen import trig
from cobot_casadi.codegen.emit import write_robot
from cobot_casadi.runtime import compiled
from cobot_casadi.symbolic.registry import FUNCTIONS, LIBM_TRIG

COUNTED = ("fk_jac", "mass", "gravity", "inverse_dynamics", "forward_dynamics", "coriolis")
REDUCED_RANGE = math.pi / 4  # |r| after the reduction x = k pi/2 + r

_SCALAR_POLYS = """    sp = r * z * ((casadi_real)-1.66666666666666324348e-01 + z * ((casadi_real)8.33333333332248946124e-03
        + z * ((casadi_real)-1.98412698298579493134e-04 + z * ((casadi_real)2.75573137070700676789e-06
        + z * ((casadi_real)-2.50507602534068634195e-08 + z * (casadi_real)1.58969099521155010221e-10)))));
    cp = z * z * ((casadi_real)4.16666666666666019037e-02 + z * ((casadi_real)-1.38888888888741095749e-03
        + z * ((casadi_real)2.48015872894767294178e-05 + z * ((casadi_real)-2.75573143513906633035e-07
        + z * ((casadi_real)2.08757232129817482790e-09 + z * (casadi_real)-1.13596475577881948265e-11)))));
"""
_SIN = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
        2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_COS = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
        -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


def _horner(var: str, coeffs) -> str:
    out = f"(casadi_real){coeffs[-1]!r}"
    for c in reversed(coeffs[:-1]):
        out = f"((casadi_real){c!r} + {var} * {out})"
    return out


def _simd_polys() -> str:
    steps = "".join(f"      pq = pq * zz + ({{p}}_V2){{{{{s!r}, {c!r}}}}};\n" for s, c in zip(reversed(_SIN[:-1]), reversed(_COS[:-1])))
    return ("#if defined(__GNUC__) && defined(__SSE2__)\n"
            "    {{ /* lane 0 the sine's polynomial, lane 1 the cosine's, Horner's steps two at a time */\n"
            "      typedef double {p}_V2 __attribute__((vector_size(16)));\n"
            "      const {p}_V2 zz = {{(double)z, (double)z}};\n"
            f"      {{p}}_V2 pq = {{{{{_SIN[-1]!r}, {_COS[-1]!r}}}}};\n"
            + steps +
            "      pq = ({p}_V2){{(double)(r * z), (double)(z * z)}} * pq;\n"
            "      {p}_ORDER(pq);\n"
            "      sp = (casadi_real)pq[0];\n"
            "      cp = (casadi_real)pq[1];\n"
            "    }}\n#else\n" + _SCALAR_POLYS + "#endif\n")


def fit(n_coeffs: int, kind: str, nodes: int = 400, iterations: int = 40) -> tuple[tuple[float, ...], float]:
    """Coefficients of P (sine: sin r = r + r z P(z)) or Q (cosine: cos r = 1 − z/2 + z² Q(z)), z = r²,
    near-minimax in the relative error on |r| ≤ π/4 (Lawson's iteration on Chebyshev nodes in z; P and
    Q by their Taylor series, 20 terms, far below double rounding there), and that error."""
    zmax = REDUCED_RANGE ** 2
    z = zmax * (1 - np.cos(np.pi * (np.arange(nodes) + 0.5) / nodes)) / 2
    r = np.sqrt(z)
    k = np.arange(20)
    if kind == "sin":  # (sin r − r) / r³ = Σ (−1)^(k+1) z^k / (2k+3)!
        g = sum((-1.0) ** (j + 1) * z ** j / math.factorial(2 * j + 3) for j in k)
        scale = r ** 3 / np.sin(r)  # an error in P times this is relative to sin r
    else:  # (cos r − 1 + z/2) / z² = Σ (−1)^k z^k / (2k+4)!
        g = sum((-1.0) ** j * z ** j / math.factorial(2 * j + 4) for j in k)
        scale = z ** 2 / np.cos(r)
    a = np.vander(z / zmax, n_coeffs, increasing=True) * scale[:, None]  # in z / zmax in [0, 1]: well conditioned
    b = g * scale
    w = np.full(nodes, 1.0 / nodes)
    for _ in range(iterations):
        c, *_ = np.linalg.lstsq(a * np.sqrt(w)[:, None], b * np.sqrt(w), rcond=None)
        w = w * np.abs(a @ c - b)
        w /= w.sum()
    return tuple(float(v / zmax ** j) for j, v in enumerate(c)), float(np.max(np.abs(a @ c - b)))


def _shorter_polys(n_coeffs: int):
    def make() -> str:
        sin_c, _ = fit(n_coeffs, "sin")
        cos_c, _ = fit(n_coeffs, "cos")
        return (f"    sp = r * z * {_horner('z', sin_c)};\n"
                f"    cp = z * z * {_horner('z', cos_c)};\n")
    return make


VARIANTS = {"shipped": None, "simd": _simd_polys, "short": _shorter_polys(5), "shorter": _shorter_polys(4)}


def template(variant: str) -> str:
    """The generator's sin/cos template (``trig._TRIG``) with `variant`'s double-precision polynomials."""
    make = VARIANTS[variant]
    if make is None:
        return trig._TRIG
    if trig._TRIG.count(_SCALAR_POLYS) != 1:
        raise RuntimeError("the generator's sin/cos template changed: update this prototype")
    return trig._TRIG.replace(_SCALAR_POLYS, make())


_ULP_HARNESS = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#define casadi_real double
#define v_INLINE static inline __attribute__((always_inline))
#define s_INLINE static inline __attribute__((always_inline))
#include "helper.h"
#include "shipped.h"
static double ulps(double a, double b) { if (a == b) return 0; return fabs(a - b) / (nextafter(fabs(b), INFINITY) - fabs(b)); }
int main(void) {
  double worst = 0; long differ = 0; srand(1);
  for (long i = 0; i < 400000; ++i) {
    double u = 2.0 * rand() / RAND_MAX - 1.0, x = i % 2 ? u * 7.0 : u * 1e5, c, s = v_sincos(x, &c), c0, s0 = s_sincos(x, &c0);
    worst = fmax(worst, fmax(ulps(s, sin(x)), ulps(c, cos(x))));
    differ += s != s0 || c != c0;
  }
  printf("%.2f %ld\n", worst, differ);
  return 0;
}
"""


def _helper(src: str, prefix: str, new_prefix: str) -> str:
    start = src.index("#if defined(__has_builtin)")
    end = src.index("\n", src.index(f"{prefix}_INLINE casadi_real {prefix}_cossin")) + 1
    return src[start:end].replace(f"{prefix}_", new_prefix)


def helper_ulps(src: str, shipped: str, prefix: str, workdir: Path) -> tuple[float, int]:
    """The largest difference in ulp of a file's sin/cos from libm's over 400,000 seeded angles, and
    on how many of them it differs from the shipped helper's (`shipped`: a shipped file's source)."""
    (workdir / "helper.h").write_text(_helper(src, prefix, "v_"))
    (workdir / "shipped.h").write_text(_helper(shipped, prefix, "s_"))
    (workdir / "ulp.c").write_text(_ULP_HARNESS)
    subprocess.run(["gcc", "-O2", "-std=c99", "-o", str(workdir / "ulp"), str(workdir / "ulp.c"), "-lm"], check=True)
    worst, differ = subprocess.run([str(workdir / "ulp")], check=True, capture_output=True, text=True).stdout.split()
    return float(worst), int(differ)


def measure(robot_name: str, variant: str, workdir: Path) -> dict:
    robot = bm.resolve_robot(robot_name)
    out = workdir / variant
    with mock.patch.object(trig, "_TRIG", template(variant)):
        write_robot(robot, out)
    src_dir = out / robot.name
    saved = bm._sources_of
    try:
        bm._sources_of = lambda r: src_dir
        res = bm.run([robot_name], cflags=["-O3"], functions=list(COUNTED), implementations=["ours"],
                     build_dir=workdir / f"build-{variant}-{robot.name}", log=lambda m: None)
    finally:
        bm._sources_of = saved
    counts = {s: int(res[robot.name][s]["ours_instructions"]) for s in COUNTED}
    with mock.patch.object(compiled, "generated_sources", lambda r: src_dir):
        c = compiled.Model(robot, "c")
    sx = compiled.Model(robot, "casadi")
    own = [s for s, _ in FUNCTIONS if s not in LIBM_TRIG]
    c.functions = {s: c.functions[s] for s in own}
    states = validation.random_states(robot, 100)
    checks = validation.c_vs_casadi(robot, c, sx, states)
    worst = max(checks, key=lambda k: k.worst)
    name = f"{robot.name}_fk_jac"
    ulp, differ = helper_ulps((src_dir / f"{name}.c").read_text(), (compiled.GENERATED_DIR / robot.name / f"{name}.c").read_text(),
                              name, workdir)
    return {"counts": counts, "c_vs_casadi": worst.worst, "worst_function": worst.name, "ulp": ulp, "differ": differ}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", action="append", help="robot (default: cobot7 and panda); repeatable")
    ap.add_argument("--variant", action="append", choices=list(VARIANTS), help="default: all; repeatable")
    a = ap.parse_args(argv)
    robots, variants = a.robot or ["cobot7", "panda"], a.variant or list(VARIANTS)
    for kind in ("sin", "cos"):
        for n in (4, 5):
            print(f"fit: {kind} with {n} coefficients on |r| <= pi/4: largest relative error {fit(n, kind)[1]:.2e}")
    results = {}
    with tempfile.TemporaryDirectory(prefix="trig-variants-") as tmp:
        for r in robots:
            for v in variants:
                print(f"measuring {r} {v} ...", flush=True)
                results[r, v] = measure(r, v, Path(tmp))
    print(f"\n{'instructions per call (-O3)':32s}" + "".join(f"{v:>12s}" for v in variants))
    for r in robots:
        for s in COUNTED:
            print(f"{r + ' ' + s:32s}" + "".join(f"{results[r, v]['counts'][s]:12,d}" for v in variants))
    for r in robots:
        print(f"{r + ' helper vs libm (ulp)':32s}" + "".join(f"{results[r, v]['ulp']:12.2f}" for v in variants))
        print(f"{r + ' angles unlike shipped (of 4e5)':32s}" + "".join(f"{results[r, v]['differ']:12,d}" for v in variants))
        print(f"{r + ' C vs CasADi, worst own-trig':32s}" + "".join(f"{results[r, v]['c_vs_casadi']:12.1e}" for v in variants))
        for v in variants:
            print(f"  {r} {v}: worst {results[r, v]['worst_function']}")


if __name__ == "__main__":
    main()
