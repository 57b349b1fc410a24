"""``python -m bench [--robot NAME]... [--cflags FLAGS] [--quick] [--markdown] [--output PATH]``;
``python -m bench --peers [--peer NAME]... [--flag-sets='F;F']``; ``python -m bench --scaling [--quick]``;
``python -m bench --all`` (everything BENCHMARKS.md shows). See BENCHMARKS.md."""
from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
from pathlib import Path

from cobot_casadi.robot import RobotFileError

from . import cxx, measure, report, scaling, suite
from . import peers as pr

DEFAULT_OUTPUT = Path(__file__).resolve().parent / "results.json"


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m bench",
        description="Benchmark the generated C side by side with Pinocchio C++ on the same model: "
        "generation and compile time per robot, ns and instructions per call per function (timed in C, "
        "counted with callgrind), ratios ours / Pinocchio. --scaling: growth with the number of joints. "
        "See BENCHMARKS.md.",
    )
    ap.add_argument("--robot", action="append", metavar="NAME",
                    help="robot name (robots/NAME.toml) or robot file; repeatable (default: cobot7 and panda)")
    ap.add_argument("--function", action="append", metavar="SUFFIX",
                    help="benchmark only this function suffix (e.g. mass); repeatable")
    ap.add_argument("--cflags", default=" ".join(measure.DEFAULT_CFLAGS),
                    help="C compiler flags for the generated code and the harness, one string "
                    "(--cflags='-O3 -march=native'; default: %(default)s)")
    ap.add_argument("--cc", default=None, help="C compiler (default: $CC or gcc)")
    ap.add_argument("--quick", action="store_true",
                    help="tiny repeat counts, few callgrind calls, no Pinocchio: a smoke test in seconds, rough figures")
    ap.add_argument("--markdown", action="store_true", help="print Markdown tables (for BENCHMARKS.md)")
    ap.add_argument("--output", type=Path, default=None,
                    help=f"write the results as JSON here (default: {DEFAULT_OUTPUT.relative_to(Path.cwd()) if DEFAULT_OUTPUT.is_relative_to(Path.cwd()) else DEFAULT_OUTPUT}; "
                    "with --quick nothing is written unless given)")
    ap.add_argument("--no-output", action="store_true", help="write no JSON")
    ap.add_argument("--from-json", type=Path, metavar="PATH",
                    help="measure nothing: print the report of a results file (bench/results.json; with --scaling "
                    "bench/scaling.json, and redraw the figure given with --figure)")
    ap.add_argument("--cpu", type=int, default=-2, help="core to pin the timing to (default: 1 if allowed, else the last allowed)")
    ap.add_argument("--no-pin", action="store_true", help="do not pin the timing loop to a core")
    ap.add_argument("--no-callgrind", action="store_true", help="skip the instruction counts")
    pin = ap.add_mutually_exclusive_group()
    pin.add_argument("--no-pinocchio", action="store_true", help="time our generated C only")
    pin.add_argument("--pinocchio", action="store_true",
                     help="also with --quick, compare with Pinocchio C++ (an error when it cannot be built)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the pseudo-random inputs (default: %(default)s)")
    ap.add_argument("--inputs", action="append", metavar="SUFFIX=VARIANT", default=[],
                    help="draw a function's inputs from a named variant of its input models (bench/harness.py "
                    "FUNCTION_INPUTS, e.g. ik_step_qp=cap: a call at the QP's iteration cap); repeatable")
    sc = ap.add_argument_group("scaling study")
    sc.add_argument("--scaling", action="store_true",
                    help="instead: the scaling study over synthetic DH chains n = 2..30 (writes bench/scaling.json "
                    "and docs/img/scaling.png; with --quick n = 2..4 and nothing written unless asked)")
    sc.add_argument("--scaling-n", type=lambda s: [int(x) for x in s.split(",")], metavar="N,N,...",
                    help="the chain lengths of the scaling study (default 2,...,10,12,14,17,20,24,30)")
    sc.add_argument("--scaling-budget", type=float, default=None, metavar="SECONDS",
                    help="compile and run a function at the next n only while its compile is predicted within "
                    "this (default: bench/scaling.py COMPILE_BUDGET_S)")
    sc.add_argument("--scaling-only", action="store_true",
                    help="generate only the --function functions at each n (their run at large n; the total "
                    "generation time of every registered function is then not measured)")
    sc.add_argument("--scaling-merge", type=Path, action="append", default=[], metavar="PATH",
                    help="with --scaling --from-json: add the figures of another scaling run (e.g. the heavy "
                    "functions at larger n, run on their own) where the first has none; --output writes the merge")
    sc.add_argument("--figure", type=Path, default=None, help="where the scaling figure goes (default docs/img/scaling.png)")
    ap.add_argument("--build-dir", type=Path, default=measure.DEFAULT_BUILD_DIR,
                    help="where the harness and objects are built (default: build/bench/)")
    pg = ap.add_argument_group("peers (other routes to C on the same model; needs the bench extra: pip install -e '.[bench]')")
    pg.add_argument("--peers", action="store_true",
                    help="also build, check (<= 1e-12 against our C) and measure the peers: Pinocchio on casadi::SX, "
                    "ADAM's CasADi backend, Pinocchio's CppADCodeGen (natural and same-trig C)")
    pg.add_argument("--peer", action="append", choices=pr.PEERS, metavar="NAME",
                    help=f"only these peers (repeatable; default all: {', '.join(pr.PEERS)})")
    pg.add_argument("--variants", default=None, metavar="V,V",
                    help="the peers' trig variants: natural (their C as written, libm sin/cos) and/or sametrig "
                    "(our inline sin/cos) (default both)")
    pg.add_argument("--flag-sets", default=None, metavar="'F;F;...'",
                    help="several flag sets in one run, ';'-separated, given with '=' since they start with a dash "
                    "(--flag-sets='-O3;-O2;-O3 -march=native'); each writes its own results file (bench/results.json for -O3, bench/results_<flags>.json)")
    pg.add_argument("--no-skip", action="store_true",
                    help="measure every peer function at every flag set (by default -O2 and -O3 -march=native leave "
                    "out the jac(Pinocchio-in-SX) peers and ADAM's derivatives, and -O3 the jac RK4 "
                    "Jacobians: the C that takes longest to compile; see bench/suite.py)")
    pg.add_argument("--all", action="store_true",
                    help="re-measure everything BENCHMARKS.md shows: --peers at -O3, -O2 and -O3 -march=native, "
                    "the scaling study n = 2..30, the figure, and the tables in BENCHMARKS.md (--write-md)")
    pg.add_argument("--merge-into", type=Path, default=None, metavar="PATH",
                    help="with one flag set: replace, in this stored results file, the entries of the functions "
                    "measured now (each one's own figures, Pinocchio's and the peers' of this run, complete) and "
                    "keep every other function's; the file's settings record what was merged when (for a change "
                    "to some functions without re-measuring hours of the rest)")
    pg.add_argument("--write-md", type=Path, default=None, metavar="PATH",
                    help="rewrite the generated tables of this Markdown file (between its <!-- bench:... --> "
                    "markers) from the results (with --all: BENCHMARKS.md)")
    return ap


