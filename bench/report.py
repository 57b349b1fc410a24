"""Printing the results dict of :func:`bench.measure.run`: a plain table, Markdown, JSON.

Columns come in one group per implementation found in the results (``ours_*`` now; a later
``pinocchio_*`` gets its own group without changes here).
"""
from __future__ import annotations

import json
from pathlib import Path

LABELS = {"ours": "generated C", "pinocchio": "Pinocchio"}


def implementations(results: dict) -> list[str]:
    return list(results.get("settings", {}).get("implementations", ["ours"]))


def fmt_ns(x: float | None) -> str:
    if x is None:
        return "-"
    if x >= 1000:
        return f"{x / 1000:.2f} µs"
    return f"{x:.1f} ns" if x < 100 else f"{x:.0f} ns"


def fmt_instr(x: float | None) -> str:
    return "-" if x is None else f"{x:,.0f}"


def fmt_spread(s: dict | None) -> str:
    if not s:
        return "-"
    return f"{fmt_ns(s['min'])} – {fmt_ns(s['max'])}"


def _status(fig: dict, impl: str = "ours") -> str:
    t, v = fig.get("target_ns"), fig.get(f"{impl}_ns")
    if t is None or v is None:
        return ""
    return "ok" if v <= t else "OVER"


def _rows(results: dict, robot: str) -> tuple[list[str], list[list[str]]]:
    impls = implementations(results)
    head = ["function"]
    for impl in impls:
        label = LABELS.get(impl, impl)
        head += [f"{label} ns/call (median)", "spread (min – max)", "instr/call"]
    head += ["target", ""]
    rows = []
    for suffix, fig in results[robot].items():
        generic = any(fig.get(f"{impl}_generic_inputs") for impl in impls)
        row = [f"{robot}_{suffix}" + (" *" if generic else "")]
        for impl in impls:
            row += [fmt_ns(fig.get(f"{impl}_ns")), fmt_spread(fig.get(f"{impl}_ns_spread")),
                    fmt_instr(fig.get(f"{impl}_instructions"))]
        t = fig.get("target_ns")
        row += [f"<= {fmt_ns(t)}" if t is not None else "", _status(fig)]
        rows.append(row)
    return head, rows


def _footnotes(results: dict, robot: str) -> list[str]:
    marked = {}
    for suffix, fig in results[robot].items():
        for impl in implementations(results):
            if fig.get(f"{impl}_generic_inputs"):
                marked[suffix] = fig[f"{impl}_generic_inputs"]
    if not marked:
        return []
    what = "; ".join(f"{s}: {', '.join(v)}" for s, v in marked.items())
    return [f"* inputs with no input model, drawn from uniform(-0.5, 0.5) (figures may not be typical): {what}"]


def _build_line(results: dict, robot: str) -> str:
    b = results["build"][robot]
    if b.get("partial"):
        return (f"generation {b['generation_s']:.2f} s + compile {b['compile_s']:.2f} s (only the "
                f"{b['n_files']} selected files: no build target)")
    status = "ok" if b["total_s"] <= b["target_s"] else "OVER"
    return (f"generation {b['generation_s']:.2f} s + compile {b['compile_s']:.2f} s ({b['n_files']} files)"
            f" = {b['total_s']:.2f} s  (target <= {b['target_s']:.0f} s: {status})")


