"""The initial guesses of wbto.problems.build.initial_guess, above all ``ballistic``.

``ballistic`` is the thesis's ``nominal`` guess (the initial state at every knot) with the knots
of each flight phase on the free-fall arc of the nominal posture: measured on the robot's own
dynamics, the flight knots have no gaps, the arc lands where the feet land, and every other knot
is the nominal one (a walk, without flight, gets exactly the nominal guess).
"""
import numpy as np
import pytest

from wbto.config import load_config
from wbto.pipeline.generate import describe
from wbto.pipeline.sequence import segment_description
from wbto.problems import build_problem, initial_guess
from wbto.problems.build import INITIAL_GUESSES, flight_phases, landing_displacement
from wbto.robots import load_robot

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def _problem(experiment, **overrides):
    exp = load_config(ROOT / "configs" / "experiments" / f"{experiment}.yaml", "experiment")
    for key, value in overrides.items():
        exp[key] = dict(exp[key], **value)
    desc = describe(load_config(ROOT / "configs" / "robots" / "talos.yaml", "robot"), exp)
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    return desc, build_problem(desc, robot)


def _gaps(problem, xs, us):
    """|f(x_k, u_k) ⊖ x_{k+1}|_inf per knot k."""
    out = []
    for k, stage in enumerate(problem.stages):
        data = stage.create_data()
        stage.calc(data, xs[k], us[k])
        out.append(float(np.abs(problem.state.difference(xs[k + 1], data.xnext)).max()))
    return np.array(out)


@pytest.fixture(scope="module")
def jumps():
    return {name: _problem(name) for name in ("jump_vertical", "jump_forward")}


@pytest.mark.parametrize("experiment, length", [("jump_vertical", 0.0), ("jump_forward", 0.3)])
def test_ballistic_flight_has_no_gaps_and_lands_on_the_landing_placement(jumps, experiment,
                                                                        length):
    desc, problem = jumps[experiment]
    phases = flight_phases(desc["knots"])
    assert len(phases) == 1
    first, end = phases[0]
    assert all(not desc["knots"][k]["contacts"] for k in range(first, end))
    assert desc["knots"][first - 1]["contacts"] and desc["knots"][end]["kind"] == "impulse"
    np.testing.assert_allclose(landing_displacement(desc["knots"], first, end), [length, 0, 0],
                               atol=1e-12)
    xs, us = initial_guess(desc, problem, "ballistic")
    xn, un = initial_guess(desc, problem, "nominal")
    gaps, gaps_nominal = _gaps(problem, xs, us), _gaps(problem, xn, un)
    # the nominal guess falls by g dt per flight knot; the arc is the flight's own rollout
    assert gaps_nominal[first:end - 1].min() > 0.09
    assert gaps[first:end - 1].max() < 1e-12
    # the state the arc reaches at the touchdown knot: base moved by the feet's displacement
    data = problem.stages[end - 1].create_data()
    problem.stages[end - 1].calc(data, xs[end - 1], us[end - 1])
    np.testing.assert_allclose(data.xnext[:3] - xs[0][:3], [length, 0, 0], atol=1e-9)
    nq = problem.state.nq
    # lift-off: upward (and forward) base velocity, joints at rest, posture kept
    assert xs[first][nq + 2] > 1.0
    assert xs[first][nq] == pytest.approx(length / ((end - first) * desc["dt"]), rel=0.05)
    np.testing.assert_array_equal(xs[first][nq + 3:], 0.0)
    for k in range(first, end):
        np.testing.assert_allclose(xs[k][7:nq], xn[k][7:nq], atol=1e-9)
    apex = max(x[2] for x in xs[first:end]) - xs[0][2]
    assert apex == pytest.approx(desc["experiment_config"]["jump"]["height"], rel=0.1)
    # every other knot is the nominal one, the controls are the same
    for k in list(range(first)) + list(range(end, problem.horizon + 1)):
        np.testing.assert_array_equal(xs[k], xn[k])
    for u, v in zip(us, un):
        np.testing.assert_array_equal(u, v)


def test_ballistic_follows_a_higher_jump():
    desc, problem = _problem("jump_vertical", jump={"height": 0.2})
    (first, end), = flight_phases(desc["knots"])
    xs, _ = initial_guess(desc, problem, "ballistic")
    apex = max(x[2] for x in xs[first:end]) - xs[0][2]
    assert apex == pytest.approx(0.2, rel=0.1)


def test_ballistic_on_each_segment_of_the_obstacle_jumps():
    desc, problem = _problem("jump_obstacles")
    seg = desc["segments"][1]
    sub = segment_description(desc, seg, desc["segments"][1]["x0"])
    robot = load_robot(sub["robot"]["config"], sub["robot"]["reduction"])
    sub_problem = build_problem(sub, robot)
    xs, us = initial_guess(sub, sub_problem, "ballistic")
    (first, end), = flight_phases(sub["knots"])
    assert _gaps(sub_problem, xs, us)[first:end - 1].max() < 1e-12
    data = sub_problem.stages[end - 1].create_data()
    sub_problem.stages[end - 1].calc(data, xs[end - 1], us[end - 1])
    step = landing_displacement(sub["knots"], first, end)
    assert step[0] > 0.3  # the obstacle jumps' length
    np.testing.assert_allclose(data.xnext[:3] - xs[0][:3], step, atol=1e-9)


def test_a_walk_has_no_flight_and_gets_the_nominal_guess():
    desc, problem = _problem("walk_dynamic")
    assert flight_phases(desc["knots"]) == []
    xs, us = initial_guess(desc, problem, "ballistic")
    xn, _ = initial_guess(desc, problem, "nominal")
    for a, b in zip(xs, xn):
        np.testing.assert_array_equal(a, b)


def test_flight_phases_need_contacts_on_both_sides():
    ground = {"kind": "contact", "contacts": ["left"], "placements": {}}
    air = {"kind": "contact", "contacts": [], "placements": {}}
    impulse = {"kind": "impulse", "contacts": ["left"], "placements": {}}
    assert flight_phases([ground, air, air, impulse, ground]) == [(1, 3)]
    assert flight_phases([air, air, impulse]) == []          # starts in the air
    assert flight_phases([ground, air, air]) == []           # never lands
    assert flight_phases([ground, air, ground, air, impulse]) == [(1, 2), (3, 4)]


def test_unknown_guess_names_the_allowed_ones(jumps):
    desc, problem = jumps["jump_vertical"]
    assert "ballistic" in INITIAL_GUESSES
    with pytest.raises(ValueError, match=r"initial_guess: 'parabolic'.*ballistic"):
        initial_guess(desc, problem, "parabolic")
