"""The compiled core against the NumPy reference (issue 26): every catalogue problem, both
robots, both modes, solved with ``backend: native`` and ``backend: python``.

- Knot models: ``calc``/``calc_diff`` of every knot of every catalogue problem (running,
  impulse and terminal knots, costs and constraint rows) at perturbed states agree to 1e-12
  relative (measured: 1e-16 to 5e-16).
- Solves: the catalogue in short form (:func:`short_experiment`: the same costs, constraints,
  contacts and phase sequence with a few knots per phase) through ``solve_description``: the same
  status and iteration count, costs to 1e-9 relative and trajectories to 1e-7 relative to their
  largest entry (measured worst 3.3e-8, RH5's obstacle jump: the two backends order the
  floating-point operations differently, Eigen against NumPy's BLAS, and the regularised Riccati
  recursion, condition numbers up to 1e9, amplifies those 1e-16 differences over the
  iterations; the knot models themselves agree to 1e-16). Mode constrained is capped at a few iterations: its own iterations are Python
  in both backends (issue 27 rebuilds them); what the backend changes there is its Box-FDDP
  warm start.
"""
import copy
import os

import numpy as np
import pytest

from conftest import config
from wbto.native import available
from wbto.pipeline.generate import describe
from wbto.pipeline.solve import solve_description
from wbto.problems import build_problem, initial_guess
from wbto.robots import is_available, load_robot

pytestmark = pytest.mark.skipif(not available(), reason="wbto._native is not built")

TRAJECTORY_RTOL = 1e-7  # see the module docstring: measured worst 3.3e-8
EXPERIMENTS = ("walk_static", "walk_dynamic", "walk_dynamic_cop50", "balance_one_leg", "squats",
               "jump_vertical", "jump_forward", "jump_obstacles")
# mode constrained solves the thesis's formulation of the dynamic walk, the balancing and the
# obstacle jumps: on wbto's defaults (1-5 ms knots around the touchdowns, the yaw rows, the CoP
# hard) three constrained iterations of both backends measured 2026-12-25 a cost difference of
# 1e-4 (Talos walk_dynamic), 3e-7 (RH5 balance_one_leg) and 1.2e-8 (Talos jump_obstacles)
# relative, with different QP iteration counts (4554 vs 2981; 14345 vs 14797): the QPs of
# those knots are ill-conditioned enough for round-off to change the interior-point path (issue
# 28 note); the defaults of the other motions agree to the tolerances below, and every default
# in mode penalty
CONSTRAINED_VARIANT = {"walk_dynamic": "walk_dynamic_thesis",
                       "balance_one_leg": "balance_one_leg_thesis",
                       "jump_obstacles": "jump_obstacles_thesis"}


def robots():
    out = ["talos"]
    rh5 = config("robots", "rh5")
    if is_available(rh5):
        out.append("rh5")
    return out


def short_experiment(exp: dict) -> dict:
    """``exp`` with a few knots per phase (same terms, contacts and phase order)."""
    exp = copy.deepcopy(exp)
    dt = float(exp.get("dt", 0.01))
    if exp["motion"] == "walk":
        timing = exp["walk"]["timing"]
        for key in timing:
            timing[key] = (12 if key == "single_support" else 4) * dt
        exp["walk"]["footsteps"] = exp["walk"]["footsteps"][:2]
    elif exp["motion"] == "squat":
        exp["squat"].update(count=1, timing={"squat": 8 * dt, "hold": 3 * dt})
    else:  # the jumps: short ground and recovery phases, a lower jump
        for phase in exp["phases"]:
            if "duration" in phase and phase["duration"] != "ballistic":
                phase["duration"] = 4 * dt
        exp["jump"]["height"] = min(float(exp["jump"].get("height", 0.05)), 0.03)
        if "length" in exp["jump"]:
            exp["jump"]["length"] = min(float(exp["jump"]["length"]), 0.10)
        if "count" in exp["jump"]:
            exp["jump"]["count"] = 1
        if "obstacles" in exp:  # a low box the short jump clears
            exp["jump"].update(height=0.05, length=0.30)
            exp["obstacles"].update(size=[0.05, 1.0, 0.01], clearance=0.005)
    return exp


def robot_config(name: str) -> dict:
    from wbto.config import load_config
    from conftest import ROOT
    return load_config(ROOT / "configs" / "robots" / f"{name}.yaml", "robot")


@pytest.fixture(scope="module", params=robots())
def robot_name(request):
    return request.param


def relative(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(a)))) if a.size else 0.0


