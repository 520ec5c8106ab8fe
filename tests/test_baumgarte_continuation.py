"""The Baumgarte gain continuation of the solve stage (``baumgarte.continuation``,
wbto.pipeline.solve.penalty_solve): the penalty problem solved at the listed position gains
first, each from the plan of the one before, then at ``alpha`` (docs/jumps.md: a high gain from
the initial guess diverges)."""
import json

import numpy as np
import pytest
import yaml

from conftest import ROOT, one_experiment_project, write_short_jump
from wbto.config import ConfigError, load_config, validate_all
from wbto.pipeline import generate, solve
from wbto.problems import build_problem, initial_guess
from wbto.robots import load_robot
from wbto.solvers import SolverSettings

CFG = ROOT / "configs"


def short_jump(folder, baumgarte: dict):
    """The short Talos jump (conftest.write_short_jump) with the Baumgarte block ``baumgarte``:
    (problem description, penalty solver config path)."""
    exp, solvers = write_short_jump(folder, modes=("penalty",), height=0.03)
    cfg = yaml.safe_load(exp.read_text())
    cfg["baumgarte"] = baumgarte
    exp.write_text(yaml.safe_dump(cfg))
    generate.run(CFG / "config.yaml", CFG / "robots/talos.yaml", exp, folder / "problem.json")
    return json.loads((folder / "problem.json").read_text()), solvers["penalty"]


def test_the_continuation_solves_each_gain_from_the_plan_before(tmp_path):
    desc, solver_path = short_jump(tmp_path, {"alpha": 200.0, "beta": 100.0,
                                              "continuation": [50.0]})
    assert desc["baumgarte"] == {"alpha": 200.0, "beta": 100.0, "continuation": [50.0]}
    meta = solve.run(tmp_path / "problem.json", solver_path, tmp_path / "sol.npz",
                     tmp_path / "sol.json")
    saved = json.loads((tmp_path / "sol.json").read_text())
    assert meta["status"] == "converged"
    steps = saved["baumgarte_continuation"]
    assert [s["alpha"] for s in steps] == [50.0] and steps[0]["status"] == "converged"

    # the same by hand: the problem at alpha 50 from the initial guess, then at 200 from it
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    solver_cfg = load_config(solver_path, "solver")
    settings = SolverSettings.from_config(solver_cfg)
    high = build_problem(desc, robot, roles=("cost", "penalty"))
    xs, us = initial_guess(desc, high, solver_cfg["initial_guess"])
    low = build_problem(dict(desc, baumgarte={"alpha": 50.0, "beta": 100.0}), robot,
                        roles=("cost", "penalty"))
    first = solve.box_fddp(low, settings).solve(xs, us)
    assert first.iterations == steps[0]["iterations"]
    second = solve.box_fddp(high, settings).solve(list(first.xs), list(first.us))
    assert second.iterations == saved["iterations"]
    npz = np.load(tmp_path / "sol.npz")
    np.testing.assert_array_equal(npz["xs"], np.asarray(second.xs))
    # a solve from the initial guess at alpha 200 is another plan (the continuation is used)
    cold = solve.box_fddp(high, settings).solve(xs, us)
    assert cold.iterations != saved["iterations"] or \
        not np.array_equal(np.asarray(cold.xs), npz["xs"])


def test_without_continuation_no_report(tmp_path):
    desc, solver_path = short_jump(tmp_path, {"alpha": 200.0, "beta": 100.0})
    assert "continuation" not in desc["baumgarte"]
    solve.run(tmp_path / "problem.json", solver_path, tmp_path / "sol.npz",
              tmp_path / "sol.json")
    assert "baumgarte_continuation" not in json.loads((tmp_path / "sol.json").read_text())


@pytest.mark.parametrize("steps", [[100.0, 50.0], [50.0, 50.0], [200.0], [300.0]])
def test_bad_continuation_names_the_key(tmp_path, steps):
    from conftest import config

    exp = config("experiments", "jump_vertical")
    exp["baumgarte"] = {"alpha": 200.0, "beta": 100.0, "continuation": steps}
    with pytest.raises(ConfigError, match="baumgarte.continuation"):
        validate_all(one_experiment_project(tmp_path, exp))
