"""Runs of several flag sets, with the peers: ``python -m bench --peers`` and ``python -m bench --all``.

``--all`` re-measures everything BENCHMARKS.md shows, in one command: for each flag set of
FLAG_SETS (``-O3``, the headline, then ``-O2`` and ``-O3 -march=native``) our generated C,
templated Pinocchio C++ (recompiled with those flags, cached) and the peers (bench/peers.py) on
cobot7 and panda; then the scaling study (bench/scaling.py, n = 2..30); then the tables of
BENCHMARKS.md between its ``<!-- bench:... -->`` markers (bench/peer_report.py) and the figure.
Each flag set's results go to their own JSON file (RESULT_FILES).
"""
from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

from . import measure, peer_report, report, scaling
from . import peers as pr
from .peer_bench import PeerHook
from .report import fmt_instr, fmt_ns

BENCH_DIR = Path(__file__).resolve().parent
FLAG_SETS = ("-O3", "-O2", "-O3 -march=native")
# The trig variants of the peers per flag set: both at -O3 and -O2; with -march=native the peers'
# C as they write it (the same-trig comparison is the -O3 one).
VARIANTS = {"-O3": pr.VARIANTS, "-O2": pr.VARIANTS, "-O3 -march=native": ("natural",)}
# What is left out, per flag set, to keep the run within hours on a small machine: the peers whose
# C takes the longest to compile and that no target of the second tables needs. The -O3 run (the
# targets) has everything but the jac(Pinocchio-in-SX) RK4 Jacobians (5 MB of C each, a quarter of
# an hour apiece to compile at -O3 on a 2-core machine): they are measured by a run of their own,
# ``python -m bench --peers --peer pinsxj --peer pinsxsj --function plant_rk4_jacobian --variants
# natural --no-skip --output bench/results_O3_rk4jac.json`` (RK4_JAC_FILE), merged into the -O3
# tables by write_markdown; their same-trig variant is not measured (a few sin/cos among ~250k
# operations).
_HEAVY_JAC = frozenset({("pinsxj", "plant_rk4_jacobian", "*"), ("pinsxsj", "plant_rk4_jacobian", "*")})
# ... and, in the same-trig variant, the C that no same-trig baseline can come from: the jac peers'
# derivatives and ADAM's (in the natural variant both cost more than Pin-SX's analytical
# derivatives in SX, so the minimum of the same-trig target is Pin-SX or Pin-SX snapped either way)
_O3_SKIP = _HEAVY_JAC | frozenset({("pinsxj", "*", "sametrig"), ("pinsxsj", "*", "sametrig"),
                                   ("adam", "inverse_dynamics_derivatives", "sametrig"),
                                   ("adam", "forward_dynamics_derivatives", "sametrig")})
_LIGHT = frozenset({("pinsxj", "*", "*"), ("pinsxsj", "*", "*"), ("adam", "inverse_dynamics_derivatives", "*"),
                    ("adam", "forward_dynamics_derivatives", "*")})
SKIP = {"-O3": _O3_SKIP, "-O2": _LIGHT, "-O3 -march=native": _LIGHT}


def result_file(flags: str) -> Path:
    """bench/results.json for -O3 (the headline), bench/results_<flags>.json for the others."""
    if flags.strip() == "-O3":
        return BENCH_DIR / "results.json"
    slug = re.sub(r"[^A-Za-z0-9]+", "_", flags.replace("-march=", "")).strip("_")
    return BENCH_DIR / f"results_{slug}.json"


