"""``python -m bench``: speed of the generated C next to Pinocchio C++, per robot and function.

For cobot7 and panda (or ``--robot NAME``): time to generate the C (``cobot_casadi.codegen.emit.robot_files``) and
to compile it; then for every function of the index header the median ns per call of a pinned
tight C loop and the instructions per call under callgrind, and for FK, FK+J, M, g, C, τ and
forward dynamics the same of Pinocchio C++ on the same model (built from the robot file, checked
equal first), with the ratios ours / Pinocchio. ``python -m bench --scaling``: the study over
synthetic chains (:mod:`bench.scaling`). ``bench.run(robots, quick=True) -> dict`` is the
comparison without printing (used by the smoke test; quick = no Pinocchio). See BENCHMARKS.md.
"""
from .measure import BenchError, run

__all__ = ["BenchError", "run"]
