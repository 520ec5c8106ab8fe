"""Chapter 4 tables and macros (workflow/scripts/tables/{gait_table, walk_constraints_table,
chapter4_macros}.py) on small synthetic solution dicts: the cells, the merged rows, the honest
status of a plan that did not converge, and a macros file that defines every macro once with a
valid name (and every macro that the walking chapter prints)."""
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

import conftest

ROOT = Path(__file__).resolve().parents[1]
WALKS = ["walk_static", "walk_dynamic", "walk_dynamic_cop50"]


def load_script(name):
    return conftest.load_script(f"workflow/scripts/tables/{name}.py", f"wbto_table_{name}")


@pytest.fixture(scope="module")
def gait():
    return load_script("gait_table")


@pytest.fixture(scope="module")
def constraints():
    return load_script("walk_constraints_table")


@pytest.fixture(scope="module")
def chapter4():
    return load_script("chapter4_macros")


def exp_config(name):
    return conftest.config("experiments", name)


def solution(status="converged", achieved=True, length=0.4, apex=0.044, cop=True, warm=False):
    """A trimmed solution JSON of a two-step walk."""
    viol = {"friction": 0.17, "joint_position": 0.0726, "joint_velocity": 0.0, "torque": 0.0}
    if cop:
        viol.update({"cop": 0.0204, "cop_distance": 1.15e-5})
    meta = {
        "status": status, "iterations": 59, "cost": 1071.06, "task_achieved": achieved,
        "task_errors": {"status": {"ok": status == "converged"},
                        "step1_apex_height_m": {"ok": True}},
        "max_violation": viol,
        "final_state": {"max_abs_velocity": 7.3e-4},
        "walk": {"planned": {"step_height_m": 0.05, "travel_m": [0.4, 0.0], "steps": 2,
                             "duration_s": 4.35},
                 "steps": [{"foot": "right", "touchdown_knot": 2, "length_m": length,
                            "apex_m": apex, "single_support_s": 1.35},
                           {"foot": "left", "touchdown_knot": 4, "length_m": 0.40025,
                            "apex_m": 0.0434, "single_support_s": 1.35}],
                 "single_support_s": 2.7, "double_support_s": 1.65, "total_time_s": 4.35,
                 "com_travel_m": 0.3976, "average_forward_com_speed_mps": 0.09139,
                 "max_lateral_com_excursion_m": 0.07054, "peak_vertical_grf_n": 1070.9,
                 "peak_vertical_grf_bw": 1.2093, "touchdown_height_max_m": -2.4e-5,
                 "touchdown_placement_error_max_m": 2.7e-5},
    }
    if warm:
        meta["warm_start"] = {"solver": "penalty", "status": "converged", "iterations": 59,
                              "al_phase": {"status": "stalled", "max_violation": 0.0078},
                              "attempts": [{"status": "diverged", "iterations": 52},
                                           {"status": "diverged", "iterations": 74}]}
    return meta


def arrays():
    """Six knots, touchdowns (impulses) at knots 2 (right) and 4 (left)."""
    t = 0.03 * np.arange(6)
    right = np.array([[0.0, -0.1, 0], [0.2, -0.1, 0.05], [0.4, -0.1, 0], [0.4, -0.1, 0],
                      [0.4, -0.1, 0], [0.4, -0.1, 0]])
    left = np.array([[0.0, 0.1, 0], [0.0, 0.1, 0], [0.0, 0.1, 0], [0.2, 0.1, 0.05],
                     [0.4, 0.1, 0], [0.4, 0.1, 0]])
    w_right = np.zeros((5, 6))
    w_left = np.zeros((5, 6))
    w_right[2] = [0.3, 0.4, 2.0, 0, 0, 0]       # landing: tangential 0.5, normal 2
    w_left[2] = [0.0, 0.0, -0.1, 0, 0, 0]       # the stance sole pulled
    w_left[4] = [0.1, 0.0, 1.0, 0, 0, 0]        # landing: ratio 0.1
    w_right[1] = [0.0, 0.0, 1.0, 0.0, -0.12, 0]  # running knot: CoP 0.12 m ahead
    w_left[3] = [0.0, 0.0, 2e-10, 1.0, 0.0, 0]   # no normal force: no CoP
    return {"t": t, "com": np.array([[0.0, 0.0, 1.0]] * 5 + [[0.4, 0.0, 1.05]]),
            "foot_right": right, "foot_left": left, "wrench_right": w_right,
            "wrench_left": w_left, "knot_kind": np.array(["contact", "contact", "impulse",
                                                          "contact", "impulse"]),
            "in_contact_right": np.ones(5, bool), "in_contact_left": np.ones(5, bool)}


