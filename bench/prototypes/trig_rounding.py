"""The files' own sin/cos with k = round(2x/π) taken another way: by adding and removing 1.5·2⁵²
(round-to-nearest, no integer conversion; k mod 4 from the sum's low mantissa bits) and NaN for
|x| ≥ 1e6 flowing through the arithmetic, instead of the conversions (long)(t + 2²⁰ + ½) − 2²⁰ and
the final NaN branch. Tried for FK+J (about half of it is its 7 sin/cos pairs); not adopted.

``python -m bench.prototypes.trig_rounding [--cflags='-O3']`` builds both from the helper in
``generated/panda/panda_fk_jac.c`` (what the generator writes), prints the instructions of a function
of 7 angles returning every sin and cos (callgrind, 1,000 calls; the loop alone measured too), and
the largest difference from libm over 400,000 seeded angles in |x| < 1e5 (ulps; the range the README
states for the files' trig), and on how many angles the two differ.
Measured (gcc 12.2, -O3): 481 against 486 instructions per 7 pairs (the conversion is three
instructions, the bit extraction as many), both within 1 ulp of libm: no gain.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "generated" / "panda" / "panda_fk_jac.c"

NEW_ROUNDING = '''  /* NaN for NaN, +-inf and |x| >= 1e6 (it then flows through the arithmetic); double: k = round(t)
   * by adding and removing 1.5 * 2^52 (no conversion), k mod 4 from the sum's low mantissa bits */
  const casadi_real xi = (x < (casadi_real)1e6 && x > (casadi_real)-1e6) ? x : (casadi_real)NAN;
  const casadi_real t = xi * (casadi_real)0.63661977236758134308;
  union { double d; unsigned long long u; } shifted;
  long k;
  casadi_real kf;
  if (sizeof(casadi_real) < sizeof(double)) {
    k = (long)(t < (casadi_real)0 ? t - (casadi_real)0.5 : t + (casadi_real)0.5);
    kf = (casadi_real)k;
  } else {
    shifted.d = (double)t + 6755399441055744.0;
    new_KEEP(shifted.d);
    kf = (casadi_real)(shifted.d - 6755399441055744.0);
    k = (long)(shifted.u & 3u);
  }
'''

HARNESS = r'''
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#define casadi_real double
#define old_INLINE static inline __attribute__((always_inline))
#define new_INLINE static inline __attribute__((always_inline))
#include "old.h"
#include "new.h"
__attribute__((noinline)) void f_old(const double *q, double *o) { for (int i = 0; i < 7; ++i) { double c; o[i] = old_sincos(q[i], &c); o[7 + i] = c; } }
__attribute__((noinline)) void f_new(const double *q, double *o) { for (int i = 0; i < 7; ++i) { double c; o[i] = new_sincos(q[i], &c); o[7 + i] = c; } }
__attribute__((noinline)) void f_loop(const double *q, double *o) { for (int i = 0; i < 7; ++i) { o[i] = q[i]; o[7 + i] = q[i]; } }
static double ulps(double a, double b) { if (a == b) return 0; return fabs(a - b) / (nextafter(fabs(b), INFINITY) - fabs(b)); }
int main(int argc, char **argv) {
  int mode = atoi(argv[1]); long n = atol(argv[2]);
  double q[7] = {0.3, 2.2, -0.4, 2.0, 0.5, 1.9, -0.6}, o[14], acc = 0;
  if (mode == 3) {
    double worst_old = 0, worst_new = 0; long differ = 0; srand(1);
    for (long i = 0; i < n; ++i) {
      double u = 2.0 * rand() / RAND_MAX - 1.0, x = i % 3 == 0 ? u * 1e5 : i % 3 == 1 ? u * 7.0 : u * 100.0;
      double co, cn, so = old_sincos(x, &co), sn = new_sincos(x, &cn);
      worst_old = fmax(worst_old, fmax(ulps(so, sin(x)), ulps(co, cos(x))));
      worst_new = fmax(worst_new, fmax(ulps(sn, sin(x)), ulps(cn, cos(x))));
      differ += so != sn || co != cn;
    }
    printf("largest difference from libm: %.2f ulp (conversion), %.2f ulp (1.5*2^52); %ld of %ld angles differ\n",
           worst_old, worst_new, differ, n);
    return 0;
  }
  void (*f)(const double *, double *) = mode == 0 ? f_old : mode == 1 ? f_new : f_loop;
  for (long i = 0; i < n; ++i) { f(q, o); acc += o[3]; q[0] += 1e-9; }
  printf("%g\n", acc);
  return 0;
}
'''


def helpers() -> tuple[str, str]:
    """(the generator's sin/cos helper renamed old_*, the variant renamed new_*)."""
    src = SOURCE.read_text(encoding="utf-8")
    start = src.index("#if defined(__has_builtin)")
    end = src.index("\n", src.index("panda_fk_jac_INLINE casadi_real panda_fk_jac_cossin")) + 1
    old = src[start:end].replace("panda_fk_jac_", "old_")
    new = old.replace("old_", "new_")
    a = new.index("  /* 0 for NaN, +-inf")
    b = new.index("  casadi_real r, z, sp, cp, w, d, e, s, c;")
    new = new[:a] + NEW_ROUNDING + new[b:]
    new = new.replace("  if (!ok) { *c_out = (casadi_real)NAN; return (casadi_real)NAN; }\n", "")
    return old, new


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cflags", default="-O3")
    a = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind not found")
    old, new = helpers()
    with tempfile.TemporaryDirectory(prefix="trig-rounding-") as tmp:
        d = Path(tmp)
        (d / "old.h").write_text(old)
        (d / "new.h").write_text(new)
        (d / "t.c").write_text(HARNESS)
        subprocess.run(["gcc", *a.cflags.split(), "-std=c99", "-o", str(d / "t"), str(d / "t.c"), "-lm"], check=True)
        for mode, name in ((0, "conversion (as generated)"), (1, "1.5*2^52 rounding"), (2, "the loop alone")):
            out = d / f"cg.{mode}"
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(d / "t"), str(mode), "1000"],
                           check=True, capture_output=True)
            report = subprocess.run(["callgrind_annotate", str(out)], check=True, capture_output=True, text=True).stdout
            m = re.search(r"^\s*([\d,]+) .*f_(old|new|loop) ", report, re.M)
            print(f"{name}: {int(m.group(1).replace(',', '')) / 1000:.0f} instructions per call of 7 sin/cos pairs ({a.cflags})")
        print(subprocess.run([str(d / "t"), "3", "400000"], check=True, capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
