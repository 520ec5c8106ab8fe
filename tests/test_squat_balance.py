"""The motions of the thesis's hardware chapter (chapter 6): one-leg balancing (the gait builder
with one footstep of zero length and an outward apex) and squats (wbto.problems.squat, three
problems in sequence); their config checks and a short squat solved end to end."""
import copy
import json

import numpy as np
import pytest
import yaml

from conftest import ROOT, config, one_experiment_project
from wbto.config import ConfigError, validate_all
from wbto.pipeline import generate, solve
from wbto.problems.squat import SquatError, build_squat, com_profile
from wbto.problems.walk import GaitError, gait_phases, swing_reference
from wbto.robots import load_robot


@pytest.fixture(scope="module")
def talos_fixed():
    return load_robot(config("robots", "talos"), "fixed_arms")




def test_balance_phases_follow_the_thesis_knot_counts(talos_fixed):
    exp = config("experiments", "balance_one_leg")
    phases, placements = gait_phases(talos_fixed, exp)
    assert [(p.name, p.knots, p.contacts) for p in phases] == [
        ("initial", 240, ("left", "right")), ("step1_right", 480, ("left",)),
        ("touchdown1_right", 1, ("left", "right")), ("final", 240, ("left", "right")),
        ("standing", 10, ("left", "right"))]
    # the right foot comes back to where it was
    assert np.allclose(placements[1]["right"].translation, placements[0]["right"].translation)
    # the CoM goes over the left sole during `initial` and back to the middle during `final`
    left = placements[0]["left"].translation[:2]
    assert np.allclose(phases[0].com[1], left) and np.allclose(phases[1].com[0], left)
    assert np.allclose(phases[3].com[1], 0.5 * (left + placements[0]["right"].translation[:2]))


def test_balance_foot_rises_outwards_by_the_thesis_offset(talos_fixed):
    exp = config("experiments", "balance_one_leg")
    phases, _ = gait_phases(talos_fixed, exp)
    step = phases[1]
    np.testing.assert_allclose(step.apex_offset, [0.0, -0.05], atol=1e-12)
    start = step.swing_start
    for profile in ("smooth", "linear"):
        apex = swing_reference(start, step.swing_end, 0.05, 0.5, profile, step.apex_offset)
        np.testing.assert_allclose(apex.translation - start.translation, [0.0, -0.05, 0.05],
                                   atol=1e-12)
        for s in (0.0, 1.0):
            end = swing_reference(start, step.swing_end, 0.05, s, profile, step.apex_offset)
            np.testing.assert_allclose(end.translation, start.translation, atol=1e-12)
    # smooth: zero horizontal speed at lift-off and touchdown
    eps = 1e-6
    for s in (0.0, 1.0 - eps):
        a = swing_reference(start, step.swing_end, 0.05, s, "smooth", step.apex_offset)
        b = swing_reference(start, step.swing_end, 0.05, s + eps, "smooth", step.apex_offset)
        assert np.linalg.norm((b.translation - a.translation)[:2]) / eps < 1e-4


def test_double_support_timing_is_needed_only_between_steps(talos_fixed, tmp_path):
    exp = copy.deepcopy(config("experiments", "walk_static"))
    del exp["walk"]["timing"]["double_support"]
    with pytest.raises(GaitError, match="timing.double_support"):
        gait_phases(talos_fixed, exp)
    with pytest.raises(ConfigError, match="walk.timing.double_support"):
        validate_all(one_experiment_project(tmp_path, exp))


def test_squat_description_is_three_problems_with_the_thesis_knots(talos_fixed):
    exp = config("experiments", "squats")
    desc = build_squat(talos_fixed, exp)
    assert [(p["name"], p["knots"]) for p in desc["phases"]] == [
        ("squat1", 70), ("hold1", 20), ("squat2", 70), ("hold2", 20), ("squat3", 70),
        ("hold3", 20)]
    assert [(s["first_knot"], s["knots"]) for s in desc["segments"]] == [(0, 90), (90, 90),
                                                                         (180, 90)]
    z0 = desc["task"]["com_nominal"][2]
    heights = [next(t for t in k["terms"] if t["name"] == "com")["residual"]["reference"][2]
               for k in desc["knots"][:90]]
    assert min(heights) == pytest.approx(z0 - 0.15) and heights[34] == pytest.approx(z0 - 0.15)
    assert heights[69] == pytest.approx(z0) and all(h == pytest.approx(z0) for h in heights[70:])
    assert all(k["contacts"] == ["left", "right"] for k in desc["knots"])
    assert com_profile(0.25, 0.15) == pytest.approx(-0.075)


@pytest.mark.parametrize("change, key", [
    (lambda s: s.update(depth=0.9), "squat.depth"),
    (lambda s: s["timing"].update(squat=0.031), "squat.timing.squat"),
])
def test_bad_squat_configs_name_the_key(talos_fixed, tmp_path, change, key):
    exp = copy.deepcopy(config("experiments", "squats"))
    change(exp["squat"])
    with pytest.raises((SquatError, ConfigError), match=key.split(".", 1)[1]):
        if key == "squat.depth":
            build_squat(talos_fixed, exp)
        else:
            validate_all(one_experiment_project(tmp_path, exp))


def test_squat_without_its_block_is_refused(tmp_path):
    exp = copy.deepcopy(config("experiments", "squats"))
    del exp["squat"]
    with pytest.raises(ConfigError, match="squat"):
        validate_all(one_experiment_project(tmp_path, exp))


def test_short_squat_solved_end_to_end_reaches_its_depth(tmp_path):
    exp = copy.deepcopy(config("experiments", "squats"))
    exp["squat"]["count"] = 2  # the thesis's squat, twice
    (tmp_path / "squats.yaml").write_text(yaml.safe_dump(exp))
    solver = dict(config("solvers", "penalty"), verbose=False, max_iterations=100)
    (tmp_path / "penalty.yaml").write_text(yaml.safe_dump(solver))
    generate.run(ROOT / "configs/config.yaml", ROOT / "configs/robots/talos.yaml",
                 tmp_path / "squats.yaml", tmp_path / "problem.json")
    meta = solve.run(tmp_path / "problem.json", tmp_path / "penalty.yaml",
                     tmp_path / "penalty.npz", tmp_path / "penalty.json")
    assert meta["status"] == "converged" and meta["physics_check"]["passed"]
    assert [s["name"] for s in meta["sequence"]] == ["squat1", "squat2"]
    task = json.loads((tmp_path / "problem.json").read_text())["task"]
    com = np.load(tmp_path / "penalty.npz")["com"]
    z0 = task["com_nominal"][2]
    for sq, report in zip(task["squats"], meta["squat"]["squats"]):
        first = sq["first_knot"]
        depth = z0 - com[first:first + sq["squat_knots"] + 1, 2].min()
        assert report["depth_m"] == pytest.approx(depth, abs=1e-12)
        assert 0.85 * 0.15 <= depth <= 1.05 * 0.15  # measured from the saved CoM
        assert abs(com[first + sq["knots"], 2] - z0) < 0.01
    assert meta["task_achieved"] and all(e["ok"] for e in meta["task_errors"].values())
    # the same plan against a deeper request misses it: the check can fail
    from wbto.analysis.solution import task_achievement
    deeper = {"task": dict(task, depth=0.20)}
    meta_deeper = dict(meta, squat=dict(meta["squat"], planned_depth_m=0.20))
    ok, errors = task_achievement(deeper, meta_deeper)
    assert not ok and not errors["squat1_depth_m"]["ok"]
