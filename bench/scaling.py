"""``python -m bench --scaling``: how generation, code size and run time grow with the number of joints.

For the seeded synthetic standard-DH chains of :mod:`bench.synthetic` (n = 2 ... 30):

* generation: seconds to build every registered CasADi Function of the chain (the SX builders)
  and to emit its C (``cobot_casadi.codegen.emit.function_source``), per function and in total;
* for every function of FUNCTIONS (FK+J, M, g, C, τ, forward dynamics, the three derivative
  functions, the IK step) and the literal n³ Christoffel construction of C
  (``cobot_casadi.symbolic.dynamics.build_christoffel_literal``, the reference curve for C): the C
  file's size, its compile time (``gcc -c`` per file, two at a time, cached by source and flags) and
  the callgrind instructions and the ns per call in the bench's harness (median, and the fastest
  repeat: the figure plots that one, less disturbed by other jobs on a shared machine); the same
  figures of templated Pinocchio C++ (bench/pinocchio.py: FK+J, crba, computeGeneralizedGravity,
  computeCoriolisMatrix, rnea, aba, computeRNEADerivatives, computeABADerivatives and the RK4 step's
  Jacobian from four computeABADerivatives) on the same chains, after the same equality check. A
  function is compiled and run only while its predicted compile time at the next n stays within
  COMPILE_BUDGET_S (LITERAL_COMPILE_BUDGET_S for the literal C, whose compile time about doubles per
  joint); beyond, its size and build time are still recorded;
* growth exponents: the slope of a least-squares line through (log n, log y), over all n and
  over n >= FIT_TAIL_FROM (the asymptotic part); the crossover with Pinocchio: the first n at which
  ours costs more instructions than Pinocchio's, and the n at which the two tail fits cross;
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

from . import pinocchio as pn
from .cxx import BuildFailed, compile_all
from .harness import parse_header
from .machine import machine_info
from .report import portable_path, write_json
from .measure import (DEFAULT_BUILD_DIR, DEFAULT_CFLAGS, REPO, BenchError, Config, RobotContext, Settings, _default_cpu,
                      _log, link_harness, measure, ours_harness, prepare_pinocchio)
from .synthetic import DEFAULT_SEED, N_RANGE, chain_robot

FUNCTIONS = ("fk_jac", "mass", "gravity", "coriolis", "inverse_dynamics", "forward_dynamics",
             "inverse_dynamics_derivatives", "forward_dynamics_derivatives", "plant_rk4_jacobian", "ik_step",
             "ik_step_qp")
LITERAL = "coriolis_literal"
LABELS = {"fk_jac": "FK+J", "mass": "M", "gravity": "g", "coriolis": "C", "inverse_dynamics": "τ",
          "forward_dynamics": "fd", "inverse_dynamics_derivatives": "∂τ", "forward_dynamics_derivatives": "∂fd",
          "plant_rk4_jacobian": "RK4 Jacobian", "ik_step": "IK step", "ik_step_qp": "QP IK step", LITERAL: "C, literal Christoffel"}
PIN_LABELS = {"fk_jac": "FK+J", "mass": "crba", "gravity": "computeGeneralizedGravity",
              "coriolis": "computeCoriolisMatrix", "inverse_dynamics": "rnea", "forward_dynamics": "aba",
              "inverse_dynamics_derivatives": "computeRNEADerivatives",
              "forward_dynamics_derivatives": "computeABADerivatives",
              "plant_rk4_jacobian": "4 x computeABADerivatives + stages"}
FIT_TAIL_FROM = 7
# The literal C's compile time grows fastest of all (about x2 per joint); once the next n's is
# predicted above this, larger n are skipped for the literal curve (the other curves go on).
LITERAL_COMPILE_BUDGET_S = 90.0
# Every other function: compiled and run while its next compile is predicted (power law through
# its last two compile times) within this; the derivative C grows to megabytes at n = 30.
COMPILE_BUDGET_S = 1200.0
BUILD_REPEATS = 3  # functions whose build takes under a second: the fastest of a few (ms, noisy)

FULL = Settings(repeats=9, target_ms=10.0, warmup_ms=20.0, callgrind_calls=200, chunks=3)
QUICK = Settings(repeats=1, target_ms=0.5, warmup_ms=0.5, callgrind_calls=3)
QUICK_N = (2, 3, 4)
QUICK_FUNCTIONS = ("fk_jac", "mass", "coriolis", "inverse_dynamics", "ik_step")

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


def _generate(robot, log, functions=FUNCTIONS, literal: bool = True,
              only_studied: bool = False) -> tuple[dict, dict, list]:
    """Build every registered Function and emit its C, timed: ({suffix: figures}, {file: text},
    [(Function, builder)] of the scaling functions and the literal C)."""

    figs, files, selected = {}, {}, []
    for suffix, builder in [*REGISTRY, *([(LITERAL, build_christoffel_literal)] if literal else [])]:
        if only_studied and suffix not in functions:
            continue  # a run of a few functions at large n: the others' generation is not timed
        studied = suffix in functions or suffix == LITERAL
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
            if first > 1.0:  # slow enough to time once
                break
        figs[suffix] = {"build_s": build_s, "emit_s": emit_s, "first_s": first, "c_bytes": len(src.encode()),
                        "sx_instructions": int(f.n_instructions())}
        if studied:
            files[f"{f.name()}.c"] = src
            selected.append(_index_entry(f, builder, src))
    files[f"{robot.name}.h"] = index_header(robot, selected)
    return figs, files, selected


def _build(ctx: RobotContext, files: dict, skip: set[str]) -> dict[str, float]:
    """Write the sources, compile each function's file (timed; cached by source and flags; two at a
    time) but those in `skip` (beyond their compile budget), and link the harness of the rest."""
    cfg, log = ctx.config, ctx.log
    ctx.src_dir.mkdir(parents=True, exist_ok=True)
    for old in ctx.src_dir.glob("*"):
        old.unlink()
    for name, text in files.items():
        (ctx.src_dir / name).write_text(text, encoding="utf-8")
    ctx.specs = [s for s in ctx.specs if ctx.suffix(s.name) not in skip]
    paths = [ctx.src_dir / f"{spec.name}.c" for spec in ctx.specs]
    objects = compile_all(cfg.cc, cfg.cflags, paths, cfg.build_dir / "objects", log, f"[scaling] {ctx.robot.name}")
    link_harness(ctx, cfg, [o for o, _, _ in objects.values()], log)
    return {ctx.suffix(stem): secs for stem, (_, secs, _) in objects.items()}


def _next_compile(history: list[tuple[int, float]], n_next: int) -> float:
    """The compile seconds predicted at n_next from the last two (n, seconds): a power law."""
    if len(history) < 2:
        return history[-1][1] if history else 0.0
    (n0, c0), (n1, c1) = history[-2], history[-1]
    if c0 <= 0 or c1 <= 0 or n1 == n0:
        return c1
    k = max(0.0, math.log(c1 / c0) / math.log(n1 / n0))
    return c1 * (n_next / n1) ** k


def run_scaling(ns=None, quick: bool = False, *, seed: int = DEFAULT_SEED, cflags=None, cc: str | None = None,
                build_dir: str | Path | None = None, cpu: int | None = -2, callgrind: bool = True,
                pinocchio: bool | None = None, log: Callable[[str], None] = _log, functions=None,
                compile_budget_s: float = COMPILE_BUDGET_S, only_studied: bool = False,
                checkpoint: Callable[[dict], None] | None = None) -> dict:
    """The scaling study (see the module docstring); returns the dict ``bench/scaling.json`` holds.
    `pinocchio`: None = when not quick and its headers are there; True = required;
    `compile_budget_s`: see COMPILE_BUDGET_S; `checkpoint(results)` is called after every n with the
    results so far (``"complete": False``), so that a long run stopped part-way keeps its figures."""
    t_start = time.perf_counter()
    settings = QUICK if quick else FULL
    ns = tuple(ns) if ns else (QUICK_N if quick else N_RANGE)
    functions = tuple(functions) if functions else (QUICK_FUNCTIONS if quick else FUNCTIONS)
    cfg = Config(cc=cc or os.environ.get("CC", "gcc"), cflags=tuple(cflags) if cflags is not None else DEFAULT_CFLAGS,
                 build_dir=Path(build_dir) if build_dir else DEFAULT_BUILD_DIR / "scaling",
                 cpu=_default_cpu() if cpu == -2 else cpu, seed=1, callgrind=callgrind, settings=settings)
    cfg.pinning = "none" if cfg.cpu is None else f"taskset -c {cfg.cpu}"
    pin_build = None
    if pinocchio or (pinocchio is None and not quick):
        try:
            pin_build = pn.build_harness(pn.cxx_for(cfg.cc), cfg.cflags, log)
        except pn.PinocchioUnavailable as exc:
            if pinocchio:
                raise BenchError(f"Pinocchio: {exc}") from None
            log(f"note: no Pinocchio curves: {exc}")
    rows: dict[int, dict] = {}
    history: dict[str, list[tuple[int, float]]] = {}
    skip: dict[str, int] = {}  # function -> first n not compiled (beyond its budget)
    for k, n in enumerate(ns):
        t_n = time.perf_counter()
        robot = chain_robot(n, seed)
        log(f"[scaling] n = {n}: generating every registered function"
            + (" and the literal C" if LITERAL not in skip else ""))
        gen_figs, files, _ = _generate(robot, log, functions, literal=not only_studied,
                                       only_studied=only_studied)
        bdir = cfg.build_dir / robot.name
        header = bdir / "src" / f"{robot.name}.h"
        specs = parse_header(files[header.name])
        ctx = RobotContext(robot, bdir / "src", header, specs, bdir, cfg, log)
        bdir.mkdir(parents=True, exist_ok=True)
        log(f"[scaling] n = {n}: compiling {len(specs) - len(skip)} files" + (f" (beyond their compile budget: "
            f"{', '.join(sorted(skip))})" if skip else ""))
        try:
            compile_s = _build(ctx, files, set(skip))
        except BuildFailed as exc:
            raise BenchError(str(exc)) from None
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
        studied = [*functions, *([LITERAL] if LITERAL in gen_figs else [])]
        for suffix in studied:
            # beyond its compile budget: size and build time only (not compiled, not run)
            ours = figs["ours"].get(suffix, {})
            entry = {**gen_figs[suffix], "compile_s": compile_s.get(suffix), "ns": ours.get("ns"),
                     "ns_min": (ours.get("ns_spread") or {}).get("min"), "instructions": ours.get("instructions")}
            pin = figs.get("pinocchio", {}).get(suffix)
            if pin:
                entry.update(pinocchio_ns=pin["ns"], pinocchio_ns_min=pin["ns_spread"]["min"],
                             pinocchio_instructions=pin.get("instructions"))
            row["functions"][suffix] = entry
        rows[n] = row
        if k + 1 < len(ns):
            n_next = ns[k + 1]
            for suffix in studied:
                c = row["functions"][suffix]["compile_s"]
                if suffix in skip or c is None:
                    continue
                history.setdefault(suffix, []).append((n, c))
                hist = history[suffix]
                if suffix == LITERAL:  # about doubles per joint: extrapolate exponentially
                    nxt = hist[-1][1] * (hist[-1][1] / hist[-2][1]) ** ((n_next - hist[-1][0]) / (hist[-1][0] - hist[-2][0])) \
                        if len(hist) > 1 and hist[-2][1] > 0 else hist[-1][1]
                    budget = LITERAL_COMPILE_BUDGET_S
                else:
                    nxt, budget = _next_compile(hist, n_next), compile_budget_s
                if nxt > budget:
                    skip[suffix] = n_next
                    log(f"[scaling] {LABELS[suffix]}: compiled in {c:.0f} s at n = {n} (n = {n_next}: ~{nxt:.0f} s "
                        f"predicted, over the {budget:.0f} s budget): not compiled beyond")
        log(f"[scaling] n = {n} done in {time.perf_counter() - t_n:.0f} s (generation {row['generation_s']:.2f} s)")
        if checkpoint is not None:
            checkpoint(_results(rows, seed, functions, skip, compile_budget_s, cfg, settings, quick, pin_build,
                                t_start, complete=k + 1 == len(ns), planned=ns))
    return _results(rows, seed, functions, skip, compile_budget_s, cfg, settings, quick, pin_build, t_start,
                    complete=True, planned=ns)


def _results(rows, seed, functions, skip, compile_budget_s, cfg, settings, quick, pin_build, t_start, *,
             complete: bool, planned) -> dict:
    results = {"ns": list(rows), "rows": {str(n): r for n, r in rows.items()}, "seed": seed, "functions": list(functions),
               "complete": complete, "planned_ns": list(planned),
               "fits": fits(rows, functions), "fit_tail_from": FIT_TAIL_FROM, "skipped_from": dict(skip),
               "compile_budget_s": {"functions": compile_budget_s, "literal": LITERAL_COMPILE_BUDGET_S},
               "machine": machine_info(cfg.cc), "flags": " ".join(cfg.cflags), "quick": quick,
               "settings": {"repeats": settings.repeats, "target_ms": settings.target_ms,
                            "callgrind_calls": settings.callgrind_calls, "pinning": cfg.pinning},
               "pinocchio": {k: portable_path(v) if isinstance(v, Path) else v for k, v in pin_build.items()}
               if pin_build else None,
               "wall_s": time.perf_counter() - t_start}
    return results


GENERATION_KEYS = ("generation_s", "generation_functions", "c_bytes_all")  # a row's figures of the whole generation


def merge_results(base: dict, extra: dict) -> dict:
    """`base` with the figures of a second scaling run `extra` (same seed and flags; e.g. the heavy
    functions run on their own at larger n): for every n and function, `extra`'s entry where
    `base` has no instruction count; rows only in `extra` are added; the fits are recomputed. A row's
    generation figures ("generation (all)": time, function count, C size) are those of the run that
    generated more functions at that n (a one-function re-run merged first keeps the full run's);
    the functions in the order of :data:`FUNCTIONS`."""
    if (base.get("seed"), base.get("flags")) != (extra.get("seed"), extra.get("flags")):
        raise BenchError("scaling runs of other seeds or flags cannot be merged")
    rows = {int(n): r for n, r in base["rows"].items()}
    for n_txt, row in extra["rows"].items():
        n = int(n_txt)
        if n not in rows:
            rows[n] = row
            continue
        if row.get("generation_functions", 0) > rows[n].get("generation_functions", 0):
            rows[n].update({k: row[k] for k in GENERATION_KEYS if k in row})
        mine = rows[n]["functions"]
        for suffix, entry in row["functions"].items():
            if mine.get(suffix, {}).get("instructions") is None and entry.get("instructions") is not None:
                mine[suffix] = entry
    functions = sorted(dict.fromkeys([*base["functions"], *extra["functions"]]),
                       key=lambda s: FUNCTIONS.index(s) if s in FUNCTIONS else len(FUNCTIONS))
    rows = dict(sorted(rows.items()))
    skipped = {}
    for suffix in (*functions, LITERAL):
        last = max((n for n, r in rows.items() if r["functions"].get(suffix, {}).get("instructions")), default=None)
        later = [n for n in rows if last is not None and n > last]
        if later:
            skipped[suffix] = min(later)
    out = dict(base)
    out.update(ns=list(rows), rows={str(n): r for n, r in rows.items()}, functions=functions,
               fits=fits(rows, functions), skipped_from=skipped,
               merged_from=[*base.get("merged_from", []),  # every merge kept, in order
                            {"functions": extra["functions"], "ns": extra["ns"], "wall_s": extra.get("wall_s"),
                             "compile_budget_s": extra.get("compile_budget_s")}],
               wall_s=(base.get("wall_s") or 0) + (extra.get("wall_s") or 0))
    return out


METRICS = ("instructions", "ns_min", "c_bytes", "build_s", "compile_s", "pinocchio_instructions", "pinocchio_ns_min")


def fits(rows: dict[int, dict], functions=FUNCTIONS) -> dict:
    """{function: {metric: {"all": slope, "tail": slope, "n": [...]}, "crossover": {...}}} and the total
    generation time's."""
    out: dict = {}
    ns = sorted(rows)
    for suffix in (*functions, LITERAL):
        per: dict = {}
        for metric in METRICS:
            pts = [(n, rows[n]["functions"].get(suffix, {}).get(metric)) for n in ns]
            pts = [(n, y) for n, y in pts if y is not None]
            if len(pts) < 2:
                continue
            per[metric] = {"all": fit_exponent(*zip(*pts)),
                           "tail": fit_exponent(*zip(*[(n, y) for n, y in pts if n >= FIT_TAIL_FROM]))
                           if sum(1 for n, _ in pts if n >= FIT_TAIL_FROM) >= 2 else None,
                           "n": [n for n, _ in pts]}
        cross = crossover(rows, suffix)
        if cross:
            per["crossover"] = cross
        out[suffix] = per
    out["generation"] = {"generation_s": {"all": fit_exponent(ns, [rows[n]["generation_s"] for n in ns])}}
    return out


def _tail_fit(ns, ys) -> tuple[float, float] | None:
    """(k, log a) of y = a n^k by least squares on the tail (n >= FIT_TAIL_FROM)."""
    pts = [(math.log(n), math.log(y)) for n, y in zip(ns, ys) if n >= FIT_TAIL_FROM and y]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    k, c = np.polyfit(x, y, 1)
    return float(k), float(c)


def crossover(rows: dict[int, dict], suffix: str) -> dict | None:
    """Ours against Pinocchio in instructions: the ratio at each measured n, the first n where ours
    costs more ("measured"), and where the tail fits y = a n^k cross ("predicted": None when they
    diverge, i.e. ours grows no faster and starts below)."""
    pts = [(n, rows[n]["functions"].get(suffix, {})) for n in sorted(rows)]
    pts = [(n, f["instructions"], f["pinocchio_instructions"]) for n, f in pts
           if f.get("instructions") and f.get("pinocchio_instructions")]
    if len(pts) < 2:
        return None
    ratio = {n: o / p for n, o, p in pts}
    first = next((n for n, o, p in pts if o >= p), None)
    a = _tail_fit([n for n, _, _ in pts], [o for _, o, _ in pts])
    b = _tail_fit([n for n, _, _ in pts], [p for _, _, p in pts])
    predicted = None
    if a and b and abs(a[0] - b[0]) > 1e-9:
        n_star = math.exp((b[1] - a[1]) / (a[0] - b[0]))
        if a[0] > b[0] and n_star > 1:  # ours grows faster: it catches up at n_star
            predicted = n_star
    return {"ratio": {str(n): r for n, r in ratio.items()}, "measured": first, "predicted": predicted,
            "ours_tail": a[0] if a else None, "pinocchio_tail": b[0] if b else None}


# ---- report ------------------------------------------------------------------------------------


def _e(x) -> str:
    return "-" if x is None else f"{x:.2f}"


def _fns(results: dict) -> list[str]:
    return [f for f in (*results.get("functions", FUNCTIONS), LITERAL) if results["fits"].get(f)]


def _n(x) -> str:
    return "-" if x is None else (f"{x:.0f}" if x >= 10 else f"{x:.1f}")


def markdown(results: dict) -> str:
    rows = {int(n): r for n, r in results["rows"].items()}
    ns = sorted(rows)
    fit = results["fits"]
    tail = results["fit_tail_from"]
    skipped = results.get("skipped_from") or {}
    out = [f"Seeded synthetic standard-DH chains (bench/synthetic.py, seed {results['seed']}), n = "
           f"{', '.join(map(str, ns))}; `{results['flags']}` for both. Growth exponent k of y ∝ n^k: least squares on "
           f"(log n, log y) over all n, and over n >= {tail} (in brackets). Crossover: the first measured n at which "
           "ours costs more instructions than Pinocchio (none: ours is below at every measured n), and the n at which "
           "the two tail fits cross (none: they do not, ours grows no faster).", ""]
    head = ["function", "instr/call", "ns/call (fastest repeat)", "C size", "symbolic build", "compile",
            "Pinocchio instr/call", "Pinocchio ns/call", f"ours / Pinocchio at n = {ns[0]}, 7, {ns[-1]}",
            "crossover measured / predicted"]
    out += ["| " + " | ".join(head) + " |", "|:---|" + "---:|" * (len(head) - 1)]
    for suffix in _fns(results):
        f = fit.get(suffix, {})
        label = LABELS[suffix]
        ninstr = (f.get("instructions") or {}).get("n") or []
        if ninstr and max(ninstr) < ns[-1]:
            label += f" (run to n = {max(ninstr)})"
        cells = [label]
        for metric in METRICS:
            m = f.get(metric)
            cells.append("-" if not m else f"{_e(m['all'])} ({_e(m['tail'])})")
        cr = f.get("crossover")
        if cr:
            r = cr["ratio"]
            cells.append(" / ".join(f"{r[str(n)]:.2f}" if str(n) in r else "-" for n in (ns[0], 7, ns[-1])))
            cells.append(f"{cr['measured'] or 'none'} / {_n(cr['predicted']) if cr['predicted'] else 'none'}")
        else:
            cells += ["-", "-"]
        out.append("| " + " | ".join(cells) + " |")
    g = fit["generation"]["generation_s"]["all"]
    out += ["", f"Generation of every registered function ({rows[ns[-1]]['generation_functions']} of them) grows as "
            f"n^{_e(g)}; at n = {ns[-1]} it takes {rows[ns[-1]]['generation_s']:.1f} s."]
    if skipped:
        out += ["", "Not compiled beyond their compile budget (size and build time still measured): "
                + ", ".join(f"{LABELS[s]} from n = {n}" for s, n in skipped.items()) + "."]
    out.append("")
    fns = [s for s in _fns(results) if s != LITERAL]
    head = ["n", "generation (all)", "C size (all)", *[f"{LABELS[s]}" for s in fns], LABELS[LITERAL]]
    out += ["Instructions per call, ours (Pinocchio's in brackets):", "",
            "| " + " | ".join(head) + " |", "|" + "---:|" * len(head)]
    for n in ns:
        r = rows[n]
        fn = r["functions"]
        cells = [str(n), f"{r['generation_s']:.2f} s", f"{r['c_bytes_all'] / 1024:.0f} kB"]
        for s_ in fns:
            e = fn.get(s_, {})
            txt = _i(e.get("instructions"))
            if e.get("pinocchio_instructions"):
                txt += f" ({_i(e['pinocchio_instructions'])})"
            cells.append(txt)
        cells.append(_i(fn.get(LITERAL, {}).get("instructions")))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def _i(x) -> str:
    return "-" if x is None else f"{x:,.0f}"


COLORS = {"fk_jac": "tab:blue", "mass": "tab:orange", "gravity": "tab:olive", "coriolis": "tab:green",
          "inverse_dynamics": "tab:red", "forward_dynamics": "tab:brown", "inverse_dynamics_derivatives": "tab:pink",
          "forward_dynamics_derivatives": "tab:cyan", "plant_rk4_jacobian": "black", "ik_step": "tab:purple",
          "ik_step_qp": "tab:gray",
          LITERAL: "darkgray"}
GROUPS = (("fk_jac", "mass", "gravity", "coriolis", "inverse_dynamics", "forward_dynamics", "ik_step", "ik_step_qp",
           LITERAL),
          ("inverse_dynamics_derivatives", "forward_dynamics_derivatives", "plant_rk4_jacobian"))


def _loglog(ax, ns, title):
    ax.set_xscale("log")
    ax.set_yscale("log")
    ticks = [n for n in ns if n in (2, 3, 4, 5, 7, 10, 14, 20, 30) or n == ns[-1]]
    ax.set_xticks(ticks)
    ax.set_xticklabels([str(n) for n in ticks])
    ax.minorticks_off()
    ax.set_xlabel("joints n")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="major", alpha=0.3)


