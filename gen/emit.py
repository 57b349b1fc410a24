"""Emit dependency-free C for one robot: a file per function, named after what it returns, and an
index header listing every function's inputs/outputs, work sizes and provenance.

The only place C is written. CasADi's code generator does the work; this module fixes the
options once, makes the output pass ``gcc -std=c99 -Wall -Wextra -Wpedantic -Werror`` (CasADi
leaves the ``iw``/``w``/``mem`` arguments unused, which ``-Wextra`` rejects) and adds the banner.
"""
from __future__ import annotations

import re
import shutil
import tempfile
from pathlib import Path

import casadi as ca

from cobot_casadi.functions import FUNCTIONS
from cobot_casadi.robot import ROBOTS_DIR, Robot

# Stated once: the generated code's options (see CasADi's CodeGenerator documentation).
CODEGEN_OPTIONS = {
    "with_header": False,  # one index header per robot instead
    "casadi_int": "int",
    "casadi_real": "double",  # overridable: compile with -Dcasadi_real=float for the float build
    "mex": False,
    "main": False,
    "verbose": False,
}

_ENTRY = re.compile(
    r"(static int casadi_f\d+\(const casadi_real\*\* arg, casadi_real\*\* res, casadi_int\* iw, casadi_real\* w, int mem\) \{\n)"
)
_RELEASE = re.compile(r"(void \w+_release\(int mem\) \{\n)")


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


def robot_label(robot: Robot) -> str:
    """The robot file as named in banners: relative to the repository for shipped robots."""
    src = Path(robot.source)
    try:
        return str(src.resolve().relative_to(ROBOTS_DIR.parent))
    except ValueError:
        return src.name


def _shape(sp: ca.Sparsity) -> str:
    return f"{sp.size1()}x{sp.size2()}"


def _doc(builder) -> list[str]:
    lines = (builder.__doc__ or "").strip().splitlines()
    para = []
    for line in lines:
        if not line.strip():
            break
        para.append(line.strip())
    return para


def _io_lines(f: ca.Function) -> list[str]:
    out = []
    for i in range(f.n_in()):
        out.append(f"  in  {i}: {f.name_in(i):10s} {_shape(f.sparsity_in(i)):>6s}  dense, column-major")
    for i in range(f.n_out()):
        out.append(f"  out {i}: {f.name_out(i):10s} {_shape(f.sparsity_out(i)):>6s}  dense, column-major")
    return out


def _banner(robot: Robot, lines: list[str]) -> str:
    body = [
        "GENERATED by `python -m gen` (cobot-casadi): do not edit; regenerate instead.",
        f"robot file: {robot_label(robot)}  sha256: {robot.source_sha256}",
        f"CasADi {ca.__version__}",
        *lines,
    ]
    return "/* " + "\n * ".join(body) + "\n */\n"


_WORK = re.compile(r"_work\(casadi_int \*sz_arg, casadi_int\* sz_res, casadi_int \*sz_iw, casadi_int \*sz_w\) \{\n"
                   r"  if \(sz_arg\) \*sz_arg = (\d+);\n  if \(sz_res\) \*sz_res = (\d+);\n"
                   r"  if \(sz_iw\) \*sz_iw = (\d+);\n  if \(sz_w\) \*sz_w = (\d+);")


def work_sizes(src: str) -> tuple[int, int, int, int]:
    """(sz_arg, sz_res, sz_iw, sz_w) exactly as the generated ``<f>_work()`` reports them (the
    generated code keeps its intermediates in local variables, so sz_w is often 0 where the
    CasADi Function's own VM needs more)."""
    m = _WORK.search(src)
    if m is None:  # pragma: no cover - guards against CasADi output changes
        raise RuntimeError("no _work() function in the generated source")
    return tuple(int(x) for x in m.groups())


