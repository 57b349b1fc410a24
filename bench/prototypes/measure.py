"""Instruction counts of a prototype builder, through the bench's own harness (callgrind, -O3).

:func:`count` puts `builder` in the registry as `suffix` alone, generates its C into a temporary
folder with the generator (``cobot_casadi.codegen.emit.write_robot``), points the bench at it and
runs ``bench.measure.run`` for that one function (no Pinocchio, no JSON): the same compile flags,
inputs and counting as ``python -m bench --robot R --function SUFFIX --no-pinocchio --no-output``.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from bench import measure as bm
from cobot_casadi.codegen.emit import write_robot
from cobot_casadi.symbolic import registry


def count(robot_name: str, suffix: str, builder, cflags=("-O3",), log=lambda m: None) -> int:
    """Instructions per call of `builder`'s generated C for robot `robot_name` (registered as `suffix`)."""
    robot = bm.resolve_robot(robot_name)
    saved, saved_sources = list(registry.FUNCTIONS), bm._sources_of
    with tempfile.TemporaryDirectory(prefix="proto-") as tmp:
        try:
            registry.FUNCTIONS[:] = [(suffix, builder)]
            write_robot(robot, Path(tmp))
            bm._sources_of = lambda r: Path(tmp) / r.name
            res = bm.run([robot_name], cflags=list(cflags), functions=[suffix], implementations=["ours"],
                         build_dir=Path(tmp) / "build", log=log)
        finally:
            registry.FUNCTIONS[:] = saved
            bm._sources_of = saved_sources
    return int(res[robot.name][suffix]["ours_instructions"])
