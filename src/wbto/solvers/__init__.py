"""Solvers of the abstract multi-stage problem (no robots, no experiments, no plots)."""
from .fddp import STOP_CRITERION, BoxFDDP, SolverResult, SolverSettings
from .problem import EuclideanSpace, ShootingProblem, StageData, StageModel, StateSpace, TerminalModel

__all__ = ["BoxFDDP", "EuclideanSpace", "STOP_CRITERION", "ShootingProblem", "SolverResult",
           "SolverSettings", "StageData", "StageModel", "StateSpace", "TerminalModel"]
