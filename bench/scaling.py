"""``python -m bench --scaling``: how generation, code size and run time grow with the number of joints.

For the seeded synthetic standard-DH chains of :mod:`bench.synthetic` (n = 2 ... 14):

* generation: seconds to build every registered CasADi Function of the chain (the SX builders)
  and to emit its C (``cobot_casadi.codegen.emit.function_source``), per function and in total;
* for FK+J, M, C, τ and the IK step (and the literal n³ Christoffel construction of C,
  ``cobot_casadi.symbolic.dynamics.build_christoffel_literal``, as the reference curve for C): the C file's
  size, its compile time (one ``gcc -c`` per file) and the callgrind instructions and the ns per
  call in the bench's harness (median, and the fastest repeat: the figure plots that one, less
  disturbed by other jobs on a shared machine); the same figures of Pinocchio C++ (FK+J, crba,
  computeCoriolisMatrix, rnea) on the same chains, after the same equality check. The literal C
  is compiled and run only while its compile time (about x2 per joint) stays within
  LITERAL_COMPILE_BUDGET_S; beyond, its size and build time are still recorded;
* growth exponents: the slope of a least-squares line through (log n, log y), over all n and
  over n >= FIT_TAIL_FROM (the asymptotic part);
* a log-log figure (``docs/img/scaling.png``) and ``bench/scaling.json``.
"""
from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

from cobot_casadi.codegen import emit
from cobot_casadi.codegen.emit import function_source, index_header
from cobot_casadi.symbolic.dynamics import build_christoffel_literal
from cobot_casadi.symbolic.registry import FUNCTIONS as REGISTRY
from .harness import parse_header
from .machine import machine_info
from .report import portable_path
from .measure import (DEFAULT_BUILD_DIR, DEFAULT_CFLAGS, REPO, BenchError, Config, RobotContext, Settings, _default_cpu,
                      _log, _run, link_harness, measure, ours_harness, prepare_pinocchio)
from .synthetic import DEFAULT_SEED, N_RANGE, chain_robot

FUNCTIONS = ("fk_jac", "mass", "coriolis", "inverse_dynamics", "ik_step")
LITERAL = "coriolis_literal"
LABELS = {"fk_jac": "FK+J", "mass": "M", "coriolis": "C", "inverse_dynamics": "τ", "ik_step": "IK step",
          LITERAL: "C, literal Christoffel"}
PIN_LABELS = {"fk_jac": "FK+J", "mass": "crba", "coriolis": "computeCoriolisMatrix", "inverse_dynamics": "rnea"}
FIT_TAIL_FROM = 7
# The literal C's compile time grows fastest of all (about x2 per joint); once the next n's is
# predicted above this, larger n are skipped for the literal curve (the other curves go on).
LITERAL_COMPILE_BUDGET_S = 90.0
BUILD_REPEATS = 3

FULL = Settings(repeats=9, target_ms=10.0, warmup_ms=20.0, callgrind_calls=200, chunks=3)
QUICK = Settings(repeats=1, target_ms=0.5, warmup_ms=0.5, callgrind_calls=3)
QUICK_N = (2, 3, 4)

DEFAULT_JSON = Path(__file__).resolve().parent / "scaling.json"
DEFAULT_FIGURE = REPO / "docs" / "img" / "scaling.png"


def fit_exponent(ns, ys) -> float | None:
    """Slope of the least-squares line through (log n, log y): y ∝ n^slope.

    >>> round(fit_exponent([2, 4, 8], [3.0, 12.0, 48.0]), 6)
    2.0
    """
    pts = [(math.log(n), math.log(y)) for n, y in zip(ns, ys) if y is not None and y > 0]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def _index_entry(f, builder, src: str) -> tuple:
    """One entry of cobot_casadi.codegen.emit.index_header's list: (f, builder, work sizes) where the
    generator reads the work sizes from the emitted C (emit.work_sizes), else (f, builder)."""

    return (f, builder, emit.work_sizes(src)) if hasattr(emit, "work_sizes") else (f, builder)


