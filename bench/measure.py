"""The benchmark: generation and compile time per robot, ns per call and instructions per call per
generated function, for our generated C and, side by side on the same model, Pinocchio C++.
``run()`` does it all and returns the results dict that ``results.json`` holds.

Results shape::

    {"robots": ["cobot7", ...],
     "cobot7": {"mass": {"ours_ns": .., "ours_ns_spread": {"min": .., "max": ..}, "ours_instructions": ..,
                         "pinocchio_ns": .., "pinocchio_instructions": .., "pinocchio_call": "crba ...",
                         "ratio_ns": .., "ratio_instructions": .., "target_ratio": 0.5,
                         "target_met": {"ns": true, "instructions": true}}, ...},
     "build": {"cobot7": {"generation_s": .., "compile_s": .., "total_s": .., "pinocchio_check": {...}}},
     "pinocchio": {"binary": .., "cached": .., "compile_s": .., "flags": ..},
     "machine": {...}, "flags": "-O2", "settings": {...}}

Paths in it are portable (:func:`bench.report.portable_path`): ``build.<robot>.sources`` relative
to the repository, ``pinocchio.binary`` relative to the cache, the include folders relative to
``site-packages``.

Each implementation is a :class:`Harness` (a binary speaking the protocol of
bench/harness_template.c); its figures are stored with its name as prefix (``ours_ns``,
``pinocchio_ns``...). With two implementations the timed repeats alternate between them in chunks.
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
from cobot_casadi.codegen.emit import robot_files
from cobot_casadi.runtime import generated_sources  # the committed C when in sync, else the cache's
from cobot_casadi.symbolic.registry import SUFFIXES
from cobot_casadi.symbolic.registry import build_all

from . import pinocchio as pn
from .harness import EMPTY, EMPTY_SOURCE, FunctionSpec, draw_inputs, harness_source, parse_header
from .machine import machine_info
from .report import portable_path

REPO = Path(__file__).resolve().parent.parent
GENERATED_DIR = REPO / "generated"
DEFAULT_BUILD_DIR = REPO / "build" / "bench"
# -O3: each side at its best flags, as a Pinocchio user builds it (its CMake release build); -O2
# and -O3 -march=native with --cflags (python -m bench --all measures all three)
DEFAULT_CFLAGS = ("-O3",)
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
    chunks: int = 1  # with two implementations, the repeats are split in chunks timed alternately


FULL = Settings(repeats=15, target_ms=30.0, warmup_ms=100.0, callgrind_calls=1000, chunks=3)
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
    input_variants: dict = field(default_factory=dict)  # {suffix: variant} of the harness inputs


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


# The robots of the comparison; other robots with generated C are benchmarked on request.
DEFAULT_ROBOTS = ("cobot7", "panda")


def generated_robot_names() -> list[str]:
    """Every robot with a folder (holding its index header) in generated/."""
    if not GENERATED_DIR.is_dir():
        return []
    return sorted(p.name for p in GENERATED_DIR.iterdir()
                  if p.is_dir() and not p.name.startswith(".") and (p / f"{p.name}.h").exists())


def default_robot_names() -> list[str]:
    """DEFAULT_ROBOTS that have generated C (all generated robots when none of them has)."""
    have = generated_robot_names()
    return [r for r in DEFAULT_ROBOTS if r in have] or have


def resolve_robot(name: str) -> Robot:
    """A robot by name (``robots/<name>.toml``) or by the path of its robot file."""
    path = Path(name)
    if path.suffix != ".toml":
        path = ROBOTS_DIR / f"{name}.toml"
    if not path.exists():
        raise BenchError(f"no robot file for '{name}' (looked for {path})")
    return load_robot(path)


def _sources_of(robot: Robot) -> Path:

    return Path(generated_sources(robot))


# ---- generation and compilation (ours) -----------------------------------------------------


def time_generation(robot: Robot) -> float:
    """Seconds to build the robot's CasADi Functions and emit their C (``cobot_casadi.codegen.emit.robot_files``)."""

    t0 = time.perf_counter()
    robot_files(robot)
    return time.perf_counter() - t0



