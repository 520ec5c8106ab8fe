"""Problem builders: experiment config -> description (JSON) -> solver stages."""
from .build import build_problem, initial_guess
from .jump import build_jump

BUILDERS = {"jump": build_jump}

__all__ = ["BUILDERS", "build_jump", "build_problem", "initial_guess"]
