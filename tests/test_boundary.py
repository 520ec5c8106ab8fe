"""The feasibility boundary of a sweep (wbto.pipeline.boundary): verdicts with evidence, the
bracket on the grid, bisection with a fake solve function, the cases without a bracket."""
import pytest

from wbto.pipeline.boundary import bisect, boundary, grid_bracket, midpoint, verdict

LIMITS = {"joint_position": 0.0, "joint_velocity": 0.0, "torque": 0.0, "friction": 0.0,
          "cop": 0.0}


def solution(status="converged", task=True, vel=0.0, fz=None, frm="penalty"):
    m = {"status": status, "task_achieved": task, "iterations": 9,
         "max_violation": dict(LIMITS, joint_velocity=vel), "warm_start": {"from": frm}}
    if fz is not None:
        m["feasibility"] = fz
    return m


CERT = {"verdict": "infeasible", "minimum_violation": {
    "max_violation": 0.8, "per_kind": {"joint_velocity": 0.8, "cop": 1e-9},
    "violated_knots": [40, 41]}}


def test_verdicts_need_evidence():
    assert verdict(solution())["verdict"] == "feasible"
    v = verdict(solution(status="infeasible", vel=1.2, fz=CERT))
    assert v["verdict"] == "infeasible" and v["smallest_violation"] == 0.8
    assert v["violated_kinds"] == ["joint_velocity"] and v["violated_knots"] == [40, 41]
    assert v["largest_violation"] == 1.2 and v["worst_kind"] == "joint_velocity"
    # no certificate, no infeasible: max_iterations with a violation is undecided
    assert verdict(solution(status="max_iterations", vel=0.3))["verdict"] == "undecided"
    # the certificate is the evidence (the solver then ends infeasible)
    assert verdict(solution(status="diverged", vel=1.2, fz=CERT))["verdict"] == "infeasible"
    # the status says infeasible but the minimum-violation solve did not: undecided
    inconclusive = dict(CERT, verdict="inconclusive")
    v = verdict(solution(status="infeasible", vel=0.3, fz=inconclusive))
    assert v["verdict"] == "undecided" and v["smallest_violation"] == 0.8
    # converged but beyond the tolerance, or the task missed: not feasible
    assert verdict(solution(vel=2e-6))["verdict"] == "undecided"
    assert verdict(solution(task=False))["verdict"] == "undecided"
    # within every limit and consistent, but not converged: undecided, the evidence flagged
    m = dict(solution(status="diverged"), max_dynamics_gap=1e-17, task_errors={
        "status": {"ok": False}, "apex_height_m": {"ok": True}})
    v = verdict(m)
    assert v["verdict"] == "undecided" and v["plan_within_limits"]
    # the whole-horizon SQP's `feasible` without a KKT point counts when the data agree
    sqp = {"verdict": {"verdict": "feasible", "evidence": "a trajectory with every gap and row "
                       "violation below 1e-6, not a KKT point"}}
    v = verdict(dict(m, diagnostics=sqp))
    assert v["verdict"] == "feasible" and v["evidence"].startswith("a trajectory")
    assert verdict(dict(m, diagnostics={"verdict": {"verdict": "undecided"}}))["verdict"] == \
        "undecided"
    m["task_errors"]["apex_height_m"]["ok"] = False
    assert not verdict(m)["plan_within_limits"]
    assert verdict(dict(m, diagnostics=sqp))["verdict"] == "undecided"  # the data disagree
    assert not verdict(solution())["plan_within_limits"]
    assert verdict(solution(frm="jump_vertical@height=0.1"))["warm_start_from"] == \
        "jump_vertical@height=0.1"


def pts(**verdicts):
    return [{"value": float(k[1:].replace("_", ".")), "verdict": v} for k, v in verdicts.items()]


