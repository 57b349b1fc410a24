"""``python -m gen [--check] [--trig auto|inline|libm] [ROBOT.toml ...]``: regenerate the committed ``generated/`` tree of a
checkout for every shipped robot (or the named robot files).

With ``--check`` nothing is written: the C is generated in memory and compared with the committed
tree; any difference (stale, missing or extra file) is printed as a diff and the exit code is 1.
The top-level ``gen/`` package of the checkout is a thin shim over :func:`main`.
"""
from __future__ import annotations

import argparse
import difflib
import sys
import time
from pathlib import Path

from ..robot import RobotFileError, load_robot
from ..robot.shipped import GENERATED_DIR, ROBOTS_DIR, shipped_robots
from .emit import robot_files, write_robot
from .trig import TRIG_HELP, TRIG_MODES

MAX_DIFF_LINES = 200


def check(robots, out_dir: Path, whole_tree: bool = True, trig: str = "auto") -> int:
    """Compare the C of `robots` with `out_dir`; `whole_tree`: also report folders of no robot
    (only when every shipped robot is checked: naming some robots checks just theirs)."""
    stale = 0
    expected_dirs = set()
    for robot in robots:
        expected_dirs.add(robot.name)
        target = out_dir / robot.name
        want = robot_files(robot, trig)
        have = {p.name: p.read_text(encoding="utf-8") for p in sorted(target.glob("*"))} if target.is_dir() else {}
        for name in sorted(set(want) | set(have)):
            a, b = have.get(name), want.get(name)
            if a == b:
                continue
            stale += 1
            rel = f"{out_dir.name}/{robot.name}/{name}"
            if b is None:
                print(f"extra file not produced by the generator: {rel}")
                continue
            diff = list(
                difflib.unified_diff(
                    (a or "").splitlines(keepends=True), b.splitlines(keepends=True), f"a/{rel}", f"b/{rel} (regenerated)"
                )
            )
            sys.stdout.writelines(diff[:MAX_DIFF_LINES])
            if len(diff) > MAX_DIFF_LINES:
                print(f"... {len(diff) - MAX_DIFF_LINES} more diff lines for {rel}")
    if whole_tree and out_dir.is_dir():
        for p in sorted(out_dir.iterdir()):
            if p.is_dir() and not p.name.startswith(".") and p.name not in expected_dirs:
                stale += 1
                print(f"extra folder with no robot file: {out_dir.name}/{p.name}")
    if stale:
        print(f"generated/ is stale ({stale} file(s) differ): run `python -m gen` and commit the result")
        return 1
    print(f"generated/ is up to date ({len(robots)} robot(s))")
    return 0


def main(argv=None, robots_dir: Path = ROBOTS_DIR, out_dir: Path = GENERATED_DIR) -> int:
    ap = argparse.ArgumentParser(prog="python -m gen", description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with generated/ instead of writing; exit 1 when stale")
    ap.add_argument("--trig", choices=TRIG_MODES, default="auto",
                    help=TRIG_HELP)
    ap.add_argument("robots", nargs="*", type=Path, help=f"robot files (default: every {robots_dir.name}/*.toml)")
    args = ap.parse_args(argv)
    try:
        robots = [load_robot(p) for p in (args.robots or shipped_robots())]
    except RobotFileError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not robots:
        print(f"error: no robot files in {robots_dir}", file=sys.stderr)
        return 2
    if args.check:
        return check(robots, out_dir, whole_tree=not args.robots, trig=args.trig)
    for robot in robots:
        t0 = time.perf_counter()
        target = write_robot(robot, out_dir, args.trig)
        print(f"{robot.name}: wrote {out_dir.name}/{target.name}/ in {time.perf_counter() - t0:.1f} s")
    return 0
