"""Printing the results dict of :func:`bench.measure.run`: a plain table, Markdown, JSON.

With Pinocchio figures in the results, each robot gets a side-by-side table of the functions that
have a Pinocchio counterpart (ns and instructions of both, the ratio ours / Pinocchio, the target
ratio and whether it is met), then the other generated functions alone.

The JSON files are committed, so :func:`write_json` records every path portably
(:func:`portable_path`): relative to the repository, to the cache or to ``site-packages``, else
by its file name; never the machine's absolute paths.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CACHE_VARIABLE = "COBOT_CASADI_CACHE"  # the cache root (default ~/.cache/cobot-casadi), as the package uses it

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


def fmt_ratio(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}x"


def fmt_spread(s: dict | None) -> str:
    if not s:
        return "-"
    return f"{fmt_ns(s['min'])} – {fmt_ns(s['max'])}"


def _status(fig: dict, impl: str = "ours") -> str:
    t, v = fig.get("target_ns"), fig.get(f"{impl}_ns")
    if t is None or v is None:
        return ""
    return "ok" if v <= t else "OVER"


def _met(fig: dict) -> str:
    met = fig.get("target_met")
    if not met:
        return ""
    words = [f"{'time' if k == 'ns' else 'instr'} {'ok' if v else 'MISSED'}" for k, v in met.items()]
    return ", ".join(words)


def _compared(results: dict, robot: str) -> list[str]:
    return [s for s, fig in results[robot].items() if fig.get("pinocchio_ns") is not None]


def _comparison_rows(results: dict, robot: str) -> tuple[list[str], list[list[str]]]:
    head = ["function", "Pinocchio call", "ours ns", "Pinocchio ns", "ratio (time)", "ours instr", "Pinocchio instr",
            "ratio (instr)", "target", "met", "in libm (ours / Pinocchio)", "ratio (instr, excl. libm)"]
    rows = []
    for suffix in _compared(results, robot):
        fig = results[robot][suffix]
        t = fig.get("target_ratio")
        rows.append([suffix, fig.get("pinocchio_call", ""), fmt_ns(fig.get("ours_ns")), fmt_ns(fig.get("pinocchio_ns")),
                     fmt_ratio(fig.get("ratio_ns")), fmt_instr(fig.get("ours_instructions")),
                     fmt_instr(fig.get("pinocchio_instructions")), fmt_ratio(fig.get("ratio_instructions")),
                     f"<= {t:g}x" if t is not None else "", _met(fig),
                     f"{fmt_instr(fig.get('ours_libm_instructions'))} / {fmt_instr(fig.get('pinocchio_libm_instructions'))}"
                     if fig.get("ours_libm_instructions") is not None else "-",
                     fmt_ratio(fig.get("ratio_instructions_excluding_libm"))])
    return head, rows


def _rows(results: dict, robot: str, skip: set[str] = frozenset()) -> tuple[list[str], list[list[str]]]:
    """Our functions alone (the ones in `skip` left out)."""
    head = ["function", "ns/call (median)", "spread (min – max)", "instr/call", "target", ""]
    rows = []
    for suffix, fig in results[robot].items():
        if suffix in skip:
            continue
        generic = bool(fig.get("ours_generic_inputs"))
        t = fig.get("target_ns")
        rows.append([f"{robot}_{suffix}" + (" *" if generic else ""), fmt_ns(fig.get("ours_ns")),
                     fmt_spread(fig.get("ours_ns_spread")), fmt_instr(fig.get("ours_instructions")),
                     f"<= {fmt_ns(t)}" if t is not None else "", _status(fig)])
    return head, rows


def _footnotes(results: dict, robot: str) -> list[str]:
    marked = {s: f["ours_generic_inputs"] for s, f in results[robot].items() if f.get("ours_generic_inputs")}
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


def _check_line(results: dict, robot: str) -> str | None:
    chk = results["build"][robot].get("pinocchio_check")
    if not chk:
        return None
    errs = chk["max_rel_diff"]
    worst = max(errs.values()) if errs else 0.0
    return (f"equality first: Pinocchio and the generated C at the benchmark's inputs differ by at most "
            f"{worst:.1e} (relative to max(1, |value|); tolerance {chk['tolerance']:g}: "
            f"{'ok' if chk['ok'] else 'ABOVE'})")


def _overhead_line(results: dict, robot: str) -> str | None:
    b = results["build"][robot]
    ours, pin = b.get("loop_overhead_ns"), b.get("pinocchio_loop_overhead_ns")
    if ours is None:
        return None
    txt = f"the harness loop around an empty function costs {fmt_ns(ours)} a call"
    if pin is not None:
        txt += f" (Pinocchio's loop: {fmt_ns(pin)})"
    return txt + "; included in the times, not subtracted (instruction counts are of the call alone)"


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
    ]
    pin = results.get("pinocchio")
    if pin:
        how = "cached binary" if pin.get("cached") else f"compiled in {pin['compile_s']:.0f} s, now cached"
        lines.append(f"pinocchio: {pin['pinocchio_version']} headers (PyPI pin), Eigen {pin['eigen_version']}, "
                     f"{pin['cxx']} {pin['flags']} ({how})")
    lines += [
        f"timing:   median of {s['repeats']} repeats of N calls, N chosen for ~{s['target_ms']:g} ms a repeat, "
        f"after {s['warmup_ms']:g} ms warm-up; CLOCK_MONOTONIC; pinned: {s['pinning']}"
        + (f"; repeats alternate between the implementations in {s['chunks']} chunks" if pin and s.get("chunks", 1) > 1 else ""),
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


def _plain_table(head: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[k]) for r in [head, *rows]) for k in range(len(head))]
    fmt = lambda r: "  ".join(c.ljust(w) if k < 2 else c.rjust(w) for k, (c, w) in enumerate(zip(r, widths))).rstrip()  # noqa: E731
    line = fmt(head)
    return [line, "-" * len(line), *map(fmt, rows)]


def text_report(results: dict) -> str:
    out = header_lines(results)
    for robot in results["robots"]:
        out += ["", f"{robot}: {_build_line(results, robot)}"]
        for extra in (_check_line(results, robot), _overhead_line(results, robot)):
            if extra:
                out.append(f"  ({extra})")
        if not results["build"][robot].get("verified", True):
            out.append("  (harness outputs not checked against CasADi, or different: see stderr)")
        compared = _compared(results, robot)
        if compared:
            out += ["", *_plain_table(*_comparison_rows(results, robot)), ""]
        head, rows = _rows(results, robot, skip=set(compared))
        if rows:
            out += _plain_table(head, rows)
        out += _footnotes(results, robot)
    out.append(f"\nwall time {results['settings']['wall_s']:.1f} s")
    return "\n".join(out)


def _md_table(head: list[str], rows: list[list[str]], code_first: bool = True) -> list[str]:
    out = ["| " + " | ".join(h or "status" for h in head) + " |",
           "|" + "|".join([":---"] + [":---" if h == "Pinocchio call" else "---:" for h in head[1:]]) + "|"]
    for r in rows:
        name, star = (r[0][:-2], " \\*") if r[0].endswith(" *") else (r[0], "")
        first = f"`{name}`{star}" if code_first else name + star
        cells = [first, *(f"`{c}`" if head[k + 1] == "Pinocchio call" and c else c for k, c in enumerate(r[1:]))]
        out.append("| " + " | ".join(cells) + " |")
    return out


def markdown_machine(results: dict) -> str:
    m, s = results["machine"], results["settings"]
    txt = (f"Measured on {m['cpu_model']} ({m['logical_cpus']} logical CPUs"
           + (", virtual machine" if m.get("virtualized") else "") + f"), {m['kernel']}, {m['compiler']}, "
           f"`{results['flags']}`; median of {s['repeats']} repeats of a tight C loop pinned to one core "
           f"({s['pinning']}); instructions per call from `valgrind --tool=callgrind` ({m.get('valgrind') or '?'})"
           f"{' (quick mode: rough figures)' if s.get('quick') else ''}.")
    pin = results.get("pinocchio")
    if pin:
        txt += (f" Pinocchio {pin['pinocchio_version']} (headers of PyPI `pin`, Eigen {pin['eigen_version']}) "
                f"compiled by the same compiler with `{pin['flags']}`; its repeats alternate with ours in "
                f"{s.get('chunks', 1)} chunks.")
    load = m.get("loadavg_1min") or {}
    if load.get("start") is not None:
        txt += f" 1-min load average {load['start']:.2f} at the start, {load['end']:.2f} at the end."
    return txt


def markdown_report(results: dict) -> str:
    out = [markdown_machine(results)]
    for robot in results["robots"]:
        notes = [x for x in (_check_line(results, robot), _overhead_line(results, robot)) if x]
        out += ["", f"**{robot}**: {_build_line(results, robot)}" + "".join(f"; {x}" for x in notes), ""]
        compared = _compared(results, robot)
        if compared:
            head, rows = _comparison_rows(results, robot)
            out += _md_table(head, rows) + [""]
        head, rows = _rows(results, robot, skip=set(compared))
        if not any(r[-1] for r in rows):  # no ns targets: drop the two target columns
            head, rows = head[:-2], [r[:-2] for r in rows]
        if rows:
            if compared:
                out += ["Other generated functions (no Pinocchio counterpart timed):", ""]
            out += _md_table(head, rows)
        notes = ["\\" + n for n in _footnotes(results, robot)]  # "\*": not a list item
        out += ["", *notes] if notes else []
    targets = targets_table(results)
    if targets:
        out += ["", "Targets (ours / Pinocchio; ✗ = missed):", "", *targets]
    return "\n".join(out)


def targets_table(results: dict) -> list[str]:
    """Markdown: the ratio targets against every robot's time and instruction ratios."""
    from .measure import TARGET_RATIOS

    robots = [r for r in results["robots"] if _compared(results, r)]
    if not robots:
        return []
    head = ["function", "target", *[f"{r} {k}" for r in robots for k in ("time", "instr")], "verdict"]
    out = ["| " + " | ".join(head) + " |", "|:---|" + "---:|" * (len(head) - 2) + ":---|"]
    for suffix, target in TARGET_RATIOS.items():
        cells, missed = [suffix, f"<= {target:g}x"], []
        for r in robots:
            fig = results[r].get(suffix, {})
            for key, word in (("ns", "time"), ("instructions", "instr")):
                ratio = fig.get(f"ratio_{key}")
                ok = ratio is not None and ratio <= target
                cells.append("-" if ratio is None else f"{ratio:.2f}x" + ("" if ok else " **✗**"))
                if ratio is not None and not ok:
                    missed.append(f"{r} {word}")
        cells.append("met" if not missed else "missed: " + ", ".join(missed))
        out.append("| " + " | ".join(cells) + " |")
    return out