def run_flag_sets(flag_sets: list[str], robots: list[str] | None, *, peers: tuple[str, ...] | None,
                  variants: dict[str, tuple[str, ...]] | None = None, quick: bool = False, cc: str | None = None,
                  build_dir: Path = measure.DEFAULT_BUILD_DIR, cpu: int | None = -2, functions=None, seed: int = 1,
                  callgrind: bool = True, implementations=None, log=measure._log,
                  skip: frozenset | None = None, input_variants: dict | None = None) -> dict[str, dict]:
    """{flags: the results dict of bench.measure.run} for every flag set, the peers' functions
    built once per robot and compiled per flag set."""
    if peers:
        pr.check_requirements(peers)
    hook = PeerHook(peers, Path(build_dir) / "peers", log=log) if peers else None
    out = {}
    for k, flags in enumerate(flag_sets, start=1):
        t0 = time.perf_counter()
        log(f"=== flag set {k}/{len(flag_sets)}: {flags} ===")
        if hook is not None:
            hook.variants = (variants or {}).get(flags, pr.VARIANTS)
            hook.skip = SKIP.get(flags.strip(), _HEAVY_JAC) if skip is None else skip
        slug = re.sub(r"[^A-Za-z0-9]+", "_", flags).strip("_") or "default"
        out[flags] = measure.run(robots, quick=quick, cflags=flags.split(), cc=cc, build_dir=Path(build_dir) / slug,
                                 cpu=cpu, functions=functions, seed=seed, callgrind=callgrind,
                                 implementations=implementations, input_variants=input_variants, log=log,
                                 extra_harnesses=hook)
        out[flags]["settings"]["peers"] = list(peers or ())
        out[flags]["settings"]["peer_variants"] = list(hook.variants) if hook else []
        out[flags]["settings"]["peer_skip"] = sorted(map(list, hook.skip)) if hook else []
        log(f"=== flag set {flags} done in {time.perf_counter() - t0:.0f} s ===")
    return out


# ---- the command line (python -m bench --peers / --flag-sets / --all / --write-md) ---------------


def _flag_sets(args) -> list[str]:
    if args.all:
        return list(FLAG_SETS)
    if args.flag_sets:
        return [f.strip() for f in args.flag_sets.split(";") if f.strip()]
    return [" ".join(args.cflags_list)]


def _variants(args, flag_sets: list[str]) -> dict[str, tuple[str, ...]]:
    if args.variants:
        chosen = tuple(v.strip() for v in args.variants.split(",") if v.strip())
        bad = [v for v in chosen if v not in pr.VARIANTS]
        if bad:
            raise measure.BenchError(f"unknown variant(s) {bad}; known: {list(pr.VARIANTS)}")
        return {f: chosen for f in flag_sets}
    return {f: VARIANTS.get(f, pr.VARIANTS) for f in flag_sets}


def text_summary(results: dict) -> str:
    """The plain report of ours and Pinocchio, then the peers' instruction tables and the targets."""
    out = [report.text_report(results)]
    peers = peer_report.peers_markdown(results, results["robots"])
    if peers:
        out += ["", peers]
        out += ["", "targets (instruction counts):", peer_report.targets_markdown(results, results["robots"])]
    return "\n".join(out)


def markdown_summary(results: dict) -> str:
    out = [report.markdown_report(results)]
    peers = peer_report.peers_markdown(results, results["robots"])
    if peers:
        out += ["", peers, "", peer_report.targets_markdown(results, results["robots"])]
    return "\n".join(out)


