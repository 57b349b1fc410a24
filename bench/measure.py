"""The benchmark: generation and compile time per robot, ns per call and instructions per call per
generated function. ``run()`` does it all and returns the results dict that ``results.json`` holds.

Results shape::

    {"robots": ["cobot7", ...],
     "cobot7": {"fk": {"ours_ns": .., "ours_ns_spread": {"min": .., "max": ..},
                       "ours_instructions": .., "ours_calls_per_repeat": .., "target_ns": ..}, ...},
     "build": {"cobot7": {"generation_s": .., "compile_s": .., "total_s": .., "target_s": 30.0}},
     "machine": {...}, "flags": "-O2", "settings": {...}}

Per-function figures come from the entries of ``IMPLEMENTATIONS``: each maps a robot to
``{suffix: {"ns", "ns_spread", "instructions", ...}}`` and its figures are stored with its name as
prefix (``ours_ns``...). A second implementation (e.g. Pinocchio, giving ``pinocchio_ns`` and
``pinocchio_instructions``) is one more entry; the report shows a column group per implementation.
"""
from __future__ import annotations

import os
import shlex
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from cobot_casadi.robot import ROBOTS_DIR, Robot, load_robot

from .harness import EMPTY, EMPTY_SOURCE, FunctionSpec, harness_source, parse_header
from .machine import machine_info

REPO = Path(__file__).resolve().parent.parent
GENERATED_DIR = REPO / "generated"
DEFAULT_BUILD_DIR = REPO / "build" / "bench"
DEFAULT_CFLAGS = ("-O2",)
# Added for the harness only (not for the generated code): binding every symbol at load keeps the
# dynamic linker's lazy binding of libm out of the first calls (and out of the instruction counts).
HARNESS_CFLAGS: tuple[str, ...] = ()
HARNESS_LDFLAGS = ("-Wl,-z,now", "-lm")

# The targets (cobot7): ns per call, and seconds to generate + compile one robot.
TARGETS_NS: dict[str, dict[str, float]] = {
    "cobot7": {"fk_jac": 150.0, "mass": 400.0, "gravity": 100.0, "coriolis": 1500.0, "inverse_dynamics": 500.0},
}
BUILD_TARGET_S = 30.0


@dataclass(frozen=True)
class Settings:
    repeats: int  # timed repeats per function; the median is reported
    target_ms: float  # wall time of one repeat (N is chosen for it)
    warmup_ms: float
    callgrind_calls: int  # calls per function under callgrind


FULL = Settings(repeats=15, target_ms=30.0, warmup_ms=100.0, callgrind_calls=1000)
QUICK = Settings(repeats=3, target_ms=1.0, warmup_ms=1.0, callgrind_calls=10)


@dataclass
class Config:
    cc: str
    cflags: tuple[str, ...]
    build_dir: Path
    cpu: int | None
    seed: int
    callgrind: bool
    settings: Settings
    pinning: str = ""


@dataclass
class RobotContext:
    """One robot being benchmarked: what the implementations need."""

    robot: Robot
    src_dir: Path  # the generated C benchmarked
    header: Path
    specs: list[FunctionSpec]
    build_dir: Path
    config: Config
    log: Callable[[str], None]
    extra: dict = field(default_factory=dict)  # filled by the build step (binary, inputs)

    def suffix(self, fn: str) -> str:
        return fn[len(self.robot.name) + 1 :]


class BenchError(RuntimeError):
    """The benchmark cannot run (missing robot, compiler error...)."""


def _log(msg: str) -> None:
    print(f"bench: {msg}", file=sys.stderr, flush=True)


def _run(cmd: list[str], log, cwd: Path | None = None, stderr_to=subprocess.PIPE) -> subprocess.CompletedProcess:
    """Run `cmd` (check=True, stdout captured); stderr captured unless `stderr_to` says where."""
    try:
        return subprocess.run(cmd, check=True, stdout=subprocess.PIPE, stderr=stderr_to, text=True, cwd=cwd)
    except subprocess.CalledProcessError as exc:
        log(f"command failed ({exc.returncode}): {shlex.join(cmd)}\n{(exc.stderr or '').strip()[:3000]}")
        raise


