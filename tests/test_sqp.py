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


@pytest.mark.parametrize("v_max", (0.2, 0.62, 1.0))
def test_second_order_correction_keeps_the_lp_verdicts(v_max):
    """With the second-order correction of restoration the verdicts are still the LP's."""
    prob = reach(v_max)
    us = [np.zeros(1)] * N
    res = WholeHorizonSQP(prob, SQPSettings(second_order_correction=True)).solve(
        prob.rollout(us), us)
    expected = "feasible" if lp_feasible(v_max) else "infeasible"
    assert res.diagnostics["verdict"]["verdict"] == expected


def test_second_order_correction_moves_the_bounds_by_the_model_error():
    """The corrected QP's bounds are those of the restoration QP moved by ``g(trial) - (g +
    G d)``: nothing on the double integrator (linear dynamics and rows, the rollout is the
    QP's own step), the rows' curvature where a row is not linear (here a changed row value
    at the trial stands in for it)."""
    import copy
    from wbto.solvers.problem import changeable_rows
    from wbto.solvers.sqp import _Point
    prob = reach(0.2)
    us = [np.full(1, 0.5)] * N
    xs = prob.rollout(us)
    sqp = WholeHorizonSQP(prob, SQPSettings())
    sqp.masks = changeable_rows(prob, xs[0], us[0])
    pt = _Point(prob, xs, us, sqp.masks)
    pt.diff()
    qp = sqp._solve_qp(sqp._qp_knots(pt, 1.0, 1e-3, True), sqp.settings.qp)
    trial = sqp._trial(pt, qp, 1.0)
    plain = sqp._qp_knots(pt, 1.0, 1e-3, True)
    soc = sqp._soc_knots(pt, qp, trial, 1e-3)
    for a, b in zip(plain, soc):
        assert np.allclose(a.lo, b.lo, atol=1e-9) and np.allclose(a.hi, b.hi, atol=1e-9)
    bent = copy.copy(trial)
    bent.datas = [copy.copy(d) for d in trial.datas]
    bent.datas[3].g = trial.datas[3].g + 0.25
    moved = sqp._soc_knots(pt, qp, bent, 1e-3)
    assert np.allclose(moved[3].hi, soc[3].hi - 0.25, atol=1e-9)
    assert np.allclose(moved[4].hi, soc[4].hi, atol=1e-9)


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


def test_settings_from_config():
    """configs/solvers/constrained.yaml's block `sqp` and the top-level budgets reach the
    solver; an unknown key is an error that names it."""
    from wbto.config import load_config
    from conftest import ROOT
    cfg = load_config(ROOT / "configs" / "solvers" / "constrained.yaml", "solver")
    s = SQPSettings.from_config(dict(cfg, max_iterations=7))
    assert cfg["algorithm"] in ("sqp", "stagewise") and s.max_iterations == 7
    assert s.violation_tolerance == cfg["violation_tolerance"]
    assert s.dual_tolerance == cfg["sqp"]["dual_tolerance"]
    assert s.qp.tolerance == cfg["sqp"]["qp"]["tolerance"]
    assert s.backend == cfg["backend"] and s.restoration == cfg["sqp"]["restoration"]
    with pytest.raises(ValueError, match="nu_start"):
        SQPSettings.from_config({"sqp": {"nu_start": 1.0}})


# 0.5: feasible (88 s, a plan within every row; measured 2026-12-24, docs/solver.md), too long
# for the suite
@pytest.mark.parametrize("scale,expected", [(1.0, "feasible"), (0.3, "infeasible"),
                                            (0.1, "infeasible")])