def _cache_root() -> Path:
    return Path(os.environ.get(CACHE_VARIABLE, Path.home() / ".cache" / "cobot-casadi"))


def portable_path(path: str | Path) -> str:
    """`path` as the committed JSON records it: relative to the repository (``generated/cobot7``),
    else relative to the cache (``$COBOT_CASADI_CACHE/bench/pinocchio-<key>/pinocchio_harness``),
    else from the ``site-packages`` folder on (``site-packages/cmeel.prefix/include``), else its
    file name alone.

    >>> portable_path(REPO / "generated" / "cobot7")
    'generated/cobot7'
    >>> portable_path("/opt/x/lib/python3.11/site-packages/casadi/include/eigen3")
    'site-packages/casadi/include/eigen3'
    >>> portable_path("/usr/include/eigen3")
    'eigen3'
    """
    p = Path(os.path.expanduser(str(path)))
    if not p.is_absolute():
        return p.as_posix()
    p = Path(os.path.normpath(p))
    for root, prefix in ((REPO, ""), (_cache_root(), f"${CACHE_VARIABLE}/")):
        for base in {root, root.resolve()}:
            if p.is_relative_to(base) and p != base:
                return prefix + p.relative_to(base).as_posix()
    if "site-packages" in p.parts:
        parts = p.parts
        k = len(parts) - 1 - parts[::-1].index("site-packages")  # the innermost site-packages
        return Path(*parts[k:]).as_posix()
    return p.name