# ---- robots --------------------------------------------------------------------------------


def default_robot_names() -> list[str]:
    """Every robot with a folder (holding its index header) in generated/."""
    if not GENERATED_DIR.is_dir():
        return []
    return sorted(p.name for p in GENERATED_DIR.iterdir()
                  if p.is_dir() and not p.name.startswith(".") and (p / f"{p.name}.h").exists())


def resolve_robot(name: str) -> Robot:
    """A robot by name (``robots/<name>.toml``) or by the path of its robot file."""
    path = Path(name)
    if path.suffix != ".toml":
        path = ROBOTS_DIR / f"{name}.toml"
    if not path.exists():
        raise BenchError(f"no robot file for '{name}' (looked for {path})")
    return load_robot(path)


def _sources_of(robot: Robot) -> Path:
    from cobot_casadi.model import generated_sources  # the committed C when in sync, else the cache's

    return Path(generated_sources(robot))


# ---- generation and compilation (ours) -----------------------------------------------------


def time_generation(robot: Robot) -> float:
    """Seconds to build the robot's CasADi Functions and emit their C (``gen.emit.robot_files``)."""
    from gen.emit import robot_files

    t0 = time.perf_counter()
    robot_files(robot)
    return time.perf_counter() - t0


def build_ours(ctx: RobotContext) -> dict:
    """Compile the generated C (timed) and the harness; returns the build figures."""
    cfg, log = ctx.config, ctx.log
    obj_dir = ctx.build_dir / "obj"
    shutil.rmtree(obj_dir, ignore_errors=True)
    obj_dir.mkdir(parents=True)
    sources = sorted(ctx.src_dir.glob("*.c"))
    if not sources:
        raise BenchError(f"no generated .c files in {ctx.src_dir}")
    partial = False
    if ctx.extra.get("selected"):  # --function: compile only those functions' files (<function>.c)
        own = [p for p in sources if p.stem in {s.name for s in ctx.specs}]
        if len(own) == len(ctx.specs):
            sources, partial = own, True
    cmd = [cfg.cc, *cfg.cflags, "-c", *map(str, sources)]
    log(f"[{ctx.robot.name}] compiling {len(sources)} generated files: {cfg.cc} {' '.join(cfg.cflags)} -c ...")
    t0 = time.perf_counter()
    _run(cmd, log, cwd=obj_dir)
    compile_s = time.perf_counter() - t0
    objects = sorted(obj_dir.glob("*.o"))

    src, inputs, generic = harness_source(ctx.robot, ctx.header, ctx.specs, cfg.seed)
    harness_c = ctx.build_dir / "harness.c"
    harness_c.write_text(src, encoding="utf-8")
    harness_o = ctx.build_dir / "harness.o"
    empty_c, empty_o = ctx.build_dir / f"{EMPTY}.c", ctx.build_dir / f"{EMPTY}.o"
    empty_c.write_text(EMPTY_SOURCE, encoding="utf-8")
    binary = ctx.build_dir / "harness"
    _run([cfg.cc, *cfg.cflags, *HARNESS_CFLAGS, f"-I{ctx.src_dir}", "-c", str(harness_c), "-o", str(harness_o)], log)
    _run([cfg.cc, *cfg.cflags, "-c", str(empty_c), "-o", str(empty_o)], log)
    _run([cfg.cc, *cfg.cflags, "-o", str(binary), str(harness_o), str(empty_o), *map(str, objects), *HARNESS_LDFLAGS], log)
    listing = _run([str(binary), "list"], log).stdout.split("\n")
    ctx.extra.update(binary=binary, inputs=inputs, generic_inputs=generic, listing=listing)
    return {"compile_s": compile_s, "compile_command": " ".join([cfg.cc, *cfg.cflags, "-c"]) + f" <{len(sources)} .c files>",
            "n_files": len(sources), "partial": partial}


