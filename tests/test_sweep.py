"""Parameter sweeps (wbto.pipeline.sweep): point names, configs, validation and the targets the
workflow makes of them."""
import copy
import json

import numpy as np
import pytest
import yaml

from conftest import ROOT, config
from test_workflow import copy_configs, snakemake
from wbto.config import ConfigError, validate_all
from wbto.pipeline import generate
from wbto.pipeline.sweep import (find_point, parse_point, point_config, point_id,
                                 sweep_points)

SWEEPS = {"jump_vertical": {"key": "jump.height", "values": [0.01, 0.2]},
          "jump_forward": {"key": "jump.length", "values": [0.5]}}


def test_point_names_round_trip():
    assert point_id("jump_vertical", "jump.height", 0.20) == "jump_vertical@height=0.2"
    assert point_id("jump_forward", "jump.length", 0.1) == "jump_forward@length=0.1"
    assert parse_point("jump_vertical@height=0.2") == {"experiment": "jump_vertical",
                                                       "leaf": "height", "value": 0.2}
    assert parse_point("jump_vertical") is None


def test_points_from_config_in_order():
    points = sweep_points(SWEEPS)
    assert [p["point"] for p in points] == ["jump_vertical@height=0.01",
                                            "jump_vertical@height=0.2",
                                            "jump_forward@length=0.5"]
    assert points[1] == {"point": "jump_vertical@height=0.2", "experiment": "jump_vertical",
                         "key": "jump.height", "value": 0.2, "limits": []}
    with pytest.raises(ValueError, match="not in config.yaml `sweeps`"):
        find_point(SWEEPS, "jump_vertical@height=0.3")


def test_point_config_changes_one_key_only():
    exp = config("experiments", "jump_vertical")
    before = copy.deepcopy(exp)
    changed = point_config(exp, "jump.height", 0.2)
    assert changed["jump"]["height"] == 0.2 and exp == before
    assert {k: v for k, v in changed.items() if k != "jump"} == \
        {k: v for k, v in exp.items() if k != "jump"}
    with pytest.raises(KeyError):
        point_config(exp, "jump.width", 0.2)


def test_limits_are_zero_weight_rows_in_penalty_and_hard_in_constrained(talos):
    """A sweep's ``limits``: mode penalty keeps the experiment's formulation (the rows weigh
    nothing), mode constrained gets joint position and velocity rows."""
    from wbto.problems import build_problem

    exp = config("experiments", "jump_vertical")
    cfg = point_config(exp, "jump.height", 0.05, ["joint_position", "joint_velocity"])
    assert cfg["applied_limits"] == ["torque", "joint_position", "joint_velocity"]
    desc = generate.describe(config("robots", "talos"), cfg)
    plain = generate.describe(config("robots", "talos"), point_config(exp, "jump.height", 0.05))
    # the velocity rows weigh nothing; the position range is the experiment's own (its weight)
    limits = [t for k in desc["knots"] for t in k["terms"] if t.get("kind") == "joint_velocity"]
    assert limits and all(t["weight"] == 0.0 for t in limits)
    position = [t for k in desc["knots"] for t in k["terms"] if t.get("kind") == "joint_position"]
    assert position and all(t["weight"] == exp["weights"]["joint_position_penalty"]
                            for t in position)
    pen, pen0 = (build_problem(d, talos, roles=("cost", "penalty")) for d in (desc, plain))
    xs, us = [pen.x0] * (pen.horizon + 1), [np.zeros(s.nu) for s in pen.stages]
    for k in (0, 20, len(pen.stages) - 1):
        a, b = pen.stages[k].create_data(), pen0.stages[k].create_data()
        pen.stages[k].calc(a, xs[k], us[k])
        pen0.stages[k].calc(b, xs[k], us[k])
        assert a.cost == b.cost
    con = build_problem(desc, talos, roles=("cost",), constraint_roles=("penalty",))
    kinds = set(con.stages[20].g_kinds)
    assert {"joint_position", "joint_velocity"} <= kinds


