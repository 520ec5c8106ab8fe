"""Numerical faults of a solve: detected, reported as a status with diagnostics, never raised.

A solver that meets a non-finite value (NaN or inf) in the rollout, the cost, the derivatives,
the value function or the stage QPs, a stage QP solver that raises, or non-finite settings ends
with status ``numerical_failure`` (:data:`NUMERICAL_FAILURE`) and ``diagnostics``:

- ``iteration``: the iteration at which it happened (0: the initial trajectory or the settings);
- ``knot``: the knot (``None`` when not tied to one, ``N`` for the terminal model);
- ``where``: the stage of the algorithm (``settings``, ``initial``, ``calc_diff``, ``backward``,
  ``stage_qp``, ``forward``);
- ``nonfinite``: the names of the quantities that were not finite (e.g. ``Fx``, ``Quu``, ``Vx``);
- ``message``: one line.

A failed factorisation is first answered by a larger regularisation (as before); only when the
regularisation exceeds its maximum does the solve end, as ``diverged``, with the same
``diagnostics`` keys describing the last failure.
"""
from __future__ import annotations

import math

import numpy as np

NUMERICAL_FAILURE = "numerical_failure"


class NumericalFailure(Exception):
    """A non-finite quantity (or a QP solver exception) at ``knot`` in ``where``."""

    def __init__(self, where: str, knot, nonfinite, message: str = ""):
        self.where, self.knot = where, (None if knot is None else int(knot))
        self.nonfinite = list(nonfinite)
        self.text = message or f"non-finite {', '.join(self.nonfinite)} in {where}" + (
            "" if knot is None else f" at knot {knot}")
        super().__init__(self.text)

    def diagnostics(self, iteration: int) -> dict:
        return {"iteration": int(iteration), "knot": self.knot, "where": self.where,
                "nonfinite": self.nonfinite, "message": self.text}


def nonfinite_names(**arrays) -> list:
    """Names of the arrays (or scalars) that hold a NaN or an inf."""
    return [name for name, a in arrays.items()
            if a is not None and not np.all(np.isfinite(np.asarray(a, float)))]


_add = np.add.reduce


def all_finite(*arrays) -> bool:
    """Whether every entry of ``arrays`` is finite. Fast path: a finite sum of all entries
    means that every entry is finite (a NaN or an inf makes it non-finite); only when the sum
    is not finite (possibly an overflow of finite entries) are the arrays checked entry by
    entry."""
    total = 0.0
    with np.errstate(over="ignore", invalid="ignore"):
        for a in arrays:
            if a is not None:
                total += _add(a, None)  # np.add.reduce over all entries: np.sum's result
    if math.isfinite(total):
        return True
    return all(np.all(np.isfinite(np.asarray(a, float))) for a in arrays if a is not None)


def check_finite(where: str, knot, **arrays) -> None:
    """Raise :class:`NumericalFailure` naming the non-finite ``arrays``."""
    if all_finite(*arrays.values()):
        return
    bad = nonfinite_names(**arrays)
    if bad:
        raise NumericalFailure(where, knot, bad)


def check_settings(settings, names) -> None:
    """Tolerances and regularisation bounds must be finite numbers (a NaN tolerance would make
    every test ``value < tol`` false and run all iterations)."""
    bad = [n for n in names if not np.isfinite(float(getattr(settings, n)))]
    if bad:
        raise NumericalFailure("settings", None, [f"settings.{n}" for n in bad],
                               f"non-finite solver settings: {', '.join(bad)}")
