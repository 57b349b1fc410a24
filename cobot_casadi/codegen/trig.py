"""The generated files' own math: sin and cos without libm (right under every flag set a firmware
build uses), and the other math.h calls in the precision of ``casadi_real`` (no double arithmetic
in a float build, no standard name redefined).

CasADi writes each operation as one statement (``a3=sin(a2);``); :func:`inline_math` rewrites those
calls to static inline helpers that it inserts once per file:

* ``<f>_sin`` / ``<f>_cos`` (``trig="inline"``, the default): x = k·π/2 + r with k = round(2x/π) by an
  integer conversion and the quadrant from k (the former "add and remove 1.5·2^52" rounding is
  folded away by ``-ffast-math``/``-Ofast``/``-fassociative-math``), the Cody–Waite reduction kept
  from being regrouped by ``__builtin_assoc_barrier`` (gcc ≥ 12; an empty ``asm`` elsewhere when the
  compiler reassociates), then fdlibm's minimax kernels: within 1 ulp of libm on joint ranges, the
  same bits under every flag set without FMA contraction (tests/test_flags.py). NaN, ±inf and
  |x| ≥ 1e6 rad give NaN (with ``-ffinite-math-only`` the compiler may assume no NaN: finite inputs
  stay exact). ``trig="libm"`` calls the platform's sin/cos instead, ``"libm-double"`` only when
  casadi_real is double: the generator's default (``--trig auto``, ``emit.file_trig``) gives the
  IK functions and the forward dynamics' derivatives the latter (``registry.LIBM_TRIG``), as their
  solves amplify sin/cos's last bit and libm's reproduce CasADi's evaluation bit for bit;
  ``--trig libm`` gives every file libm's (for a vendor-optimised libm), ``--trig inline`` none.
* ``<f>_math_sqrt``, ``_atan2``, ``_tan``, ``_fabs`` (and ``_sin``, ``_cos`` with ``trig="libm"``): the
  float or the double function, chosen by ``sizeof(casadi_real)`` at compile time.
"""
from __future__ import annotations

import re

TRIG_MODES = ("auto", "inline", "libm")  # of the generator; each file gets one of FILE_TRIG (``emit.file_trig``)
TRIG_HELP = ("sin/cos: auto (default) = libm's in the IK functions and the forward dynamics' derivatives (bit for bit "
             "CasADi's evaluation; the files' own in a float build) and the files' own, right under -ffast-math, "
             "elsewhere; inline = the files' own everywhere; libm = the platform's everywhere")  # --trig of gen and generate
FILE_TRIG = ("inline", "libm", "libm-double")  # libm-double: libm's in double, the file's own in float


_INLINE = r"""
/* the file's own math helpers (cobot_casadi/codegen/trig.py): always inlined where the compiler allows it, also at -Os */
#if defined(__GNUC__)
#define {p}_INLINE static inline __attribute__((always_inline))
#else
#define {p}_INLINE static inline
#endif
"""