def _generate(robot, log) -> tuple[dict, dict, list]:
    """Build every registered Function and emit its C, timed: ({suffix: figures}, {file: text},
    [(Function, builder)] of the scaling functions and the literal C)."""

    figs, files, selected = {}, {}, []
    for suffix, builder in [*REGISTRY, (LITERAL, build_christoffel_literal)]:
        studied = suffix in FUNCTIONS or suffix == LITERAL
        build_s = emit_s = math.inf
        for rep in range(BUILD_REPEATS if studied else 1):  # studied ones: the fastest of a few (ms, noisy)
            t0 = time.perf_counter()
            f = builder(robot)
            t1 = time.perf_counter()
            src = function_source(robot, f, builder)
            t2 = time.perf_counter()
            if rep == 0:
                first = (t1 - t0) + (t2 - t1)
            build_s, emit_s = min(build_s, t1 - t0), min(emit_s, t2 - t1)
        figs[suffix] = {"build_s": build_s, "emit_s": emit_s, "first_s": first, "c_bytes": len(src.encode()),
                        "sx_instructions": int(f.n_instructions())}
        if studied:
            files[f"{f.name()}.c"] = src
            selected.append(_index_entry(f, builder, src))
    files[f"{robot.name}.h"] = index_header(robot, selected)
    return figs, files, selected


def _build(ctx: RobotContext, files: dict, literal: bool) -> dict[str, float]:
    """Write the sources, compile each function's file (timed) and link the harness."""
    cfg, log = ctx.config, ctx.log
    ctx.src_dir.mkdir(parents=True, exist_ok=True)
    obj_dir = ctx.build_dir / "obj"
    obj_dir.mkdir(parents=True, exist_ok=True)
    for old in [*ctx.src_dir.glob("*"), *obj_dir.glob("*.o")]:
        old.unlink()
    for name, text in files.items():
        (ctx.src_dir / name).write_text(text, encoding="utf-8")
    compile_s, objects = {}, []
    for spec in ctx.specs:
        suffix = ctx.suffix(spec.name)
        if suffix == LITERAL and not literal:
            continue
        obj = obj_dir / f"{spec.name}.o"
        t0 = time.perf_counter()
        _run([cfg.cc, *cfg.cflags, "-c", str(ctx.src_dir / f"{spec.name}.c"), "-o", str(obj)], log)
        compile_s[suffix] = time.perf_counter() - t0
        objects.append(obj)
    if not literal:
        ctx.specs = [s for s in ctx.specs if ctx.suffix(s.name) != LITERAL]
    link_harness(ctx, cfg, objects, log)
    return compile_s


