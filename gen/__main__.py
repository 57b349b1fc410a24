"""``python -m gen [--check]``: regenerate ``generated/`` for every robot in ``robots/``.

With ``--check`` nothing is written: the C is generated in memory and compared with the committed
tree; any difference (stale, missing or extra file) is printed as a diff and the exit code is 1.
"""
from __future__ import annotations

import argparse
import difflib
import sys
import time
from pathlib import Path

from cobot_casadi.robot import ROBOTS_DIR, RobotFileError, load_robot, shipped_robots

from .emit import robot_files, write_robot

GENERATED_DIR = ROBOTS_DIR.parent / "generated"
MAX_DIFF_LINES = 200


def check(robots, out_dir: Path, whole_tree: bool = True) -> int:
    """Compare the C of `robots` with `out_dir`; `whole_tree`: also report folders of no robot
    (only when every shipped robot is checked: naming some robots checks just theirs)."""
    stale = 0
    expected_dirs = set()
    for robot in robots:
        expected_dirs.add(robot.name)
        target = out_dir / robot.name
        want = robot_files(robot)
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gen", description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with generated/ instead of writing; exit 1 when stale")
    ap.add_argument("robots", nargs="*", type=Path, help="robot files (default: every robots/*.toml)")
    args = ap.parse_args(argv)
    try:
        robots = [load_robot(p) for p in (args.robots or shipped_robots())]
    except RobotFileError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not robots:
        print(f"error: no robot files in {ROBOTS_DIR}", file=sys.stderr)
        return 2
    if args.check:
        return check(robots, GENERATED_DIR, whole_tree=not args.robots)
    for robot in robots:
        t0 = time.perf_counter()
        target = write_robot(robot, GENERATED_DIR)
        print(f"{robot.name}: wrote {target.relative_to(GENERATED_DIR.parent)}/ in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