def test_gait_rows_cells_and_merged_modes(gait, tmp_path):
    same = {("rh5", "walk_dynamic", "penalty"): solution(),
            ("rh5", "walk_dynamic", "constrained"): solution(warm=True)}
    rows = gait.gait_rows(same, ["rh5"], ["walk_dynamic"], ["penalty", "constrained"])
    assert len(rows) == 1 and len(rows[0]) == len(gait.HEADER)
    row = rows[0]
    assert row[:3] == ["walk_dynamic", "rh5", "both"]  # raw: pandas escapes the table
    assert row[3] == (0.4, 0.40025) and row[4] == (0.044, 0.0434)
    assert row[5:11] == [2.7, 1.65, 4.35, 0.09139, 0.07054, 1.2093]
    assert row[11] == "penalty: converged, task met; constrained: converged, task met"
    df = gait.gait_frame(rows)
    tex = gait.gait_table(df)
    assert "\\texttt{walk\\_dynamic} & rh5 & both & 0.400 / 0.400 & 0.044 / 0.043 & 2.70 & " \
        "1.65 & 4.35 & 0.091 & 0.071 & 1.21 &" in tex
    gait.tables.write_csv(tmp_path / "g.csv", df)
    cells = (tmp_path / "g.csv").read_text().splitlines()[1].split(",")
    assert cells[:5] == ["walk_dynamic", "rh5", "both", "0.4 / 0.40025", "0.044 / 0.0434"]


def test_gait_rows_show_a_failed_solve(gait):
    sols = {("talos", "walk_dynamic", "penalty"): solution(),
            ("talos", "walk_dynamic", "constrained"): solution("diverged", False, length=0.39)}
    rows = gait.gait_rows(sols, ["talos", "rh5"], ["walk_dynamic"], ["penalty", "constrained"])
    assert [r[2] for r in rows] == ["penalty", "constrained"]  # rh5 not built: no row
    assert rows[1][3] == (0.39, 0.40025)
    assert rows[1][-1] == "diverged, task NOT met (status)"
    tex = gait.gait_table(gait.gait_frame(rows))
    assert "\\label{tab:walk:gait}" in tex and tex.count("\\\\") == len(rows) + 1
    assert "0.390 / 0.400" in tex


def test_constraint_rows_from_the_configs(constraints):
    exps = [exp_config(w) for w in WALKS]
    rows = {r[0]: r[1:] for r in constraints.constraint_rows(exps, {"talos": 0.7, "rh5": 0.7})}
    assert all(len(v) == 3 for v in rows.values())
    # wbto's default: the static walk with a CoP condition (the thesis's: none, "--")
    assert rows["CoP rectangle"][:2] == ["95 % of the sole: pen. $10^{4}$ / hard"] * 2
    assert rows["CoP rectangle"][2].startswith("50 % of the sole")
    exps[2] = dict(exps[2], cop_fraction=0.5, impulse_cop_fraction=1.0)
    rows = {r[0]: r[1:] for r in constraints.constraint_rows(exps, {"talos": 0.7})}
    assert rows["CoP rectangle"][2] == ("50 % of the sole (impulses: 100 %): "
                                        "pen. $10^{4}$ / hard")
    assert rows["friction pyramid ($\\mu = 0.7$)"] == ["pen. $10^{2}$ / hard"] * 3
    assert rows["joint velocity limits"] == ["pen. $10^{1}$ / hard"] * 3
    assert rows["torque limits"] == ["hard box (both)"] * 3
    assert rows["CoM reference"][0].startswith("over the stance sole")
    assert rows["CoM reference"][1:] == ["none", "none"]
    assert rows["touchdown placement"] == ["pen. $10^{8}$ / equality"] * 3
    assert rows["footsteps (forward, m)"] == ["right 0.10, left 0.10"] + \
        ["right 0.40, left 0.40"] * 2
    assert rows["model reduction"] == ["fixed arms", "arms free", "arms free"]


def test_measured_violations(constraints):
    sols = {("rh5", "walk_static", "penalty"): solution(cop=False),
            ("rh5", "walk_static", "constrained"): solution("max_iterations", False)}
    rows = constraints.measured_rows(sols, ["rh5"], ["walk_static"], ["penalty", "constrained"])
    assert len(rows) == 2 and all(len(r) == len(constraints.MEASURED_HEADER) for r in rows)
    cop, dist, fric, q, qd, tau, td, vel = rows[0][4:]
    assert (cop, dist) == (None, None)  # not applied by the walk
    assert (fric, q, qd, tau) == (0.17, 0.0726, 0.0, 0.0)
    assert td == pytest.approx(0.027) and vel == 7.3e-4
    assert rows[1][3] == "max. iter., task NOT met"
    assert rows[1][5] == pytest.approx(0.0115)  # CoP distance in mm
    tex = constraints.constraints_table(constraints.frames(["walk_static"], [["a", "b"]], rows))
    assert "\\label{tab:walk:constraints}" in tex and "\\label{tab:walk:violations}" in tex
    assert "& -- & -- & 0.17 & 0.0726 & 0 & 0 & 0.027 & $7.30 \\times 10^{-4}$ \\\\" in tex
    assert "max. iter., task NOT met & 0.0204 & 0.0115 &" in tex


