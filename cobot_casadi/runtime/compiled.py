"""One NumPy API over two backends: the CasADi Functions and the compiled generated C.

``Model(robot, backend="c")`` compiles the robot's generated C (the committed ``generated/<robot>/``
when it matches the robot file, else freshly generated into the cache) with the system C compiler
into a shared library in the cache (``$COBOT_CASADI_CACHE``, default ``~/.cache/cobot-casadi``) and
calls it through ctypes; ``backend="casadi"`` evaluates the CasADi Functions. Both return NumPy
arrays: vectors 1-D, matrices 2-D, scalars as float.

>>> import numpy as np
>>> from cobot_casadi.robot import load_robot
>>> robot = load_robot("cobot7")
>>> c, sx = Model(robot, "c"), Model(robot, "casadi")
>>> q = np.full(7, 0.4)
>>> bool(np.allclose(c.fk(q), sx.fk(q), atol=1e-12, rtol=0))
True
"""
from __future__ import annotations

import contextlib
import ctypes
import hashlib
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX
    fcntl = None

import casadi as ca
import numpy as np

from ..codegen.emit import write_robot
from ..robot import Robot
from ..robot.shipped import GENERATED_DIR
from ..symbolic.registry import FUNCTIONS, MATRIX_OUTPUTS, SCALAR_OUTPUTS, SUFFIXES

CC = os.environ.get("CC", "cc")
# Flags of the Python-side shared library (benchmarks print their own): each file compiled with
# CFLAGS_OBJECT (in parallel), then linked -shared.
CFLAGS_OBJECT = ("-O2", "-std=c99", "-fPIC")
CFLAGS = CFLAGS_OBJECT + ("-shared",)


def cache_dir() -> Path:
    d = Path(os.environ.get("COBOT_CASADI_CACHE", Path.home() / ".cache" / "cobot-casadi"))
    d.mkdir(parents=True, exist_ok=True)
    return d


class CompileError(RuntimeError):
    """The system C compiler rejected the generated code."""


def compile_shared(sources: list[Path], include_dirs: list[Path] = (), defines: tuple[str, ...] = (),
                   cflags: tuple[str, ...] = CFLAGS_OBJECT) -> Path:
    """Compile C sources into a shared library in the cache (each file with `cflags`, ``-fPIC`` added
    when missing, in parallel, then linked ``-shared``); reused while sources and flags match."""
    cflags = tuple(cflags) + (() if "-fPIC" in cflags else ("-fPIC",))
    h = hashlib.sha256()
    for part in (CC, *cflags, "-shared", *defines, *map(str, include_dirs)):
        h.update(part.encode() + b"\0")
    for src in sorted(sources):
        h.update(src.name.encode() + b"\0" + src.read_bytes())
    for d in include_dirs:
        for hdr in sorted(Path(d).glob("*.h")):
            h.update(hdr.name.encode() + b"\0" + hdr.read_bytes())
    out = cache_dir() / f"lib-{h.hexdigest()[:24]}.so"
    if out.exists():
        return out
    with _compile_lock(out):  # another process (a pytest -n worker) compiling the same library: wait for it
        if out.exists():
            return out
        return _compile_into(out, sources, include_dirs, defines, cflags)


@contextlib.contextmanager
def _compile_lock(out: Path):
    """An exclusive lock on `out`'s lock file (POSIX flock) while it is compiled: parallel processes
    that need the same library compile it once (the result is renamed into place either way)."""
    if fcntl is None:  # no flock here: each process compiles its own copy, renamed into place
        yield
        return
    with open(out.with_name(out.name + ".lock"), "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _compile_into(out: Path, sources: list[Path], include_dirs, defines, cflags) -> Path:
    flags = [*cflags, *(f"-D{d}" for d in defines), *(f"-I{d}" for d in include_dirs)]
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=".build-") as build:
        objects = [Path(build) / f"{k}-{src.stem}.o" for k, src in enumerate(sources)]

        def compile_one(job):  # one compiler process per file, as many at once as there are cores
            src, obj = job
            return subprocess.run([CC, *flags, "-c", str(src), "-o", str(obj)], capture_output=True, text=True)

        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            results = list(pool.map(compile_one, zip(sources, objects)))
        for res in results:
            if res.returncode != 0:
                raise CompileError(f"{CC} failed ({res.returncode}): {res.stderr.strip()[:2000]}")
        tmp = Path(build) / out.name
        res = subprocess.run([CC, *cflags, "-shared", "-o", str(tmp), *map(str, objects), "-lm"], capture_output=True, text=True)
        if res.returncode != 0:
            raise CompileError(f"{CC} failed to link ({res.returncode}): {res.stderr.strip()[:2000]}")
        os.replace(tmp, out)
    return out