def function_source(robot: Robot, f: ca.Function, builder) -> str:
    """C source of one Function, strict-C99 clean, with the banner and the builder's docstring."""
    cg = ca.CodeGenerator(f.name(), CODEGEN_OPTIONS)
    cg.add(f)
    src = cg.dump()
    src = _ENTRY.sub(r"\1  (void)iw; (void)w; (void)mem;\n", src)
    src = _RELEASE.sub(r"\1  (void)mem;\n", src)
    src = inline_trig(src, f.name())
    for name in ("casadi_f0",):
        if name not in src:  # pragma: no cover - guards the post-processing against CasADi changes
            raise RuntimeError(f"unexpected CasADi output for {f.name()}")
    return _banner(robot, [f"{f.name()}: " + " ".join(_doc(builder)), *_io_lines(f)]) + src


def index_header(robot: Robot, functions: list[tuple[ca.Function, object, tuple[int, int, int, int]]]) -> str:
    """``<robot>.h``: prototypes, shapes and work sizes of every generated function."""
    up = robot.name.upper()
    out = [
        _banner(robot, [f"Index of the generated functions of robot '{robot.name}' ({robot.n} joints, {robot.dh} DH)."]),
        f"#ifndef {up}_GENERATED_H",
        f"#define {up}_GENERATED_H",
        "",
        "#ifndef casadi_real",
        "#define casadi_real double",
        "#endif",
        "#ifndef casadi_int",
        "#define casadi_int int",
        "#endif",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        f"#define {up}_N {robot.n}",
        f'#define {up}_CASADI_VERSION "{ca.__version__}"',
        f'#define {up}_ROBOT_SHA256 "{robot.source_sha256}"  /* the robot file\'s bytes */',
        f'#define {up}_MODEL_SHA256 "{robot.model_sha256}"  /* the model it describes */',
        "",
        "/* Calling convention (CasADi): f(arg, res, iw, w, 0) with arg[i] -> input i, res[i] -> output i,",
        " * iw and w work arrays of at least <F>_SZ_IW ints and <F>_SZ_W reals (the figures <F>_work()",
        " * reports; pass a non-null pointer even when 0). Every array is dense and",
        " * column-major; the functions return 0. Units: m, rad, kg, N, N*m, seconds. */",
        "",
    ]
    for f, builder, (sz_arg, sz_res, sz_iw, sz_w) in functions:
        fu = f.name().upper()
        out.append("/* " + f"{f.name()}: " + "\n * ".join([" ".join(_doc(builder)), *_io_lines(f)]) + " */")
        out.append(f"#define {fu}_SZ_ARG {sz_arg}")
        out.append(f"#define {fu}_SZ_RES {sz_res}")
        out.append(f"#define {fu}_SZ_IW {sz_iw}")
        out.append(f"#define {fu}_SZ_W {sz_w}")
        for i in range(f.n_in()):
            out.append(f"#define {fu}_IN_{f.name_in(i).upper()} {i}  /* {_shape(f.sparsity_in(i))} */")
        for i in range(f.n_out()):
            out.append(f"#define {fu}_OUT_{f.name_out(i).upper()} {i}  /* {_shape(f.sparsity_out(i))} */")
        out.append(
            f"int {f.name()}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);"
        )
        out.append(f"int {f.name()}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w);")
        out.append("")
    out += ["#ifdef __cplusplus", "}", "#endif", "", f"#endif /* {up}_GENERATED_H */", ""]
    return "\n".join(out)


def robot_files(robot: Robot) -> dict[str, str]:
    """Every generated file of a robot: {file name: text}."""
    functions = []
    files = {}
    for suffix, builder in FUNCTIONS:
        f = builder(robot)
        src = function_source(robot, f, builder)
        functions.append((f, builder, work_sizes(src)))
        files[f"{f.name()}.c"] = src
    files[f"{robot.name}.h"] = index_header(robot, functions)
    return files


def write_robot(robot: Robot, out_dir: Path) -> Path:
    """Write `out_dir/<robot>/` atomically (a temporary folder renamed into place)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / robot.name
    files = robot_files(robot)
    tmp = Path(tempfile.mkdtemp(prefix=f".{robot.name}-", dir=out_dir))
    try:
        for name, text in files.items():
            (tmp / name).write_text(text, encoding="utf-8")
        if target.exists():
            old = target.with_name(f".{robot.name}-old")
            shutil.rmtree(old, ignore_errors=True)
            target.rename(old)
            tmp.rename(target)
            shutil.rmtree(old)
        else:
            tmp.rename(target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return target