def link_harness(ctx, cfg, objects, log) -> Path:
    """Write the timing harness of ctx.specs, compile it with the empty reference function and
    link it with the generated objects; records binary and inputs in ctx.extra, returns the binary."""
    src, inputs, generic = harness_source(ctx.robot, ctx.header, ctx.specs, cfg.seed,
                                          overrides=ctx.extra.get("input_overrides"), variants=cfg.input_variants)
    harness_c, harness_o = ctx.build_dir / "harness.c", ctx.build_dir / "harness.o"
    harness_c.write_text(src, encoding="utf-8")
    empty_c, empty_o = ctx.build_dir / f"{EMPTY}.c", ctx.build_dir / f"{EMPTY}.o"
    empty_c.write_text(EMPTY_SOURCE, encoding="utf-8")
    binary = ctx.build_dir / "harness"
    _run([cfg.cc, *cfg.cflags, *HARNESS_CFLAGS, f"-I{ctx.src_dir}", "-c", str(harness_c), "-o", str(harness_o)], log)
    _run([cfg.cc, *cfg.cflags, "-c", str(empty_c), "-o", str(empty_o)], log)
    _run([cfg.cc, *cfg.cflags, "-o", str(binary), str(harness_o), str(empty_o), *map(str, objects), *HARNESS_LDFLAGS], log)
    ctx.extra.update(binary=binary, inputs=inputs, generic_inputs=generic)
    return binary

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

    binary = link_harness(ctx, cfg, objects, log)
    ctx.extra["listing"] = _run([str(binary), "list"], log).stdout.split("\n")
    return {"compile_s": compile_s, "compile_command": " ".join([cfg.cc, *cfg.cflags, "-c"]) + f" <{len(sources)} .c files>",
            "n_files": len(sources), "partial": partial}


def verify_ours(ctx: RobotContext) -> bool:
    """The harness's outputs at its base inputs equal the CasADi Functions' (wiring check)."""
    try:
        import casadi as ca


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


@dataclass
class Harness:
    """A built timing harness of one implementation, as the bench drives it.

    Both harnesses (ours: bench/harness_template.c, Pinocchio's: bench/pinocchio_harness.cpp)
    speak the same protocol after ``argv``: ``time R TARGET_MS WARMUP_MS CPU name...`` prints
    ``time <name> <N> <ns/call of each repeat>``; ``count K name...`` brackets K calls of each
    function with callgrind client requests."""

    impl: str
    argv: list[str]  # the binary (and its arguments) before the mode word
    names: dict[str, str]  # the harness's function name -> our suffix
    empty: str  # the harness's empty function (loop overhead)
    callees: dict[str, str]  # the symbol callgrind sees called from the loop -> our suffix
    info: dict = field(default_factory=dict)  # per-suffix extras stored with the figures


def ours_harness(ctx: RobotContext) -> Harness:
    names = {spec.name: ctx.suffix(spec.name) for spec in ctx.specs}
    return Harness("ours", [str(ctx.extra["binary"])], names, EMPTY, dict(names))


def time_harness(ctx: RobotContext, h: Harness, repeats: int) -> tuple[dict[str, dict], list[float]]:
    """`repeats` timed repeats of every function of `h` (round-robin inside the harness):
    ({suffix: {"calls": N, "per_call": [ns...]}}, per-call ns of the empty function)."""
    cfg, s = ctx.config, ctx.config.settings
    cmd = [*h.argv, "time", str(repeats), repr(s.target_ms), repr(s.warmup_ms)]
    if cfg.cpu is not None and shutil.which("taskset"):
        cmd = ["taskset", "-c", str(cfg.cpu), *cmd, "-1"]
    else:
        cmd = [*cmd, str(cfg.cpu if cfg.cpu is not None else -1)]
    label = report_label(h.impl)
    ctx.log(f"[{ctx.robot.name}] timing {label}: {len(h.names)} functions, {repeats} repeats of ~{s.target_ms:g} ms (round-robin)")
    live = ctx.log is _log  # the harness's progress goes straight to our stderr, else through log
    res = _run([*cmd, *h.names, h.empty], ctx.log, stderr_to=None if live else subprocess.PIPE)
    if not live:
        for line in (res.stderr or "").splitlines():
            ctx.log(line.removeprefix("bench: "))
    out: dict[str, dict] = {}
    empty: list[float] = []
    for line in res.stdout.splitlines():
        if not line.startswith("time "):
            continue
        _, name, n, *per = line.split()
        per_call = [float(x) for x in per]
        if name == h.empty:
            empty = per_call
        elif name in h.names:
            out[h.names[name]] = {"calls": int(n), "per_call": per_call}
    return out, empty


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