def test_point_description_has_the_value_and_its_flight(tmp_path):
    point = find_point(SWEEPS, "jump_vertical@height=0.2")
    out = tmp_path / "p.json"
    cfg = ROOT / "configs"
    generate.run(cfg / "config.yaml", cfg / "robots/talos.yaml",
                 cfg / "experiments/jump_vertical.yaml", out, point=point)
    desc = json.loads(out.read_text())
    assert desc["sweep"] == point
    assert desc["experiment"] == "jump_vertical"
    assert desc["task"]["height"] == 0.2
    flight = [p for p in desc["phases"] if p["name"] == "flight"][0]
    assert flight["knots"] == round(2 * (2 * 0.2 / 9.81) ** 0.5 / 0.01)  # 40


@pytest.mark.parametrize("sweeps, key, words", [
    ({"jump_sideways": {"key": "jump.height", "values": [0.1]}}, "sweeps.jump_sideways",
     ["one of experiments"]),
    ({"jump_vertical": {"key": "jump.width", "values": [0.1]}}, "sweeps.jump_vertical.key",
     ["must name a number"]),
    ({"jump_vertical": {"key": "jump.height", "values": [0.1, -0.2]}},
     "sweeps.jump_vertical.values[1]", ["-0.2", "invalid experiment", "jump.height"]),
    ({"jump_vertical": {"key": "jump.height", "values": [0.1, 0.1000000001]}},
     "sweeps.jump_vertical.values", ["same point name"]),
    ({"jump_vertical": {"key": "jump.height"}}, "sweeps.jump_vertical", ["values"]),
])
def test_bad_sweeps_are_rejected_with_their_key(tmp_path, sweeps, key, words):
    configs = copy_configs(tmp_path)
    project = yaml.safe_load((configs / "config.yaml").read_text())
    project["sweeps"] = sweeps
    with pytest.raises(ConfigError) as err:
        validate_all(configs / "config.yaml", config=project)
    text = str(err.value)
    assert key in text and all(w in text for w in words), text


@pytest.mark.parametrize("origin, key, words", [
    ({"sweep": "jump_sideways", "value": 0.1}, "sweeps.jump_forward.origin.sweep",
     ["another sweep", "jump_vertical"]),
    ({"sweep": "jump_forward", "value": 0.1}, "sweeps.jump_forward.origin.sweep",
     ["another sweep"]),
    ({"sweep": "jump_vertical", "value": 0.15}, "sweeps.jump_forward.origin.value",
     ["must be a value of sweeps.jump_vertical.values"]),
    ({"sweep": "jump_vertical", "value": 0.05}, "sweeps.jump_forward.origin",
     ["is not jump_forward at jump.length = 0", "differ in jump"]),
    ({"sweep": "jump_vertical"}, "sweeps.jump_forward", ["value"]),
])
def test_bad_sweep_origin_is_rejected_with_its_key(tmp_path, origin, key, words):
    """``origin``: another sweep, one of its values, and the same problem as this sweep at 0
    (a vertical jump of another height is not the forward jump of length 0)."""
    configs = copy_configs(tmp_path)
    project = yaml.safe_load((configs / "config.yaml").read_text())
    project["sweeps"]["jump_forward"]["origin"] = origin
    with pytest.raises(ConfigError) as err:
        validate_all(configs / "config.yaml", config=project)
    text = str(err.value)
    assert key in text and all(w in text for w in words), text


def test_origin_with_other_limits_is_rejected(tmp_path):
    configs = copy_configs(tmp_path)
    project = yaml.safe_load((configs / "config.yaml").read_text())
    project["sweeps"]["jump_vertical"]["limits"] = ["joint_position", "apex"]
    with pytest.raises(ConfigError) as err:
        validate_all(configs / "config.yaml", config=project)
    assert "differ in applied_limits" in str(err.value), str(err.value)


def test_shipped_sweeps_validate():
    points = validate_all(ROOT / "configs/config.yaml")["sweeps"]
    names = [p["point"] for p in points]
    assert "jump_vertical@height=0.3" in names and "jump_forward@length=0.5" in names
    assert len(names) == 11 and "jump_obstacles@length=0.6" in names
    # the forward sweep starts from the vertical jump of its height (checked to be the same)
    assert {p.get("origin") for p in points if p["experiment"] == "jump_forward"} == \
        {"jump_vertical@height=0.1"}
    assert not any(p.get("origin") for p in points if p["experiment"] != "jump_forward")
    # the obstacle sequence first starts from the experiment's own plan
    assert [p["point"] for p in points if p.get("experiment_start")] == \
        ["jump_obstacles@length=0.6"]


