"""wbto.analysis.limits.classify and the chapter 5 system-limit table
(workflow/scripts/tables/limits_table.py) on hand-made solutions (no solver run): the 50 ms
reserve rule on contiguous runs, impulse knots, exceeded velocity / position limits, the
agreement with a real saved solution's ``limit_excess``, and the table cells."""
from pathlib import Path

import numpy as np
import pytest

from conftest import load_script
from wbto.analysis.io import load_solution
from wbto.analysis import limits
from wbto.analysis.limits import classify, longest_runs_ms

ROOT = Path(__file__).resolve().parents[1]
NU = 4
NAMES = ["hip", "knee_left", "knee_right", "ankle"]
TAU = np.array([100.0, 200.0, 200.0, 50.0])
VLIM = np.array([5.0, 8.0, 8.0, 6.0])
QLO, QHI = np.full(NU, -1.0), np.full(NU, 1.0)


def plan(N=40, dt=0.01, impulse=()):
    """(meta, arrays) of a resting plan of N knots of ``dt`` s (impulse knots: dt 0, zero u)."""
    kinds = np.array(["impulse" if k in impulse else "contact" for k in range(N)])
    steps = np.where(kinds == "impulse", 0.0, dt)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    nq = 7 + NU
    xs = np.zeros((N + 1, nq + 6 + NU))
    xs[:, 6] = 1.0
    arrays = {"t": t, "xs": xs, "us": np.zeros((N, NU)), "knot_kind": kinds, "tau_limit": TAU,
              "v_limit": VLIM, "q_lower": QLO, "q_upper": QHI}
    meta = {"actuated_joints": NAMES, "status": "converged", "task_achieved": True}
    return meta, arrays


def test_torque_held_60ms_is_reserve():
    meta, arrays = plan()
    arrays["us"][10:16, 0] = 0.995 * TAU[0]          # 6 knots of 0.01 s in one run
    result = classify(meta, arrays)["torque"]
    assert result["status"] == "reserve" and result["joints"] == 0
    assert result["longest_at_limit_ms"]["hip"] == pytest.approx(60.0)
    assert result["reserve_names"] == ["hip"]


def test_two_separate_30ms_runs_are_satisfied():
    meta, arrays = plan()
    arrays["us"][5:8, 1] = -0.995 * TAU[1]           # 30 ms (negative torque counts too)
    arrays["us"][20:23, 1] = 0.995 * TAU[1]          # another 30 ms, 60 ms in total
    result = classify(meta, arrays)["torque"]
    assert result["status"] == "satisfied"
    assert result["longest_at_limit_ms"] == {"knee_left": pytest.approx(30.0)}


def test_exactly_50ms_is_satisfied_and_below_fraction_does_not_count():
    meta, arrays = plan()
    arrays["us"][10:15, 0] = TAU[0]                  # 5 knots: 50 ms, not more than 50
    arrays["us"][20:30, 3] = 0.98 * TAU[3]           # 100 ms but below 99 %
    result = classify(meta, arrays)["torque"]
    assert result["status"] == "satisfied"
    assert set(result["longest_at_limit_ms"]) == {"hip"}
    assert classify(meta, arrays, reserve_ms=40.0)["torque"]["status"] == "reserve"


def test_impulse_knots_add_no_time():
    meta, arrays = plan(impulse=(13,))
    arrays["us"][10:16, 0] = 0.995 * TAU[0]          # 6 knots, one of them the impulse: 50 ms
    result = classify(meta, arrays)["torque"]
    assert result["longest_at_limit_ms"]["hip"] == pytest.approx(50.0)
    assert result["status"] == "satisfied"
    # the impulse knot (zero torque in the saved plans) does not break the run either
    arrays["us"][13, 0] = 0.0
    arrays["us"][16, 0] = 0.995 * TAU[0]
    assert classify(meta, arrays)["torque"]["longest_at_limit_ms"]["hip"] == pytest.approx(60.0)


