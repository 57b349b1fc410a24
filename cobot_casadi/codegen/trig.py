"""The generated files' own sin and cos (no libm call): the C text and the rewrite that calls it."""
from __future__ import annotations

import re

# sin and cos of the joint angles without libm. Every generated function calls them once per
# joint, and glibc's sincos was most of FK's instructions (BENCHMARKS.md "Why the misses"); inlined,
# the shared range reduction of sin(x) and cos(x) is computed once. x = k·π/2 + r with
# k = round(2x/π), |r| <= π/4: Cody–Waite reduction with π/2 split so that k·p1 is exact (double:
# fdlibm's 33-bit p1 + tail, |k| < 2^20; float: three parts, p1 of 8 bits, |k| < 2^16), then the
# minimax polynomials of fdlibm's __kernel_sin/__kernel_cos on r: within 1 ulp of libm on joint
# ranges and 2 ulp up to 1e5 rad in double, 1.4 float ulp on joint ranges in float
# (tests/test_generated.py). Outside |x| < 1e6 rad, like for NaN, the result is NaN: the callers'
# finiteness checks report it.
_TRIG = r"""
/* sin/cos without libm (gen/emit.py): x = k*pi/2 + r, |r| <= pi/4, minimax polynomials on r;
 * always inlined where the compiler allows it, also at -Os */
#if defined(__GNUC__)
#define {p}_INLINE static inline __attribute__((always_inline))
#else
#define {p}_INLINE static inline
#endif
{p}_INLINE casadi_real {p}_sincos(casadi_real x, casadi_real *c_out) {{
  /* outside |x| < 1e6 rad (no joint angle is) the answer is NaN, as for NaN in: reported downstream
   * as a non-finite output, never a wrong number (x / 0 = inf, then r = inf - inf). Like the
   * rounding below, plain arithmetic (no branch, no libm call), so that gcc merges the sin and the
   * cos of one angle */
  const casadi_real xx = x / (casadi_real)(fabs(x) < (casadi_real)1e6);
  /* k = round(2x/pi): adding and removing 1.5 * 2^(mantissa bits) rounds to an integer */
  const casadi_real big = sizeof(casadi_real) < sizeof(double) ? (casadi_real)12582912.0 : (casadi_real)6755399441055744.0;
  const casadi_real k = (xx * (casadi_real)0.63661977236758134308 + big) - big;
  const casadi_real r = sizeof(casadi_real) < sizeof(double)
      ? ((xx - k * (casadi_real)1.5703125) - k * (casadi_real)4.837512969970703125e-4) - k * (casadi_real)7.549789954891882e-8
      : (xx - k * (casadi_real)1.57079632673412561417) - k * (casadi_real)6.07710050650619224932e-11;
  const casadi_real z = r * r;
  const casadi_real s = r + r * z * ((casadi_real)-1.66666666666666324348e-01 + z * ((casadi_real)8.33333333332248946124e-03
      + z * ((casadi_real)-1.98412698298579493134e-04 + z * ((casadi_real)2.75573137070700676789e-06
      + z * ((casadi_real)-2.50507602534068634195e-08 + z * (casadi_real)1.58969099521155010221e-10)))));
  const casadi_real c = (casadi_real)1 - (casadi_real)0.5 * z + z * z * ((casadi_real)4.16666666666666019037e-02
      + z * ((casadi_real)-1.38888888888741095749e-03 + z * ((casadi_real)2.48015872894767294178e-05
      + z * ((casadi_real)-2.75573143513906633035e-07 + z * ((casadi_real)2.08757232129817482790e-09
      + z * (casadi_real)-1.13596475577881948265e-11)))));
  switch (((k > (casadi_real)-1e7 && k < (casadi_real)1e7) ? (long)k : 0L) & 3) {{ /* inf, NaN: s, c are NaN */
    case 0: *c_out = c; return s;
    case 1: *c_out = -s; return c;
    case 2: *c_out = -c; return -s;
    default: *c_out = s; return -c;
  }}
}}
{p}_INLINE casadi_real {p}_sin(casadi_real x) {{ casadi_real c; return {p}_sincos(x, &c); }}
{p}_INLINE casadi_real {p}_cos(casadi_real x) {{ casadi_real c; {p}_sincos(x, &c); return c; }}
"""
_CALL = re.compile(r"=(sin|cos)\(")


def inline_trig(src: str, prefix: str) -> str:
    """`src` with every ``=sin(`` / ``=cos(`` calling the file's own static sin/cos (see _TRIG)."""
    if not _CALL.search(src):
        return src
    anchor = "#ifndef casadi_int"
    if anchor not in src:  # pragma: no cover - guards the post-processing against CasADi changes
        raise RuntimeError(f"unexpected CasADi output for {prefix}")
    src = src.replace(anchor, _TRIG.format(p=prefix).lstrip("\n") + "\n" + anchor, 1)
    return _CALL.sub(lambda m: f"={prefix}_{m.group(1)}(", src)