_TRIG = r"""
/* sin/cos without libm (cobot_casadi/codegen/trig.py): x = k*pi/2 + r, |r| <= pi/4, minimax polynomials on r.
 * Bit for bit the same results with -ffast-math, -Ofast or -fassociative-math as without (FMA
 * contraction, e.g. -march=native with -ffp-contract=fast, aside): k = round(2x/pi) comes from an
 * integer conversion (adding and removing 1.5*2^52 is folded away by reassociation), the quadrant
 * from the integer k, and {p}_KEEP stops the compiler from regrouping the exact steps of the
 * reduction (it would merge the parts of pi/2 into one constant), {p}_ORDER those of the polynomials.
 * NaN, +-inf and |x| >= 1e6 rad (no joint angle) give NaN, reported downstream as a non-finite
 * output, never a wrong number. -ffinite-math-only (part of -ffast-math) lets the compiler assume
 * that no NaN or inf occurs: finite x are unaffected; keeping NaN/inf out is then the caller's job.
 * The polynomial coefficients are fdlibm's __kernel_sin/__kernel_cos (float: the first four):
 * ====================================================
 * Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
 *
 * Developed at SunPro, a Sun Microsystems, Inc. business.
 * Permission to use, copy, modify, and distribute this
 * software is freely granted, provided that this notice
 * is preserved.
 * ====================================================
 */
/* {p}_KEEP(v): v is not reassociated with the arithmetic that uses it; no instruction. gcc >= 12:
 * __builtin_assoc_barrier. Other compilers need it only when they reassociate (-ffast-math,
 * -fassociative-math), and get an empty asm with v in a register (GNU C; the sin and the cos of one
 * angle are then no longer computed together). {p}_ORDER(v): the same where it is free
 * (__builtin_assoc_barrier), else nothing; it keeps the last bit the same under -ffast-math */
#if defined(__has_builtin)
#if __has_builtin(__builtin_assoc_barrier)
#define {p}_KEEP(v) ((v) = __builtin_assoc_barrier(v))
#define {p}_ORDER(v) {p}_KEEP(v)
#endif
#endif
#if defined({p}_KEEP)
#elif !defined(__FAST_MATH__) && !defined(__ASSOCIATIVE_MATH__)
#define {p}_KEEP(v) ((void)0)
#elif defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__)) && defined(__SSE2_MATH__)
#define {p}_KEEP(v) __asm__("" : "+x"(v))
#elif defined(__GNUC__) && defined(__arm__)
#define {p}_KEEP(v) __asm__("" : "+rw"(v))
#elif defined(__GNUC__) && defined(__aarch64__)
#define {p}_KEEP(v) __asm__("" : "+w"(v))
#elif defined(__GNUC__)
#define {p}_KEEP(v) __asm__("" : "+m"(v))
#else
#define {p}_KEEP(v) ((void)0)
#endif
#if !defined({p}_ORDER)
#define {p}_ORDER(v) ((void)0)
#endif
{p}_INLINE casadi_real {p}_sincos(casadi_real x, casadi_real *c_out) {{
  /* 0 for NaN, +-inf and |x| >= 1e6, where x is replaced by 0 so that the conversion stays in range */
  const int ok = (x < (casadi_real)1e6) & (x > (casadi_real)-1e6);
  const casadi_real xi = ok ? x : (casadi_real)0;
  const casadi_real t = xi * (casadi_real)0.63661977236758134308; /* 2x/pi, |t| < 636620 */
  /* k = round(t): double: floor(t + 0.5) as the truncation of t + 0.5 + 2^20 > 0, less 2^20 as an
   * integer (no branch; the sum's ulp 2^-32 moves k only where t is that close to a half-integer,
   * and |r| then exceeds pi/4 by < 4e-10); float (ulp 0.125 at 2^20): by the sign */
  const long k = sizeof(casadi_real) < sizeof(double)
      ? (long)(t < (casadi_real)0 ? t - (casadi_real)0.5 : t + (casadi_real)0.5)
      : (long)(t + (casadi_real)1048576.5) - 1048576L;
  const casadi_real kf = (casadi_real)k;
  casadi_real r, z, sp, cp, w, d, e, s, c;
  if (sizeof(casadi_real) < sizeof(double)) {{
    /* pi/2 = p1 (8 bits) + p2 (7 bits) + p3: k*p1 and k*p2 exact for |k| < 2^16 (|x| < 1e5) */
    casadi_real r1 = xi - kf * (casadi_real)1.5703125, r2;
    {p}_KEEP(r1);
    r2 = r1 - kf * (casadi_real)4.84466552734375e-4;
    {p}_KEEP(r2);
    r = r2 + kf * (casadi_real)6.39757843146071536466e-07;
    {p}_ORDER(r);
    z = r * r;
    sp = r * z * ((casadi_real)-1.66666666666666324348e-01 + z * ((casadi_real)8.33333333332248946124e-03
        + z * ((casadi_real)-1.98412698298579493134e-04 + z * (casadi_real)2.75573137070700676789e-06)));
    cp = z * z * ((casadi_real)4.16666666666666019037e-02 + z * ((casadi_real)-1.38888888888741095749e-03
        + z * ((casadi_real)2.48015872894767294178e-05 + z * (casadi_real)-2.75573143513906633035e-07)));
  }} else {{
    /* pi/2 = p1 (33 bits) + p2: k*p1 exact for |k| < 2^20 */
    casadi_real r1 = xi - kf * (casadi_real)1.57079632673412561417;
    {p}_KEEP(r1);
    r = r1 - kf * (casadi_real)6.07710050650619224932e-11;
    {p}_ORDER(r);
    z = r * r;
    sp = r * z * ((casadi_real)-1.66666666666666324348e-01 + z * ((casadi_real)8.33333333332248946124e-03
        + z * ((casadi_real)-1.98412698298579493134e-04 + z * ((casadi_real)2.75573137070700676789e-06
        + z * ((casadi_real)-2.50507602534068634195e-08 + z * (casadi_real)1.58969099521155010221e-10)))));
    cp = z * z * ((casadi_real)4.16666666666666019037e-02 + z * ((casadi_real)-1.38888888888741095749e-03
        + z * ((casadi_real)2.48015872894767294178e-05 + z * ((casadi_real)-2.75573143513906633035e-07
        + z * ((casadi_real)2.08757232129817482790e-09 + z * (casadi_real)-1.13596475577881948265e-11)))));
  }}
  {p}_ORDER(sp);
  {p}_ORDER(cp);
  w = (casadi_real)1 - (casadi_real)0.5 * z;
  {p}_ORDER(w);
  d = (casadi_real)1 - w; /* exact */
  {p}_ORDER(d);
  e = d - (casadi_real)0.5 * z; /* the rounding error of w (fdlibm's __kernel_cos) */
  {p}_ORDER(e);
  e = e + cp;
  {p}_ORDER(e);
  s = r + sp; /* sin(r) */
  c = w + e; /* cos(r) */
  if (!ok) {{ *c_out = (casadi_real)NAN; return (casadi_real)NAN; }}
  {{ /* the quadrant, k mod 4 (also for k < 0): bit 0 a quarter turn, (s, c) -> (c, -s), bit 1 a half turn */
    const unsigned long quadrant = (unsigned long)k;
    casadi_real s_k = (quadrant & 1u) ? c : s, c_k = (quadrant & 1u) ? -s : c;
    if (quadrant & 2u) {{ s_k = -s_k; c_k = -c_k; }}
    *c_out = c_k;
    return s_k;
  }}
}}
{p}_INLINE casadi_real {p}_sin(casadi_real x) {{ casadi_real c; return {p}_sincos(x, &c); }}
{p}_INLINE casadi_real {p}_cos(casadi_real x) {{ casadi_real c; {p}_sincos(x, &c); return c; }}
/* {p}_cossin(x, &s): cos x, and sin x into s (the generated code's first use of an angle is its cos) */
{p}_INLINE casadi_real {p}_cossin(casadi_real x, casadi_real *s_out) {{ casadi_real c; *s_out = {p}_sincos(x, &c); return c; }}
"""