def verify_ours(ctx: RobotContext) -> bool:
    """The harness's outputs at its base inputs equal the CasADi Functions' (wiring check)."""
    try:
        import casadi as ca

        from cobot_casadi.functions import build_all

        functions = {f.name(): f for f in build_all(ctx.robot).values()}
    except Exception as exc:  # the registry may be mid-edit: a failed check is reported, not fatal
        ctx.log(f"[{ctx.robot.name}] note: cannot build the CasADi Functions to check the harness: {exc}")
        return False
    dump = _run([str(ctx.extra["binary"]), "dump"], ctx.log).stdout
    ok = True
    for line in dump.splitlines():
        _, name, *vals = line.split()
        spec = next((s for s in ctx.specs if s.name == name), None)
        f = functions.get(name)
        if f is None or spec is None:  # bench_empty, or a function the registry no longer has
            continue
        args = [ca.DM(v.reshape((io.rows, io.cols), order="F")) for v, io in zip(ctx.extra["inputs"][name], spec.inputs)]
        res = f(*args)
        res = res if isinstance(res, (tuple, list)) else [res]
        want = np.concatenate([np.array(r).reshape(-1, order="F") for r in res])
        have = np.array([float(v) for v in vals])
        if not np.isfinite(have).all():
            ctx.log(f"[{ctx.robot.name}] WARNING: {name}: non-finite outputs at the benchmark's inputs")
        if want.shape != have.shape or not np.allclose(have, want, rtol=1e-9, atol=1e-9):
            ctx.log(f"[{ctx.robot.name}] WARNING: {name}: the harness's outputs differ from the CasADi Function's")
            ok = False
    return ok


def _time_ours(ctx: RobotContext) -> dict[str, dict]:
    cfg, s = ctx.config, ctx.config.settings
    binary = ctx.extra["binary"]
    cmd = [str(binary), "time", str(s.repeats), repr(s.target_ms), repr(s.warmup_ms)]
    if cfg.cpu is not None and shutil.which("taskset"):
        cmd = ["taskset", "-c", str(cfg.cpu), *cmd, "-1"]
    else:
        cmd = [*cmd, str(cfg.cpu if cfg.cpu is not None else -1)]
    names = [spec.name for spec in ctx.specs] + [EMPTY]
    ctx.log(f"[{ctx.robot.name}] timing {len(names) - 1} functions ({s.repeats} repeats of ~{s.target_ms:g} ms, round-robin)")
    live = ctx.log is _log  # the harness's progress goes straight to our stderr, else through log
    res = _run([*cmd, *names], ctx.log, stderr_to=None if live else subprocess.PIPE)
    if not live:
        for line in (res.stderr or "").splitlines():
            ctx.log(line.removeprefix("bench: "))
    text = res.stdout
    out: dict[str, dict] = {}
    for line in text.splitlines():
        if not line.startswith("time "):
            continue
        _, name, n, *per = line.split()
        per_call = [float(x) for x in per]
        if name == EMPTY:
            ctx.extra["loop_overhead_ns"] = statistics.median(per_call)
            continue
        out[ctx.suffix(name)] = {
            "ns": statistics.median(per_call),
            "ns_spread": {"min": min(per_call), "max": max(per_call)},
            "calls_per_repeat": int(n),
            "repeats": len(per_call),
        }
    return out


def parse_callgrind(text: str, names: set[str]) -> dict[str, tuple[int, int]]:
    """{callee: (calls, inclusive Ir)} of the calls the harness makes to `names`, from a callgrind
    output file written with ``--compress-strings=no --compress-pos=no``.

    >>> parse_callgrind("fn=r_fk_loop\\n0 5\\ncfn=r_fk\\ncalls=10 0\\n0 1230\\n", {"r_fk"})
    {'r_fk': (10, 1230)}
    """
    out: dict[str, list[int]] = {}
    fn = cfn = None
    lines = iter(text.splitlines())
    for line in lines:
        if line.startswith("fn="):
            fn = line[3:].strip()
        elif line.startswith("cfn="):
            cfn = line[4:].strip()
        elif line.startswith("calls=") and cfn in names and fn not in names:
            calls = int(line[6:].split()[0])
            cost = next(lines).split()
            acc = out.setdefault(cfn, [0, 0])
            acc[0] += calls
            acc[1] += int(cost[1]) if len(cost) > 1 else 0
    return {k: (v[0], v[1]) for k, v in out.items()}


