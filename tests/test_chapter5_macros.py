"""Chapter 5 macros (workflow/scripts/tables/chapter5_macros.py): the settings quoted by the text
come from the problem description, the sequence numbers from the solution and check JSONs."""
import pytest

import conftest
from conftest import config
from wbto.problems.jump import build_jump


@pytest.fixture(scope="module")
def macros():
    return conftest.load_script("workflow/scripts/tables/chapter5_macros.py", "wbto_ch5_macros")


def test_problem_settings_of_a_single_jump(macros, talos):
    desc = dict(build_jump(talos, config("experiments", "jump_forward")),
                experiment_config=config("experiments", "jump_forward"))
    v = macros.problem_values(desc)
    assert (v["groundknots"], v["flightknots"], v["recoveryknots"]) == ("45", "29", "25")
    assert v["standings"] == "0.30" and v["dt"] == "0.01" and v["count"] == "1"
    assert v["foottracking"] == "10^{6}" and v["touchdownplacement"] == "10^{8}"
    assert "boxes" not in v


def test_problem_settings_of_the_obstacles(macros, talos):
    exp = config("experiments", "jump_obstacles")
    desc = dict(build_jump(talos, exp), experiment_config=exp)
    v = macros.problem_values(desc)
    assert (v["count"], v["flightknots"], v["knotsperjump"], v["knots"]) == ("3", "45", "200",
                                                                            "600")
    assert (v["baumgartealpha"], v["baumgartecontinuation"]) == ("5000", "400, 1000, 2500")
    assert v["boxes"] == "3" and v["boxsize"] == "0.20 \\times 1.00 \\times 0.10"
    assert float(v["referenceclearancecm"]) >= float(v["requiredclearancecm"]) == 2


def test_sequence_values(macros):
    meta = {"jump": {"planned": {"length_m": 0.6},
                     "jumps": [{"apex_height_m": 0.21, "landing_displacement_m": 0.6004},
                               {"apex_height_m": 0.23, "landing_displacement_m": 0.5990}]},
            "sequence": [{"status": "converged"}, {"status": "max_iterations"}]}
    v = macros.sequence_values(meta, {"obstacles": {"min_distance_m": 0.0301, "passed": True}})
    assert (v["jumpsconverged"], v["apexmincm"], v["apexmaxcm"]) == ("1", "21.0", "23.0")
    assert float(v["displacementerrormm"]) == pytest.approx(1.0)
    assert (v["clearancecm"], v["clearancepassed"]) == ("3.0", "yes")
    assert macros.sequence_values({"jump": {}}, {}) == {}


def test_sweep_summaries(macros):
    """Per robot, swept experiment and solver: the points, those within every limit, and the
    numbers of the largest point under '{experiment}@largest'."""
    def plan(value, velocity_joints, status="converged"):
        excess = {"joint_position": {"joints": 0}, "torque": {"joints": 0},
                  "joint_velocity": {"joints": velocity_joints}}
        return ("rh5", "penalty", {"status": status, "iterations": 7, "task_achieved": True,
                                   "limit_excess": excess,
                                   "sweep": {"experiment": "jump_vertical", "value": value},
                                   "jump": {"velocity_limit_exceeded": {"a": 1.0} if
                                            velocity_joints else {},
                                            "largest_velocity_excess": ["a", 1.0] if
                                            velocity_joints else None}})
    plans = [plan(0.01, 0), plan(0.3, 2), plan(0.05, 0, "diverged"), plan(0.1, 0)]
    out = macros.sweep_summaries(plans + [("rh5", "penalty", {"status": "converged"})])
    v = out[("rh5", "jump_vertical@largest", "penalty")]
    assert (v["points"], v["pointswithin"], v["valuecm"]) == ("4", "2", "30")
    assert v["velocityworst"] == "a" and v["velocityworstexcess"] == "1.00"
    assert list(out) == [("rh5", "jump_vertical@largest", "penalty")]


def test_boundary_values(macros):
    bracketed = {"case": "bracketed", "largest_feasible": 0.0625, "smallest_infeasible": 0.07,
                 "interval_width": 0.0075, "tolerance": 0.01, "resolved": True,
                 "grid": [{"verdict": "feasible"}, {"verdict": "infeasible"},
                          {"verdict": "undecided"}], "bisection": [{}, {}, {}]}
    v = macros.boundary_values(bracketed)
    assert (v["largestcm"], v["smallestinfeasiblecm"], v["widthcm"]) == ("6.2", "7.0", "0.8")
    assert (v["gridpoints"], v["gridfeasible"], v["bisections"], v["resolved"]) == (
        "3", "1", "3", "yes")
    v = macros.boundary_values({"case": "below_grid", "largest_feasible": None, "grid": []})
    assert v["largestcm"] == "--" and v["case"] == "below grid" and v["resolved"] == "no"


def test_boundary_result_in_words(macros):
    assert macros.boundary_result({"largest_feasible": 0.0625, "smallest_infeasible": 0.07}) \
        == "6.2\\,cm (infeasible from 7.0\\,cm)"
    below = {"largest_feasible": None, "smallest_infeasible": 0.0125, "resolved": True,
             "bisection": [{"kind": "search"}, {"kind": "search"}, {}]}
    assert macros.boundary_result(below) == "none (infeasible down to 1.2\\,cm)"
    assert macros.boundary_values(dict(below, grid=[]))["searches"] == "2"
    assert macros.boundary_result({"largest_feasible": 0.3, "smallest_infeasible": None}) \
        == "at least 30.0\\,cm (undecided above)"
    assert macros.boundary_result({}) == "undecided"