def _portable_text(text: str) -> str:
    """A string with every word that is an absolute path (or ``-I``/``-L`` of one, or a ``-Wl,``
    option's) made portable.

    >>> _portable_text("g++ x.cpp -Wl,-rpath,/opt/v/lib/python3.11/site-packages/casadi")
    'g++ x.cpp -Wl,-rpath,site-packages/casadi'
    """
    words = text.split(" ")
    out = []
    for w in words:
        if w.startswith("-Wl,"):  # linker options: -Wl,-rpath,/abs/dir
            out.append(",".join(portable_path(x) if x[:1] in ("/", "~") else x for x in w.split(",")))
            continue
        flag = w[:2] if w[:2] in ("-I", "-L") and w[2:3] in ("/", "~") else ""
        body = w[len(flag):]
        out.append(flag + portable_path(body) if body[:1] in ("/", "~") else w)
    return " ".join(out)


def portable(obj):
    """A copy of a results dict with every path-valued string made portable (:func:`portable_path`)."""
    if isinstance(obj, dict):
        return {k: portable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [portable(v) for v in obj]
    if isinstance(obj, Path):
        return portable_path(obj)
    if isinstance(obj, str) and ("/" in obj or "~" in obj):
        return _portable_text(obj)
    return obj


def write_json(results: dict, path: Path) -> None:
    """The results as indented JSON, with portable paths (nothing of this machine's file system)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(portable(results), indent=2, default=str) + "\n", encoding="utf-8")