def test_bracket_cases():
    b = grid_bracket(pts(v0_01="feasible", v0_05="feasible", v0_1="infeasible",
                         v0_2="infeasible"))
    assert b["case"] == "bracketed"
    assert (b["largest_feasible_grid"], b["smallest_infeasible_grid"]) == (0.05, 0.1)
    b = grid_bracket(pts(v0_01="feasible", v0_05="undecided", v0_1="infeasible"))
    assert b["case"] == "bracketed" and b["undecided_in_bracket"] == [0.05]
    b = grid_bracket(pts(v0_01="feasible", v0_05="feasible"))
    assert b["case"] == "above_grid" and "above the grid" in b["text"]
    b = grid_bracket(pts(v0_01="infeasible", v0_05="infeasible"))
    assert b["case"] == "below_grid" and b["largest_feasible_grid"] is None
    assert "below" in b["text"]
    b = grid_bracket(pts(v0_01="feasible", v0_05="undecided"))
    assert b["case"] == "undecided" and b["smallest_infeasible_grid"] is None
    assert grid_bracket(pts(v0_01="undecided"))["case"] == "undecided"
    # not monotone: an infeasible point below a feasible one is reported
    b = grid_bracket(pts(v0_01="infeasible", v0_05="feasible", v0_1="infeasible"))
    assert b["case"] == "bracketed" and b["infeasible_below_feasible"] == [0.01]


def fake(boundary_value, undecided=(), undecided_from=None):
    """A solve function: feasible up to ``boundary_value``, undecided at the values of
    ``undecided`` and at those of ``undecided_from`` ({value: start}) from that start only;
    records its calls."""
    calls = []

    def solve(value, warm_from):
        calls.append((value, warm_from))
        if any(abs(value - u) < 1e-9 for u in undecided) or any(
                abs(value - u) < 1e-9 and warm_from == w
                for u, w in (undecided_from or {}).items()):
            return {"verdict": "undecided", "status": "max_iterations"}
        return {"verdict": "feasible" if value <= boundary_value else "infeasible",
                "status": "converged" if value <= boundary_value else "infeasible"}
    solve.calls = calls
    return solve


def test_bisection_midpoints_and_tolerance():
    solve = fake(0.067)
    res = bisect(0.05, 0.1, 0.01, solve)
    assert [s["value"] for s in res["solves"]] == [0.075, 0.0625, 0.06875]
    assert res["stopped"] == "tolerance" and res["width"] <= 0.01
    assert res["lo"] <= 0.067 < res["hi"] and (res["lo"], res["hi"]) == (0.0625, 0.06875)
    # each midpoint starts from the last feasible value
    assert solve.calls == [(0.075, 0.05), (0.0625, 0.05), (0.06875, 0.0625)]
    assert midpoint(0.1, 0.2) == 0.15
    # already within the tolerance: nothing to solve
    assert bisect(0.1, 0.105, 0.01, fake(1))["solves"] == []


def test_bisection_steps_around_an_undecided_midpoint():
    """An undecided midpoint (on the boundary): half a tolerance below it, the midpoint again
    from that plan, then half a tolerance above it; the interval between the sides the tolerance
    wide with the undecided value inside."""
    solve = fake(0.15, undecided=(0.15,))
    res = bisect(0.1, 0.2, 0.01, solve)
    assert [(s["value"], s.get("kind"), s["verdict"]) for s in res["solves"]] == [
        (0.15, None, "undecided"), (0.145, "side", "feasible"), (0.15, "retry", "undecided"),
        (0.155, "side", "infeasible")]
    assert solve.calls[1:] == [(0.145, 0.1), (0.15, 0.145), (0.155, 0.145)]
    assert (res["lo"], res["hi"], res["stopped"]) == (0.145, 0.155, "tolerance")
    # undecided only from the far start: decided from the plan half a tolerance below it, and
    # the bisection goes on from there (no side above)
    solve = fake(0.153, undecided_from={0.15: 0.1})
    res = bisect(0.1, 0.2, 0.01, solve)
    assert [(s["value"], s.get("kind"), s["verdict"]) for s in res["solves"]] == [
        (0.15, None, "undecided"), (0.145, "side", "feasible"), (0.15, "retry", "feasible"),
        (0.175, None, "infeasible"), (0.1625, None, "infeasible"), (0.15625, None, "infeasible")]
    assert (res["lo"], res["hi"], res["stopped"]) == (0.15, 0.15625, "tolerance")
    res = bisect(0.1, 0.2, 0.01, fake(0.148, undecided_from={0.15: 0.1}))
    assert [(s["value"], s.get("kind")) for s in res["solves"]][-1] == (0.15, "retry")
    assert (res["lo"], res["hi"]) == (0.145, 0.15)
    # the boundary below the undecided value: the side below is infeasible, the one above is
    # outside the interval then and not solved; the bisection goes on below
    res = bisect(0.1, 0.2, 0.01, fake(0.12, undecided=(0.15,)))
    assert [s["value"] for s in res["solves"]] == [0.15, 0.145, 0.1225, 0.11125, 0.116875]
    assert (res["lo"], res["hi"], res["stopped"]) == (0.116875, 0.1225, "tolerance")