def test_experiment_start_needs_the_experiments_own_value(tmp_path):
    """``experiment_start``: the experiment's own plan starts each point, so every value must be
    the experiment config's own (jump_obstacles: jump.length 0.60)."""
    configs = copy_configs(tmp_path)
    project = yaml.safe_load((configs / "config.yaml").read_text())
    project["sweeps"]["jump_obstacles"]["values"] = [0.60, 0.55]
    with pytest.raises(ConfigError) as err:
        validate_all(configs / "config.yaml", config=project)
    text = str(err.value)
    assert "sweeps.jump_obstacles.values[1]" in text and "must be jump.length" in text, text


def test_each_point_is_its_own_target():
    """A point's solution is an ordinary target: generate_point builds its problem, solve
    solves it (dry run)."""
    target = "data/solutions/talos/jump_vertical@height=0.05/penalty.json"
    result = snakemake("-n", "--forceall", "--cores", "1", "--nolock", target)
    out = result.stdout + result.stderr
    assert result.returncode == 0, out
    assert "generate_point" in out and "data/problems/talos/jump_vertical@height=0.05.json" in out
    # a value that is not a point of the sweep is not a target
    result = snakemake("-n", "--cores", "1", "--nolock",
                       "data/solutions/talos/jump_vertical@height=0.07/penalty.json")
    assert result.returncode != 0
    assert "not a sweep point" in result.stdout + result.stderr


@pytest.mark.parametrize("boundary, key, words", [
    ({"tolerance": 0.0}, "sweep_boundary.tolerance", []),
    ({"tolerance": 0.01, "experiments": ["jump_sideways"]}, "sweep_boundary.experiments[0]",
     ["one of sweeps"]),
    ({"tolerance": 0.01, "experiments": ["jump_obstacles"]}, "sweep_boundary.experiments[0]",
     ["at least two values"]),
    ({"tol": 0.01}, "sweep_boundary", []),
    ({"tolerance": 0.01, "tolerances": {"jump_sideways": 0.02}},
     "sweep_boundary.tolerances.jump_sideways", ["must be a sweep or an experiment"]),
    ({"tolerance": 0.01, "tolerances": {"jump_forward": 0}}, "sweep_boundary", []),
])
def test_bad_sweep_boundary_is_rejected_with_its_key(tmp_path, boundary, key, words):
    configs = copy_configs(tmp_path)
    project = yaml.safe_load((configs / "config.yaml").read_text())
    project["sweep_boundary"] = boundary
    with pytest.raises(ConfigError) as err:
        validate_all(configs / "config.yaml", config=project)
    text = str(err.value)
    assert key in text and all(w in text for w in words), text


def test_constrained_points_are_a_chain_and_the_boundary_a_target():
    """Continuation in the DAG: the constrained solve of a point has the constrained solutions
    of the smaller points of its sweep as inputs; the boundary of a sweep reads all of them
    (dry run, mode constrained on the sweep)."""
    target = "data/sweeps/talos/jump_vertical_boundary.json"
    result = snakemake("-n", "--forceall", "--cores", "1", "--nolock", "-p", target)
    out = result.stdout + result.stderr
    assert result.returncode == 0, out
    assert "rule sweep_boundary" in out
    jobs = out.split("rule solve:")
    chain = [j for j in jobs if "jump_vertical@height=0.1/constrained.npz" in
             j.split("output:")[-1].split("\n")[0]]
    assert chain, out
    inputs = chain[0].split("output:")[0]
    for smaller in ("0.01", "0.05"):
        assert f"data/solutions/talos/jump_vertical@height={smaller}/constrained.json" in inputs
        assert f"data/problems/talos/jump_vertical@height={smaller}.json" in inputs
    assert "jump_vertical@height=0.2/constrained.json" not in inputs
    assert "data/solutions/talos/jump_vertical@height=0.1/penalty.json" in inputs  # fallback
    # the forward sweep's first point starts from its origin, the vertical jump of its height;
    # its boundary reads that plan too (the search below the grid starts from it)
    target = "data/sweeps/talos/jump_forward_boundary.json"
    result = snakemake("-n", "--forceall", "--cores", "1", "--nolock", "-p", target)
    out = result.stdout + result.stderr
    assert result.returncode == 0, out
    jobs = out.split("rule ")
    first = [j for j in jobs if j.startswith("solve:") and
             "jump_forward@length=0.1/constrained.npz" in j.split("output:")[-1].split("\n")[0]]
    assert first, out
    assert "data/solutions/talos/jump_vertical@height=0.1/constrained.json" in \
        first[0].split("output:")[0]
    bound = [j for j in jobs if j.startswith("sweep_boundary:")]
    assert bound and "jump_vertical@height=0.1/constrained.npz" in bound[0].split("output:")[0]
    # chapter 5 with mode constrained on the sweep: the boundaries are targets
    result = snakemake("-n", "--cores", "1", "--nolock", "chapter5", "--config",
                       "sweep_solvers=[penalty,constrained]")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "sweep_boundary" in result.stdout + result.stderr