def test_longest_runs_weights_by_duration():
    mask = np.array([[1, 0], [1, 1], [0, 1], [1, 1]], bool)
    runs = longest_runs_ms(mask, np.array([0.01, 0.02, 0.01, 0.05]))
    np.testing.assert_allclose(runs, [50.0, 80.0])


def test_velocity_exceeded_in_two_knees():
    meta, arrays = plan()
    nq = 7 + NU
    arrays["xs"][12, nq + 6 + 1] = VLIM[1] + 0.5
    arrays["xs"][14, nq + 6 + 2] = -(VLIM[2] + 1.5)
    arrays["xs"][14, nq + 6 + 0] = VLIM[0] + 1e-12   # within the 1e-9 tolerance
    result = classify(meta, arrays)
    assert result["joint_velocity"]["status"] == "exceeded"
    assert result["joint_velocity"]["joints"] == 2
    assert result["joint_velocity"]["names"] == ["knee_left", "knee_right"]
    assert result["joint_velocity"]["max_excess"] == pytest.approx(1.5)
    assert result["joint_position"]["status"] == result["torque"]["status"] == "satisfied"


def test_position_below_lower_limit():
    meta, arrays = plan()
    arrays["xs"][3, 7 + 3] = QLO[3] - 0.2
    result = classify(meta, arrays)["joint_position"]
    assert (result["status"], result["joints"], result["names"]) == ("exceeded", 1, ["ankle"])
    assert result["max_excess"] == pytest.approx(0.2)


def test_torque_exceeded_is_not_reserve():
    meta, arrays = plan()
    arrays["us"][10:20, 0] = 1.01 * TAU[0]
    result = classify(meta, arrays)["torque"]
    assert (result["status"], result["joints"]) == ("exceeded", 1)
    assert result["max_excess"] == pytest.approx(0.01 * TAU[0])


def test_json_fallback_uses_total_time():
    meta = {"actuated_joints": NAMES,
            "limit_excess": {"joint_position": {"max": 0.0, "joints": 0, "exceeding": []},
                             "joint_velocity": {"max": 2.0, "joints": 1, "exceeding": ["hip"]},
                             "torque": {"max": 0.0, "joints": 0, "exceeding": []}},
            "jump": {"time_at_torque_limit_ms": {"ankle": 60.0, "hip": 10.0}}}
    result = classify(meta)
    assert result["joint_velocity"]["status"] == "exceeded"
    assert result["torque"]["status"] == "reserve" and result["torque"]["source"] == "json"


@pytest.mark.parametrize("robot", ["talos", "rh5"])
def test_agrees_with_saved_limit_excess(robot):
    base = ROOT / "data" / "solutions" / robot / "jump_vertical"
    if not (base / "penalty.npz").exists() or not (base / "penalty.json").exists():
        pytest.skip(f"no saved solution {base}/penalty.{{npz,json}} (run the pipeline first)")
    arrays, meta = load_solution(base / "penalty.npz", base / "penalty.json")
    result = classify(meta, arrays)
    for kind, saved in meta["limit_excess"].items():
        assert result[kind]["joints"] == saved["joints"], kind
        assert result[kind]["names"] == saved["exceeding"], kind
        assert result[kind]["max_excess"] == pytest.approx(saved["max"], abs=1e-12), kind
    # the contiguous run is never longer than the JSON's total time at the limit
    total = meta["jump"]["time_at_torque_limit_ms"]
    longest = result["torque"]["longest_at_limit_ms"]
    assert set(longest) == set(total)
    assert all(longest[j] <= total[j] + 1e-9 for j in longest)


@pytest.fixture(scope="module")
def table():
    return load_script("workflow/scripts/tables/limits_table.py", "wbto_table_limits")