def test_bisection_stops_when_a_side_is_undecided_too():
    res = bisect(0.1, 0.2, 0.01, fake(0.3, undecided=(0.175, 0.17)))
    assert res["stopped"] == "undecided midpoint"
    assert [s["value"] for s in res["solves"]] == [0.15, 0.175, 0.17]
    assert (res["lo"], res["hi"]) == (0.15, 0.2)


def test_bisection_input_errors():
    with pytest.raises(ValueError, match="tolerance"):
        bisect(0.1, 0.2, 0.0, fake(1))
    with pytest.raises(ValueError, match="lo < hi"):
        bisect(0.2, 0.1, 0.01, fake(1))


def grid(**verdicts):
    return [dict(p, point=f"jump_vertical@height={p['value']:g}") for p in pts(**verdicts)]


META = {"robot": "talos", "experiment": "jump_vertical", "key": "jump.height"}


def test_boundary_json_bracketed():
    out = boundary(grid(v0_05="feasible", v0_1="feasible", v0_2="infeasible",
                        v0_3="infeasible"), 0.01, fake(0.13), META)
    assert out["case"] == "bracketed" and out["bracket_grid"] == {"feasible": 0.1,
                                                                  "infeasible": 0.2}
    # the bisection, then one probe two tolerances above the upper end (from the lower end)
    assert [s["value"] for s in out["bisection"]] == [0.15, 0.125, 0.1375, 0.13125, 0.15125]
    assert out["bisection"][-1]["kind"] == "probe" and out["bisection"][-1]["warm_from"] == 0.125
    assert out["largest_feasible"] == 0.125 and out["smallest_infeasible"] == 0.13125
    assert out["interval"] == [0.125, 0.13125] and out["interval_width"] <= 0.01
    assert out["resolved"] is True and out["robot"] == "talos"
    assert [p["value"] for p in out["grid"]] == [0.05, 0.1, 0.2, 0.3]


def test_boundary_json_without_bracket():
    solve = fake(1.0)
    out = boundary(grid(v0_05="feasible", v0_1="undecided"), 0.01, solve, META)
    assert out["case"] == "undecided" and out["largest_feasible"] == 0.05
    assert out["bisection"] == [] and out["interval"] is None and not out["resolved"]
    assert out["past_grid"] is None
    assert solve.calls == []  # no bisection without a bracket


# ------------------------------------------- end to end: a feasible / infeasible pair on disk

@pytest.fixture(scope="module")
def pair(velocity_limited_jump):
    """The short Talos vertical jump of tests/test_infeasibility_jump.py (its description and
    its scaling of the joint velocity rows), solved through the pipeline stage (solve.run: the
    solution JSON on disk) with the velocity limits at 100 % (feasible) and 10 % (infeasible)
    of the robot's; the verdicts are read back from the JSON. The feasible one with the joint
    position limits applied as well: the verdict ``feasible`` needs both joint limits among the
    applied ones (wbto.analysis.limits.within_limits). The solves are the session fixture's
    (conftest); tests/test_infeasibility_jump.py checks the one at 10 % as a solver result."""
    return {1.0: velocity_limited_jump(1.0, joint_position=True).meta,
            0.1: velocity_limited_jump(0.1).meta}


def test_pair_feasible_and_certified_infeasible(pair):
    from conftest import load_script

    loose, tight = verdict(pair[1.0]), verdict(pair[0.1])
    assert loose["verdict"] == "feasible", loose
    assert pair[1.0]["status"] == "converged" and loose["largest_violation"] <= 1e-6
    assert loose["warm_start_from"] == "penalty"
    assert tight["verdict"] == "infeasible", tight
    assert pair[0.1]["status"] == "infeasible"
    assert tight["smallest_violation"] > 1e-3 and "joint_velocity" in tight["violated_kinds"]
    assert tight["violated_knots"]
    # the hard-limit table says the same from the same JSONs
    table = load_script("workflow/scripts/tables/limits_hard_table.py", "wbto_hard_pair")
    assert table.point_result(pair[1.0], 1e-6)["feasible"]
    cell = table.verdict_cell(table.point_result(pair[0.1], 1e-6))
    assert cell.startswith("infeasible: smallest violation") and "joint_velocity" in cell


# ------------------------------------------- the stage (boundary.run) with a fake solve stage

