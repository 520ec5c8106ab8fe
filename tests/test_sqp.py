"""The whole-horizon SQP of mode constrained (wbto.solvers.sqp, issue 27) on problems with known
answers.

- The double integrator of tests/test_infeasibility.py (reach a position under a speed limit):
  linear dynamics and rows, so an LP over the whole horizon decides feasibility exactly. Every
  speed limit across the threshold gets the LP's verdict: ``converged`` (a KKT point) or
  ``infeasible`` with a certificate (a stationary l1 violation, the rows that carry it).
- A feasible instance reaches the optimum of the same problem stacked into one QP (ProxQP).
"""
import numpy as np
import pytest

from test_infeasibility import N, lp_feasible, reach
from test_solver_constrained import whole_horizon_qp
from wbto.solvers.sqp import SQPSettings, WholeHorizonSQP

SPEED_LIMITS = (0.2, 0.5, 0.6, 0.62, 0.65, 0.7, 1.0)


def solve(v_max):
    prob = reach(v_max)
    us = [np.zeros(1)] * N
    return prob, WholeHorizonSQP(prob, SQPSettings()).solve(prob.rollout(us), us)


@pytest.mark.parametrize("v_max", SPEED_LIMITS)
def test_verdicts_match_the_lp(v_max):
    prob, res = solve(v_max)
    verdict = res.diagnostics["verdict"]["verdict"]
    if lp_feasible(v_max):
        assert res.status == "converged" and verdict == "feasible"
        kkt = res.diagnostics["kkt"]
        assert kkt["primal"] < 1e-6 and kkt["dual"] < 1e-6 and kkt["complementarity"] < 1e-6
    else:
        assert res.status == "infeasible" and verdict == "infeasible"
        cert = res.diagnostics["certificate"]
        assert cert["max_violation"] > 1e-3
        assert cert["stationarity"] <= 1e-6  # |P grad V|^2 / V
        # the violation sits on the rows of the problem: speed limits or the target position
        assert cert["rows"] and all(r["kind"] == "bound" for r in cert["rows"])


def test_feasible_optimum_is_the_whole_horizon_qp():
    prob, res = solve(1.0)
    xs, us = whole_horizon_qp(prob)
    cost = sum(_cost(st, x, u) for st, x, u in zip(prob.stages, xs, us))
    d = prob.terminal.create_data()
    prob.terminal.calc(d, xs[-1])
    cost += d.cost
    assert abs(res.cost - cost) < 1e-7 * cost
    # the cost is flat (weights 1e-3): the controls are determined to dual residual / weight
    assert np.abs(np.array(res.xs) - np.array(xs)).max() < 1e-4
    assert np.abs(np.array(res.us) - np.array(us)).max() < 1e-3


def _cost(stage, x, u):
    d = stage.create_data()
    stage.calc(d, x, u)
    return d.cost