def test_table_cells_of_three_points(table, tmp_path):
    nq = 7 + NU
    ok, held, failed = plan(), plan(), plan()
    held[1]["us"][0:6, 3] = 0.999 * TAU[3]              # 60 ms: reserve
    held[1]["xs"][5, nq + 6 + 1] = 9.0                 # knee_left over its velocity limit
    held[1]["xs"][6, nq + 6 + 2] = -9.0
    held[1]["xs"][7, 7] = 1.3                          # hip over its upper position limit
    failed[0].update(status="max_iterations", task_achieved=False)
    failed[1]["xs"][5, nq + 6 + 1] = 9.0

    def sweep(exp, key, value):
        return {"point": f"{exp}@{key.split('.')[-1]}={value:g}", "experiment": exp,
                "key": key, "value": value}
    # given out of order: rows by experiment (first appearance), then value
    plans = [("talos", sweep("jump_vertical", "jump.height", 0.2), *held),
             ("talos", sweep("jump_forward", "jump.length", 0.3), *failed),
             ("talos", sweep("jump_vertical", "jump.height", 0.05), *ok)]
    rows, uncounted = table.limit_rows(plans, reserve_ms=50.0, at_limit_fraction=0.99)
    assert [r[1] for r in rows] == ["vertical, $h = 0.05$ m", "vertical, $h = 0.20$ m",
                                    "forward, $l = 0.30$ m"]
    assert rows[0][2:5] == ["satisfied"] * 3
    assert rows[1][2:5] == [1, 2, "reserve"]
    assert rows[2][2:5] == ["satisfied", 1, "satisfied"] and uncounted == [2]
    assert rows[0][5] == "converged, task met" and "NOT met" in rows[2][5]
    tex = table.limits_table(table.tables.frame(rows, table.HEADER), uncounted)
    assert "\\label{tab:jump:limits}" in tex and tex.count("\\\\") == len(rows) + 1
    assert "vertical, $h = 0.05$ m & $\\checkmark$ & $\\checkmark$ & $\\checkmark$ &" in tex
    assert "& 1 joint & 2 joints & ($\\checkmark$) &" in tex
    assert ("& $\\checkmark$$^\\dagger$ & 1 joint$^\\dagger$ & $\\checkmark$$^\\dagger$ & "
            "max. iter., task NOT met$^\\dagger$") in tex
    # the sweep block parsed from the folder name when the JSON has none
    parsed = limits.sweep_of({}, tmp_path / "jump_forward@length=0.3" / "penalty.json")
    assert parsed == {"point": "jump_forward@length=0.3", "experiment": "jump_forward",
                      "key": "jump.length", "value": 0.3}


@pytest.fixture(scope="module")
def hard_table():
    return load_script("workflow/scripts/tables/limits_hard_table.py", "wbto_table_limits_hard")