def test_boundary_stage_with_fake_solves(tmp_path, monkeypatch):
    """boundary.run: the grid's verdicts from the solution JSONs, each midpoint generated as a
    sweep point (its description has the sweep block and the sweep's limits) and solved from
    the last feasible plan; the JSON is the same on a second run, the run times are elsewhere."""
    import json

    from conftest import ROOT
    from wbto.pipeline import boundary as bd
    from wbto.pipeline import solve
    from wbto.pipeline.io import write_json

    calls = []

    def fake_run(problem, solver_cfg, npz, js, warm_start_cfg_path=None, timing_json=None,
                 warm_start_neighbours=None, **kw):
        desc = json.loads(open(problem).read())
        value = desc["sweep"]["value"]
        calls.append((value, json.loads(open(warm_start_neighbours[0][1]).read())["sweep"]
                      ["value"], desc["experiment_config"]["applied_limits"]))
        ok = value <= 0.072
        meta = {"status": "converged" if ok else "infeasible", "task_achieved": ok,
                "iterations": 12, "solver": "constrained", "sweep": desc["sweep"],
                "max_violation": dict(LIMITS, joint_velocity=0.0 if ok else 0.9),
                "warm_start": {"from": json.loads(open(warm_start_neighbours[0][1]).read())
                               ["sweep"]["point"]}}
        if not ok:
            meta["feasibility"] = CERT
        write_json(js, meta)
        if timing_json is not None:
            write_json(timing_json, {"solve_time_s": 1.0})
        return dict(meta, solve_time_s=1.0)

    monkeypatch.setattr(solve, "run", fake_run)
    grid, probs = [], []
    for value, ok in ((0.01, True), (0.05, True), (0.1, False)):
        point = f"jump_vertical@height={value:g}"
        m = {"status": "converged" if ok else "infeasible", "task_achieved": ok,
             "iterations": 5, "robot": {"name": "talos"},
             "max_violation": dict(LIMITS, joint_velocity=0.0 if ok else 0.5),
             "sweep": {"point": point, "experiment": "jump_vertical", "key": "jump.height",
                       "value": value}}
        if not ok:
            m["feasibility"] = CERT
        write_json(tmp_path / f"{point}.json", m)
        grid.append((tmp_path / f"{point}.npz", tmp_path / f"{point}.json"))
        probs.append(tmp_path / f"{point}.problem.json")
    spec = {"experiment": "jump_vertical", "key": "jump.height",
            "values": [0.01, 0.05, 0.1], "limits": ["joint_position", "joint_velocity"]}
    args = (ROOT / "configs/robots/talos.yaml", ROOT / "configs/experiments/jump_vertical.yaml",
            ROOT / "configs/solvers/constrained.yaml", ROOT / "configs/solvers/penalty.yaml",
            spec, grid, probs)
    out = bd.run(*args, tmp_path / "b.json", tmp_path / "solves", 0.01, 10,
                 tmp_path / "timing.json", tmp_path / "timings")
    assert out["case"] == "bracketed" and out["bracket_grid"] == {"feasible": 0.05,
                                                                  "infeasible": 0.1}
    # the upper end, solved from 0.05, is confirmed from the plan at 0.06875 (a tolerance below)
    # then probed two tolerances above it
    assert [c[:2] for c in calls] == [(0.075, 0.05), (0.0625, 0.05), (0.06875, 0.0625),
                                      (0.075, 0.06875), (0.095, 0.06875)]
    assert [s.get("kind") for s in out["bisection"]][-2:] == ["confirm", "probe"]
    assert all(c[2][-2:] == ["joint_position", "joint_velocity"] for c in calls)
    assert out["largest_feasible"] == 0.06875 and out["smallest_infeasible"] == 0.075
    assert out["bisection"][0]["warm_start_from"] == "jump_vertical@height=0.05"
    assert out["bisection"][0]["point"] == "jump_vertical@height=0.075"
    first = (tmp_path / "b.json").read_bytes()
    assert b"wall_s" not in first and b"time" not in first
    assert json.loads((tmp_path / "timing.json").read_text())["solves"][0]["value"] == 0.075
    bd.run(*args, tmp_path / "b.json", tmp_path / "solves", 0.01, 10, None, None)
    assert (tmp_path / "b.json").read_bytes() == first