def generator_fingerprint() -> str:
    """A hash of what the generated C depends on besides the model: the CasADi version and the
    source of the symbolic and codegen layers (a cached folder from another generator is not reused)."""
    h = hashlib.sha256(ca.__version__.encode())
    package = Path(__file__).resolve().parent.parent
    for layer in ("symbolic", "codegen"):
        for src in sorted((package / layer).glob("*.py")):
            h.update(src.name.encode() + b"\0" + src.read_bytes())
    return h.hexdigest()


def generated_sources(robot: Robot) -> Path:
    """Folder holding the robot's generated C: the committed one when it was generated from the
    same model (content hash in the index header), else one generated into the cache."""
    committed = GENERATED_DIR / robot.name
    header = committed / f"{robot.name}.h"
    if header.exists() and f'_MODEL_SHA256 "{robot.model_sha256}"' in header.read_text(encoding="utf-8"):
        return committed
    target = cache_dir() / "src" / f"{robot.name}-{robot.model_sha256[:16]}-{generator_fingerprint()[:12]}"
    # the folder's name carries the generator's fingerprint: a registry or emitter change is a new folder
    if not (target / robot.name / f"{robot.name}.h").exists():
        if header.exists():
            print(f"note: {committed} does not match {robot.source}; generating into the cache", file=sys.stderr)
        write_robot(robot, target, replace=False)  # parallel processes (pytest -n) may share the cache
    return target / robot.name


# casadi_real of a build -> (NumPy dtype, ctypes scalar)
REALS = {"double": (np.float64, ctypes.c_double), "float": (np.float32, ctypes.c_float)}


class CFunction:
    """A generated C function called through ctypes, with NumPy inputs and outputs.

    Buffers are allocated once: :meth:`raw` copies the inputs in, calls the C and returns the
    flat (column-major) output buffers themselves, the ~5 µs path for fixed-step loops — copy what
    must be kept. Calling the object returns shaped copies (vectors 1-D, 1x1 as float).
    """

    def __init__(self, lib: ctypes.CDLL, name: str, real: str = "double"):
        self.name = name
        dtype, scalar = REALS[real]
        ptr = ctypes.POINTER(scalar)
        self._f = getattr(lib, name)
        self._f.restype = ctypes.c_int
        self._f.argtypes = [ctypes.POINTER(ptr), ctypes.POINTER(ptr), ctypes.POINTER(ctypes.c_int), ptr, ctypes.c_int]
        sz = [ctypes.c_int() for _ in range(4)]
        getattr(lib, f"{name}_work")(*map(ctypes.byref, sz))
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (s.value for s in sz)
        self.in_shapes = self._shapes(lib, "in")
        self.out_shapes = self._shapes(lib, "out")
        name_out = getattr(lib, f"{name}_name_out")
        name_out.restype = ctypes.c_char_p
        self.out_names = [name_out(i).decode() for i in range(len(self.out_shapes))]
        self._ins = [np.zeros(r * c, dtype) for r, c in self.in_shapes]
        self._outs = [np.zeros(r * c, dtype) for r, c in self.out_shapes]
        self._arg = (ptr * max(self.sz_arg, 1))(*[a.ctypes.data_as(ptr) for a in self._ins])
        self._res = (ptr * max(self.sz_res, 1))(*[o.ctypes.data_as(ptr) for o in self._outs])
        self._iw = (ctypes.c_int * max(self.sz_iw, 1))()
        self._w = (scalar * max(self.sz_w, 1))()

    def _shapes(self, lib, kind: str) -> list[tuple[int, int]]:
        n = getattr(lib, f"{self.name}_n_{kind}")()
        spf = getattr(lib, f"{self.name}_sparsity_{kind}")
        spf.restype = ctypes.POINTER(ctypes.c_int)
        shapes = []
        for i in range(n):
            sp = spf(i)
            nrow, ncol = sp[0], sp[1]
            # CasADi's compressed pattern: [nrow, ncol, 1] marks a dense matrix, else colind, row follow
            nnz = nrow * ncol if sp[2] == 1 else sp[2 + ncol]
            if nnz != nrow * ncol:
                raise RuntimeError(f"{self.name}: {kind}put {i} is not dense ({nnz} of {nrow * ncol})")
            shapes.append((nrow, ncol))
        return shapes

    def raw(self, *args) -> list[np.ndarray]:
        """Evaluate; returns the internal flat output buffers (overwritten by the next call)."""
        if len(args) != len(self._ins):
            raise TypeError(f"{self.name} takes {len(self._ins)} inputs, got {len(args)}")
        for k, (buf, a) in enumerate(zip(self._ins, args)):
            a = np.asarray(a, dtype=np.float64)  # a float build rounds the inputs to float here
            if a.size != buf.size:
                r, c = self.in_shapes[k]
                raise ValueError(f"{self.name}: input {k} needs {r}x{c} values, got shape {a.shape}")
            buf[:] = a.reshape(-1, order="F") if a.ndim > 1 else a
        if self._f(self._arg, self._res, self._iw, self._w, 0) != 0:
            raise RuntimeError(f"{self.name} returned a non-zero status")
        return self._outs

    def __call__(self, *args):
        outs = self.raw(*args)
        shaped = [_shape_out(o.reshape(s, order="F").astype(np.float64), nm) for o, s, nm in zip(outs, self.out_shapes, self.out_names)]
        return shaped[0] if len(shaped) == 1 else tuple(shaped)