def test_hard_limit_table_feasible_or_verdict(hard_table):
    """A constrained plan counts as feasible only if it converged, met its task, applied the
    joint limits and violates nothing beyond the tolerance; else the minimum-violation verdict
    and the smallest violation are reported; the grid's largest feasible value closes it."""
    def meta(status="converged", task=True, worst=1e-9, verdict=None, minimum=None):
        m = {"status": status, "task_achieved": task, "iterations": 10,
             "max_violation": {"joint_position": 0.0, "joint_velocity": worst, "torque": 0.0,
                               "friction": 0.0, "cop": 0.0}}
        if verdict:
            m["feasibility"] = {"verdict": verdict,
                                "minimum_violation": {"max_violation": minimum}}
        return m

    def sweep(value):
        return {"point": f"jump_vertical@height={value:g}", "experiment": "jump_vertical",
                "key": "jump.height", "value": value}
    plans = [("rh5", sweep(0.3), meta("diverged", False, 0.4, "infeasible", 0.12), None),
             ("rh5", sweep(0.05), meta(), None),
             ("rh5", sweep(0.2), meta(worst=2e-6), None)]
    plans.append(("rh5", sweep(0.25), meta("max_iterations", True, 0.3, "inconclusive", 0.2),
                  None))
    rows, largest = hard_table.hard_rows(plans, 1e-6)
    assert [r[5] for r in rows][0] == "feasible"
    assert rows[1][5] == "undecided (converged)"            # converged but 2e-6 > 1e-6
    # no certificate: undecided with the status and the minimum-violation solve's outcome
    assert rows[2][5] == "undecided (max_iterations; minimum-violation solve inconclusive, 0.2)"
    assert rows[3][5].startswith("infeasible: smallest violation 0.12")
    assert rows[3][3:5] == [0.4, "joint_velocity"]
    tex = hard_table.hard_table(hard_table.tables.frame(rows, hard_table.HEADER), 1e-6)
    assert "& 0.4 & joint\\_velocity & infeasible: smallest violation 0.12 \\\\" in tex
    assert "& 0.3 & joint\\_velocity & undecided (max\\_iterations;" in tex
    assert largest == {("rh5", "jump_vertical"): 0.05}
    tail = hard_table.largest_rows(largest, plans)
    assert tail[0][-1] == "0.05 m (grid)"
    # with the boundary JSON: the bisected value and its bracket, the bisection rows
    b = {"robot": "rh5", "experiment": "jump_vertical", "key": "jump.height",
         "case": "bracketed", "case_text": "feasible at 0.05, infeasible at 0.2",
         "bracket_grid": {"feasible": 0.05, "infeasible": 0.2}, "largest_feasible": 0.06875,
         "smallest_infeasible": 0.0734375, "interval_width": 0.0046875, "resolved": True,
         "bisection_stopped": "tolerance",
         "bisection": [{"value": 0.125, "status": "infeasible", "verdict": "infeasible",
                        "smallest_violation": 0.5, "violated_kinds": ["joint_velocity"],
                        "largest_violation": 0.9, "worst_kind": "joint_velocity"}]}
    tail = hard_table.largest_rows(largest, plans, [b])
    assert tail[0][-1].startswith("0.069 m (bisected to 0.005 m")
    assert "feasible 0.069, infeasible 0.073; grid 0.05--0.20" in tail[0][-1]
    # found by the march: the cell says so
    marched = hard_table.largest_rows(largest, plans, [dict(b, method="march")])
    assert marched[0][-1].startswith("0.069 m (marched to 0.005 m")
    brow, = hard_table.boundary_rows([b])
    assert brow[1] == "vertical, $h = 0.125$ m (bisection)"
    assert limits.value_text(0.2) == "0.20" and limits.value_text(0.14375) == "0.14375"
    assert brow[5] == "infeasible: smallest violation 0.5 (joint_velocity)"
    # a search past the grid: its rows say so, the cell names the value found
    search = dict(b, case="below_grid", bracket_grid={"feasible": None, "infeasible": 0.1},
                  largest_feasible=0.025, smallest_infeasible=0.03125,
                  bisection=[dict(b["bisection"][0], value=0.05, kind="search")])
    assert hard_table.boundary_rows([search])[0][1].endswith("(search past the grid)")
    # a search step solved from its own penalty plan has no value it started from (make
    # chapter5 stopped here with a TypeError)
    own = dict(search, bisection=[dict(search["bisection"][0], warm_from=None)])
    assert hard_table.boundary_rows([own])[0][1].endswith("(search past the grid)")
    recheck = dict(b, bisection=[dict(b["bisection"][0], kind="recheck", warm_from=0.2)])
    assert hard_table.boundary_rows([recheck])[0][1].endswith("(re-solved from the plan at 0.2)")
    side = dict(b, bisection=[dict(b["bisection"][0], kind="side")])
    assert hard_table.boundary_rows([side])[0][1].endswith(
        "(beside an undecided value)")
    retry = dict(b, bisection=[dict(b["bisection"][0], kind="retry", warm_from=0.145)])
    assert hard_table.boundary_rows([retry])[0][1].endswith(
        "(again from the plan at 0.145)")
    march = dict(b, bisection=[dict(b["bisection"][0], kind="march", warm_from=0.14)])
    assert hard_table.boundary_rows([march])[0][1].endswith("(march, from the plan at 0.14)")
    confirm = dict(b, bisection=[dict(b["bisection"][0], kind="confirm", warm_from=0.09375)])
    assert hard_table.boundary_rows([confirm])[0][1].endswith(
        "(bracket's upper end, again from the plan at 0.09375)")
    probe = dict(b, bisection=[dict(b["bisection"][0], kind="probe", warm_from=0.1875)])
    assert hard_table.boundary_rows([probe])[0][1].endswith(
        "(probe above the bracket, from the plan at 0.1875)")
    assert "searched below the grid's 0.10" in hard_table.largest_cell(None, search)
    assert hard_table.largest_cell(None, dict(search, largest_feasible=None,
                                              smallest_infeasible=0.0125)).startswith(
        "$<$ 0.013 m (infeasible down to")
    for case, cell in (("above_grid", "above the grid"), ("below_grid", "below the grid")):
        c = dict(b, case=case, largest_feasible=0.3 if case == "above_grid" else None,
                 smallest_infeasible=0.01)
        assert cell in hard_table.largest_cell(None, c)
    # a plan without the joint-limit rows cannot count as within every limit
    no_limits = meta()
    del no_limits["max_violation"]["joint_position"]
    assert not hard_table.point_result(no_limits, 1e-6)["feasible"]