_MATH_HEAD = r"""/* the math.h functions the generated code calls, in the precision of casadi_real (cobot_casadi/codegen/trig.py;
 * named {p}_math_*, apart from CasADi's own CASADI_PREFIX(...) helpers such as {p}_fabs):
 * for casadi_real = float the float versions (sqrtf, ...), not the double ones with a conversion
 * each way (software double on a single-precision FPU); sizeof is a compile-time constant */
"""

def _math_helper(name: str, float_branch: str | None = None) -> str:
    """The template of ``{p}_math_<name>``: libm's `name` in the precision of casadi_real (its float
    version for casadi_real = float, unless `float_branch` says otherwise); atan2 takes (y, x)."""
    args = ("y", "x") if name == "atan2" else ("x",)
    decl = ", ".join(f"casadi_real {a}" for a in args)
    in_float = float_branch or f"(casadi_real){name}f({', '.join(f'(float){a}' for a in args)})"
    in_double = f"(casadi_real){name}({', '.join(f'(double){a}' for a in args)})"
    return ("{p}_INLINE casadi_real {p}_math_" + name + "(" + decl + ") {{\n"
            "  return sizeof(casadi_real) < sizeof(double) ? " + in_float + " : " + in_double + ";\n}}\n")


_MATH = {name: _math_helper(name) for name in ("sqrt", "atan2", "tan", "fabs", "sin", "cos")}

# "libm-double": libm's sin/cos when casadi_real is double (where CasADi's own evaluation calls the
# same libm, the C reproduces it bit for bit), the file's own in a float build (no bit-identity to
# keep there: the float trig stays flag-proof and needs no libm sinf/cosf, ~5k instructions per QP
# tick on the Cortex-M4F with newlib's)
_BY_PRECISION = {name: _math_helper(name, float_branch="{p}_" + name + "(x)") for name in ("sin", "cos")}

_CALL = re.compile(r"=(sin|cos|tan|sqrt|atan2)\(")
_FABS_BODY = "  return fabs(x);\n"  # inside CasADi's casadi_fabs helper (its C99 branch)