def test_search_below_the_grid_halves_towards_zero_then_bisects():
    """No grid point feasible: the smallest infeasible value is halved until one is feasible
    (solved without a feasible plan to start from), then the bracket is bisected."""
    from wbto.pipeline.boundary import search_below

    solve = fake(0.03)
    res = search_below(0.1, 0.01, solve)
    assert [s["value"] for s in res["solves"]] == [0.05, 0.025, 0.0375, 0.03125]
    assert [s.get("kind") for s in res["solves"]] == ["search", "search", None, None]
    assert [s["step"] for s in res["solves"]] == [1, 2, 3, 4]
    assert solve.calls[:2] == [(0.05, None), (0.025, None)]
    assert solve.calls[2] == (0.0375, 0.025)  # the bisection from the feasible value found
    assert (res["lo"], res["hi"], res["stopped"]) == (0.025, 0.03125, "tolerance")
    # infeasible all the way down to the tolerance: the boundary lies in [0, hi]
    res = search_below(0.1, 0.02, fake(-1.0))
    assert [s["value"] for s in res["solves"]] == [0.05, 0.025, 0.0125]
    assert res["lo"] is None and res["hi"] == 0.0125 and res["stopped"] == "tolerance"
    # an undecided probe stops it
    res = search_below(0.1, 0.01, fake(0.03, undecided=(0.05,)))
    assert res["stopped"] == "undecided probe" and res["lo"] is None
    # a sweep with an origin: each probe starts from its plan (value 0)
    solve = fake(0.03)
    search_below(0.1, 0.01, solve, start=0.0)
    assert solve.calls[:2] == [(0.05, 0.0), (0.025, 0.0)]


def test_search_above_the_grid_steps_doubling_then_bisects():
    from wbto.pipeline.boundary import search_above

    solve = fake(0.52)
    res = search_above(0.3, 0.1, 0.01, solve)
    # 0.4, 0.6 (doubled step from 0.4) infeasible, then bisection of [0.4, 0.6]
    assert [s["value"] for s in res["solves"]][:2] == [0.4, 0.6]
    assert solve.calls[:2] == [(0.4, 0.3), (0.6, 0.4)]
    assert res["lo"] <= 0.52 < res["hi"] and res["hi"] - res["lo"] <= 0.01
    assert res["stopped"] == "tolerance"
    res = search_above(0.3, 0.1, 0.01, fake(10.0), max_solves=3)
    assert res["stopped"] == "max_solves" and res["hi"] is None and res["lo"] == 1.0


def test_boundary_json_searches_past_the_grid():
    out = boundary(grid(v0_1="infeasible", v0_2="infeasible"), 0.02, fake(-1.0), META)
    assert out["case"] == "below_grid" and out["past_grid"] == "below"
    assert out["largest_feasible"] is None and out["smallest_infeasible"] == 0.0125
    assert out["interval"] == [0.0, 0.0125] and out["resolved"] is True
    out = boundary(grid(v0_1="infeasible", v0_2="infeasible"), 0.01, fake(0.07), META)
    assert out["largest_feasible"] <= 0.07 < out["smallest_infeasible"]
    assert out["interval_width"] <= 0.01 and out["resolved"]
    out = boundary(grid(v0_1="feasible", v0_2="feasible"), 0.01, fake(0.25), META)
    assert out["past_grid"] == "above" and out["resolved"]
    assert out["largest_feasible"] <= 0.25 < out["smallest_infeasible"]


