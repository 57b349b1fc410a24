"""Cached builds: of the bench's C++ programs (the Pinocchio harness and the peers' generators): one
translation unit each, minutes apiece on a small machine, so every binary is kept in
``$COBOT_CASADI_CACHE/bench/<program>-<key>/`` (default ``~/.cache/cobot-casadi/bench/``) with a
``build.json`` (command, wall and CPU seconds), keyed by a hash of the sources (the .cpp and the
local headers it includes), the compiler's version, the command line and whatever else the caller
names (header versions). The object file is kept, so a failed link costs no recompile. Long
compiles print a progress line every 30 s. And of C objects (:func:`compile_all`: the peers' C and
the scaling study's, minutes apiece at -O3 for the largest), keyed by the source, the compiler's
version and the flags.
"""
from __future__ import annotations

import hashlib
import json
import os
import resource
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .machine import tool_version
from .report import portable

PROGRESS_S = 30.0


class BuildFailed(RuntimeError):
    """A cached C++ build failed; the message names the log file."""


def cache_root() -> Path:
    d = Path(os.environ.get("COBOT_CASADI_CACHE", Path.home() / ".cache" / "cobot-casadi")) / "bench"
    d.mkdir(parents=True, exist_ok=True)
    return d


@dataclass
class Program:
    """One C++ program: `compile` is the command without ``-c``/``-o`` (compiler, flags, source),
    `link` the flags after the object; `sources` every file whose bytes key the cache."""

    name: str
    compile: list[str]
    link: list[str]
    sources: list[Path]
    key_extra: list[str] = field(default_factory=list)
    note: str = ""  # printed before a compile (what it is, how long it takes)

    def key(self) -> str:
        h = hashlib.sha256()
        for src in self.sources:
            h.update(Path(src).read_bytes() + b"\0")
        compiler = tool_version([self.compile[0], "--version"]) or "?"
        # paths made portable (relative to the repository or site-packages): a checkout elsewhere
        # with the same sources and headers reuses the binary; the rpath of a link stays absolute
        for part in (compiler, *portable([str(p) for p in self.compile]), "--", *self.link, "--", *self.key_extra):
            h.update(str(part).encode() + b"\0")
        return h.hexdigest()[:20]

    def folder(self) -> Path:
        return cache_root() / f"{self.name}-{self.key()}"

    def command(self, out: Path | str = "<binary>") -> str:
        """The one-line command (what :func:`build` runs in two steps, ``-c`` then the link)."""
        return " ".join([*map(str, self.compile), "-o", str(out), *map(str, self.link)])


def _wait(proc: subprocess.Popen, label: str, t0: float, log: Callable[[str], None]) -> tuple[str, str]:
    while True:
        try:
            return proc.communicate(timeout=PROGRESS_S)
        except subprocess.TimeoutExpired:
            log(f"{label}: still compiling ({time.perf_counter() - t0:.0f} s)")


