"""The peers in the bench's run (``python -m bench --peers``): for every robot, after our C is built,
:class:`PeerHook` builds the peers' functions once (:func:`bench.peers.build_peer_set`,
flag-independent), then per flag set and trig variant writes their C, compiles it with the run's
compiler and flags, links it into our harness (``bench/harness_template.c``: the same loop, inputs
and empty-loop reference as ours, each peer function given exactly the inputs of our function of
the same suffix), checks every compiled peer against our generated C at those inputs (≤ 1e-12,
the bench's metric) and hands one :class:`bench.measure.Harness` per (peer, variant) to
:func:`bench.measure.measure`, which times them interleaved with ours and counts their
instructions with callgrind.

Compiled objects are cached in ``<build dir>/peers/objects/`` keyed by the source, the compiler's
version and the flags (ADAM's derivative C takes minutes at -O3 on a small machine).
"""
from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np

from . import peers as pr
from .cxx import compile_all
from .harness import draw_inputs, parse_header
from .measure import BenchError, Harness, RobotContext, _run, link_harness, ours_dump

PEER_HEADER = "peers.h"


class PeerHook:
    """The ``extra_harnesses`` hook of :func:`bench.measure.run`: the peers' harnesses of a robot."""

    def __init__(self, peers: tuple[str, ...], work_root: Path, variants: tuple[str, ...] = pr.VARIANTS,
                 log=pr.log_to_stderr, cxx_cmd: str = "g++", skip: frozenset = frozenset()):
        """`work_root`: the peers' generation folders (``gen/<robot>/``) and the object cache
        (``objects/``), shared by every flag set; `skip`: (peer, suffix, variant) left out of the
        next runs ("*" matches any), set per flag set by bench/suite.py."""
        self.peers, self.variants, self.log, self.cxx_cmd = tuple(peers), tuple(variants), log, cxx_cmd
        self.work_root = Path(work_root)
        self.skip = frozenset(skip)
        self.sets: dict[str, pr.PeerSet] = {}  # by robot: built once, used for every flag set

    def skipped(self, u: pr.Unit, variant: str) -> bool:
        return any((p in ("*", u.peer)) and (s in ("*", u.suffix)) and (v in ("*", variant)) for p, s, v in self.skip)

    def peer_set(self, ctx: RobotContext) -> pr.PeerSet:
        name = ctx.robot.name
        if name not in self.sets:
            t0 = time.perf_counter()
            self.log(f"[{name}] building the peers: {', '.join(self.peers)}")
            self.sets[name] = pr.build_peer_set(ctx.robot, self.peers, self.work_root / "gen" / name, self.log,
                                                self.cxx_cmd)
            self.sets[name].info["wall_s"] = time.perf_counter() - t0
            self.log(f"[{name}] peers built in {time.perf_counter() - t0:.0f} s")
        return self.sets[name]

    def __call__(self, ctx: RobotContext) -> dict[str, Harness]:
        ps = self.peer_set(ctx)
        ours = {ctx.suffix(s.name): s for s in ctx.specs}
        units = [u for u in ps.units if u.suffix in ours]
        if not units:
            return {}
        overrides = {}
        for u in units:
            values, scales, _ = draw_inputs(ctx.robot, ours[u.suffix], ctx.config.seed, warn=False,
                                            variants=ctx.config.input_variants)
            if u.kind == "cg":  # one input x: ours one after the other
                nx = u.inputs[0][1]
                values, scales = [np.concatenate(values)[:nx]], [np.concatenate(scales)[:nx]]
            overrides[u.name] = (values, scales)
        mine = ours_dump(ctx)
        harnesses: dict[str, Harness] = {}
        build: dict = {"info": ps.info, "variants": {}, "skipped": sorted(map(list, self.skip))}
        for variant in self.variants:
            chosen = [u for u in units if not self.skipped(u, variant)]
            if chosen:
                harnesses.update(self._variant(ctx, chosen, variant, overrides, mine, build))
        ctx.extra["peers_build"] = build
        return harnesses

    def _variant(self, ctx: RobotContext, units: list[pr.Unit], variant: str, overrides: dict,
                 mine: dict[str, list[np.ndarray]], build: dict) -> dict[str, Harness]:
        cfg, log = ctx.config, ctx.log
        bdir = ctx.build_dir / "peers" / variant
        src = bdir / "src"
        shutil.rmtree(src, ignore_errors=True)
        src.mkdir(parents=True)
        paths = []
        for u in units:
            p = src / f"{u.name}.c"
            p.write_text(u.source_of(variant), encoding="utf-8")
            paths.append(p)
        header = ["/* the peers' functions (bench/peer_bench.py) */", "#ifndef casadi_real", "#define casadi_real double",
                  "#endif", "#ifndef casadi_int", "#define casadi_int int", "#endif"]
        for u in units:
            header += u.header_lines()
        (src / PEER_HEADER).write_text("\n".join(header) + "\n", encoding="utf-8")
        label = f"[{ctx.robot.name}] peers {variant}"
        log(f"{label}: compiling {len(paths)} files: {cfg.cc} {' '.join(cfg.cflags)} -c ...")
        objects = compile_all(cfg.cc, cfg.cflags, paths, self.work_root / "objects", log, label)
        specs = parse_header((src / PEER_HEADER).read_text(encoding="utf-8"))
        pctx = RobotContext(ctx.robot, src, src / PEER_HEADER, specs, bdir, cfg, log,
                            extra={"input_overrides": overrides})
        link_harness(pctx, cfg, [o for o, _, _ in objects.values()], log)
        binary = pctx.extra["binary"]
        dump = _run([str(binary), "dump"], log).stdout
        flat = {}
        for line in dump.splitlines():
            _, name, *vals = line.split()
            flat[name] = np.array([float(v) for v in vals])
        checks = {}
        for u in units:
            got = {k.lower(): v for k, v in u.unpack(flat[u.name]).items()}
            ref_names = [o.name for o in next(s for s in ctx.specs if ctx.suffix(s.name) == u.suffix).outputs]
            ref = dict(zip(ref_names, mine[u.suffix]))
            errs = [float(np.max(np.abs(got[k] - ref[k]))) / max(1.0, float(np.max(np.abs(ref[k]))))
                    if got[k].shape == ref[k].shape else float("inf") for k in got if k in ref]
            if not errs:
                raise BenchError(f"{u.name}: no output in common with ours")
            checks[u.name] = max(errs)
        worst = max(checks.values())
        bad = {k: v for k, v in checks.items() if not v <= pr.EQUALITY_TOL}
        log(f"{label}: compiled peers vs our generated C at the benchmark's inputs: max relative difference "
            f"{worst:.1e}" + (f"; ABOVE {pr.EQUALITY_TOL:g}: " + ", ".join(f"{k} {v:.1e}" for k, v in bad.items())
                              if bad else f" (all <= {pr.EQUALITY_TOL:g})"))
        build["variants"][variant] = {
            "compile": {u.name: {"compile_s": objects[u.name][1], "cached": objects[u.name][2],
                                 "c_bytes": len(u.source_of(variant).encode())} for u in units},
            "max_rel_diff": checks}
        out: dict[str, Harness] = {}
        for peer in dict.fromkeys(u.peer for u in units):
            mine_units = [u for u in units if u.peer == peer]
            names = {u.name: u.suffix for u in mine_units}
            info = {u.suffix: {"name": u.name, "max_rel_diff": checks[u.name], "equal": checks[u.name] <= pr.EQUALITY_TOL,
                               "compile_s": objects[u.name][1], "c_bytes": len(u.source_of(variant).encode()), **u.info}
                    for u in mine_units}
            out[f"{peer}.{variant}"] = Harness(f"{peer}.{variant}", [str(binary)], names, "bench_empty", dict(names), info)
        return out
