"""``python -m bench.prototypes``: a measured change that would close the trig part of the target gaps.

Not used by the generator; it backs the figures quoted in BENCHMARKS.md ("Why the misses") and is
here for the owners of ``gen/`` to lift: :data:`INLINE_SINCOS`, a ``static inline`` sin/cos for
the generated C instead of glibc's ``sincos`` (Cody–Waite reduction by π/2 with fdlibm's two-part
constant, quadrant from ``nearbyint``, fdlibm's kernel polynomials on |r| <= π/4; ~1 ulp for
|x| < 2^20), applied here by post-processing the emitted C. Each function is generated, compiled
and counted with the bench's own harness and callgrind, with libm and with the helper, and the
outputs of both builds are compared.

(A link-frame Newton–Euler prototype measured here first is now ``cobot_casadi.dynamics``'s own
inverse dynamics, commit fc3eda8.)

>>> "a1=cobot_sin(a0)" in with_inline_sincos("a1=sin(a0);")
True
"""
from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from cobot_casadi.robot import Robot

from .harness import parse_header
from .measure import DEFAULT_BUILD_DIR, Config, RobotContext, Settings, count_harness, ours_harness, resolve_robot


INLINE_SINCOS = r"""
/* sin/cos without libm (bench/prototypes.py): x = k*pi/2 + r, |r| <= pi/4 (Cody-Waite, fdlibm's
 * pio2_1 + pio2_1t), fdlibm's __kernel_sin/__kernel_cos polynomials; ~1 ulp for |x| < 2^20. */
static inline void cobot_sincos(double x, double *s_out, double *c_out) {
  const double k = nearbyint(x * 6.36619772367581382433e-01);
  const double r = (x - k * 1.57079632673412561417e+00) - k * 6.07710050650619224932e-11;
  const double z = r * r;
  const double s = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03
                   + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06
                   + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
  const double c = 1.0 - 0.5 * z + z * z * (4.16666666666666019037e-02 + z * (-1.38888888888741095749e-03
                   + z * (2.48015872894767294178e-05 + z * (-2.75573143513906633035e-07
                   + z * (2.08757232129817482790e-09 + z * -1.13596475577881948265e-11)))));
  switch ((long)k & 3) {
    case 0: *s_out = s; *c_out = c; break;
    case 1: *s_out = c; *c_out = -s; break;
    case 2: *s_out = -s; *c_out = -c; break;
    default: *s_out = -c; *c_out = s; break;
  }
}
static inline double cobot_sin(double x) { double s, c; cobot_sincos(x, &s, &c); return s; }
static inline double cobot_cos(double x) { double s, c; cobot_sincos(x, &s, &c); return c; }
"""


def with_inline_sincos(src: str) -> str:
    """The generated C with every ``=sin(``/``=cos(`` calling the inline helper (gcc merges the
    two calls of one angle, as it merged sin and cos into sincos before)."""
    src = src.replace("#include <math.h>\n", "#include <math.h>\n" + INLINE_SINCOS, 1)
    return re.sub(r"=cos\(", "=cobot_cos(", re.sub(r"=sin\(", "=cobot_sin(", src))


def count_variant(robot: Robot, builders, build_dir: Path, inline_sincos: bool, cflags=("-O2",)):
    """({suffix: instructions per call}, {suffix: outputs at the harness's base inputs})."""
    from gen import emit

    from .scaling import _build, _index_entry

    fs, files = [], {}
    for b in builders:
        f = b(robot)
        src = emit.function_source(robot, f, b)
        if inline_sincos:
            src = with_inline_sincos(src)
        files[f"{f.name()}.c"] = src
        fs.append(_index_entry(f, b, src))
    files[f"{robot.name}.h"] = emit.index_header(robot, fs)
    header = build_dir / "src" / f"{robot.name}.h"
    cfg = Config(cc="gcc", cflags=tuple(cflags), build_dir=build_dir, cpu=None, seed=1, callgrind=True,
                 settings=Settings(repeats=1, target_ms=1.0, warmup_ms=1.0, callgrind_calls=200))
    build_dir.mkdir(parents=True, exist_ok=True)
    ctx = RobotContext(robot, build_dir / "src", header, parse_header(files[header.name]), build_dir, cfg,
                       lambda msg: None)
    _build(ctx, files, True)
    dump = subprocess.run([str(ctx.extra["binary"]), "dump"], check=True, capture_output=True, text=True).stdout
    outs = {line.split()[1][len(robot.name) + 1 :]: np.array(line.split()[2:], dtype=float)
            for line in dump.splitlines() if line.startswith("out ") and not line.split()[1].startswith("bench_")}
    return count_harness(ctx, ours_harness(ctx)), outs


def main(argv=None) -> int:
    from cobot_casadi.dynamics import build_gravity, build_inverse_dynamics, build_mass_matrix
    from cobot_casadi.kinematics import build_fk_jac

    ap = argparse.ArgumentParser(prog="python -m bench.prototypes", description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", action="append", help="robot (default: cobot7 and panda)")
    ap.add_argument("--cflags", default="-O2")
    args = ap.parse_args(argv)
    builders = [build_fk_jac, build_mass_matrix, build_gravity, build_inverse_dynamics]
    for name in args.robot or ["cobot7", "panda"]:
        robot = resolve_robot(name)
        base = DEFAULT_BUILD_DIR / "prototypes" / robot.name
        libm, outs = count_variant(robot, builders, base / "libm", False, args.cflags.split())
        inline, outs_i = count_variant(robot, builders, base / "inline", True, args.cflags.split())
        print(f"{robot.name}:")
        for suffix in libm:
            d = np.max(np.abs(outs_i[suffix] - outs[suffix])) / max(1.0, np.max(np.abs(outs[suffix])))
            print(f"  {suffix:18s} instructions: libm {libm[suffix]:7,.0f}   inline sincos {inline[suffix]:7,.0f}"
                  f"   (outputs differ by {d:.1e})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