def test_apex_limit_makes_the_apex_task_check_rows(talos):
    """``apex`` in a sweep's ``limits``: the swing soles' height in flight becomes rows (zero
    weight in mode penalty, hard in mode constrained): at least 0.8 h at the flight's middle
    knot, at most 1.2 h at every flight knot (the bounds of the apex task check, 0.1 % of h
    inside them: a plan within the rows to 1e-6 m meets the check); the penalty problem is
    unchanged and the rows hold the same values as the saved foot arrays measure."""
    from wbto.analysis.solution import APEX_RELATIVE_TOLERANCE
    from wbto.pipeline.sweep import APEX_ROW_MARGIN
    from wbto.problems import build_problem

    exp = config("experiments", "jump_vertical")
    cfg = point_config(exp, "jump.height", 0.05, ["joint_velocity", "apex"])
    assert cfg["applied_limits"] == ["torque", "joint_position", "joint_velocity"]
    assert cfg["jump"]["apex_bounds"] == [1 - APEX_RELATIVE_TOLERANCE + APEX_ROW_MARGIN,
                                          1 + APEX_RELATIVE_TOLERANCE - APEX_ROW_MARGIN]
    # within the rows to the solver's violation tolerance is within the task check's band
    assert APEX_ROW_MARGIN * 0.01 > 1e-6  # at the smallest height of the sweep, 1 cm
    desc = generate.describe(config("robots", "talos"), cfg)
    flight = next(p for p in desc["phases"] if not p["contacts"])
    rows = {k: [t for t in desc["knots"][k]["terms"] if t.get("kind") == "apex"]
            for k in range(flight["first_knot"], flight["first_knot"] + flight["knots"])}
    assert all(len(r) == 2 and all(t["weight"] == 0.0 for t in r) for r in rows.values())
    middle = flight["first_knot"] + flight["knots"] // 2
    for k, terms in rows.items():
        for t in terms:
            assert t["activation"]["upper"][2] == pytest.approx(1.199 * 0.05)
            assert t["activation"]["lower"][2] == (pytest.approx(0.801 * 0.05) if k == middle
                                                   else None)
    assert not any(t.get("kind") == "apex" for k in desc["knots"] if k["contacts"]
                   for t in k["terms"])
    con = build_problem(desc, talos, roles=("cost",), constraint_roles=("penalty",))
    stage = con.stages[middle]
    assert "apex" in stage.g_kinds
    # the row measures the sole's height above its take-off height: 0 at the nominal posture
    x = con.x0
    data = stage.create_data()
    stage.calc(data, x, np.zeros(stage.nu))
    apex = [i for i, kind in enumerate(stage.g_kinds) if kind == "apex"]
    g = np.asarray(data.g)[apex]
    assert np.allclose(g[2::3], 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="apex"):
        point_config(config("experiments", "squats"), "squat.depth", 0.1, ["apex"])


def test_apex_bounds_must_be_ordered(talos):
    cfg = copy.deepcopy(config("experiments", "jump_vertical"))
    cfg["jump"]["apex_bounds"] = [1.2, 0.8]
    cfg["weights"]["apex_penalty"] = 0.0
    with pytest.raises(ValueError, match="jump.apex_bounds"):
        generate.describe(config("robots", "talos"), cfg)
