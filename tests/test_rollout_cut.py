"""Trial rollouts stopped early (wbto.solvers.fddp): a trial of a feasible iterate is cut as soon
as the cost of its knots so far plus the lower bounds of the rest (``cost_lower_bound``) exceeds
what the acceptance test would take. The cut must not change any decision: the solve with it
gives bit-identical iterates to the solve without it, on a penalty jump and on the AL phase of a
cold constrained start, and it must actually cut trials there.
"""
import numpy as np
import pytest
from conftest import config
from wbto.costs import Cost, WeightedQuadratic
from wbto.costs.sum import CostSum
from wbto.pipeline.generate import describe
from wbto.problems import build_problem, initial_guess
from wbto.residuals.state import ControlResidual
from wbto.robots import load_robot
from wbto.solvers.augmented import ALStage, ALTerminal, Multipliers
from wbto.solvers.fddp import BoxFDDP, SolverSettings
from wbto.solvers.problem import ShootingProblem


@pytest.fixture(scope="module")
def jump():
    """The Talos forward jump: its gaps close after about 20 Box-FDDP iterations, and the
    feasible iterations after that reject trials (steps 0.5 .. 0.0625)."""
    desc = describe(config("robots", "talos"), config("experiments", "jump_forward_thesis"))
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    settings = SolverSettings.from_config(dict(config("solvers", "penalty"), verbose=False,
                                               max_iterations=32))
    return desc, robot, settings


def _solve(problem, settings, xs, us, cut: bool):
    solver = BoxFDDP(problem, settings)
    if not cut:
        solver._cost_tail = lambda: None  # no lower bounds: every trial rolled out in full
    return solver, solver.solve(xs, us)


def test_cut_keeps_every_iterate_of_a_penalty_solve(jump):
    desc, robot, settings = jump
    problem = build_problem(desc, robot)
    assert all(st.nonnegative_cost for st in problem.stages) and problem.terminal.nonnegative_cost
    xs, us = initial_guess(desc, problem, "ballistic")
    cut, res_cut = _solve(problem, settings, xs, us, cut=True)
    full, res_full = _solve(problem, settings, xs, us, cut=False)
    assert cut.trials_cut > 0 and full.trials_cut == 0
    assert res_cut.iterations == res_full.iterations
    assert res_cut.history == res_full.history
    for a, b in zip(res_cut.xs + res_cut.us, res_full.xs + res_full.us):
        np.testing.assert_array_equal(a, b)
    assert res_cut.cost == res_full.cost


def test_cut_keeps_every_iterate_of_an_al_inner_solve(jump):
    desc, robot, settings = jump
    problem = build_problem(desc, robot, roles=("cost",), constraint_roles=("penalty",))
    xs, us = initial_guess(desc, problem, "ballistic")
    models = list(problem.stages) + [problem.terminal]
    mult = Multipliers(models, 10.0)
    rng = np.random.default_rng(0)
    for i, m in enumerate(models):  # nonzero multipliers: the AL terms can be negative
        mult.lam[i] = rng.standard_normal(m.nc)
    wrapped = ShootingProblem(problem.x0, tuple(ALStage(st, i, mult)
                                                for i, st in enumerate(problem.stages)),
                              ALTerminal(problem.terminal, problem.horizon, mult), problem.state)
    assert any(st.cost_lower_bound() < 0 for st in wrapped.stages)
    cut, res_cut = _solve(wrapped, settings, xs, us, cut=True)
    full, res_full = _solve(wrapped, settings, xs, us, cut=False)
    assert cut.trials_cut > 0
    assert res_cut.history == res_full.history
    for a, b in zip(res_cut.xs, res_full.xs):
        np.testing.assert_array_equal(a, b)


def test_al_lower_bound_holds():
    class Model:
        nc = 4
        g_lower = np.array([-1.0, 0.0, 2.0, -np.inf])
        g_upper = np.array([1.0, 0.0, 3.0, 0.5])

    mult = Multipliers([Model()], 3.0)
    rng = np.random.default_rng(1)
    mult.lam[0] = 5.0 * rng.standard_normal(4)
    lb = mult.value_lower_bound(0)
    assert lb < 0
    values = [mult.value(0, 4.0 * rng.standard_normal(4)) for _ in range(2000)]
    assert min(values) >= lb - 1e-12
    # reached where every shifted value lies in its interval: g = clip(w) - lam / rho
    w = np.clip(np.zeros(4), Model.g_lower, Model.g_upper)
    assert mult.value(0, w - mult.lam[0] / mult.rho[0]) == pytest.approx(lb)


def test_cost_sum_is_nonnegative_only_for_nonnegative_weights():
    res = ControlResidual(np.zeros(3), 6)
    good = Cost("u", res, WeightedQuadratic(np.ones(3)), 1.0)
    bad_weight = Cost("u", res, WeightedQuadratic(np.ones(3)), -1.0)
    bad_activation = Cost("u", res, WeightedQuadratic(np.array([1.0, -1.0, 1.0])), 1.0)
    assert CostSum([good]).nonnegative
    assert not CostSum([good, bad_weight]).nonnegative
    assert not CostSum([bad_activation]).nonnegative
