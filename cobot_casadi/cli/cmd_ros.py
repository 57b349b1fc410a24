"""Commands ``urdf`` (robot file -> URDF) and ``rviz`` (RViz screenshots of a path, the paper's Fig. 6)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..analysis import reference_pinocchio as pref
from ..integrations.ros1.processes import RosError, RosNotInstalled
from ..integrations.ros1.roundtrip import ROUND_TRIP_PLAY_RATE, ROUND_TRIP_RATE_HZ, round_trip
from ..integrations.ros1.rviz import render_path
from ..integrations.ros1.tf_check import read_bag
from ..integrations.ros_bags import thin, write_joint_state_bag
from ..integrations.urdf_export import (TOL_URDF, check_urdf, compare_with_pinocchio, frame_links, joint_names, link_names,
                                        tool_link, urdf_text)
from ..loops.tasks import robot_task
from ..runtime import Model
from .common import UsageError, add_path_option, add_robot_argument, add_task_option, path_of, robot_of


def run_urdf(args) -> int:
    robot = robot_of(args)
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
        links = link_names(robot)
        print(f"{robot.name}: wrote {out} ({robot.n} joints, links {links[0]} .. {links[-1]}, "
              f"{len(frame_links(robot))} frames incl. the tool link '{tool_link(robot)}')")
    if args.check:
        return _check(robot, text, args.states, sys.stderr if args.output in (None, "-") else sys.stdout)
    return 0


def _check(robot, text: str, states: int, stream) -> int:
    """check_urdf, then Pinocchio on the URDF vs the generated C (on stderr when stdout is the URDF)."""
    failed = False
    try:
        ok, out = check_urdf(text)
        print(f"check_urdf: {'accepted' if ok else 'REJECTED'}", file=stream)
        if not ok:
            print(out, file=stream)
            failed = True
    except FileNotFoundError as exc:
        print(f"check_urdf: skipped ({exc})", file=stream)
    if pref.available():
        worst = compare_with_pinocchio(robot, Model(robot, "c"), states)
        print(f"Pinocchio on the URDF vs generated C, {states} seeded states (bound {TOL_URDF:.0e}):", file=stream)
        for key, value in worst.items():
            bad = not value <= TOL_URDF
            failed |= bad
            print(f"  {key:<12} {value:.2e}{'  FAILED' if bad else ''}", file=stream)
    else:
        print("Pinocchio: skipped (PyPI `pin` not installed)", file=stream)
    return 1 if failed else 0


def run_rviz(args) -> int:
    robot = robot_of(args)
    task = robot_task(robot, args.task)  # a missing or bad task is a one-line error before ROS starts
    args.path = path_of(args, task, "circle")
    if args.poses < 1:
        raise UsageError(f"--poses: must be >= 1, got {args.poses}")
    try:
        Path(args.out).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {args.out}: cannot create the folder: {exc.strerror}") from None
    try:
        report = render_path(robot, args.path, Path(args.out), poses=args.poses, size=args.size, task_file=args.task)
        print(report)
        if args.round_trip:
            return _round_trip(robot, args.path, Path(report.files["bag"]), Path(args.out))
    except RosNotInstalled as exc:
        raise UsageError(str(exc)) from None
    except RosError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


def _round_trip(robot, path: str, bag: Path, out: Path) -> int:
    """Play the exported trajectory (thinned to 50 Hz) through robot_state_publisher; /tf vs FK."""
    stamps, _, q = read_bag(bag)
    keep = thin(np.asarray(stamps, dtype=float) * 1e-9, ROUND_TRIP_RATE_HZ)
    sub = out / f"{robot.name}_{path}_{int(ROUND_TRIP_RATE_HZ)}hz.bag"
    write_joint_state_bag(sub, joint_names(robot), [stamps[k] for k in keep], q[keep])
    rt = round_trip(robot, {path: sub}, rate=ROUND_TRIP_PLAY_RATE)
    (out / f"{robot.name}_{path}_round_trip.json").write_text(json.dumps(rt.to_json(), indent=2))
    r = rt.results[0]
    print(f"round trip ({sub.name}, {r.samples} samples, rosbag play -r {ROUND_TRIP_PLAY_RATE:g}"
          f"{', private network' if rt.private_network else ''}): {r.compared}/{r.samples} samples compared, "
          f"tool position {r.max_position_error_m:.2e} m, rotation {r.max_rotation_error_rad:.2e} rad, "
          f"link frames {r.max_link_frame_error:.2e}; {r.lost_first_play} dropped by robot_state_publisher "
          f"in the first play, {r.replays} replays; {rt.timings['wall']:.1f} s")
    ok = r.every_sample and r.max_position_error_m <= 1e-6 and r.max_rotation_error_rad <= 1e-6
    return 0 if ok else 1


def register(sub) -> None:
    p = sub.add_parser("urdf", help="export a robot as URDF (its links, named frames and tool as links)")
    add_robot_argument(p)
    p.add_argument("-o", "--output", metavar="robot.urdf", help="output file (default: stdout)")
    p.add_argument("--check", action="store_true",
                   help="also run check_urdf and compare Pinocchio on the URDF with the generated C (exit 1 on failure)")
    p.add_argument("--states", type=int, default=100, help="seeded states of --check (default 100)")
    p.set_defaults(run=run_urdf)

    p = sub.add_parser("rviz", help="render the robot along a path in RViz under Xvfb (PNG screenshots)")
    add_robot_argument(p)
    add_task_option(p)
    add_path_option(p, "circle")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for the PNGs, URDF, bag and trajectory YAML")
    p.add_argument("--poses", type=int, default=4, help="number of poses along the path (default 4)")
    p.add_argument("--size", default="800x600", metavar="WxH", help="screen size (default 800x600)")
    p.add_argument("--round-trip", action="store_true",
                   help="also play the trajectory (50 Hz) through robot_state_publisher and compare /tf with FK")
    p.set_defaults(run=run_rviz)