def inline_math(src: str, prefix: str, trig: str = "inline") -> str:
    """`src` with every ``=sin(``, ``=cos(``, ``=tan(``, ``=sqrt(``, ``=atan2(`` and CasADi's
    casadi_fabs calling the file's own static inline helpers: sin/cos without libm (``trig="inline"``),
    libm's (``"libm"``) or libm's in double and the file's own in float (``"libm-double"``), the
    others in the precision of casadi_real."""
    if trig not in FILE_TRIG:
        raise ValueError(f"a file's trig must be one of {FILE_TRIG}, got {trig!r}")
    used = {m.group(1) for m in _CALL.finditer(src)}
    has_fabs = "casadi_real casadi_fabs(casadi_real x) {" in src
    if not used and not has_fabs:
        return src
    anchor = "#ifndef casadi_int"
    if anchor not in src:  # pragma: no cover - guards the post-processing against CasADi changes
        raise RuntimeError(f"unexpected CasADi output for {prefix}")
    own_trig = trig == "inline" and bool(used & {"sin", "cos"})
    by_precision = trig == "libm-double" and bool(used & {"sin", "cos"})
    parts = [_INLINE] + ([_TRIG] if own_trig or by_precision else [])
    wrapped = [n for n in ("sin", "cos") if n in used and not own_trig] + [n for n in ("sqrt", "atan2", "tan") if n in used]
    wrapped += ["fabs"] if has_fabs else []
    if wrapped:
        parts.append(_MATH_HEAD + "".join((_BY_PRECISION if by_precision and n in _BY_PRECISION else _MATH)[n] for n in wrapped))
    block = "".join(p.lstrip("\n") for p in parts).format(p=prefix)
    src = src.replace(anchor, block + "\n" + anchor, 1)
    src = _CALL.sub(lambda m: f"={prefix}_{m.group(1)}(" if own_trig and m.group(1) in ("sin", "cos")
                    else f"={prefix}_math_{m.group(1)}(", src)
    if own_trig:
        src = pair_sin_cos(src, prefix)
    if has_fabs:
        if src.count(_FABS_BODY) != 1:  # pragma: no cover - guards against CasADi changes
            raise RuntimeError(f"unexpected casadi_fabs in {prefix}")
        src = src.replace(_FABS_BODY, f"  return {prefix}_math_fabs(x);\n")
    return src


_FUNCTION = re.compile(r"^static int casadi_f\d+\(.*\) \{\n(?:.*\n)*?^\}\n", re.M)
_SIMPLE = re.compile(r"^  (?:(a\d+)=[^;]*;|if \(res\[\d+\]!=0\) res\[\d+\]\[\d+\]=[^;]*;)$")


def pair_sin_cos(src: str, prefix: str) -> str:
    """`src` (own trig) with one ``{prefix}_sincos`` per angle: CasADi writes sin(v) and cos(v) as two
    calls (``a1={prefix}_cos(a0);`` ... ``a0={prefix}_sin(a0);``), each of which the compiler inlines
    with its own quadrant selection. The first of the two becomes one call giving both, the second
    reads its saved result, where nothing between them writes v (only CasADi's plain assignments and
    output stores in between, else the pair is left as it is). The same values, bit for bit."""
    call = re.compile(r"^  (a\d+)=" + re.escape(prefix) + r"_(sin|cos)\((a\d+)\);$")

    def one(m: re.Match) -> str:
        lines = m.group(0).split("\n")
        temps = []
        for i, line in enumerate(lines):
            first = call.match(line)
            if not first:
                continue
            dst, kind, v = first.groups()
            for j in range(i + 1, len(lines)):
                second = call.match(lines[j])
                if second and second.group(3) == v:
                    if second.group(2) != kind:
                        t = f"{prefix}_t{len(temps)}"
                        temps.append(t)
                        helper = "sincos" if kind == "sin" else "cossin"
                        lines[i] = f"  {dst}={prefix}_{helper}({v}, &{t});"
                        lines[j] = f"  {second.group(1)}={t};"
                    break
                simple = _SIMPLE.match(lines[j])
                if not simple or simple.group(1) == v:
                    break
        if not temps:
            return m.group(0)
        head = lines[0] + "\n" + f"  casadi_real {', '.join(temps)};"
        return "\n".join([head] + lines[1:])

    return _FUNCTION.sub(one, src)