def figure(results: dict, path: Path) -> Path:
    """The log-log figure: instructions per call of ours and Pinocchio (two panels: kinematics and
    dynamics, derivatives), ours / Pinocchio (the crossover is where a curve crosses 1), ns per
    call, C size, build and compile times, vs n."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = {int(n): r for n, r in results["rows"].items()}
    ns = sorted(rows)
    fit = results["fits"]
    present = set(_fns(results))
    fig, axes = plt.subplots(3, 2, figsize=(12, 12.5))

    def series(suffix, metric):
        pts = [(n, rows[n]["functions"].get(suffix, {}).get(metric)) for n in ns]
        return [n for n, y in pts if y is not None], [y for _, y in pts if y is not None]

    for ax, group, title in ((axes[0, 0], GROUPS[0], "instructions per call (callgrind): kinematics, dynamics, IK"),
                             (axes[0, 1], GROUPS[1], "instructions per call (callgrind): derivatives")):
        for suffix in group:
            if suffix not in present:
                continue
            x, y = series(suffix, "instructions")
            if x:
                k = (fit[suffix].get("instructions") or {}).get("all")
                ax.plot(x, y, marker="o", ms=3, color=COLORS[suffix], ls=":" if suffix == LITERAL else "-",
                        label=f"{LABELS[suffix]} ~n^{_e(k)}")
            xp, yp = series(suffix, "pinocchio_instructions")
            if xp:
                kp = (fit[suffix].get("pinocchio_instructions") or {}).get("all")
                ax.plot(xp, yp, marker="^", ms=3, ls="--", color=COLORS[suffix], alpha=0.7,
                        label=f"Pinocchio {PIN_LABELS[suffix]} ~n^{_e(kp)}")
        _loglog(ax, ns, title)
        ax.legend(fontsize=6, loc="upper left", ncol=2 if group is GROUPS[0] else 1)
    ax = axes[1, 0]
    for suffix in _fns(results):
        cr = fit[suffix].get("crossover")
        if not cr:
            continue
        x = sorted(int(n) for n in cr["ratio"])
        ax.plot(x, [cr["ratio"][str(n)] for n in x], marker="o", ms=3, color=COLORS[suffix],
                label=f"{LABELS[suffix]}" + (f" (crosses at n ≈ {_n(cr['predicted'])})" if cr["predicted"] else ""))
    ax.axhline(1.0, color="black", lw=0.8)
    _loglog(ax, ns, "ours / Pinocchio, instructions (above 1: Pinocchio cheaper)")
    ax.legend(fontsize=6, loc="lower right", ncol=2)
    ax = axes[1, 1]
    for suffix in _fns(results):
        x, y = series(suffix, "ns_min")
        if x:
            ax.plot(x, y, marker="o", ms=3, color=COLORS[suffix], ls=":" if suffix == LITERAL else "-", label=LABELS[suffix])
        xp, yp = series(suffix, "pinocchio_ns_min")
        if xp:
            ax.plot(xp, yp, marker="^", ms=3, ls="--", color=COLORS[suffix], alpha=0.7)
    _loglog(ax, ns, "ns per call (fastest repeat; dashed: Pinocchio; a shared machine)")
    ax.legend(fontsize=6, loc="upper left", ncol=2)
    ax = axes[2, 0]
    for suffix in _fns(results):
        x, y = series(suffix, "c_bytes")
        ax.plot(x, y, marker="o", ms=3, color=COLORS[suffix], ls=":" if suffix == LITERAL else "-",
                label=f"{LABELS[suffix]} ~n^{_e((fit[suffix].get('c_bytes') or {}).get('all'))}")
    _loglog(ax, ns, "generated C size (bytes)")
    ax.legend(fontsize=6, loc="upper left", ncol=2)
    ax = axes[2, 1]
    for suffix in _fns(results):
        pts = [(n, rows[n]["functions"].get(suffix, {})) for n in ns]
        x = [n for n, f in pts if f]
        y = [f["build_s"] + f["emit_s"] for _, f in pts if f]
        ax.plot(x, y, marker="o", ms=3, color=COLORS[suffix], ls=":" if suffix == LITERAL else "-",
                label=f"{LABELS[suffix]} build ~n^{_e(fit_exponent(x, y))}")
        xc, yc = series(suffix, "compile_s")
        if xc:
            ax.plot(xc, yc, marker="s", ms=3, color=COLORS[suffix], ls="-.", alpha=0.6,
                    label=f"{LABELS[suffix]} compile ~n^{_e(fit_exponent(xc, yc))}")
    ax.plot(ns, [rows[n]["generation_s"] for n in ns], color="black", marker="D", ms=3,
            label=f"all {rows[ns[-1]]['generation_functions']} functions: generation "
            f"~n^{_e(fit['generation']['generation_s']['all'])}")
    _loglog(ax, ns, "symbolic build + emit, and compile (s)")
    ax.legend(fontsize=5.5, ncol=2, loc="upper left")
    fig.suptitle(f"Scaling over synthetic DH chains (seed {results['seed']}, {results['flags']}): solid = generated C, "
                 "dashed = Pinocchio C++, dotted = literal Christoffel C, dash-dot = compile", fontsize=10)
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
    for suffix in _fns(results):
        f = results["fits"].get(suffix, {})
        if "instructions" in f:
            pin = f.get("pinocchio_instructions")
            cr = f.get("crossover")
            lines.append(f"  {LABELS[suffix]:24s} instructions ~ n^{_e(f['instructions']['all'])} "
                         f"(n>={results['fit_tail_from']}: {_e(f['instructions']['tail'])})"
                         + (f"; Pinocchio ~ n^{_e(pin['all'])} ({_e(pin['tail'])})" if pin else "")
                         + (f"; crossover measured {cr['measured'] or 'none'}, predicted "
                            f"{_n(cr['predicted']) if cr['predicted'] else 'none'}" if cr else ""))
    lines.append(f"  generation of all functions at n = {ns[-1]}: {rows[ns[-1]]['generation_s']:.1f} s")
    return "\n".join(lines)


def main_scaling(args) -> int:  # called by bench.__main__
    out = args.output if args.output is not None else (None if args.quick else DEFAULT_JSON)
    save = None
    if out is not None and not args.no_output:
        def save(partial: dict) -> None:  # after every n: a run stopped part-way keeps what it measured
            write_json(partial, out)
    res = run_scaling(args.scaling_n or None, quick=args.quick, cflags=args.cflags_list, cc=args.cc,
                      build_dir=args.build_dir / "scaling" if args.build_dir else None,
                      cpu=None if args.no_pin else args.cpu, callgrind=not args.no_callgrind,
                      pinocchio=False if args.no_pinocchio else (True if args.pinocchio else None),
                      functions=args.function, checkpoint=save,
                      compile_budget_s=getattr(args, "scaling_budget", None) or COMPILE_BUDGET_S,
                      only_studied=getattr(args, "scaling_only", False))
    print(markdown(res) if args.markdown else text_summary(res))
    if out is not None and not args.no_output:
        write_json(res, out)
        print(f"bench: wrote {out}", file=sys.stderr)
    fig_path = args.figure if args.figure is not None else (None if args.quick else DEFAULT_FIGURE)
    if fig_path is not None:
        figure(res, fig_path)
        print(f"bench: wrote {fig_path} ({fig_path.stat().st_size / 1024:.0f} kB)", file=sys.stderr)
    return 0
