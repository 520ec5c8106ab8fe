"""The compiled whole-horizon QP (src/native/ipqp.cpp) against its NumPy reference
(wbto.solvers.ipqp), as tests/test_native_agreement.py does for Box-FDDP (issue 27):

- random LQ problems with hard, elastic, equality and one-sided rows and the box: the same
  status and iteration count, steps and multipliers to 1e-9;
- the QPs of a real iteration (the short Talos jump of the agreement tests at its ballistic
  guess, priced and feasibility QP) and a whole SQP solve of the double integrator with both
  backends.
"""
import numpy as np
import pytest

from test_ipqp import random_qp
from wbto.native import available
from wbto.solvers.ipqp import IPSettings, solve_lq_qp

pytestmark = pytest.mark.skipif(not available(), reason="wbto._native is not built")


def agree(a, b, tol=1e-9, iterations=0, gains=True):
    assert a.status == b.status
    assert abs(a.iterations - b.iterations) <= iterations
    for name in ("dx", "du", "s", "z_row", "z_box", "costate"):
        for x, y in zip(getattr(a, name), getattr(b, name)):
            scale = max(1.0, float(np.max(np.abs(x), initial=0.0)))
            assert np.max(np.abs(x - y), initial=0.0) <= tol * scale, name
    assert abs(a.objective - b.objective) <= tol * max(1.0, abs(a.objective))
    # the gains of the last factorisation, whose barrier weights z / t span up to 1e10 near
    # the solution: rounding moves them by up to 2e-5 (measured), the steps by 1e-15
    for x, y in zip(a.K if gains else [], b.K):
        assert np.max(np.abs(x - y), initial=0.0) <= 1e-3 * max(1.0, np.max(np.abs(x),
                                                                              initial=0.0))


@pytest.mark.parametrize("seed", range(30))
def test_random_qps_agree(seed):
    from wbto.solvers.native_ipqp import solve_lq_qp_native
    knots = random_qp(np.random.default_rng(seed), tight=seed % 2 == 1, quadratic=seed % 3 == 2)
    agree(solve_lq_qp(knots), solve_lq_qp_native(knots))


def test_knots_whose_shapes_do_not_fit_are_refused():
    """The compiled QP reads the arrays without bounds checks: a row block of the wrong size
    is a ValueError naming the knot and the field, not a crash."""
    import copy
    from wbto.solvers.native_ipqp import solve_lq_qp_native
    knots = random_qp(np.random.default_rng(0), tight=True)
    k = next(i for i, kn in enumerate(knots) if np.size(kn.lo))
    bad = copy.deepcopy(knots)
    bad[k].G_x = bad[k].G_x[:0]
    with pytest.raises(ValueError, match=f"QP knot {k}: G_x has shape"):
        solve_lq_qp_native(bad)
    bad = copy.deepcopy(knots)
    bad[0].B = bad[0].B[:, :0]
    with pytest.raises(ValueError, match="QP knot 0: B has shape"):
        solve_lq_qp_native(bad)
    solve_lq_qp_native(knots)  # the knots as they are pass


@pytest.mark.parametrize("seed", range(3))
def test_stalled_qps_agree(seed):
    """A tolerance below rounding (1e-17) cannot be met: both stop as `stalled` once the
    scaled residual has not halved for stall_iterations, at the same point (iterations within
    one)."""
    from wbto.solvers.native_ipqp import solve_lq_qp_native
    knots = random_qp(np.random.default_rng(seed), tight=True)
    st = IPSettings(tolerance=1e-17, stall_iterations=3, stall_tolerance=1e-6)
    a, b = solve_lq_qp(knots, st), solve_lq_qp_native(knots, st)
    assert a.status == "stalled" and a.iterations < st.max_iterations
    # not the gains: with the centring target at 1e-17 the barrier weights reach 1e17 and the
    # last factorisation's gains are not determined to 1e-3 (measured: 0.5 apart). Where the
    # residual stops halving is rounding: the compiled Riccati products (AVX2 + FMA, another
    # summation order) stop up to stall_iterations apart (measured: 3), at points that agree
    # to the accuracy both reached
    assert b.status == "stalled"
    agree(a, b, tol=1e-6, iterations=st.stall_iterations, gains=False)
    # the stalled point is the solution to the default tolerance's accuracy
    ref = solve_lq_qp(knots)
    assert ref.status == "solved"
    assert abs(a.objective - ref.objective) <= 1e-7 * max(1.0, abs(ref.objective))


