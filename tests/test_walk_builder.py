"""The gait builder (wbto.problems.walk): phases, footsteps, touchdown rows and the config checks
of the walks."""
import copy

import numpy as np
import pinocchio as pin
import pytest

from conftest import ROOT, config, one_experiment_project
from wbto.config import ConfigError, validate_all
from wbto.pipeline import generate
from wbto.problems import build_problem
from wbto.problems.walk import (GaitError, footstep_placements, gait_phases, nominal_placements,
                                swing_reference)
from wbto.robots import load_robot


@pytest.fixture(scope="module")
def talos_fixed():
    return load_robot(config("robots", "talos"), "fixed_arms")


@pytest.fixture(scope="module")
def talos_free():
    return load_robot(config("robots", "talos"), "arms_free")


def describe(name, **walk):
    exp = config("experiments", name)
    exp["walk"].update(walk)
    return generate.describe(config("robots", "talos"), exp)


def test_dynamic_walk_phases_follow_the_thesis_knot_counts():
    desc = describe("walk_dynamic_thesis")  # the default splits knots (contact_refinement)
    got = [(p["name"], p["knots"], p["contacts"]) for p in desc["phases"]]
    assert got == [("initial", 15, ["left", "right"]),
                   ("step1_right", 45, ["left"]),
                   ("touchdown1_right", 1, ["left", "right"]),
                   ("double_support1", 15, ["left", "right"]),
                   ("step2_left", 45, ["right"]),
                   ("touchdown2_left", 1, ["left", "right"]),
                   ("final", 15, ["left", "right"]),
                   ("standing", 10, ["left", "right"])]
    assert len(desc["knots"]) == 147
    assert [k["kind"] for k in desc["knots"]].count("impulse") == 2
    # the initial guess has one torque vector per running knot
    assert len(desc["initial_guess"]["us"]) == 145


def test_static_walk_has_90_knot_phases_and_a_com_reference_over_the_stance_foot():
    desc = describe("walk_static")
    assert [p["knots"] for p in desc["phases"]] == [90, 90, 1, 90, 90, 1, 90, 10]
    feet = {fs["foot"]: fs["placement"]["translation"] for fs in desc["task"]["footsteps"]}
    com = {}
    for k in desc["knots"]:
        for t in k["terms"]:
            if t["name"] == "com":
                com.setdefault(k["phase"], []).append(t["residual"]["reference"])
    left0 = nominal_placements(load_robot(config("robots", "talos"), "fixed_arms"))["left"]
    # end of `initial`: over the left sole (the right foot steps first); held during step 1
    assert np.allclose(com["initial"][-1][:2], left0.translation[:2])
    assert np.allclose(com["step1_right"], com["initial"][-1])
    # end of the second double support: over the right foot's new placement
    assert np.allclose(com["double_support1"][-1][:2], feet["right"][:2])
    # the CoM residual is weighted in x and y only (the thesis)
    term = next(t for t in desc["knots"][0]["terms"] if t["name"] == "com")
    assert term["activation"]["weights"] == [1.0, 1.0, 0.0]


def test_footsteps_and_touchdown_rows(talos_free):
    desc = describe("walk_dynamic_thesis")  # (the knots of the thesis's 30 ms grid)
    start = nominal_placements(talos_free)
    steps = desc["task"]["footsteps"]
    assert [(s["foot"], s["knot"]) for s in steps] == [("right", 60), ("left", 121)]
    for s in steps:
        p = np.array(s["placement"]["translation"])
        assert np.allclose(p, start[s["foot"]].translation + [0.40, 0.0, 0.0])
        knot = desc["knots"][s["knot"]]
        assert knot["kind"] == "impulse" and knot["contacts"] == ["left", "right"]
        rows = [t for t in knot["terms"] if t.get("kind") == "touchdown"]
        # only the landing sole gets the placement rows: the stance sole is held by its contact
        assert [t["residual"]["foot"] for t in rows] == [s["foot"]]
        assert np.allclose(rows[0]["residual"]["translation"], p)
        assert rows[0]["set"] == {"lower": [0.0] * 6, "upper": [0.0] * 6}
        # after the touchdown every contact knot holds the sole at the footstep
        after = desc["knots"][s["knot"] + 1]
        assert np.allclose(after["placements"][s["foot"]]["translation"], p)
    # mode constrained: the touchdown placement is a 6-row equality of its own kind
    problem = build_problem(desc, talos_free, roles=("cost",), constraint_roles=("penalty",))
    stage = problem.stages[60]
    kinds = list(stage.g_kinds)
    assert kinds.count("touchdown") == 6
    assert np.all(stage.g_lower[np.array(kinds) == "touchdown"] == 0.0)


def test_swing_reference_reaches_apex_and_footstep():
    a = pin.SE3(np.eye(3), np.array([0.0, -0.1, 0.0]))
    R = pin.exp3(np.array([0.0, 0.0, 0.3]))
    b = pin.SE3(R, np.array([0.4, -0.1, 0.0]))
    assert np.allclose(swing_reference(a, b, 0.05, 0.0).translation, a.translation)
    mid = swing_reference(a, b, 0.05, 0.5)
    assert np.allclose(mid.translation, [0.2, -0.1, 0.05])
    assert np.isclose(np.linalg.norm(pin.log3(mid.rotation)), 0.15)
    end = swing_reference(a, b, 0.05, 1.0)
    assert np.allclose(end.translation, b.translation) and np.allclose(end.rotation, R)


