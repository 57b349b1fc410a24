"""Commands ``urdf`` (robot file -> URDF) and ``rviz`` (RViz screenshots of a path, the paper's Fig. 6)."""
from __future__ import annotations

import sys
from pathlib import Path

from .robot import load_robot


def run_urdf(args) -> int:
    from .urdf import urdf_text

    robot = load_robot(args.robot)
    text = urdf_text(robot)
    missing = [j.name for j in robot.joints if j.qd_max is None or j.tau_max is None]
    if missing:
        print(f"warning: no qd_max/tau_max for {', '.join(missing)}: written as 0 (urdfdom requires them)", file=sys.stderr)
    if args.output in (None, "-"):
        sys.stdout.write(text)
    else:
        out = Path(args.output)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
        print(f"{robot.name}: wrote {out} ({robot.n} revolute joints, links base, link0..link{robot.n}, tool)")
    return 0


def run_rviz(args) -> int:
    from .cli import UsageError
    from .ros_roundtrip import RosError, RosNotInstalled, render_path

    robot = load_robot(args.robot)
    if args.poses < 1:
        raise UsageError(f"--poses: must be >= 1, got {args.poses}")
    try:
        report = render_path(robot, args.path, Path(args.out), poses=args.poses, size=args.size)
    except RosNotInstalled as exc:
        raise UsageError(str(exc)) from None
    except RosError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    print(report)
    return 0


def register(sub) -> None:
    p = sub.add_parser("urdf", help="export a robot file as URDF (links base, link0..linkN, tool)")
    p.add_argument("robot", metavar="ROBOT.toml")
    p.add_argument("-o", "--output", metavar="robot.urdf", help="output file (default: stdout)")
    p.set_defaults(run=run_urdf)

    p = sub.add_parser("rviz", help="render the robot along a path in RViz under Xvfb (PNG screenshots)")
    p.add_argument("robot", metavar="ROBOT.toml")
    p.add_argument("--path", required=True, choices=("circle", "line"), help="the paper's circular or rectilinear path")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the PNGs, URDF, bag and trajectory YAML")
    p.add_argument("--poses", type=int, default=4, help="number of poses along the path (default 4)")
    p.add_argument("--size", default="800x600", metavar="WxH", help="screen size (default 800x600)")
    p.set_defaults(run=run_rviz)