@pytest.fixture(scope="module")
def sweep_figure():
    return load_script("workflow/scripts/figures/limit_sweep.py", "wbto_fig_limit_sweep")


def test_sweep_figure_series_pick_the_most_loaded_joints(sweep_figure):
    """Peak |qd| / v_limit over all knots and peak |tau| / tau_limit over running knots; the
    most loaded joints over the points of one experiment, in the order of the swept value."""
    def point(value, peak_v, peak_tau, status="converged"):
        meta, arrays = plan()
        meta["status"] = status
        nq = 7 + NU
        arrays["xs"][3, nq + 6 + 1] = peak_v          # joint 1's velocity
        arrays["us"][2, 2] = peak_tau                 # joint 2's torque (a running knot)
        sweep = {"point": f"jump_vertical@height={value:g}", "experiment": "jump_vertical",
                 "key": "jump.height", "value": value}
        return ("talos", sweep, meta, arrays)
    plans = [point(0.2, 2 * VLIM[1], 0.5 * TAU[2], "max_iterations"), point(0.05, 0.5 * VLIM[1],
                                                                            0.25 * TAU[2])]
    series = sweep_figure.sweep_series(plans, top=1)["jump_vertical"]
    assert series["values"] == [0.05, 0.2] and series["counts"] == [True, False]
    (name_v, fr_v), = series["top"]["velocity"].items()
    (name_t, fr_t), = series["top"]["torque"].items()
    assert np.allclose(fr_v, [0.5, 2.0]) and np.allclose(fr_t, [0.25, 0.5])
    assert name_v != name_t


def test_sweep_figure_marks_the_largest_feasible_value(sweep_figure):
    """The boundary JSON's largest feasible value: a solid line when bisected, dotted when it
    is a bound of the grid; nothing when no value is feasible."""
    marks = sweep_figure.boundary_marks([
        {"experiment": "jump_vertical", "case": "bracketed", "largest_feasible": 0.0625,
         "smallest_infeasible": 0.06875},
        {"experiment": "jump_forward", "case": "above_grid", "largest_feasible": 0.5,
         "smallest_infeasible": None},
        {"experiment": "jump_obstacles", "case": "below_grid", "largest_feasible": None,
         "smallest_infeasible": 0.6}])
    assert marks["jump_vertical"]["value"] == 0.0625 and marks["jump_vertical"]["style"] == "-"
    assert "0.069" in marks["jump_vertical"]["label"]
    assert marks["jump_forward"]["style"] == ":" and "whole grid" in marks["jump_forward"]["label"]
    assert "jump_obstacles" not in marks