def test_smooth_swing_lands_vertically():
    """wbto's default profile: same heights as the thesis's, zero horizontal speed at lift-off
    and touchdown (the thesis's linear path lands with the step's horizontal speed)."""
    a = pin.SE3(np.eye(3), np.zeros(3))
    b = pin.SE3(np.eye(3), np.array([0.4, 0.0, 0.0]))
    h, eps = 0.05, 1e-4
    for s in (0.1, 0.25, 0.5, 0.8):
        assert np.isclose(swing_reference(a, b, h, s, "smooth").translation[2],
                          swing_reference(a, b, h, s, "linear").translation[2])
    for profile, speed in (("smooth", 0.0), ("linear", 0.4)):
        p1 = swing_reference(a, b, h, 1.0, profile).translation
        p0 = swing_reference(a, b, h, 1.0 - eps, profile).translation
        v = (p1 - p0) / eps
        assert np.isclose(v[0], speed, atol=1e-3), (profile, v)
        assert np.isclose(v[2], -2 * h, atol=1e-6)
    with pytest.raises(GaitError, match="swing_profile"):
        swing_reference(a, b, h, 0.5, "cubic")


def test_turning_and_lateral_steps_by_configuration(talos_free):
    walk = {"footsteps": [{"foot": "left", "lateral": 0.05, "turn": 0.2},
                          {"foot": "right", "forward": 0.1, "turn": 0.2}]}
    placements = footstep_placements(talos_free, walk)
    left0 = placements[0]["left"]
    assert np.allclose(placements[1]["left"].translation, left0.translation + [0, 0.05, 0])
    assert np.isclose(pin.log3(placements[2]["right"].rotation)[2], 0.2)
    desc = describe("walk_dynamic", footsteps=walk["footsteps"])
    assert np.isclose(desc["task"]["turn_rad"], 0.2)


@pytest.mark.parametrize("steps, key, words", [
    ([{"foot": "right", "forward": 1.0}], "footsteps[0]", "reach"),
    ([{"foot": "right", "lateral": 0.16}], "footsteps[0]", "overlap or cross"),
    ([{"foot": "right"}, {"foot": "right"}], "footsteps[1].foot", "twice in a row"),
])
def test_unreachable_or_impossible_steps_are_rejected(talos_free, steps, key, words):
    with pytest.raises(GaitError) as err:
        footstep_placements(talos_free, {"footsteps": steps})
    assert err.value.key == key and words in str(err.value)


def test_gait_phases_reject_timing_off_the_grid(talos_free):
    exp = config("experiments", "walk_dynamic")
    exp["walk"]["timing"]["single_support"] = 1.36
    with pytest.raises(GaitError, match="timing.single_support"):
        gait_phases(talos_free, exp)




@pytest.mark.parametrize("change, key, words", [
    (lambda w: w["footsteps"][0].update(forward=1.0), "walk.footsteps[0]", "reach"),
    (lambda w: w["timing"].update(initial=0.44), "walk.timing.initial", "multiple of dt"),
    (lambda w: w["footsteps"].append({"foot": "left"}), "walk.footsteps[2].foot",
     "twice in a row"),
    (lambda w: w.update(com_reference="above"), "walk.com_reference", "stance"),
])
def test_config_validation_names_the_key(tmp_path, change, key, words):
    exp = copy.deepcopy(config("experiments", "walk_dynamic"))
    change(exp["walk"])
    with pytest.raises(ConfigError) as err:
        validate_all(one_experiment_project(tmp_path, exp))
    text = str(err.value)
    assert key in text and words in text, text


def test_static_walk_needs_the_com_weight(tmp_path):
    exp = copy.deepcopy(config("experiments", "walk_static"))
    del exp["weights"]["com"]
    with pytest.raises(ConfigError, match="weights.com"):
        validate_all(one_experiment_project(tmp_path, exp))


def test_shipped_walk_configs_validate():
    cfg = validate_all(ROOT / "configs/config.yaml")
    for name in ("walk_static", "walk_dynamic", "walk_dynamic_cop50"):
        assert cfg["experiments"][name]["motion"] == "walk"


def test_cop50_region_on_forces_and_whole_sole_on_impulses(talos_free):
    desc = describe("walk_dynamic_cop50")
    length = talos_free.feet["left"].length
    for knot in desc["knots"]:
        for t in knot["terms"]:
            if t.get("kind") == "cop":
                frac = 1.0 if knot["kind"] == "impulse" else 0.5
                assert np.isclose(t["residual"]["half_length"], 0.5 * frac * length), knot["phase"]


def test_measured_cop_violation_uses_the_impulse_region(talos_free):
    """The analysis measures the impulses against ``impulse_cop_fraction``, the forces against
    ``cop_fraction``: a CoP at 70 % of the half sole violates 50 % only on the force knot."""
    from wbto.analysis.solution import stability_violation
    X = 0.5 * talos_free.feet["left"].length
    fz = 100.0
    w = np.zeros((2, 6))
    w[:, 2] = fz
    w[:, 4] = -0.7 * X * fz  # tau_y = -p_x f_z: CoP at p_x = 0.7 X
    wrenches = {"left": {"wrench": w, "contact": np.array([True, True])}}
    kinds = np.array(["contact", "impulse"])
    both = stability_violation(wrenches, talos_free, 0.5, 0.0, kinds)
    forces_only = stability_violation(wrenches, talos_free, 0.5, 0.0, kinds, 1.0)
    assert both["cop_distance"] > 0.19 * X and forces_only["cop_distance"] > 0.19 * X
    wrenches["left"]["contact"] = np.array([False, True])  # only the impulse knot
    assert stability_violation(wrenches, talos_free, 0.5, 0.0, kinds)["cop"] > 0
    assert stability_violation(wrenches, talos_free, 0.5, 0.0, kinds, 1.0)["cop"] == 0.0