def parse_libm_self(text: str) -> tuple[str | None, int]:
    """(the client-request name that triggered this callgrind dump, the instructions executed in
    libm during it): the self cost of every function whose object is libm (sin, cos, sincos...).

    >>> parse_libm_self("desc: Trigger: Client Request: r_fk\\nob=(4) /lib/libm.so.6\\nfn=(1) sincos\\n37 700\\n"
    ...                 "ob=(6) /h\\nfn=(2) r_fk\\n5 90\\ncob=(4)\\ncfn=(1)\\ncalls=1 0\\n0 700\\n")
    ('r_fk', 700)
    """
    trigger, objects, ob, after_call, total = None, {}, None, False, 0
    for line in text.splitlines():
        if line.startswith("desc: Trigger: Client Request: "):
            trigger = line.removeprefix("desc: Trigger: Client Request: ").strip()
        elif line.startswith(("ob=", "cob=")):
            ref = line.split("=", 1)[1].strip()
            if ref.startswith("("):
                key, _, name = ref.partition(")")
                if name.strip():
                    objects[key] = name.strip()
                name = objects.get(key, "")
            else:
                name = ref
            if line.startswith("ob="):
                ob = name
        elif line.startswith("calls="):
            after_call = True
        elif line[:1].isdigit() or line[:1] in "+-*":
            if after_call:  # the inclusive cost of a call, not self cost
                after_call = False
            elif ob and "libm" in Path(ob).name:
                parts = line.split()
                total += int(parts[1]) if len(parts) > 1 else 0
    return trigger, total


def count_harness(ctx: RobotContext, h: Harness) -> dict[str, float]:
    """Instructions per call from one callgrind run of ``count K``: the inclusive cost (the
    function and what it calls, libm included) of the loop's calls to each function, divided by
    the number of calls. With the callgrind client requests (valgrind/callgrind.h) the warm-up
    calls are zeroed away and each function gets its own dump; without, they count too."""
    k = ctx.config.settings.callgrind_calls
    out_file = ctx.build_dir / f"callgrind-{h.impl}.out"
    ctx.log(f"[{ctx.robot.name}] callgrind {report_label(h.impl)}: {k} calls of each of {len(h.names)} functions")
    for old in out_file.parent.glob(out_file.name + "*"):
        old.unlink()
    cmd = ["valgrind", "--tool=callgrind", "-q", "--compress-strings=no", "--compress-pos=no",
           f"--callgrind-out-file={out_file}", *h.argv, "count", str(k), *h.names]
    _run(cmd, ctx.log)
    totals: dict[str, list[int]] = {}
    libm: dict[str, float] = {}
    for path in sorted(out_file.parent.glob(out_file.name + "*")):
        text = path.read_text(encoding="utf-8", errors="replace")
        per = parse_callgrind(text, set(h.callees))
        for name, (calls, cost) in per.items():
            acc = totals.setdefault(name, [0, 0])
            acc[0] += calls
            acc[1] += cost
        trigger, libm_ir = parse_libm_self(text)
        if trigger in h.names and len(per) == 1:  # one dump per function (client requests)
            (calls, _), = per.values()
            if calls:
                libm[h.names[trigger]] = libm_ir / calls
    ctx.extra.setdefault("libm_instructions", {})[h.impl] = libm
    return {h.callees[n]: cost / calls for n, (calls, cost) in totals.items() if calls}


def counts_or_none(ctx: RobotContext, h: Harness) -> dict[str, float]:
    if not ctx.config.callgrind:
        return {}
    if shutil.which("valgrind") is None:
        ctx.log("note: valgrind not found: no instruction counts")
        return {}
    try:
        return count_harness(ctx, h)
    except subprocess.CalledProcessError:
        ctx.log("note: callgrind failed (SIGILL means code valgrind cannot decode, e.g. AVX-512 from -march=native): "
                "no instruction counts")
        return {}