def main_suite(args) -> int:
    """``--peers``, ``--flag-sets``, ``--all``; ``--write-md`` alone redraws the tables from the stored JSON."""
    if args.write_md is not None and not (args.all or args.peers or args.flag_sets):
        write_markdown(args.write_md)  # from the stored JSON files, measuring nothing
        print(f"bench: rewrote the generated tables of {args.write_md}", file=sys.stderr)
        return 0
    flag_sets = _flag_sets(args)
    peers = tuple(args.peer or pr.PEERS) if (args.peers or args.all) else ()
    if peers:
        pr.check_requirements(peers)  # before anything long
    if args.from_json:
        results = json.loads(args.from_json.read_text(encoding="utf-8"))
        print(markdown_summary(results) if args.markdown else text_summary(results))
        return 0
    res = run_flag_sets(flag_sets, args.robot, peers=peers, variants=_variants(args, flag_sets), quick=args.quick,
                        cc=args.cc, build_dir=args.build_dir, cpu=None if args.no_pin else args.cpu,
                        functions=args.function, seed=args.seed, callgrind=not args.no_callgrind,
                        implementations=["ours"] if args.no_pinocchio else (["ours", "pinocchio"] if args.pinocchio else None),
                        skip=frozenset() if args.no_skip else None,
                        input_variants=getattr(args, "input_variants", None))
    for flags, results in res.items():
        print(markdown_summary(results) if args.markdown else text_summary(results))
        if args.no_output or (args.quick and args.output is None):
            continue
        if args.merge_into is not None:
            merge_functions(results, args.merge_into)
            print(f"bench: merged the {flags} figures of {', '.join(args.function or ['every function'])} into "
                  f"{args.merge_into}", file=sys.stderr)
            continue
        path = args.output if (args.output is not None and len(res) == 1) else result_file(flags)
        report.write_json(results, path)
        print(f"bench: wrote {path}", file=sys.stderr)
    if args.all:  # the QP step alone on cobot7 at -O3: a loop tick and a call at the iteration cap
        for path, inputs in ((QP_TICK_FILE, None), (QP_CAP_FILE, {"ik_step_qp": "cap"})):
            qres = measure.run(["cobot7"], quick=args.quick, cflags=["-O3"], cc=args.cc,
                               build_dir=Path(args.build_dir or measure.DEFAULT_BUILD_DIR) / "ik_step_qp",
                               cpu=None if args.no_pin else args.cpu, functions=["ik_step_qp"], seed=args.seed,
                               callgrind=not args.no_callgrind, implementations=["ours"], input_variants=inputs)
            print(text_summary(qres))
            if not (args.no_output or args.quick):
                report.write_json(qres, path)
                print(f"bench: wrote {path}", file=sys.stderr)
        sres = scaling.run_scaling(quick=args.quick, cc=args.cc, cpu=None if args.no_pin else args.cpu,
                                   callgrind=not args.no_callgrind,
                                   build_dir=args.build_dir / "scaling" if args.build_dir else None)
        print(scaling.text_summary(sres))
        if not (args.no_output or args.quick):
            report.write_json(sres, scaling.DEFAULT_JSON)
            scaling.figure(sres, scaling.DEFAULT_FIGURE)
            print(f"bench: wrote {scaling.DEFAULT_JSON} and {scaling.DEFAULT_FIGURE}", file=sys.stderr)
    md = args.write_md if args.write_md is not None else (REPO / "BENCHMARKS.md" if args.all and not args.quick else None)
    if md is not None and not args.no_output:
        write_markdown(md)
        print(f"bench: rewrote the generated tables of {md}", file=sys.stderr)
    return 0


# ---- BENCHMARKS.md's generated tables -----------------------------------------------------------

REPO = BENCH_DIR.parent
_MARK = re.compile(r"(<!-- bench:(?P<name>[\w-]+) -->\n)(.*?)(<!-- /bench:(?P=name) -->)", re.S)


def merge_functions(results: dict, path: Path) -> None:
    """Replace in the stored results file `path` the entries of every (robot, function) that
    `results` measured, whole (ours, Pinocchio's and the peers' figures of one run belong together),
    and record the merge in its settings; everything else in the file stays as measured then."""
    stored = _load(Path(path))
    if stored is None:
        raise measure.BenchError(f"--merge-into {path}: no such results file")
    if stored.get("flags") != results.get("flags"):
        raise measure.BenchError(f"--merge-into {path}: its flags are {stored.get('flags')!r}, this run's "
                                 f"{results.get('flags')!r}")
    merged = []
    for robot in results.get("robots", []):
        if robot not in stored:
            raise measure.BenchError(f"--merge-into {path}: robot {robot} is not in the file")
        for fn, fig in results[robot].items():
            stored[robot][fn] = fig
            merged.append(f"{robot}/{fn}")
    stored["settings"].setdefault("merged", []).append({
        "functions": merged, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "loadavg_1min": results.get("machine", {}).get("loadavg_1min"),
        "peers": results.get("settings", {}).get("peers"), "peer_variants": results.get("settings", {}).get("peer_variants")})
    report.write_json(stored, path)