def test_macro_names(chapter4):
    assert chapter4.camel("walk_dynamic_cop50") == "DynamicCopfifty"
    assert chapter4.camel("rh5") == "Rhfive"
    assert chapter4.camel("cop_distance") == "CopDistance"


def synthetic_macros(chapter4):
    plans = {(r, e, s): (solution(warm=s == "constrained", cop=e != "walk_static"), arrays())
             for r in ("talos", "rh5") for e in WALKS for s in ("penalty", "constrained")}
    robots = {r: yaml.safe_load((ROOT / "configs/robots" / f"{r}.yaml").read_text())
              for r in ("talos", "rh5")}
    linear = {"robot": "rh5", "experiment": "walk_dynamic", "touchdown_speed_mps": 0.33,
              "vertical_speed_mps": 0.09, "tangential_impulse_ns": 0.19,
              "normal_impulse_ns": 0.26, "touchdown_ratio": 0.73, "penalty_iterations": 68,
              "penalty_friction_violation": 3.6e-4, "constrained_status": "converged",
              "constrained_iterations": 154, "constrained_attempts": 2,
              "constrained_touchdown_ratio": 0.877}
    return chapter4.macros(plans, {e: exp_config(e) for e in WALKS}, robots, linear)


def test_macros_file_defines_each_macro_once(chapter4, tmp_path):
    rows = synthetic_macros(chapter4)
    tex = chapter4.macros_tex(rows)
    names = re.findall(r"\\newcommand\{\\([^}]*)\}", tex)
    assert len(names) == len(rows) == len(tex.splitlines())
    assert len(set(names)) == len(names)
    assert all(re.fullmatch(r"walk[A-Za-z]+", n) for n in names)
    values = {r[0]: r[-1] for r in rows}
    assert values["walkRhfiveDynamicPenaltyIterations"] == "59"
    assert values["walkRhfiveDynamicPenaltyStepOneLength"] == "0.400"
    assert values["walkRhfiveDynamicPenaltyLateralCm"] == "7.1"
    assert values["walkRhfiveDynamicConstrainedAttempts"] == "2"
    assert values["walkRhfiveDynamicConstrainedFirstAttemptStatus"] == "diverged"
    assert values["walkRhfiveDynamicPenaltyTouchdownTangential"] == "0.50"
    assert values["walkRhfiveDynamicPenaltyTouchdownNormal"] == "2.00"
    assert values["walkRhfiveDynamicPenaltyStanceImpulse"] == "$-$0.10"
    assert values["walkRhfiveDynamicPenaltyTouchdownSpeed"] == "6.667"
    # running knots only; sole 0.20 m long: 0.12 - 0.10 (CoP100), 0.12 - 0.05 (CoP50)
    assert values["walkRhfiveDynamicPenaltyCopDistanceRunningMm"] == "25"  # 95 % of the sole
    assert values["walkRhfiveDynamicCopfiftyPenaltyCopDistanceRunningMm"] == "70"
    # the default static walk has a CoP term (wbto; the thesis's has none)
    assert "walkRhfiveStaticPenaltyCopDistanceRunningMm" in values
    assert values["walkRhfiveDynamicPenaltyCopForwardPercent"] == "120"
    assert values["walkRhfiveDynamicPenaltyFrictionWorstAt"] == "a touchdown, on the standing sole"
    assert values["walkDynamicCopfiftyCopPercent"] == "50"
    assert values["walkRhfiveDynamicPenaltyComRiseCm"] == "5.0"
    assert values["walkStaticSingleSupportKnots"] == "90"
    assert values["walkLinearTouchdownSpeed"] == "0.33"
    assert values["walkLinearPenaltyViolFriction"] == "$3.60 \\times 10^{-4}$"
    assert values["walkLinearConstrainedIterations"] == "154"
    assert values["walkLinearConstrainedTouchdownRatio"] == "0.88"
    assert "walkStaticPenaltyViolCop" not in values  # not applied: no macro
    # duplicate names are refused
    with pytest.raises(ValueError, match="twice"):
        chapter4.macros({}, {"walk_a": exp_config("walk_static"),
                             "a": exp_config("walk_static")}, {})


def test_walking_chapter_uses_defined_macros(chapter4):
    """Every \\walkv{...} of thesis/chapters/walking.tex is a macro of the generated file (for
    the configured robots, walks and modes)."""
    defined = {r[0] for r in synthetic_macros(chapter4)}
    text = re.sub(r"(?<!\\)%.*", "", (ROOT / "thesis/chapters/walking.tex").read_text())
    used = set(re.findall(r"\\walkv\{([A-Za-z]+)\}", text))
    missing = sorted(f"walk{u}" for u in used if f"walk{u}" not in defined)
    assert not missing, missing