def run_scaling(ns=None, quick: bool = False, *, seed: int = DEFAULT_SEED, cflags=None, cc: str | None = None,
                build_dir: str | Path | None = None, cpu: int | None = -2, callgrind: bool = True,
                pinocchio: bool | None = None, log: Callable[[str], None] = _log) -> dict:
    """The scaling study (see the module docstring); returns the dict ``bench/scaling.json`` holds.
    `pinocchio`: None = when not quick and its headers are there; True = required."""
    t_start = time.perf_counter()
    settings = QUICK if quick else FULL
    ns = tuple(ns) if ns else (QUICK_N if quick else N_RANGE)
    cfg = Config(cc=cc or os.environ.get("CC", "gcc"), cflags=tuple(cflags) if cflags is not None else DEFAULT_CFLAGS,
                 build_dir=Path(build_dir) if build_dir else DEFAULT_BUILD_DIR / "scaling",
                 cpu=_default_cpu() if cpu == -2 else cpu, seed=1, callgrind=callgrind, settings=settings)
    cfg.pinning = "none" if cfg.cpu is None else f"taskset -c {cfg.cpu}"
    pin_build = None
    if pinocchio or (pinocchio is None and not quick):
        from . import pinocchio as pn

        try:
            pin_build = pn.build_harness(pn.cxx_for(cfg.cc), cfg.cflags, log)
        except pn.PinocchioUnavailable as exc:
            if pinocchio:
                raise BenchError(f"Pinocchio: {exc}") from None
            log(f"note: no Pinocchio curves: {exc}")
    rows: dict[int, dict] = {}
    literal, lit_compile = True, []
    for n in ns:
        t_n = time.perf_counter()
        robot = chain_robot(n, seed)
        log(f"[scaling] n = {n}: generating every registered function and the literal C")
        gen_figs, files, _ = _generate(robot, log)
        bdir = cfg.build_dir / robot.name
        header = bdir / "src" / f"{robot.name}.h"
        specs = parse_header(files[header.name])
        ctx = RobotContext(robot, bdir / "src", header, specs, bdir, cfg, log)
        bdir.mkdir(parents=True, exist_ok=True)
        log(f"[scaling] n = {n}: compiling {len(specs) - (0 if literal else 1)} files one by one")
        compile_s = _build(ctx, files, literal)
        harnesses = {"ours": ours_harness(ctx)}
        check = None
        if pin_build is not None:
            h = prepare_pinocchio(ctx, pin_build)
            if h is not None:
                harnesses["pinocchio"] = h
                check = ctx.extra.get("pinocchio_check")
        figs = measure(ctx, harnesses)
        registry = [s for s in gen_figs if s != LITERAL]
        row = {
            "generation_s": sum(gen_figs[s]["first_s"] for s in registry),  # one pass, as python -m gen does
            "generation_functions": len(registry),
            "c_bytes_all": sum(gen_figs[s]["c_bytes"] for s in registry),
            "functions": {},
            "pinocchio_check": check,
        }
        for suffix in (*FUNCTIONS, LITERAL):
            # the literal beyond its compile budget: size and build time only (not compiled, not run)
            ours = figs["ours"].get(suffix, {})
            entry = {**gen_figs[suffix], "compile_s": compile_s.get(suffix), "ns": ours.get("ns"),
                     "ns_min": (ours.get("ns_spread") or {}).get("min"), "instructions": ours.get("instructions")}
            pin = figs.get("pinocchio", {}).get(suffix)
            if pin:
                entry.update(pinocchio_ns=pin["ns"], pinocchio_ns_min=pin["ns_spread"]["min"],
                             pinocchio_instructions=pin.get("instructions"))
            row["functions"][suffix] = entry
        rows[n] = row
        lit = row["functions"].get(LITERAL)
        if literal and lit and lit["compile_s"] is not None:
            lit_compile.append(lit["compile_s"])
            # its compile time about doubles from one n to the next: extrapolate from the last two
            nxt = lit_compile[-1] ** 2 / lit_compile[-2] if len(lit_compile) > 1 else lit_compile[-1]
            if nxt > LITERAL_COMPILE_BUDGET_S:
                literal = False
                log(f"[scaling] the literal C took {lit['compile_s']:.0f} s to compile at n = {n} (next: ~{nxt:.0f} s, "
                    f"over the {LITERAL_COMPILE_BUDGET_S:.0f} s budget): no literal curve beyond")
        log(f"[scaling] n = {n} done in {time.perf_counter() - t_n:.0f} s (generation {row['generation_s']:.2f} s)")
    results = {"ns": list(rows), "rows": {str(n): r for n, r in rows.items()}, "seed": seed,
               "fits": fits(rows), "fit_tail_from": FIT_TAIL_FROM,
               "machine": machine_info(cfg.cc), "flags": " ".join(cfg.cflags), "quick": quick,
               "settings": {"repeats": settings.repeats, "target_ms": settings.target_ms,
                            "callgrind_calls": settings.callgrind_calls, "pinning": cfg.pinning},
               "pinocchio": {k: portable_path(v) if isinstance(v, Path) else v for k, v in pin_build.items()}
               if pin_build else None,
               "wall_s": time.perf_counter() - t_start}
    return results


METRICS = ("instructions", "ns_min", "c_bytes", "build_s", "compile_s", "pinocchio_instructions", "pinocchio_ns_min")


def fits(rows: dict[int, dict]) -> dict:
    """{function: {metric: {"all": slope, "tail": slope}}} and the total generation time's."""
    out: dict = {}
    ns = sorted(rows)
    for suffix in (*FUNCTIONS, LITERAL):
        per = {}
        for metric in METRICS:
            pts = [(n, rows[n]["functions"].get(suffix, {}).get(metric)) for n in ns]
            pts = [(n, y) for n, y in pts if y is not None]
            if len(pts) < 2:
                continue
            per[metric] = {"all": fit_exponent(*zip(*pts)),
                           "tail": fit_exponent(*zip(*[(n, y) for n, y in pts if n >= FIT_TAIL_FROM]))
                           if sum(1 for n, _ in pts if n >= FIT_TAIL_FROM) >= 2 else None,
                           "n": [n for n, _ in pts]}
        out[suffix] = per
    out["generation"] = {"generation_s": {"all": fit_exponent(ns, [rows[n]["generation_s"] for n in ns])}}
    return out


