"""A jump whose joint velocity limits are loosened step by step: an infeasible verdict only with
evidence, never for a problem that is feasible (issue 8).

The short Talos vertical jump (3 cm) with the joint velocity limits applied as hard rows and
scaled by 0.1 ... 1.0. At 10 % of the limits no take-off speed is reachable: the
minimum-violation solve stalls at a strictly positive violation (certified ``infeasible``).
From 70 % on the problem is feasible (a feasible trajectory is found: converged, or the
minimum-violation solve's feasible point), and no instance from there on may be called
infeasible.
"""
import numpy as np
import pytest

from conftest import VELOCITY_SCALES as SCALES
from wbto.solvers.feasibility import violation_report


@pytest.fixture(scope="module")
def results(velocity_limited_jump):
    """{scale: (problem, result)}: the solves of the session fixture (conftest), mode constrained
    with ``globalisation: none`` (the verdicts, not the AL phase, are tested)."""
    return {scale: (s.problem, s.result) for scale in SCALES
            for s in [velocity_limited_jump(scale)]}


def test_tight_limits_are_certified_infeasible(results):
    problem, res = results[0.1]
    assert res.status == "infeasible", res.message
    f = res.feasibility
    assert f["verdict"] == "infeasible" and f["minimum_violation"]["max_violation"] > 1e-3
    # the evidence is about the whole problem: recomputed from the returned end point
    rep = violation_report(problem, res.xs, res.us)
    assert rep["max_violation"] >= f["minimum_violation"]["max_violation"] - 1e-9
    assert "stationary point" in res.message
    assert f["minimum_violation"]["violated_knots"]  # names where


def test_feasible_limits_are_never_called_infeasible(results):
    for scale in SCALES[1:]:
        problem, res = results[scale]
        assert res.status != "infeasible", (scale, res.message)
        f = getattr(res, "feasibility", None)
        feasible_found = res.status == "converged" or (f and f["verdict"] == "feasible")
        assert feasible_found, (scale, res.status, f)
        if res.status == "converged":
            assert violation_report(problem, res.xs, res.us)["max_violation"] < 1e-6
            assert res.max_gap < 1e-9
    for scale in (0.8, 1.0):
        assert results[scale][1].status == "converged"


def test_looser_limits_cost_less(results):
    """Where both converged, looser limits give a lower (or equal) optimum."""
    costs = [results[s][1].cost for s in (0.8, 1.0)]
    assert costs[1] <= costs[0] * (1 + 1e-6)
    assert np.isfinite(costs).all()