def test_qps_of_a_robot_iteration_agree():
    from conftest import config
    from test_native_agreement import robot_config, short_experiment
    from wbto.pipeline.generate import describe
    from wbto.problems import build_problem, initial_guess
    from wbto.robots import load_robot
    from wbto.solvers.native_ipqp import solve_lq_qp_native
    from wbto.solvers.problem import changeable_rows
    from wbto.solvers.sqp import WholeHorizonSQP, _Point
    # the thesis's formulation (the default's 1 ms knots: dx agreed to 1.6e-7, measured)
    exp = short_experiment(config("experiments", "jump_vertical_thesis"))
    rc = robot_config("talos")
    desc = describe(rc, exp)
    robot = load_robot(rc, exp["reduction"])
    prob = build_problem(desc, robot, roles=("cost",), constraint_roles=("penalty",))
    xs, us = initial_guess(desc, prob, "ballistic")
    solver = WholeHorizonSQP(prob)
    solver.masks = changeable_rows(prob, xs[0], us[0])
    pt = _Point(prob, xs, us, solver.masks)
    pt.diff()
    for feasibility, price in ((False, 1e4), (True, 1.0)):
        knots = solver._qp_knots(pt, price, 1e-8, feasibility)
        a = solve_lq_qp(knots, IPSettings())
        b = solve_lq_qp_native(knots, IPSettings())
        assert a.status == b.status == "solved"
        # 30-odd iterations on rows in N and rad: the two may stop one iteration apart when a
        # residual lands within rounding of its tolerance, and the QP is flat in some
        # directions (du agrees to 1e-5 there, both within the tolerance); the iterates agree
        # until the barrier weights grow large: compare after 20 iterations
        assert abs(a.iterations - b.iterations) <= 1
        assert abs(a.objective - b.objective) <= 1e-9 * max(1.0, abs(a.objective))
        st = IPSettings(max_iterations=20)
        agree(solve_lq_qp(knots, st), solve_lq_qp_native(knots, st), tol=1e-7)  # measured 2e-9


def test_sqp_backends_agree_on_the_double_integrator():
    from test_infeasibility import N, reach
    from wbto.solvers.sqp import SQPSettings, WholeHorizonSQP
    for v_max in (0.5, 1.0):  # infeasible, feasible
        prob = reach(v_max)
        us = [np.zeros(1)] * N
        out = [WholeHorizonSQP(prob, SQPSettings(backend=b)).solve(prob.rollout(us), us)
               for b in ("python", "native")]
        assert out[0].status == out[1].status
        assert out[0].iterations == out[1].iterations
        assert abs(out[0].cost - out[1].cost) < 1e-9 * max(1.0, abs(out[0].cost))
        assert np.abs(np.array(out[0].us) - np.array(out[1].us)).max() < 1e-7


@pytest.mark.parametrize("where", ["R", "lo", "c"])
def test_qps_with_non_finite_data_fail_at_once(where):
    """A QP whose data are not finite (a diverged rollout's rows in the SQP's second-order
    correction) is `failed` at once in both backends: before, the compiled factorisation
    retried with 100x the regularisation while it stayed below 1e-4 x an infinite Hessian
    entry, for ever (measured: an RH5 forward jump's boundary solve ran 40 minutes)."""
    from wbto.solvers.native_ipqp import solve_lq_qp_native
    knots = random_qp(np.random.default_rng(0), tight=True)
    if where == "R":
        knots[1].R[0, 0] = np.inf
    elif where == "lo":
        knots[1].lo[0] = knots[1].hi[0] = np.inf
    else:
        knots[2].c[0] = np.nan
    for solve in (solve_lq_qp, solve_lq_qp_native):
        res = solve(knots)
        assert res.status == "failed" and res.iterations == 0
        assert f"QP knot {1 if where != 'c' else 2}" in res.residuals["reason"]
    assert solve_lq_qp(random_qp(np.random.default_rng(0), tight=True)).status != "failed"