# ---- report ------------------------------------------------------------------------------------


def _e(x) -> str:
    return "-" if x is None else f"{x:.2f}"


def markdown(results: dict) -> str:
    rows = {int(n): r for n, r in results["rows"].items()}
    ns = sorted(rows)
    fit = results["fits"]
    tail = results["fit_tail_from"]
    out = [f"Seeded synthetic standard-DH chains (bench/synthetic.py, seed {results['seed']}), n = {ns[0]} ... {ns[-1]}; "
           f"`{results['flags']}`. Growth exponent k of y ∝ n^k: least squares on (log n, log y) over all n, and "
           f"over n >= {tail} (in brackets).", ""]
    head = ["function", "instr/call", "ns/call (fastest repeat)", "C size", "symbolic build", "compile",
            "Pinocchio instr/call", "Pinocchio ns/call"]
    out += ["| " + " | ".join(head) + " |", "|:---|" + "---:|" * (len(head) - 1)]
    for suffix in (*FUNCTIONS, LITERAL):
        f = fit.get(suffix, {})
        if not f:
            continue
        cells = [LABELS[suffix] + (f" (n <= {max(f['instructions']['n'])})" if suffix == LITERAL and "instructions" in f else "")]
        for metric in METRICS:
            m = f.get(metric)
            cells.append("-" if not m else f"{_e(m['all'])} ({_e(m['tail'])})")
        out.append("| " + " | ".join(cells) + " |")
    g = fit["generation"]["generation_s"]["all"]
    out += ["", f"Generation of every registered function ({rows[ns[-1]]['generation_functions']} of them) grows as "
            f"n^{_e(g)}; at n = {ns[-1]} it takes {rows[ns[-1]]['generation_s']:.1f} s.", ""]
    head = ["n", "generation (all)", "C size (all)", *[f"{LABELS[s]} instr" for s in FUNCTIONS],
            f"{LABELS[LITERAL]} instr", *[f"Pinocchio {PIN_LABELS[s]} instr" for s in PIN_LABELS]]
    out += ["| " + " | ".join(head) + " |", "|" + "---:|" * len(head)]
    for n in ns:
        r = rows[n]
        fn = r["functions"]
        cells = [str(n), f"{r['generation_s']:.2f} s", f"{r['c_bytes_all'] / 1024:.0f} kB"]
        cells += [_i(fn.get(s, {}).get("instructions")) for s in (*FUNCTIONS, LITERAL)]
        cells += [_i(fn.get(s, {}).get("pinocchio_instructions")) for s in PIN_LABELS]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def _i(x) -> str:
    return "-" if x is None else f"{x:,.0f}"