def measure(ctx: RobotContext, harnesses: dict[str, Harness]) -> dict[str, dict[str, dict]]:
    """Time every harness in interleaved chunks (ours, Pinocchio, ours, Pinocchio...: a burst of
    noise on this shared machine hits both), then count instructions.
    Returns {impl: {suffix: {"ns", "ns_spread", "calls_per_repeat", "repeats", "instructions"}}}."""
    s = ctx.config.settings
    chunks = max(1, min(s.chunks, s.repeats)) if len(harnesses) > 1 else 1
    sizes = [s.repeats // chunks + (1 if c < s.repeats % chunks else 0) for c in range(chunks)]
    per: dict[str, dict[str, dict]] = {impl: {} for impl in harnesses}
    empty: dict[str, list[float]] = {impl: [] for impl in harnesses}
    for c, size in enumerate(sizes):
        if chunks > 1:
            ctx.log(f"[{ctx.robot.name}] timing chunk {c + 1}/{chunks}")
        for impl, h in harnesses.items():
            figs, e = time_harness(ctx, h, size)
            empty[impl] += e
            for suffix, fig in figs.items():
                acc = per[impl].setdefault(suffix, {"calls": [], "per_call": []})
                acc["calls"].append(fig["calls"])
                acc["per_call"] += fig["per_call"]
    out: dict[str, dict[str, dict]] = {}
    for impl, h in harnesses.items():
        counts = counts_or_none(ctx, h)
        figs = {}
        for suffix, acc in per[impl].items():
            v = acc["per_call"]
            figs[suffix] = {"ns": statistics.median(v), "ns_spread": {"min": min(v), "max": max(v)},
                            "calls_per_repeat": int(statistics.median(acc["calls"])), "repeats": len(v),
                            "instructions": counts.get(suffix),
                            "libm_instructions": ctx.extra.get("libm_instructions", {}).get(impl, {}).get(suffix),
                            **h.info.get(suffix, {})}
        out[impl] = figs
        ctx.extra.setdefault("loop_overhead_ns", {})[impl] = statistics.median(empty[impl]) if empty[impl] else None
    generic = ctx.extra.get("generic_inputs", {})
    for suffix, fig in out.get("ours", {}).items():
        names = generic.get(f"{ctx.robot.name}_{suffix}")
        if names:
            fig["generic_inputs"] = names
    return out


def report_label(impl: str) -> str:
    return {"ours": "generated C", "pinocchio": "Pinocchio"}.get(impl, impl)


IMPLEMENTATIONS = ("ours", "pinocchio")


# ---- the benchmark -------------------------------------------------------------------------


def _default_cpu() -> int | None:
    try:
        allowed = sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None
    if not allowed:
        return None
    return 1 if 1 in allowed else allowed[-1]


def ours_dump(ctx: RobotContext) -> dict[str, list[np.ndarray]]:
    """{suffix: [flat outputs]} of our harness at its base inputs."""
    dump = _run([str(ctx.extra["binary"]), "dump"], ctx.log).stdout
    out = {}
    for line in dump.splitlines():
        _, name, *vals = line.split()
        spec = next((sp for sp in ctx.specs if sp.name == name), None)
        if spec is None:
            continue
        flat, k, outs = np.array([float(v) for v in vals]), 0, []
        for o in spec.outputs:
            outs.append(flat[k : k + o.size])
            k += o.size
        out[ctx.suffix(name)] = outs
    return out


def prepare_pinocchio(ctx: RobotContext, build: dict) -> Harness | None:
    """Model and inputs files of this robot for the (already built) Pinocchio harness, and the
    equality check: Pinocchio's outputs at the benchmark's base inputs against our generated C's.
    Returns None when none of the mapped functions is benchmarked."""
    entries = []
    for spec in ctx.specs:
        suffix = ctx.suffix(spec.name)
        if suffix not in pn.CALLS:
            continue
        values, scales, _ = draw_inputs(ctx.robot, spec, ctx.config.seed, warn=False,
                                        variants=ctx.config.input_variants)  # the same as our harness's
        entries.append((suffix, pn.CALLS[suffix][1], values, scales))
    if not entries:
        return None
    rng = np.random.default_rng(ctx.config.seed)
    q_empty = ctx.robot.random_q(rng)
    entries.append((pn.EMPTY, 1, [q_empty], [np.ones(ctx.robot.n)]))
    model_file, inputs_file = ctx.build_dir / "pinocchio_model.txt", ctx.build_dir / "pinocchio_inputs.txt"
    model_file.write_text(pn.model_file_text(ctx.robot), encoding="utf-8")
    inputs_file.write_text(pn.inputs_file_text(ctx.robot.n, entries), encoding="utf-8")
    argv = [str(build["binary"]), str(model_file), str(inputs_file)]
    listing = _run([*argv, "list"], ctx.log).stdout
    nv = next((int(line.split()[3]) for line in listing.splitlines() if line.startswith("nq ")), None)
    if nv != ctx.robot.n:
        raise BenchError(f"{ctx.robot.name}: the Pinocchio model has nv = {nv}, the robot {ctx.robot.n} joints")
    dump = pn.parse_dump(_run([*argv, "dump"], ctx.log).stdout)
    pin_outs = {sfx: pn.pinocchio_outputs(sfx, d, ctx.robot.n) for sfx, d in dump.items() if sfx != pn.EMPTY}
    errors = pn.compare(ours_dump(ctx), pin_outs)
    worst = max(errors.values()) if errors else 0.0
    ok = worst <= pn.EQUALITY_TOL
    ctx.log(f"[{ctx.robot.name}] Pinocchio vs generated C at the benchmark inputs: max relative difference "
            f"{worst:.1e} ({'ok' if ok else 'ABOVE'} {pn.EQUALITY_TOL:g}): "
            + ", ".join(f"{k} {v:.1e}" for k, v in errors.items()))
    ctx.extra["pinocchio_check"] = {"max_rel_diff": errors, "tolerance": pn.EQUALITY_TOL, "ok": ok}
    names = {sfx: sfx for sfx, *_ in entries if sfx != pn.EMPTY}
    info = {sfx: {"call": pn.CALLS[sfx][0], "max_rel_diff": errors.get(sfx)} for sfx in names}
    return Harness("pinocchio", argv, names, pn.EMPTY, {f"pinbench_{sfx}": sfx for sfx in names}, info)


# The targets: ours / templated Pinocchio C++ (both at -O3), in time and in instructions, for every
# robot (issue 16; the peers' targets are in bench/peer_report.py).
TARGET_RATIOS = {"fk_jac": 0.25, "mass": 0.15, "gravity": 0.2, "coriolis": 0.35, "inverse_dynamics": 0.2,
                 "forward_dynamics": 0.15, "inverse_dynamics_derivatives": 0.3, "forward_dynamics_derivatives": 0.3}


def add_ratios(per_fn: dict[str, dict]) -> None:
    """ours / Pinocchio per function (ns and instructions) and the target status."""
    for suffix, fig in per_fn.items():
        for key in ("ns", "instructions"):
            a, b = fig.get(f"ours_{key}"), fig.get(f"pinocchio_{key}")
            if a is not None and b:
                fig[f"ratio_{key}"] = a / b
        la, lb = fig.get("ours_libm_instructions"), fig.get("pinocchio_libm_instructions")
        if "ratio_instructions" in fig and la is not None and lb is not None:
            # both call the same glibc sin/cos: the ratio of the instructions outside libm
            fig["ratio_instructions_excluding_libm"] = (fig["ours_instructions"] - la) / (fig["pinocchio_instructions"] - lb)
        target = TARGET_RATIOS.get(suffix)
        if target is not None and "ratio_ns" in fig:
            fig["target_ratio"] = target
            fig["target_met"] = {k: fig[f"ratio_{k}"] <= target for k in ("ns", "instructions") if f"ratio_{k}" in fig}


def run(robots: list[str] | None = None, quick: bool = False, *, cflags: list[str] | tuple[str, ...] | None = None,
        cc: str | None = None, build_dir: str | Path | None = None, cpu: int | None = -2,
        functions: list[str] | None = None, seed: int = 1, callgrind: bool = True,
        implementations: list[str] | None = None, input_variants: dict | None = None,
        log: Callable[[str], None] = _log,
        extra_harnesses: Callable[[RobotContext], dict[str, Harness]] | None = None) -> dict:
    """Benchmark `robots` (names or robot-file paths; default: cobot7 and panda) and
    return the results dict (see the module docstring). `quick` uses tiny repeat counts and no
    Pinocchio (CI smoke test); `functions` limits the run to these suffixes; `cpu` pins to a core
    (-2: choose, None: no pinning); `implementations` defaults to ours and, unless quick,
    Pinocchio (skipped with a note when its headers are missing); `input_variants` = {suffix:
    variant} selects other input models for a function (bench/harness.py FUNCTION_INPUTS);
    `extra_harnesses(ctx)` adds more implementations of the robot after ours is built (the peers,
    bench/peer_bench.py): their figures go to ``results[robot][suffix]["peers"][impl]``."""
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
        input_variants=dict(input_variants or {}),
    )
    if shutil.which(cfg.cc) is None:
        raise BenchError(f"C compiler '{cfg.cc}' not found")
    if cfg.cpu is None:
        cfg.pinning = "none"
    elif shutil.which("taskset"):
        cfg.pinning = f"taskset -c {cfg.cpu}"
    else:
        cfg.pinning = f"sched_setaffinity(cpu {cfg.cpu})"
    explicit = implementations is not None
    impls = list(implementations) if explicit else (["ours"] if quick else list(IMPLEMENTATIONS))
    unknown = [i for i in impls if i not in IMPLEMENTATIONS]
    if unknown:
        raise BenchError(f"unknown implementation(s) {unknown}; known: {list(IMPLEMENTATIONS)}")
    if "ours" not in impls:
        impls.insert(0, "ours")  # the Pinocchio check and inputs come from our harness
    names = list(robots) if robots else default_robot_names()
    if not names:
        raise BenchError(f"no robots: no folders in {GENERATED_DIR} and none given")

    results: dict = {"robots": [], "build": {}}
    pin_build = None
    if "pinocchio" in impls:
        try:
            pin_build = pn.build_harness(pn.cxx_for(cfg.cc), cfg.cflags, log)
            results["pinocchio"] = {k: portable_path(v) if isinstance(v, Path) else v for k, v in pin_build.items()}
        except pn.PinocchioUnavailable as exc:
            if explicit:
                raise BenchError(f"Pinocchio: {exc}") from None
            log(f"note: no Pinocchio comparison: {exc}")
            impls.remove("pinocchio")
    for name in names:
        robot = resolve_robot(name)
        log(f"[{robot.name}] generating C (timing cobot_casadi.codegen.emit.robot_files)")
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
        harnesses = {"ours": ours_harness(ctx)}
        if pin_build is not None:
            h = prepare_pinocchio(ctx, pin_build)
            if h is not None:
                harnesses["pinocchio"] = h
                results["build"][robot.name]["pinocchio_check"] = ctx.extra["pinocchio_check"]
        if extra_harnesses is not None:
            harnesses.update(extra_harnesses(ctx))
            if "peers_build" in ctx.extra:
                results["build"][robot.name]["peers"] = ctx.extra["peers_build"]
        per_fn: dict[str, dict] = {s.name[len(robot.name) + 1 :]: {} for s in specs}
        for impl, figs in measure(ctx, harnesses).items():
            for suffix, fig in figs.items():
                if impl in IMPLEMENTATIONS:
                    per_fn.setdefault(suffix, {}).update({f"{impl}_{k}": v for k, v in fig.items()})
                else:
                    per_fn.setdefault(suffix, {}).setdefault("peers", {})[impl] = fig
        overhead = ctx.extra.get("loop_overhead_ns", {})
        results["build"][robot.name]["loop_overhead_ns"] = overhead.get("ours")
        if "pinocchio" in overhead:
            results["build"][robot.name]["pinocchio_loop_overhead_ns"] = overhead["pinocchio"]
        for suffix, target in TARGETS_NS.get(robot.name, {}).items():
            if suffix in per_fn:
                per_fn[suffix]["target_ns"] = target
        add_ratios(per_fn)
        results["robots"].append(robot.name)
        results[robot.name] = per_fn
    results["machine"] = {**machine_info(cfg.cc), "loadavg_1min": {"start": load_start, "end": _loadavg()}}
    results["flags"] = " ".join(cfg.cflags)
    results["settings"] = {
        **asdict(settings), "quick": quick, "seed": seed, "pinning": cfg.pinning, "cc": cfg.cc,
        "harness_cflags": " ".join(HARNESS_CFLAGS), "harness_ldflags": " ".join(HARNESS_LDFLAGS),
        "implementations": impls, "input_variants": cfg.input_variants, "wall_s": time.perf_counter() - t_start,
    }
    return results


def _loadavg() -> float | None:
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover
        return None


def _display_path(p: Path) -> str:
    """`p` as the results record it: relative to the repository, else to the cache (the generated C
    of a robot file that the committed ``generated/`` does not match), never absolute."""
    return portable_path(p.resolve())


def _check_registry(robot: Robot, specs: list[FunctionSpec], log) -> None:
    have = {s.name for s in specs}
    missing = [s for s in SUFFIXES if f"{robot.name}_{s}" not in have]
    if missing:
        log(f"[{robot.name}] note: registered but not in the index header (regenerate: python -m gen): {missing}")
