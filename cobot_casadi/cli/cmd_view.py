"""Command ``view``: the 3D viewer page of a run folder written by ``ik`` or ``control``
(:mod:`cobot_casadi.integrations.run_folder`, :mod:`cobot_casadi.integrations.run_viewer`), and
optionally a screenshot of it taken in headless Chromium."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..integrations.chromium import BrowserError, Chromium
from ..integrations.run_folder import RunFolderError, read_run_folder, write_view
from ..integrations.run_viewer import ViewerError
from .common import UsageError


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise UsageError(f"--size: expected WIDTHxHEIGHT, got {text!r}") from None
    if not (200 <= w <= 8000 and 200 <= h <= 8000):
        raise UsageError(f"--size: each side must be 200..8000 pixels, got {text!r}")
    return w, h


def run_view(args) -> int:
    size = _size(args.size)
    try:
        run = read_run_folder(args.run_dir)
        page = write_view(run, args.output)
    except (RunFolderError, ViewerError) as exc:
        raise UsageError(str(exc)) from None
    print(f"wrote {page} ({page.stat().st_size / 1e6:.2f} MB: {len(run.t)} samples; open it in a browser, no network needed)",
          file=sys.stderr)
    if args.screenshot is None:
        return 0
    t_end = float(run.t[-1])
    at = t_end if args.at is None else args.at
    if not run.t[0] <= at <= t_end:
        raise UsageError(f"--at {at:g}: outside the run's t = {run.t[0]:g} … {t_end:g} s")
    try:
        with Chromium(size=size) as browser:
            tab = browser.open(page, wait_for="window.viewer && window.viewer.ready")
            tab.evaluate(f"viewer.setTime({json.dumps(at)})")
            png = tab.screenshot()
            problems = tab.problems() + [f"page error: {e}" for e in tab.evaluate("viewer.errors")]
    except BrowserError as exc:
        print(f"error: screenshot: {exc}", file=sys.stderr)
        return 1
    shot = Path(args.screenshot)
    shot.parent.mkdir(parents=True, exist_ok=True)
    shot.write_bytes(png)
    print(f"wrote {shot} (t = {at:g} s, {size[0]}x{size[1]})", file=sys.stderr)
    for p in problems:
        print(f"page problem: {p}", file=sys.stderr)
    return 1 if problems else 0


def register(sub) -> None:
    p = sub.add_parser("view", help="a run folder of ik/control as one self-contained 3D viewer page (HTML)",
                       description="Write the run in RUN_DIR (its run.json, robot.urdf and CSV) as one HTML file that "
                                   "plays it in 3D in any browser from file://, with no network: the robot from its "
                                   "URDF, the desired path, the tool trace, a time slider, play/pause, joint-limit "
                                   "margins and the error curves.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="output folder of `cobot-casadi ik` or `control`")
    p.add_argument("-o", "--output", metavar="HTML", help="where to write the page (default: RUN_DIR/<ik|control>.html)")
    p.add_argument("--screenshot", metavar="PNG", help="also render the page in headless Chromium and save a screenshot")
    p.add_argument("--at", type=float, metavar="T", help="--screenshot: the time shown, s (default: the run's end)")
    p.add_argument("--size", default="1280x800", metavar="WxH", help="--screenshot: viewport, default %(default)s")
    p.set_defaults(run=run_view)