def test_points_below_a_feasible_one_are_rechecked_from_above():
    """An infeasible (or undecided) grid point below a feasible one is solved again from the
    plan of the nearest feasible point above it before the bracket is taken
    (wbto.pipeline.boundary.recheck_below): its certificate is local, the plan above a start
    its own solve did not try. A feasible re-solve makes it feasible (the grid
    verdict kept as ``grid_verdict``), the bracket then starts above it."""
    solve = fake(0.25)
    out = boundary(grid(v0_1="infeasible", v0_2="feasible", v0_3="infeasible",
                        v0_4="infeasible"), 0.02, solve, META)
    assert solve.calls[0] == (0.1, 0.2)  # the recheck, from the plan at 0.2
    assert out["rechecked"] == [0.1]
    first = out["bisection"][0]
    assert first["kind"] == "recheck" and first["warm_from"] == 0.2 and first["step"] == 1
    g = {p["value"]: p for p in out["grid"]}
    assert g[0.1]["verdict"] == "feasible" and g[0.1]["grid_verdict"] == "infeasible"
    assert out["infeasible_below_feasible"] == []
    assert out["bracket_grid"] == {"feasible": 0.2, "infeasible": 0.3}
    assert [s["step"] for s in out["bisection"]] == list(range(1, len(out["bisection"]) + 1))
    assert out["largest_feasible"] == 0.25 and out["resolved"]
    # a re-solve that is certified too leaves the point infeasible (now from two starts)
    calls = []

    def certified_at_003(value, warm_from):
        calls.append((value, warm_from))
        ok = value <= 0.05 and abs(value - 0.03) > 1e-9
        return {"verdict": "feasible" if ok else "infeasible",
                "status": "converged" if ok else "infeasible"}
    out = boundary(grid(v0_01="feasible", v0_03="infeasible", v0_05="feasible",
                        v0_1="infeasible"), 0.01, certified_at_003, META)
    assert calls[0] == (0.03, 0.05)
    assert {p["value"]: p["verdict"] for p in out["grid"]}[0.03] == "infeasible"
    assert out["infeasible_below_feasible"] == [0.03]
    # nothing to recheck: no feasible point above a non-feasible one
    solve = fake(0.13)
    out = boundary(grid(v0_05="feasible", v0_1="feasible", v0_2="infeasible"), 0.01, solve,
                   META)
    assert out["rechecked"] == [] and all(c[1] < c[0] for c in solve.calls)


def test_the_upper_end_is_confirmed_from_the_plan_a_tolerance_below():
    """A certificate at the bracket's upper end from a far start (the grid point's own starts)
    is local: the end is solved again from the feasible plan a tolerance below it; feasible
    there, the bracket moves up and is bisected again (measured: Talos h = 0.10 m)."""
    calls = []

    def solve(value, warm_from):
        calls.append((value, warm_from))
        near = warm_from is not None and value - warm_from <= 0.01 + 1e-9
        ok = value <= 0.153 if near or value < 0.1 else False  # from afar: local minima
        return {"verdict": "feasible" if ok else "infeasible",
                "status": "feasible_found" if ok else "infeasible"}

    g = grid(v0_05="feasible", v0_1="infeasible", v0_2="infeasible")
    for e in g:
        e["warm_start_from"] = "penalty"
    out = boundary(g, 0.01, solve, META)
    kinds = [(s["value"], s.get("kind"), s["verdict"]) for s in out["bisection"]]
    assert kinds[:4] == [(0.075, None, "feasible"), (0.0875, None, "feasible"),
                         (0.09375, None, "feasible"), (0.1, "confirm", "feasible")]
    # then [0.1, 0.2] is bisected (each midpoint from the last feasible plan), and its upper
    # end, solved from farther than a tolerance, confirmed again
    assert (out["largest_feasible"], out["smallest_infeasible"]) == (0.15, 0.15625)
    assert kinds[-2:] == [(0.15625, None, "infeasible"), (0.17625, "probe", "infeasible")]
    assert out["bisection_stopped"] == "tolerance"
    # every infeasible end it stopped at had its start within the tolerance below it
    assert [k for k in kinds if k[1] == "confirm"] == [
        (0.1, "confirm", "feasible"), (0.1125, "confirm", "feasible"),
        (0.125, "confirm", "feasible"), (0.1375, "confirm", "feasible"),
        (0.15, "confirm", "feasible")]
    g10 = next(e for e in out["grid"] if e["value"] == 0.1)
    assert g10["verdict"] == "feasible" and g10["grid_verdict"] == "infeasible"
    assert out["resolved"] is True
    # a grid end decided from a plan within the tolerance below it is not solved again
    g = grid(v0_05="feasible", v0_055="infeasible")
    g[1]["warm_start_from"] = "jump_vertical@height=0.05"
    assert [s.get("kind") for s in boundary(
        g, 0.01, lambda v, w: {"verdict": "feasible" if v <= 0.05 else "infeasible",
                               "status": "x"}, META)["bisection"]] == ["probe"]
    # the confirmation infeasible too: the bracket stands
    out = boundary(grid(v0_05="feasible", v0_1="infeasible"), 0.01,
                   lambda v, w: {"verdict": "feasible" if v < 0.1 else "infeasible",
                                 "status": "x"}, META)
    assert [s.get("kind") for s in out["bisection"]][-2:] == ["confirm", "probe"]
    assert out["interval"] == [0.09375, 0.1]