def _load(path: Path) -> dict | None:
    return json.loads(path.read_text(encoding="utf-8")) if path.exists() else None


def builds_markdown(runs: dict[str, dict]) -> str:
    """Build times: the C++ programs (cached), the peers' C, ours, per flag set."""
    out = ["| what | flags | wall s | CPU s | note |", "|:---|:---|---:|---:|:---|"]
    seen = set()
    for flags, res in runs.items():
        pin = res.get("pinocchio") or {}
        if pin:
            out.append(f"| Pinocchio C++ harness (templated on double, all timed algorithms) | `{pin.get('flags', flags)}` | "
                       f"{_s(pin.get('build_compile_s') or pin.get('compile_s'))} | {_s(pin.get('cpu_s'))} | "
                       f"{'cached in this run' if pin.get('cached') else 'compiled in this run'} |")
        for robot in res.get("robots", []):
            b = res["build"][robot]
            out.append(f"| our generated C, {robot} ({b['n_files']} files, one gcc call) | `{flags}` | {_s(b['compile_s'])} | - | "
                       f"generation {b['generation_s']:.1f} s |")
            peers = b.get("peers") or {}
            info = peers.get("info") or {}
            for prog, bi in (info.get("builds") or {}).items():
                if prog in seen:
                    continue
                seen.add(prog)
                out.append(f"| `{prog}` generator program (g++ {' '.join(GENERATOR_FLAGS)}) | - | {_s(bi.get('compile_s'))} | "
                           f"{_s(bi.get('cpu_s'))} | once, cached; `{_short_cmd(bi.get('command', ''))}` |")
            for variant, vb in (peers.get("variants") or {}).items():
                per_peer: dict[str, float] = {}
                for name, c in vb["compile"].items():
                    peer = name.split("_", 1)[0]
                    per_peer[peer] = per_peer.get(peer, 0.0) + c["compile_s"]
                txt = ", ".join(f"{peer_report.SHORT[p]} {v:.0f}" for p, v in per_peer.items())
                out.append(f"| the peers' C, {robot}, {variant} (gcc per file, 2 at a time; s per peer) | `{flags}` | "
                           f"{sum(per_peer.values()):.0f} | - | {txt} |")
    return "\n".join(out)


GENERATOR_FLAGS = pr.GENERATOR_CXXFLAGS


def _s(v) -> str:
    return "-" if v is None else f"{v:.0f}"


def _short_cmd(cmd: str) -> str:
    return report._portable_text(cmd)


def sections(runs: dict[str, dict], sres: dict | None) -> dict[str, str]:
    """The generated sections of BENCHMARKS.md from the stored results."""
    out: dict[str, str] = {}
    for flags, res in runs.items():
        slug = re.sub(r"[^A-Za-z0-9]+", "-", flags).strip("-")
        out[f"ours-{slug}"] = report.markdown_report(res)
        if any(res["build"][r].get("peers") for r in res["robots"]):
            variants = tuple(res["settings"].get("peer_variants") or pr.VARIANTS)
            txt = [peer_report.peers_markdown(res, res["robots"], variants)]
            if flags == "-O3":
                txt += ["Times, median ns per call (same loop, interleaved with ours; a shared machine: indicative):", ""]
                for robot in res["robots"]:
                    for variant in variants:
                        txt += [f"*{robot}, {variant}*", "", peer_report.peer_table(res, robot, variant, "ns"), ""]
                txt += ["Equality first: worst max |Δ| / max(1, max |ours|) of each compiled peer against our generated C "
                        "at the benchmark's inputs (every flag set and variant; ✗ in the tables above = above 1e-12):", ""]
                for robot in res["robots"]:
                    txt += [f"*{robot}*", "", peer_report.equality_table(res, robot), ""]
            out[f"peers-{slug}"] = "\n".join(txt)
        if flags == "-O3":
            out["targets"] = peer_report.targets_markdown(res, res["robots"])
    out["builds"] = builds_markdown(runs)
    if sres:
        out["scaling"] = scaling.markdown(sres)
    return out