def _count_ours(ctx: RobotContext) -> dict[str, float]:
    """Instructions per call from one callgrind run of ``harness count K``: the inclusive cost
    (the function and what it calls, libm included) of the harness's calls to each function,
    divided by the number of calls. With the callgrind client requests (valgrind/callgrind.h) the
    warm-up calls are zeroed away and each function gets its own dump; without, they count too."""
    k = ctx.config.settings.callgrind_calls
    out_file = ctx.build_dir / "callgrind.out"
    names = [s.name for s in ctx.specs]
    ctx.log(f"[{ctx.robot.name}] callgrind: {k} calls of each of {len(names)} functions")
    for old in out_file.parent.glob(out_file.name + "*"):
        old.unlink()
    cmd = ["valgrind", "--tool=callgrind", "-q", "--compress-strings=no", "--compress-pos=no",
           f"--callgrind-out-file={out_file}", str(ctx.extra["binary"]), "count", str(k), *names]
    _run(cmd, ctx.log)
    totals: dict[str, list[int]] = {}
    for path in sorted(out_file.parent.glob(out_file.name + "*")):
        for name, (calls, cost) in parse_callgrind(path.read_text(encoding="utf-8", errors="replace"), set(names)).items():
            acc = totals.setdefault(name, [0, 0])
            acc[0] += calls
            acc[1] += cost
    return {ctx.suffix(n): cost / calls for n, (calls, cost) in totals.items() if calls}


def measure_ours(ctx: RobotContext) -> dict[str, dict]:
    """Our generated C: median ns per call (pinned tight loop) and callgrind instructions per call."""
    figures = _time_ours(ctx)
    counts: dict[str, float] = {}
    if ctx.config.callgrind:
        if shutil.which("valgrind") is None:
            ctx.log("note: valgrind not found: no instruction counts")
        else:
            try:
                counts = _count_ours(ctx)
            except subprocess.CalledProcessError:
                ctx.log("note: callgrind failed (SIGILL means code valgrind cannot decode, e.g. AVX-512 from -march=native): "
                        "no instruction counts")
    generic = ctx.extra.get("generic_inputs", {})
    for suffix, fig in figures.items():
        fig["instructions"] = counts.get(suffix)
        names = generic.get(f"{ctx.robot.name}_{suffix}")
        if names:
            fig["generic_inputs"] = names
    return figures


# name -> measure(ctx) -> {suffix: {"ns", "ns_spread", "instructions", ...}}
IMPLEMENTATIONS: dict[str, Callable[[RobotContext], dict[str, dict]]] = {"ours": measure_ours}


# ---- the benchmark -------------------------------------------------------------------------


def _default_cpu() -> int | None:
    try:
        allowed = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None
    if not allowed:
        return None
    return 1 if 1 in allowed else allowed[-1]