def test_pipeline_algorithm_sqp(tmp_path, scale, expected):
    """`algorithm: sqp` through the pipeline stage solve.run (compiled knots and QP): the
    velocity-limited short Talos jump (joint position limits too, as the sweeps apply them) keeps
    its verdicts; the solution JSON carries the
    verdict's evidence, and at 0.1 the certificate's rows, which the sweep's verdict reads."""
    from conftest import solve_velocity_limited, velocity_limited_description
    from wbto.analysis.limits import verdict
    s = solve_velocity_limited(velocity_limited_description(joint_position=True), scale, tmp_path,
                               "sqp")
    meta = s.meta
    assert meta["diagnostics"]["verdict"]["verdict"] == expected
    v = verdict(meta)
    assert v["verdict"] == expected and v["evidence"] == \
        meta["diagnostics"]["verdict"]["evidence"]
    if expected == "infeasible":
        assert meta["status"] == "infeasible"
        rows = meta["diagnostics"]["certificate"]["rows"]
        kinds = {r["kind"] for r in rows}
        assert rows and kinds <= {"joint_velocity", "joint_position", "touchdown", "rest",
                                  "friction", "cop"}
        assert v["smallest_violation"] > 1e-6 and set(v["violated_kinds"]) == kinds
        assert v["violated_knots"] == sorted({r["knot"] for r in rows})
    else:
        # converged, or stopped with its cost settled to 1e-9 while the dual residual sat at
        # its tolerance (measured with the terminal leg-speed band: 1.01e-6 after 16
        # iterations); both are feasible verdicts resting on the trajectory
        assert meta["status"] in ("converged", "cost_stalled")
        assert meta["max_dynamics_gap"] < 1e-9
        assert meta["diagnostics"]["kkt"]["dual"] < 1e-5
        assert meta["physics_check"]["passed"]


def test_sweep_points_use_the_sweep_algorithm(tmp_path):
    """`sweep_algorithm` applies to a description with a sweep block (the limit study's points)
    and `algorithm` to every other: the same velocity-limited jump at 0.1 of its limits, as a
    sweep point, is solved by the SQP (its certificate in the JSON) although `algorithm` is
    stagewise, and the screening budgets of the stagewise solver are not applied to it."""
    from conftest import solve_velocity_limited, velocity_limited_description
    from wbto.pipeline.solve import for_description, screened
    sweep = {"point": "jump_vertical@height=0.05", "experiment": "jump_vertical",
             "key": "jump.height", "value": 0.05, "limits": ["joint_velocity"]}
    s = solve_velocity_limited(velocity_limited_description(), 0.1, tmp_path, "stagewise",
                               sweep=sweep, sweep_algorithm="sqp")
    assert s.meta["sweep"] == sweep
    assert s.meta["status"] == "infeasible" and "certificate" in s.meta["diagnostics"]
    assert s.meta["diagnostics"]["verdict"]["verdict"] == "infeasible"
    cfg = {"name": "constrained", "algorithm": "stagewise", "sweep_algorithm": "sqp",
           "screening": {"max_iterations": 20, "max_inner_total": 400,
                         "infeasibility_max_iterations": 200}}
    assert for_description(cfg, {"experiment": "jump_vertical"})["algorithm"] == "stagewise"
    point = for_description(cfg, {"sweep": sweep})
    assert point["algorithm"] == "sqp" and screened(point, "x")[1] is None
    assert screened(cfg, "x")[1] is not None


@pytest.mark.parametrize("active, valid", [(1e-2, True), (1e-5, False)])
def test_l1_certificate_counts_rows_near_a_bound_at_it(active, valid):
    """The l1 certificate's active set: a row violated by less than ``active_tolerance *
    max violation`` carries no multiplier (the QP's step clears it) and a row inside its bound
    by less than that carries one (the step takes it to the bound); both count as at the bound,
    the inside one as a tightening of its bound by its distance. With a smaller tolerance the
    same multipliers are not those of the l1 violation."""
    from types import SimpleNamespace
    from wbto.solvers.problem import changeable_rows
    from wbto.solvers.sqp import _Point
    v_max, dt = 0.2, 0.1
    prob = reach(v_max)
    # v_1 = v_max + 0.05 (violated), v_2 = v_max + 1e-5 (barely), v_3 = v_max - 2e-5 (inside,
    # near the bound), then at rest: the target position is far from reached (violated)
    v = [0.0, v_max + 0.05, v_max + 1e-5, v_max - 2e-5] + [0.0] * (N - 3)
    us = [np.array([(v[k + 1] - v[k]) / dt]) for k in range(N)]
    xs = prob.rollout(us)
    sqp = WholeHorizonSQP(prob, SQPSettings(active_tolerance=active))
    sqp.masks = changeable_rows(prob, xs[0], us[0])
    pt = _Point(prob, xs, us, sqp.masks)
    e = sqp._excess(pt)
    assert pt.max_violation > 0.5  # the target position
    # multipliers y: sign(excess) on the clearly violated rows, 0.5 on the row inside
    ys = [np.where(np.abs(ek) > 1e-3, np.sign(ek), 0.0) for ek in e]
    ys[3][0] = 0.5
    got, _, (beyond, tightening, moved) = sqp._l1_multipliers(
        pt, SimpleNamespace(z_row=[-y for y in ys]), e)
    assert got is valid
    if valid:
        assert moved == 2 and tightening == pytest.approx(2e-5, rel=1e-6)
        assert beyond == pytest.approx(pt.violation_l1 - 1e-5, rel=1e-9)