def header_lines(results: dict) -> list[str]:
    m, s = results["machine"], results["settings"]
    cores = f"{m['logical_cpus']} logical CPUs" + (f", {m['physical_cores']} cores" if m.get("physical_cores") else "")
    extra = ", virtual machine" if m.get("virtualized") else ""
    gov = f", governor {m['scaling_governor']}" if m.get("scaling_governor") else ""
    lines = [
        f"machine:  {m['cpu_model']} ({cores}{extra}{gov}), {m['kernel']} {m['arch']}",
        f"compiler: {m['compiler']}",
        f"flags:    {results['flags']}   (the harness: the same{' + ' + s['harness_cflags'] if s['harness_cflags'] else ''}, "
        f"linked with {s['harness_ldflags']})",
        f"timing:   median of {s['repeats']} repeats of N calls, N chosen for ~{s['target_ms']:g} ms a repeat, "
        f"after {s['warmup_ms']:g} ms warm-up; CLOCK_MONOTONIC; pinned: {s['pinning']}",
        f"counts:   {m['valgrind'] or 'valgrind (not found)'} --tool=callgrind, {s['callgrind_calls']} calls a function, "
        "instructions inside the function incl. libm",
    ]
    load = m.get("loadavg_1min") or {}
    if load.get("start") is not None:
        lines.append(f"load:     1-min load average {load['start']:.2f} at the start, {load['end']:.2f} at the end "
                     f"(other processes share the {m['logical_cpus']} CPUs: timings are noisier when high)")
    if s.get("quick"):
        lines.append("mode:     --quick (smoke test: figures are rough)")
    return lines


def text_report(results: dict) -> str:
    out = header_lines(results)
    for robot in results["robots"]:
        head, rows = _rows(results, robot)
        widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head))]
        out += ["", f"{robot}: {_build_line(results, robot)}"]
        overhead = results["build"][robot].get("loop_overhead_ns")
        if overhead is not None:
            out.append(f"  (the harness loop around an empty function costs {fmt_ns(overhead)} a call; "
                       "included in the figures below, not subtracted)")
        if not results["build"][robot].get("verified", True):
            out.append("  (harness outputs not checked against CasADi, or different: see stderr)")
        line = "  ".join(h.ljust(w) if k == 0 else h.rjust(w) for k, (h, w) in enumerate(zip(head, widths)))
        out += [line.rstrip(), "-" * len(line.rstrip())]
        for r in rows:
            out.append("  ".join(c.ljust(w) if k == 0 else c.rjust(w) for k, (c, w) in enumerate(zip(r, widths))).rstrip())
        out += _footnotes(results, robot)
    out.append(f"\nwall time {results['settings']['wall_s']:.1f} s")
    return "\n".join(out)


def markdown_report(results: dict) -> str:
    out = []
    m = results["machine"]
    s = results["settings"]
    out.append(f"Measured on {m['cpu_model']} ({m['logical_cpus']} logical CPUs"
               + (", virtual machine" if m.get("virtualized") else "") + f"), {m['compiler']}, "
               f"`{results['flags']}`; median of {s['repeats']} repeats of a tight C loop pinned to one core "
               f"({s['pinning']}); instructions per call from `valgrind --tool=callgrind`"
               f"{' (quick mode: rough figures)' if s.get('quick') else ''}.")
    for robot in results["robots"]:
        head, rows = _rows(results, robot)
        if not any(r[-1] for r in rows):  # no targets for this robot: drop the two target columns
            head, rows = head[:-2], [r[:-2] for r in rows]
        overhead = results["build"][robot].get("loop_overhead_ns")
        loop = f"; the harness loop alone costs {fmt_ns(overhead)} a call (included)" if overhead is not None else ""
        out += ["", f"**{robot}**: {_build_line(results, robot)}{loop}", ""]
        out.append("| " + " | ".join(h or "status" for h in head) + " |")
        out.append("|" + "|".join([":---"] + ["---:"] * (len(head) - 1)) + "|")
        for r in rows:
            name, star = (r[0][:-2], " \\*") if r[0].endswith(" *") else (r[0], "")
            out.append("| " + " | ".join([f"`{name}`{star}", *r[1:]]) + " |")
        notes = ["\\" + n for n in _footnotes(results, robot)]  # "\*": not a list item
        out += ["", *notes] if notes else []
    return "\n".join(out)


def write_json(results: dict, path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(results, indent=2, default=str) + "\n", encoding="utf-8")