def _variants(items: list[str]) -> dict[str, str]:
    from .harness import FUNCTION_INPUTS

    out = {}
    for item in items:
        suffix, _, variant = item.partition("=")
        if f"{suffix}@{variant}" not in FUNCTION_INPUTS:
            known = sorted(k.replace("@", "=") for k in FUNCTION_INPUTS if "@" in k)
            raise measure.BenchError(f"--inputs {item}: no such input variant (known: {', '.join(known)})")
        out[suffix] = variant
    return out


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    args.cflags_list = shlex.split(args.cflags)
    try:
        args.input_variants = _variants(args.inputs)
    except measure.BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.all or args.peers or args.flag_sets or args.write_md is not None or args.merge_into is not None:
        try:
            return suite.main_suite(args)
        except pr.PeersUnavailable as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except (measure.BenchError, RobotFileError, cxx.BuildFailed) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except subprocess.CalledProcessError as exc:
            print(f"error: {shlex.join(map(str, exc.cmd))} failed with exit code {exc.returncode}", file=sys.stderr)
            return 1
    if args.from_json and args.scaling:
        results = json.loads(args.from_json.read_text(encoding="utf-8"))
        for extra in args.scaling_merge:
            results = scaling.merge_results(results, json.loads(extra.read_text(encoding="utf-8")))
        if args.scaling_merge and args.output is not None:
            report.write_json(results, args.output)
            print(f"bench: wrote {args.output}", file=sys.stderr)
        print(scaling.markdown(results) if args.markdown else scaling.text_summary(results))
        if args.figure is not None:
            scaling.figure(results, args.figure)
            print(f"bench: wrote {args.figure} ({args.figure.stat().st_size / 1024:.0f} kB)", file=sys.stderr)
        return 0
    if args.from_json:
        results = json.loads(args.from_json.read_text(encoding="utf-8"))
        print(report.markdown_report(results) if args.markdown else report.text_report(results))
        return 0
    try:
        if args.scaling:
            return scaling.main_scaling(args)
        results = measure.run(
            args.robot, quick=args.quick, cflags=shlex.split(args.cflags), cc=args.cc, build_dir=args.build_dir,
            cpu=None if args.no_pin else args.cpu, functions=args.function, seed=args.seed,
            callgrind=not args.no_callgrind,
            implementations=["ours"] if args.no_pinocchio else (["ours", "pinocchio"] if args.pinocchio else None),
            input_variants=args.input_variants,
        )
    except (measure.BenchError, RobotFileError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except subprocess.CalledProcessError as exc:
        print(f"error: {shlex.join(map(str, exc.cmd))} failed with exit code {exc.returncode}", file=sys.stderr)
        return 1
    print(report.markdown_report(results) if args.markdown else report.text_report(results))
    output = args.output if args.output is not None else (None if args.quick else DEFAULT_OUTPUT)
    if output is not None and not args.no_output:
        report.write_json(results, output)
        print(f"bench: wrote {output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
