"""Problem builders: experiment config -> description (JSON) -> solver stages."""
from .build import build_problem, initial_guess
from .jump import build_jump
from .walk import build_walk

BUILDERS = {"jump": build_jump, "walk": build_walk}

__all__ = ["BUILDERS", "build_jump", "build_problem", "build_walk", "initial_guess"]