def build(prog: Program, log: Callable[[str], None]) -> dict:
    """The cached binary of `prog`, compiled now when missing: {"binary", "cached", "compile_s",
    "cpu_s", "command", "key"}. Raises BuildFailed (with the log's path) when it does not build."""
    folder = prog.folder()
    binary = folder / prog.name
    meta = folder / "build.json"
    if binary.exists() and meta.exists():
        info = json.loads(meta.read_text(encoding="utf-8"))
        log(f"{prog.name}: cached {binary}")
        return {**info, "binary": binary, "cached": True}
    folder.mkdir(parents=True, exist_ok=True)
    obj = folder / f"{prog.name}.o"
    log_file = folder / "compile.log"
    if prog.note:
        log(f"{prog.name}: {prog.note}")
    log(f"{prog.name}: {' '.join(map(str, prog.compile))} -c -o {obj}")
    t0 = time.perf_counter()
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = err = ""
    if not obj.exists():
        # a temporary name of this process's own: two processes compiling the same program into the
        # shared cache (two bench runs, pytest -n workers) must not write one file
        obj_tmp = folder / f".{prog.name}.{os.getpid()}.o"
        proc = subprocess.Popen([*map(str, prog.compile), "-c", "-o", str(obj_tmp)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        out, err = _wait(proc, prog.name, t0, log)
        if proc.returncode != 0:
            log_file.write_text(out + err, encoding="utf-8")
            obj_tmp.unlink(missing_ok=True)
            raise BuildFailed(f"{prog.name}: compile failed ({proc.returncode}); log: {log_file}\n{err.strip()[-3000:]}")
        os.replace(obj_tmp, obj)
    compile_s = time.perf_counter() - t0
    tmp = folder / f".{prog.name}.{os.getpid()}"
    link_cmd = [str(prog.compile[0]), str(obj), "-o", str(tmp), *map(str, prog.link)]
    proc = subprocess.run(link_cmd, capture_output=True, text=True)
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    log_file.write_text(out + err + proc.stdout + proc.stderr, encoding="utf-8")
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise BuildFailed(f"{prog.name}: link failed ({proc.returncode}); log: {log_file}\n{proc.stderr.strip()[-3000:]}")
    os.replace(tmp, binary)
    info = {"command": prog.command(binary), "compile_s": round(compile_s, 1),
            "cpu_s": round((cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime), 1),
            "max_rss_mb": round(cpu1.ru_maxrss / 1024), "key": prog.key()}
    meta_tmp = folder / f".build.{os.getpid()}.json"  # renamed into place: a reader never sees half of it
    meta_tmp.write_text(json.dumps(info, indent=1) + "\n", encoding="utf-8")
    os.replace(meta_tmp, meta)
    log(f"{prog.name}: compiled in {compile_s:.0f} s wall, {info['cpu_s']:.0f} s CPU")
    return {**info, "binary": binary, "cached": False}


COMPILE_JOBS = max(1, min(2, os.cpu_count() or 1))


def cached_object(cc: str, cflags, src: Path, cache: Path) -> tuple[Path, float, bool]:
    """(object of `src` compiled with `cc` and `cflags`, compile seconds when it was compiled, cached?)."""
    compiler = tool_version([cc, "--version"]) or cc
    key = hashlib.sha256(Path(src).read_bytes() + "\0".join([compiler, cc, *cflags]).encode()).hexdigest()[:24]
    obj, meta = cache / f"{key}.o", cache / f"{key}.json"
    if obj.exists() and meta.exists():
        return obj, json.loads(meta.read_text(encoding="utf-8"))["compile_s"], True
    tmp = cache / f".{key}.{os.getpid()}.o"
    t0 = time.perf_counter()
    proc = subprocess.run([cc, *cflags, "-c", str(src), "-o", str(tmp)], capture_output=True, text=True)
    secs = time.perf_counter() - t0
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise BuildFailed(f"{cc} {' '.join(cflags)} -c {src} failed ({proc.returncode}):\n{proc.stderr.strip()[-3000:]}")
    os.replace(tmp, obj)
    meta.write_text(json.dumps({"compile_s": secs, "source": Path(src).name, "flags": " ".join(cflags)}) + "\n",
                    encoding="utf-8")
    return obj, secs, False


def compile_all(cc: str, cflags, sources: list[Path], cache: Path, log: Callable[[str], None],
                label: str) -> dict[str, tuple[Path, float, bool]]:
    """{file stem: cached_object(...)} of `sources`, COMPILE_JOBS at a time, largest first, with a
    progress line per compiled file."""
    cache.mkdir(parents=True, exist_ok=True)
    order = sorted(sources, key=lambda p: -Path(p).stat().st_size)
    out: dict[str, tuple[Path, float, bool]] = {}
    t0 = time.perf_counter()
    with ThreadPoolExecutor(COMPILE_JOBS) as pool:
        futures = {pool.submit(cached_object, cc, tuple(cflags), Path(p), cache): Path(p).stem for p in order}
        for k, fut in enumerate(as_completed(futures), start=1):
            stem = futures[fut]
            out[stem] = fut.result()
            if not out[stem][2]:
                log(f"{label}: compiled {stem}.c ({k}/{len(order)}, {out[stem][1]:.0f} s; "
                    f"{time.perf_counter() - t0:.0f} s so far)")
    return {Path(p).stem: out[Path(p).stem] for p in sources}