def test_stop_when_feasible_stops_at_the_first_iterate_within_every_row():
    """``stop_when_feasible`` (a sweep point's ``sweep_stop: feasible``): the SQP stops at the
    first gap-free iterate within every row with status ``feasible_found`` and the verdict
    ``feasible`` on that trajectory; the same problem without it runs on to its KKT point. An
    infeasible instance still ends with its certificate."""
    from dataclasses import replace
    v_max = 1.0
    prob = reach(v_max)
    us = [np.zeros(1)] * N
    full = WholeHorizonSQP(prob, SQPSettings()).solve(prob.rollout(us), us)
    early = WholeHorizonSQP(prob, replace(SQPSettings(), stop_when_feasible=True)).solve(
        prob.rollout(us), us)
    assert full.status == "converged"
    assert early.status == "feasible_found" and early.iterations <= full.iterations
    assert early.diagnostics["verdict"]["verdict"] == "feasible"
    assert "stop_when_feasible" in early.diagnostics["verdict"]["evidence"]
    assert early.max_gap <= 1e-6 and early.diagnostics["max_violation"] <= 1e-6
    # the rows really hold on the returned trajectory (recomputed here)
    for stage, x, u in zip(prob.stages, early.xs, early.us):
        d = stage.create_data()
        stage.calc(d, x, u)
        assert np.all(d.g <= stage.g_upper + 1e-6) and np.all(d.g >= stage.g_lower - 1e-6)
    # a start within every row stops at once
    again = WholeHorizonSQP(prob, replace(SQPSettings(), stop_when_feasible=True)).solve(
        early.xs, early.us)
    assert again.status == "feasible_found" and again.iterations == 0
    bad = reach(0.2)
    res = WholeHorizonSQP(bad, replace(SQPSettings(), stop_when_feasible=True)).solve(
        bad.rollout(us), us)
    assert not lp_feasible(0.2) and res.status == "infeasible"


def test_sweep_stop_feasible_applies_to_sweep_points_only():
    from wbto.pipeline.solve import for_description
    cfg = {"name": "constrained", "algorithm": "stagewise", "sweep_algorithm": "sqp",
           "sweep_stop": "feasible", "sqp": {"dual_tolerance": 1e-6}}
    point = for_description(cfg, {"sweep": {"point": "jump_vertical@height=0.05"}})
    assert point["sqp"] == {"dual_tolerance": 1e-6, "stop_when_feasible": True}
    assert SQPSettings.from_config(point).stop_when_feasible
    plain = for_description(cfg, {"experiment": "jump_vertical"})
    assert not SQPSettings.from_config(plain).stop_when_feasible
    kkt = for_description(dict(cfg, sweep_stop="kkt"), {"sweep": {"point": "x"}})
    assert not SQPSettings.from_config(kkt).stop_when_feasible


def test_a_restoration_that_creeps_stops_undecided(tmp_path):
    """``restoration_stall_iterations``: a restoration whose l1 violation does not fall by the
    factor ``restoration_stall_ratio`` over that many iterations stops, ``undecided`` (no
    certificate), and says by how much it fell. The velocity-limited Talos jump at 0.3 of its
    limits (certified infeasible with the defaults, test_pipeline_algorithm_sqp) asked for a
    fall by 1e9 per iteration, which no restoration meets, stops at its second restoration
    iteration."""
    from conftest import config, solve_velocity_limited, velocity_limited_description
    cfg = config("solvers", "constrained")
    sqp = dict(cfg["sqp"], restoration_stall_iterations=1, restoration_stall_ratio=1e-9)
    s = solve_velocity_limited(velocity_limited_description(joint_position=True), 0.3, tmp_path,
                               "sqp", sqp=sqp)
    assert s.result.status == "restoration_stalled"
    assert s.meta["diagnostics"]["verdict"]["verdict"] == "undecided"
    assert "no certificate" in s.meta["diagnostics"]["verdict"]["evidence"]
    before, now = s.meta["diagnostics"]["kkt"]["restoration_violation"]
    assert now > 1e-9 * before