RK4_JAC_FILE = BENCH_DIR / "results_O3_rk4jac.json"  # the jac(Pin-SX) RK4 Jacobians at -O3 (see _HEAVY_JAC)
QP_CAP_FILE = BENCH_DIR / "results_ik_step_qp_cap.json"  # --inputs ik_step_qp=cap, cobot7
# the loop tick measured on its own (python -m bench --robot cobot7 --function ik_step_qp --output ...):
# preferred to the -O3 run's figure of the same function when present
QP_TICK_FILE = BENCH_DIR / "results_ik_step_qp.json"
QP_TARGET_US = 5.0  # the QP IK issue's per-call target (median time, cobot7)


def merge_rk4_jacobians(res: dict, extra: dict | None) -> None:
    """Put the peers of the separate RK4-Jacobian run into the -O3 results (same flags, same inputs:
    our instruction count there must be the same, else nothing is merged)."""
    if not extra:
        return
    for robot in res.get("robots", []):
        mine, theirs = (res.get(robot) or {}).get("plant_rk4_jacobian"), (extra.get(robot) or {}).get("plant_rk4_jacobian")
        if not mine or not theirs or mine.get("ours_instructions") != theirs.get("ours_instructions"):
            continue
        mine.setdefault("peers", {}).update({k: v for k, v in (theirs.get("peers") or {}).items()
                                             if k not in (mine.get("peers") or {})})
        for key in ("peers",):
            b = (extra["build"].get(robot) or {}).get(key)
            if b:
                res["build"][robot].setdefault("peers_rk4jac", b)


def qp_markdown(res: dict | None, cap: dict | None, robot: str = "cobot7") -> str:
    """The QP IK step: instructions and median time per call at a loop tick and at the iteration cap."""
    rows = ["| inputs | instructions per call | median per call | spread (min – max) | target ≤ 5 µs (median) |",
            "|:---|---:|---:|---:|:---|"]
    for label, r in (("a path-loop tick (loop parameters, box at q, y_warm = 0; no bound active)", res),
                      ("at the iteration cap (`--inputs ik_step_qp=cap`: shrunk limits, slow joints, fast task, "
                       "cold start; status bit 8 set)", cap)):
        fig = ((r or {}).get(robot) or {}).get("ik_step_qp")
        if not fig:
            rows.append(f"| {label} | not measured | | | |")
            continue
        ns = fig.get("ours_ns")
        sp = fig.get("ours_ns_spread") or {}
        verdict = "-" if ns is None else ("met" if ns <= QP_TARGET_US * 1e3 else "**missed**")
        rows.append(f"| {label} | {fmt_instr(fig.get('ours_instructions'))} | {fmt_ns(ns)} | "
                    f"{fmt_ns(sp.get('min'))} – {fmt_ns(sp.get('max'))} | {verdict} |")
    flags = (res or cap or {}).get("flags", "?")
    return f"{robot}, `{flags}`:\n\n" + "\n".join(rows)


def write_markdown(path: Path) -> None:
    """Rewrite every marked section of `path` that the stored results can fill."""
    runs = {f: r for f in FLAG_SETS if (r := _load(result_file(f))) is not None}
    if "-O3" in runs:
        merge_rk4_jacobians(runs["-O3"], _load(RK4_JAC_FILE))
    secs = sections(runs, _load(scaling.DEFAULT_JSON))
    secs["ik-qp"] = qp_markdown(_load(QP_TICK_FILE) or runs.get("-O3"), _load(QP_CAP_FILE))
    text = Path(path).read_text(encoding="utf-8")

    def fill(m: re.Match) -> str:
        body = secs.get(m.group("name"))
        return m.group(0) if body is None else m.group(1) + body.rstrip() + "\n" + m.group(4)

    Path(path).write_text(_MARK.sub(fill, text), encoding="utf-8")
