"""Constraints: a residual plus a set.

The set is the box ``lower <= r <= upper`` (``-inf``/``+inf`` where open): ``upper = 0`` with
``lower = -inf`` is the negative orthant, ``lower == upper`` an equality. The friction pyramid,
the CoP rectangle, unilaterality, joint position and velocity bounds are all of this form (see
:mod:`wbto.residuals`). Torque bounds are a box on the controls, handled by the stage itself.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..residuals.base import KnotContext, Residual


@dataclass(frozen=True)
class Constraint:
    name: str
    residual: Residual
    lower: np.ndarray  # (nr,)
    upper: np.ndarray  # (nr,)
    kind: str  # joint_position, joint_velocity, friction, cop, touchdown, rest

    @property
    def nr(self) -> int:
        return self.residual.nr

    def value(self, ctx: KnotContext) -> np.ndarray:
        return self.residual.calc(ctx)

    def violation(self, r: np.ndarray) -> np.ndarray:
        """(nr,) distance of ``r`` outside the set (zero inside)."""
        return np.maximum(r - self.upper, 0.0) + np.maximum(self.lower - r, 0.0)


def stack(constraints) -> tuple:
    """(lower, upper, kinds) of a list of constraints, row-stacked."""
    if not constraints:
        return np.zeros(0), np.zeros(0), ()
    lower = np.concatenate([c.lower for c in constraints])
    upper = np.concatenate([c.upper for c in constraints])
    kinds = tuple(k for c in constraints for k in [c.kind] * c.nr)
    return lower, upper, kinds
