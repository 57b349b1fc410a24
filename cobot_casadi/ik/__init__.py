"""Layer 5, ik: the single-pose IK solver on the generated ``<robot>_ik_solve`` (:mod:`.solver`)
and the campaign over random targets (:mod:`.campaign`)."""
from .campaign import run_campaign
from .solver import SOLVE_PARAMS, IKResult, IKSolver, SolveSettings, solve_ik

__all__ = ["IKResult", "IKSolver", "SOLVE_PARAMS", "SolveSettings", "run_campaign", "solve_ik"]