def test_an_undecided_value_is_solved_again_from_the_nearest_feasible_plan():
    """An undecided grid point above the bracket and one below the largest feasible value:
    each solved once more, from the feasible plan within two tolerances below it, else from
    the nearest one above it (kind retry)."""
    def solve(value, warm_from):
        if value == 0.125 and warm_from != 0.12:
            return {"verdict": "undecided", "status": "max_iterations"}
        return {"verdict": "feasible" if value <= 0.13 else "infeasible", "status": "x"}

    out = boundary(grid(v0_1="feasible", v0_12="feasible", v0_125="undecided",
                        v0_14="infeasible"), 0.01, solve, META)
    retries = [(s["value"], s["warm_from"], s["verdict"]) for s in out["bisection"]
               if s.get("kind") == "retry"]
    assert retries == [(0.125, 0.12, "feasible")]
    g = next(e for e in out["grid"] if e["value"] == 0.125)
    assert g["verdict"] == "feasible" and g["grid_verdict"] == "undecided" and g["retried"]
    # no feasible plan near below: from the nearest one above
    out = boundary(grid(v0_05="undecided", v0_1="feasible", v0_2="infeasible"), 0.05,
                   lambda v, w: {"verdict": "feasible" if v <= 0.1 else "infeasible",
                                 "status": "x"}, META)
    assert [(s["value"], s["warm_from"], s.get("kind")) for s in out["bisection"]][0] == \
        (0.05, 0.1, "recheck")


def test_a_feasible_probe_above_a_certified_end_moves_the_bracket_up():
    """Verdicts not monotone in the value (measured: Talos forward 0.40 m certified from three
    starts, 0.45 m feasible from the plan at 0.3875 m): the probe two tolerances above the end
    is feasible, so the bracket moves up and is bisected there."""
    def solve(value, warm_from):
        ok = value <= 0.5 and abs(value - 0.4) > 1e-9  # 0.4: a local certificate everywhere
        return {"verdict": "feasible" if ok else "infeasible", "status": "x"}

    g = grid(v0_3="feasible", v0_4="infeasible", v0_6="infeasible")
    out = boundary(g, 0.02, solve, META)
    kinds = [(s["value"], s.get("kind"), s["verdict"]) for s in out["bisection"]]
    assert (0.4, "confirm", "infeasible") in kinds and (0.44, "probe", "feasible") in kinds
    assert (out["largest_feasible"], out["smallest_infeasible"]) == (0.5, 0.52)
    assert kinds[-2:] == [(0.52, "confirm", "infeasible"), (0.56, "probe", "infeasible")]
    assert out["interval_width"] <= 0.02 + 1e-12 and out["resolved"]
    assert out["infeasible_below_feasible"] == [0.4]  # reported: not monotone in the value


# ------------------------------------------------------------ the march (method: march)

def test_march_steps_a_tolerance_at_a_time_then_probes_above():
    """From the largest feasible grid value, one tolerance at a time, each from the plan below
    it; the first certificate is a step above the last feasible value, then one probe."""
    solve = fake(0.13)
    out = boundary(grid(v0_05="feasible", v0_1="feasible", v0_2="infeasible"), 0.01, solve,
                   META, max_solves=30, method="march")
    steps = [(s["value"], s["warm_from"], s["kind"], s["verdict"]) for s in out["bisection"]]
    assert steps == [(0.11, 0.1, "march", "feasible"), (0.12, 0.11, "march", "feasible"),
                     (0.13, 0.12, "march", "feasible"), (0.14, 0.13, "march", "infeasible"),
                     (0.16, 0.13, "probe", "infeasible")]
    assert out["interval"] == [0.13, 0.14] and out["resolved"] and out["method"] == "march"
    # every grid point feasible: the march goes past the grid
    out = boundary(grid(v0_05="feasible", v0_1="feasible"), 0.02, fake(0.15), META,
                   max_solves=30, method="march")
    assert out["past_grid"] == "above" and out["interval"] == [0.14, 0.16]
    # a grid without an infeasible point above the largest feasible one is marched too
    assert boundary(grid(v0_05="feasible", v0_1="undecided"), 0.01, fake(0.07), META,
                    method="march")["interval"] == [0.07, 0.08]
    with pytest.raises(ValueError, match="sweep_boundary.method"):
        boundary(grid(v0_05="feasible"), 0.01, solve, META, method="newton")


