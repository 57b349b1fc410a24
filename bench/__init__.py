"""``python -m bench``: speed of the generated C, per robot and function.

For every robot with a folder in ``generated/`` (or ``--robot NAME``): time to generate its C
(``gen.emit.robot_files``) and to compile it; then for every function of its index header the
median ns per call of a pinned tight C loop and the instructions per call under callgrind.
``bench.run(robots, quick=True) -> dict`` is the same without printing (used by the smoke test).
"""
from .measure import BenchError, run

__all__ = ["BenchError", "run"]
