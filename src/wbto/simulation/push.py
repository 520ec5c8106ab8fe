"""The largest push a controller survives: bisection on the push's weight fraction.

A push (``sim_cfg["push"]``, :func:`.run.push_window`) is survived when the robot is upright at
the end of the hold (:func:`.run.simulate_plan`). Bisection assumes that survival is monotone in
the push magnitude between the bracket ends; each tried value is kept in ``tries`` so that a
non-monotone case is visible.
"""
from __future__ import annotations

import copy

from .run import simulate_plan


def survives(robot, plan: dict, controller_cfg: dict, sim_cfg: dict, push: dict,
             fraction: float, boxes=()) -> tuple:
    """(upright, summary) of one simulation with ``push`` scaled to ``fraction`` of the weight;
    it stops where the robot falls (``stop_at_fall``: the verdict and the fall time are those of
    the whole run, the summary's other numbers cover the steps up to the fall)."""
    cfg = copy.deepcopy(sim_cfg)
    cfg["push"] = dict(push, weight_fraction=float(fraction))
    _, summary = simulate_plan(robot, plan, controller_cfg, cfg, boxes=boxes, stop_at_fall=True)
    return bool(summary["upright"]), summary


def largest_push(robot, plan: dict, controller_cfg: dict, sim_cfg: dict, push: dict,
                 upper: float, tolerance: float, boxes=(), progress=None) -> dict:
    """Bisection of the largest survived ``weight_fraction`` in ``[0, upper]`` to ``tolerance``.

    Returns ``{"largest_survived": f or None, "smallest_fallen": f or None, "case": ...,
    "tries": [{"weight_fraction", "upright", "fallen_at_s"}]}``; ``case``: ``bracketed``,
    ``survives_upper`` (no fall up to ``upper``) or ``falls_unpushed`` (falls without a push:
    then no push is survived). ``progress(message)`` is called after each simulation.
    """
    if not upper > 0 or not tolerance > 0:
        raise ValueError(f"push bisection: upper = {upper} and tolerance = {tolerance} must be > 0")
    tries = []

    def run(fraction):
        upright, summary = survives(robot, plan, controller_cfg, sim_cfg, push, fraction, boxes)
        tries.append({"weight_fraction": float(fraction), "upright": upright,
                      "fallen_at_s": summary["fallen_at_s"]})
        if progress:
            progress(f"push {fraction:.4f} x weight: {'upright' if upright else 'fallen'}")
        return upright

    if not run(0.0):
        return {"largest_survived": None, "smallest_fallen": 0.0, "case": "falls_unpushed",
                "tries": tries}
    if run(upper):
        return {"largest_survived": float(upper), "smallest_fallen": None,
                "case": "survives_upper", "tries": tries}
    lo, hi = 0.0, float(upper)
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if run(mid):
            lo = mid
        else:
            hi = mid
    return {"largest_survived": lo, "smallest_fallen": hi, "case": "bracketed", "tries": tries}
