"""``cobot-casadi``: the command line.

Each command lives in its own module with ``register(subparsers)``; this file only collects them
and turns the errors a user can cause (bad robot or task file, bad option value) into one line on
stderr with exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import sys

from ..loops.tasks import TaskNotReachable
from ..robot import RobotFileError
from . import cmd_compare, cmd_control, cmd_core, cmd_ik, cmd_ros, cmd_urdf_import, cmd_view
from .common import UsageError

# The modules that add commands, in the order `--help` lists them.
COMMAND_MODULES = (cmd_core, cmd_urdf_import, cmd_ik, cmd_control, cmd_view, cmd_ros, cmd_compare)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="cobot-casadi",
        description="CasADi kinematics and dynamics of serial arms, as generated C, from a robot file.",
    )
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(sub)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except (RobotFileError, UsageError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except TaskNotReachable as exc:  # numerical trouble, not bad input: reported, exit 1
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