def _shape_out(a: np.ndarray, name: str):
    """An output as the Python API returns it, by its name (registry.MATRIX_OUTPUTS, SCALAR_OUTPUTS):
    matrices 2-D, scalars float, everything else a 1-D vector, whatever the robot's joint count."""
    if name in MATRIX_OUTPUTS:
        return a
    if name in SCALAR_OUTPUTS:
        if a.size != 1:
            raise RuntimeError(f"output {name!r} is registered as a scalar but has shape {a.shape}")
        return float(a.reshape(-1)[0])
    if a.ndim == 2 and a.shape[1] != 1:
        raise RuntimeError(f"output {name!r} is not registered as a matrix but has shape {a.shape}")
    return a.reshape(-1).copy()


class SXFunction:
    """A CasADi Function with the same NumPy-in, NumPy-out interface as CFunction."""

    def __init__(self, f: ca.Function):
        self.name = f.name()
        self.function = f
        self.in_shapes = [f.size_in(i) for i in range(f.n_in())]
        self.out_shapes = [f.size_out(i) for i in range(f.n_out())]
        self.out_names = f.name_out()

    def __call__(self, *args):
        ins = [np.asarray(a, dtype=np.float64).reshape(s, order="F") for a, s in zip(args, self.in_shapes)]
        res = self.function(*ins)
        res = res if isinstance(res, tuple) else (res,)
        shaped = [_shape_out(np.array(r), nm) for r, nm in zip(res, self.out_names)]
        return shaped[0] if len(shaped) == 1 else tuple(shaped)


class Model:
    """The registered functions of one robot (see :mod:`cobot_casadi.symbolic.registry`), called by suffix:
    ``model.fk_jac(q) -> (T, J)``, ``model.mass(q) -> M`` ...

    For the C backend, `cflags` are the compiler flags of every file (default :data:`CFLAGS_OBJECT`)
    and `real` the build's ``casadi_real`` ("float": ``-Dcasadi_real=float``, inputs rounded to float,
    outputs returned as float64 arrays of float values)."""

    def __init__(self, robot: Robot, backend: str = "c", cflags: tuple[str, ...] = CFLAGS_OBJECT, real: str = "double"):
        if backend not in ("c", "casadi"):
            raise ValueError(f"backend must be 'c' or 'casadi', got {backend!r}")
        if real not in REALS:
            raise ValueError(f"real must be one of {tuple(REALS)}, got {real!r}")
        self.robot = robot
        self.backend = backend
        self.real = real
        if backend == "c":
            src = generated_sources(robot)
            defines = ("casadi_real=float",) if real == "float" else ()
            self.library_path = compile_shared(sorted(src.glob("*.c")), defines=defines, cflags=tuple(cflags))
            self._lib = ctypes.CDLL(str(self.library_path))
            self.functions = {s: CFunction(self._lib, f"{robot.name}_{s}", real) for s in SUFFIXES}
        else:
            self.functions = {s: SXFunction(b(robot)) for s, b in FUNCTIONS}

    def raw(self, suffix: str):
        """The raw evaluator of a compiled function (:meth:`CFunction.raw`): the ~5 µs path for
        fixed-step loops, returning the flat output buffers themselves."""
        if self.backend != "c":
            raise ValueError("raw evaluators exist for the compiled C backend only")
        return self.functions[suffix].raw

    def __getattr__(self, name: str):
        functions = self.__dict__.get("functions", {})
        if name in functions:
            return functions[name]
        raise AttributeError(f"{type(self).__name__} has no function {name!r}; registered: {', '.join(SUFFIXES)}")