def run(robots: list[str] | None = None, quick: bool = False, *, cflags: list[str] | tuple[str, ...] | None = None,
        cc: str | None = None, build_dir: str | Path | None = None, cpu: int | None = -2,
        functions: list[str] | None = None, seed: int = 1, callgrind: bool = True,
        implementations: list[str] | None = None, log: Callable[[str], None] = _log) -> dict:
    """Benchmark `robots` (names or robot-file paths; default: every folder of generated/) and
    return the results dict (see the module docstring). `quick` uses tiny repeat counts (CI smoke
    test); `functions` limits the run to these suffixes; `cpu` pins to a core (-2: choose, None:
    no pinning)."""
    t_start = time.perf_counter()
    load_start = _loadavg()
    settings = QUICK if quick else FULL
    cfg = Config(
        cc=cc or os.environ.get("CC", "gcc"),
        cflags=tuple(cflags) if cflags is not None else DEFAULT_CFLAGS,
        build_dir=Path(build_dir) if build_dir else DEFAULT_BUILD_DIR,
        cpu=_default_cpu() if cpu == -2 else cpu,
        seed=seed,
        callgrind=callgrind,
        settings=settings,
    )
    if shutil.which(cfg.cc) is None:
        raise BenchError(f"C compiler '{cfg.cc}' not found")
    if cfg.cpu is None:
        cfg.pinning = "none"
    elif shutil.which("taskset"):
        cfg.pinning = f"taskset -c {cfg.cpu}"
    else:
        cfg.pinning = f"sched_setaffinity(cpu {cfg.cpu})"
    impls = implementations or list(IMPLEMENTATIONS)
    unknown = [i for i in impls if i not in IMPLEMENTATIONS]
    if unknown:
        raise BenchError(f"unknown implementation(s) {unknown}; known: {list(IMPLEMENTATIONS)}")
    names = list(robots) if robots else default_robot_names()
    if not names:
        raise BenchError(f"no robots: no folders in {GENERATED_DIR} and none given")

    results: dict = {"robots": [], "build": {}}
    for name in names:
        robot = resolve_robot(name)
        log(f"[{robot.name}] generating C (timing gen.emit.robot_files)")
        generation_s = time_generation(robot)
        src_dir = _sources_of(robot)
        header = src_dir / f"{robot.name}.h"
        specs = parse_header(header.read_text(encoding="utf-8"))
        _check_registry(robot, specs, log)
        if functions:
            specs = [s for s in specs if s.name[len(robot.name) + 1 :] in functions]
            if not specs:
                raise BenchError(f"{robot.name}: none of the functions {functions} is generated")
        bdir = cfg.build_dir / robot.name
        bdir.mkdir(parents=True, exist_ok=True)
        ctx = RobotContext(robot, src_dir, header, specs, bdir, cfg, log, extra={"selected": bool(functions)})
        build = build_ours(ctx)
        total = generation_s + build["compile_s"]
        results["build"][robot.name] = {
            "generation_s": generation_s, **build, "total_s": total, "target_s": BUILD_TARGET_S,
            "sources": _display_path(src_dir), "verified": verify_ours(ctx),
        }
        log(f"[{robot.name}] generation {generation_s:.2f} s, compile {build['compile_s']:.2f} s")
        per_fn: dict[str, dict] = {s.name[len(robot.name) + 1 :]: {} for s in specs}
        for impl in impls:
            for suffix, fig in IMPLEMENTATIONS[impl](ctx).items():
                per_fn.setdefault(suffix, {}).update({f"{impl}_{k}": v for k, v in fig.items()})
        results["build"][robot.name]["loop_overhead_ns"] = ctx.extra.get("loop_overhead_ns")
        for suffix, target in TARGETS_NS.get(robot.name, {}).items():
            if suffix in per_fn:
                per_fn[suffix]["target_ns"] = target
        results["robots"].append(robot.name)
        results[robot.name] = per_fn
    results["machine"] = {**machine_info(cfg.cc), "loadavg_1min": {"start": load_start, "end": _loadavg()}}
    results["flags"] = " ".join(cfg.cflags)
    results["settings"] = {
        **asdict(settings), "quick": quick, "seed": seed, "pinning": cfg.pinning, "cc": cfg.cc,
        "harness_cflags": " ".join(HARNESS_CFLAGS), "harness_ldflags": " ".join(HARNESS_LDFLAGS),
        "implementations": impls, "wall_s": time.perf_counter() - t_start,
    }
    return results


def _loadavg() -> float | None:
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover
        return None


def _display_path(p: Path) -> str:
    try:
        return str(p.resolve().relative_to(REPO))
    except ValueError:
        return str(p)


def _check_registry(robot: Robot, specs: list[FunctionSpec], log) -> None:
    try:
        from cobot_casadi.functions import SUFFIXES
    except Exception:  # pragma: no cover - registry mid-edit
        return
    have = {s.name for s in specs}
    missing = [s for s in SUFFIXES if f"{robot.name}_{s}" not in have]
    if missing:
        log(f"[{robot.name}] note: registered but not in the index header (regenerate: python -m gen): {missing}")
