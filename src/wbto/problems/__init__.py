"""Problem builders: experiment config -> description (JSON) -> solver stages."""
from .build import build_problem, initial_guess
from .jump import build_jump
from .squat import build_squat
from .walk import build_walk

BUILDERS = {"jump": build_jump, "walk": build_walk, "squat": build_squat}

__all__ = ["BUILDERS", "build_jump", "build_problem", "build_squat", "build_walk",
           "initial_guess"]
