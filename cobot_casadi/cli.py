"""``cobot-casadi``: the command line.

Each command lives in its own module with ``register(subparsers)``; this file only collects them
and turns the errors a user can cause (bad robot file, bad option value) into one line on stderr
with exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from .robot import RobotFileError

# Modules that add commands, in the order `--help` lists them.
COMMAND_MODULES = ("cobot_casadi.cmd_core", "cobot_casadi.cmd_ik", "cobot_casadi.cmd_control", "cobot_casadi.cmd_ros",
                   "cobot_casadi.cmd_compare")


class UsageError(ValueError):
    """A bad command-line value: reported as one line, exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="cobot-casadi",
        description="CasADi kinematics and dynamics of serial arms, as generated C, from a robot file.",
    )
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:
                continue  # a command module not written yet
            raise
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
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    # `python -m cobot_casadi.cli`: run the package's module, not this __main__ copy, so that the
    # UsageError the commands import (from cobot_casadi.cli) is the one caught in main()
    from cobot_casadi.cli import main as package_main

    sys.exit(package_main())
