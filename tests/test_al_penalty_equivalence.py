"""The first subproblem of the augmented-Lagrangian phase (``lambda = 0``, ``rho`` = the penalty
weights, ``wbto.problems.penalty_rows.al_penalty_rows``) is the penalty problem: equal stage costs and
Gauss-Newton derivatives (docs/solver.md, "Cold start"). On the nominal guess of the vertical
jump the touchdown placement rows (equality rows) are met exactly (the robot lands where it
stands); their curvature ``rho G'G`` must be kept there, as the penalty's weighted quadratic
keeps it. Without it the cold start of the Talos vertical jump took another path than the
penalty solve and stalled (docs/solver.md, "Measured: cold vs warm start")."""
import numpy as np

from test_constrained_cold import short_jump_description
from wbto.problems.penalty_rows import al_penalty_rows
from wbto.problems import build_problem, initial_guess
from wbto.robots import load_robot
from wbto.solvers.augmented import ALStage, ALTerminal, Multipliers
from wbto.solvers.problem import changeable_rows


def test_first_al_subproblem_is_the_penalty_problem_on_the_nominal_guess():
    desc = short_jump_description()
    rob = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    penalised = build_problem(desc, rob, roles=("cost", "penalty"))
    problem = build_problem(desc, rob, roles=("cost",), constraint_roles=("penalty",))
    xs, us = initial_guess(desc, penalised, "nominal")
    models = list(problem.stages) + [problem.terminal]
    mult = Multipliers(models, 10.0, al_penalty_rows(desc, problem))
    mult.mask[0] = changeable_rows(problem, xs[0], us[0])[0]
    met_equalities = 0
    for i, (sp, sc) in enumerate(zip(penalised.stages, problem.stages)):
        al = ALStage(sc, i, mult)
        dp, da = sp.create_data(), al.create_data()
        for model, d in ((sp, dp), (al, da)):
            model.calc(d, xs[i], us[i])
            model.calc_diff(d, xs[i], us[i])
        if sc.nc:
            met_equalities += int(np.sum(mult.eq[i] & (da.g == mult.lo[i])))
        assert np.isclose(dp.cost, da.cost, rtol=1e-12, atol=1e-12), i
        # knot 0: x_0 is fixed, the pure state rows there are left out of the AL (Lx, Lxx)
        names = ("Lu", "Luu", "Lxu") if i == 0 else ("Lx", "Lu", "Lxx", "Luu", "Lxu")
        for name in names:
            a, b = getattr(dp, name), getattr(da, name)
            if a.size:
                scale = max(1.0, float(np.max(np.abs(a))))
                assert np.allclose(a, b, rtol=0.0, atol=1e-9 * scale), (i, name)
    dp, da = penalised.terminal.create_data(), problem.terminal.create_data()
    alt = ALTerminal(problem.terminal, problem.horizon, mult)
    da = alt.create_data()
    for model, d in ((penalised.terminal, dp), (alt, da)):
        model.calc(d, xs[-1])
        model.calc_diff(d, xs[-1])
    assert np.isclose(dp.cost, da.cost, rtol=1e-12, atol=1e-12)
    assert np.allclose(dp.Lxx, da.Lxx, rtol=0.0, atol=1e-9 * max(1.0, np.abs(dp.Lxx).max()))
    assert met_equalities > 0  # the case this test is about: equality rows met exactly