def with_apex_rows(exp: dict) -> dict:
    """``exp`` with the swing soles' apex rows (``jump.apex_bounds``, frame translation
    residuals), weighted in mode penalty so that their cost derivatives are compared too."""
    exp = copy.deepcopy(exp)
    exp["jump"]["apex_bounds"] = [0.8, 1.2]
    exp["weights"]["apex_penalty"] = 1.0e3
    return exp


@pytest.mark.parametrize("experiment", EXPERIMENTS + ("jump_forward+apex",))
def test_knot_models_agree(robot_name, experiment):
    from wbto.native import load
    from wbto.problems.native import native_knot
    native = load()
    rc = robot_config(robot_name)
    exp = short_experiment(config("experiments", experiment.split("+")[0]))
    if experiment.endswith("+apex"):
        exp = with_apex_rows(exp)
    desc = describe(rc, exp)
    robot = load_robot(rc, exp["reduction"])
    rng = np.random.default_rng(0)
    for roles in ({}, {"roles": ("cost",), "constraint_roles": ("penalty",)}):
        problem = build_problem(desc, robot, **roles)
        xs, us = initial_guess(desc, problem, "ballistic")
        state = native.MultibodyState(robot.model.saveToString())
        models = list(problem.stages) + [problem.terminal]
        for t, model in enumerate(models):
            terminal = t == len(models) - 1
            x = np.array(xs[t])
            x[7:] += 0.05 * rng.standard_normal(x.size - 7)
            u = np.zeros(0) if terminal else us[t] + rng.standard_normal(us[t].size)
            ref = model.create_data()
            if terminal:
                model.calc(ref, x)
                model.calc_diff(ref, x)
            else:
                model.calc(ref, x, u)
                model.calc_diff(ref, x, u)
            knot = native_knot(model, state)
            out = knot.create_data()
            knot.calc(out, x, u)
            knot.calc_diff(out, x, u)
            names = (("cost", "Lx", "Lxx", "g", "Gx") if terminal else
                     ("xnext", "cost", "Fx", "Fu", "Lx", "Lu", "Lxx", "Lxu", "Luu", "g", "Gx", "Gu"))
            for name in names:
                a, b = getattr(ref, name), getattr(out, name)
                assert np.shape(a) == np.shape(b), (t, name)
                assert relative(a, b) < 1e-12, (experiment, t, model.kind, name, relative(a, b))


def solved(robot_name, experiment, mode, backend):
    rc = robot_config(robot_name)
    exp = short_experiment(config("experiments", experiment))
    desc = describe(rc, exp)
    desc["provenance"] = {"config_sha256": "test"}
    penalty = dict(config("solvers", "penalty"), verbose=False, max_iterations=60,
                   backend=backend)
    if mode == "penalty":
        return solve_description(desc, penalty)[2]
    constrained = dict(config("solvers", "constrained"), verbose=False, max_iterations=3,
                       backend=backend)
    constrained["infeasibility"] = dict(constrained["infeasibility"], certify=False)
    constrained["globalisation"] = dict(constrained["globalisation"], method="none")
    return solve_description(desc, constrained, penalty)[2]


@pytest.mark.parametrize("mode", ("penalty", "constrained"))
@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_solves_agree(robot_name, experiment, mode):
    if mode == "constrained":
        experiment = CONSTRAINED_VARIANT.get(experiment, experiment)
    ref = solved(robot_name, experiment, mode, "python")
    out = solved(robot_name, experiment, mode, "native")
    assert out.status == ref.status
    assert out.iterations == ref.iterations
    # mode constrained: its stage QPs (ProxQP, Python in both backends) start from warm starts
    # that differ by the round-off above; measured worst 3.6e-9 (cost) on RH5's obstacle jump,
    # where one stage QP fails in both runs and ProxQP's iteration counts differ (6034, 6283)
    cost_rtol, traj_rtol = (1e-9, TRAJECTORY_RTOL) if mode == "penalty" else (1e-8, 1e-6)
    assert abs(out.cost - ref.cost) <= cost_rtol * max(1.0, abs(ref.cost))
    scale_x = max(1.0, max(np.max(np.abs(x)) for x in ref.xs))
    assert max(np.max(np.abs(a - b)) for a, b in zip(ref.xs, out.xs)) <= traj_rtol * scale_x
    us = [(a, b) for a, b in zip(ref.us, out.us) if np.size(a)]
    scale_u = max(1.0, max(np.max(np.abs(a)) for a, _ in us))
    assert max(np.max(np.abs(a - b)) for a, b in us) <= traj_rtol * scale_u
    if mode == "constrained":
        assert out.warm_start["status"] == ref.warm_start["status"]
        assert out.warm_start["iterations"] == ref.warm_start["iterations"]