def test_march_goes_on_past_a_local_certificate_when_the_probe_is_feasible():
    """Verdicts not monotone in the value (Talos forward 0.40 m certified from every start,
    0.44 m feasible): the probe two steps above the certificate is feasible, the march goes
    on from it; a grid certificate from far away is passed by the march."""
    def solve(value, warm_from):
        ok = value <= 0.5 + 1e-9 and abs(value - 0.4) > 1e-9
        return {"verdict": "feasible" if ok else "infeasible", "status": "x"}

    out = boundary(grid(v0_3="feasible", v0_4="infeasible", v0_5="infeasible"), 0.02, solve,
                   META, max_solves=30, method="march")
    kinds = [(s["value"], s["kind"], s["verdict"]) for s in out["bisection"]]
    assert kinds[:4] == [(0.32, "march", "feasible"), (0.34, "march", "feasible"),
                         (0.36, "march", "feasible"), (0.38, "march", "feasible")]
    assert (0.4, "march", "infeasible") in kinds and (0.44, "probe", "feasible") in kinds
    assert out["interval"] == [0.5, 0.52] and kinds[-1] == (0.56, "probe", "infeasible")
    assert out["infeasible_below_feasible"] == [0.4]
    g = {e["value"]: e for e in out["grid"]}
    assert g[0.5]["verdict"] == "feasible" and g[0.5]["grid_verdict"] == "infeasible"
    # the budget ends the march before a certificate: not resolved
    out = boundary(grid(v0_3="feasible", v0_4="infeasible"), 0.02, solve, META, max_solves=3,
                   method="march")
    assert out["bisection_stopped"] == "max_solves" and not out["resolved"]


def test_march_steps_around_an_undecided_value():
    """An undecided step: half a step below it, the value again from that plan, half a step
    above it; an undecided side stops the march."""
    solve = fake(0.15, undecided=(0.13,))
    out = boundary(grid(v0_1="feasible", v0_2="infeasible"), 0.01, solve, META,
                   max_solves=30, method="march")
    kinds = [(s["value"], s["kind"], s["verdict"]) for s in out["bisection"]]
    assert kinds[:6] == [(0.11, "march", "feasible"), (0.12, "march", "feasible"),
                         (0.13, "march", "undecided"), (0.125, "side", "feasible"),
                         (0.13, "retry", "undecided"), (0.135, "side", "feasible")]
    assert kinds[6] == (0.145, "march", "feasible")
    assert out["interval"] == [0.145, 0.155]
    # decided from the nearer plan: the march goes on from it
    solve = fake(0.15, undecided_from={0.13: 0.12})
    kinds = [(s["value"], s["kind"], s["verdict"]) for s in boundary(
        grid(v0_1="feasible", v0_2="infeasible"), 0.01, solve, META, max_solves=30,
        method="march")["bisection"]]
    assert kinds[2:6] == [(0.13, "march", "undecided"), (0.125, "side", "feasible"),
                          (0.13, "retry", "feasible"), (0.14, "march", "feasible")]
    # both sides undecided: stops there
    out = boundary(grid(v0_1="feasible", v0_2="infeasible"), 0.01,
                   fake(0.15, undecided=(0.12, 0.115)), META, max_solves=30, method="march")
    assert out["bisection_stopped"] == "undecided midpoint" and not out["resolved"]


def test_march_steps_around_a_certificate_of_the_other_start_only():
    """A march step whose plan below ended undecided and whose other (cold) start certified
    it: not the march's certificate, so it is stepped around; from the side's plan the value
    is feasible and the march goes on. A step certified from the plan below stands."""
    def solve(value, warm_from):
        if abs(value - 0.13) < 1e-9 and abs(warm_from - 0.12) < 1e-9:
            return {"verdict": "infeasible", "status": "infeasible",
                    "first_start_verdict": "undecided"}
        ok = value <= 0.15 + 1e-9
        return {"verdict": "feasible" if ok else "infeasible", "status": "x",
                "first_start_verdict": "feasible" if ok else "infeasible"}

    out = boundary(grid(v0_1="feasible", v0_2="infeasible"), 0.01, solve, META,
                   max_solves=30, method="march")
    kinds = [(s["value"], s["kind"], s["verdict"]) for s in out["bisection"]]
    assert kinds[2:6] == [(0.13, "march", "infeasible"), (0.125, "side", "feasible"),
                          (0.13, "retry", "feasible"), (0.14, "march", "feasible")]
    assert out["interval"] == [0.15, 0.16]