def figure(results: dict, path: Path) -> Path:
    """The log-log figure: instructions and ns per call, C size, build and compile times vs n."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = {int(n): r for n, r in results["rows"].items()}
    ns = sorted(rows)
    fit = results["fits"]
    colors = {"fk_jac": "tab:blue", "mass": "tab:orange", "coriolis": "tab:green", "inverse_dynamics": "tab:red",
              "ik_step": "tab:purple", LITERAL: "tab:gray"}
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.2))
    panels = [("instructions", "instructions per call (callgrind)", True),
              ("ns_min", "ns per call (fastest of the timed repeats: this VM is shared)", True),
              ("c_bytes", "generated C size (bytes)", False), ("build_s", "symbolic build + emit, and compile (s)", False)]
    for ax, (metric, title, with_pin) in zip(axes.flat, panels):
        for suffix in (*FUNCTIONS, LITERAL):
            pts = [(n, rows[n]["functions"].get(suffix, {})) for n in ns]
            pts = [(n, f) for n, f in pts if f]
            if not pts:
                continue
            x = [n for n, _ in pts]
            if metric == "build_s":
                y = [f["build_s"] + f["emit_s"] for _, f in pts]
                xc, yc = [n for n, f in pts if f.get("compile_s") is not None], [f["compile_s"] for _, f in pts if f.get("compile_s") is not None]
                k = fit_exponent(x, y)
                ax.plot(x, y, marker="o", ms=3, color=colors[suffix], ls=":" if suffix == LITERAL else "-",
                        label=f"{LABELS[suffix]} build ~n^{_e(k)}")
                kc = fit_exponent(xc, yc)
                ax.plot(xc, yc, marker="s", ms=3, color=colors[suffix], ls="-.", alpha=0.6, label=f"{LABELS[suffix]} compile ~n^{_e(kc)}")
                continue
            pts = [(n, f) for n, f in pts if f.get(metric) is not None]
            if not pts:
                continue
            x, y = [n for n, _ in pts], [f[metric] for _, f in pts]
            k = (fit.get(suffix, {}).get(metric) or {}).get("all")
            ax.plot(x, y, marker="o", ms=3, color=colors[suffix], ls=":" if suffix == LITERAL else "-",
                    label=f"{LABELS[suffix]} ~n^{_e(k)}")
            if with_pin and suffix in PIN_LABELS:
                yp = [f.get(f"pinocchio_{metric}") for _, f in pts]
                if any(v is not None for v in yp):
                    kp = (fit.get(suffix, {}).get(f"pinocchio_{metric}") or {}).get("all")
                    ax.plot(x, yp, marker="^", ls="--", ms=3, color=colors[suffix], alpha=0.7,
                            label=f"Pinocchio {PIN_LABELS[suffix]} ~n^{_e(kp)}")
        if metric == "build_s":
            ax.plot(ns, [rows[n]["generation_s"] for n in ns], color="black", marker="D", ms=3,
                    label=f"all {rows[ns[-1]]['generation_functions']} functions: generation "
                    f"~n^{_e(fit['generation']['generation_s']['all'])}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(ns)
        ax.set_xticklabels([str(n) for n in ns])
        ax.minorticks_off()
        ax.set_xlabel("joints n")
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=6.5, ncol=2 if metric == "build_s" else 1, loc="upper left")
    fig.suptitle(f"Scaling over synthetic DH chains (seed {results['seed']}, {results['flags']}): "
                 "solid = generated C, dashed = Pinocchio C++, dotted = literal Christoffel C, dash-dot = compile", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    try:  # a palette PNG: a third of the size, no visible difference for line plots
        from PIL import Image

        with Image.open(path) as im:
            im.convert("RGB").quantize(colors=64).save(path, optimize=True)
    except ImportError:  # pragma: no cover - Pillow comes with matplotlib
        pass
    return path


def text_summary(results: dict) -> str:
    rows = {int(n): r for n, r in results["rows"].items()}
    ns = sorted(rows)
    lines = [f"scaling: n = {ns[0]}..{ns[-1]}, wall {results['wall_s']:.0f} s"]
    for suffix in (*FUNCTIONS, LITERAL):
        f = results["fits"].get(suffix, {})
        if "instructions" in f:
            pin = f.get("pinocchio_instructions")
            lines.append(f"  {LABELS[suffix]:24s} instructions ~ n^{_e(f['instructions']['all'])} "
                         f"(n>={results['fit_tail_from']}: {_e(f['instructions']['tail'])})"
                         + (f"; Pinocchio ~ n^{_e(pin['all'])} ({_e(pin['tail'])})" if pin else ""))
    lines.append(f"  generation of all functions at n = {ns[-1]}: {rows[ns[-1]]['generation_s']:.1f} s")
    return "\n".join(lines)


def main_scaling(args) -> int:  # called by bench.__main__
    from .report import write_json

    res = run_scaling(args.scaling_n or None, quick=args.quick, cflags=args.cflags_list, cc=args.cc,
                      build_dir=args.build_dir / "scaling" if args.build_dir else None,
                      cpu=None if args.no_pin else args.cpu, callgrind=not args.no_callgrind,
                      pinocchio=False if args.no_pinocchio else (True if args.pinocchio else None))
    print(markdown(res) if args.markdown else text_summary(res))
    out = args.output if args.output is not None else (None if args.quick else DEFAULT_JSON)
    if out is not None and not args.no_output:
        write_json(res, out)
        print(f"bench: wrote {out}", file=sys.stderr)
    fig_path = args.figure if args.figure is not None else (None if args.quick else DEFAULT_FIGURE)
    if fig_path is not None:
        figure(res, fig_path)
        print(f"bench: wrote {fig_path} ({fig_path.stat().st_size / 1024:.0f} kB)", file=sys.stderr)
    return 0

