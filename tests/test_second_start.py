"""A sweep point solved from two starts (``sweep_starts: 2``, wbto.pipeline.solve.second_start,
wbto.solvers.restart.combine_starts): which start comes second, and how the two verdicts make
one."""
from types import SimpleNamespace

import pytest

from wbto.pipeline import solve
from wbto.solvers.restart import combine_starts, verdict_of


def result(verdict, status, iterations=5, total=10.0):
    return SimpleNamespace(status=status, iterations=iterations, timings={"total": total,
                                                                           "qp": total / 2},
                           diagnostics={"verdict": {"verdict": verdict,
                                                    "evidence": f"{status} evidence"}},
                           feasibility={"verdict": verdict, "evidence": f"{status} evidence"})


def test_a_feasible_start_decides_whatever_the_other_found():
    a, b = result("infeasible", "infeasible"), result("feasible", "feasible_found", 7, 30.0)
    chosen = combine_starts([("jump_vertical@height=0.05", a), ("penalty", b)])
    assert chosen is b and verdict_of(chosen) == "feasible"
    assert chosen.starts == [
        {"start": "jump_vertical@height=0.05", "status": "infeasible", "verdict": "infeasible",
         "iterations": 5},
        {"start": "penalty", "status": "feasible_found", "verdict": "feasible", "iterations": 7}]
    assert chosen.timings == {"total": 40.0, "qp": 20.0}  # both solves' time
    text = chosen.diagnostics["verdict"]["evidence"]
    assert text.startswith("feasible_found evidence") and "1 of 2 feasible" in text
    assert "this plan from penalty" in text
    assert chosen.feasibility["starts_agree"] is False


def test_infeasible_needs_a_certificate_and_says_whether_the_starts_agree():
    a, b = result("undecided", "max_iterations"), result("infeasible", "infeasible")
    chosen = combine_starts([("penalty", a), ("jump_forward@length=0.1", b)])
    assert chosen is b and "1 of 2 infeasible" in chosen.feasibility["evidence"]
    c, d = result("infeasible", "infeasible"), result("infeasible", "infeasible")
    both = combine_starts([("penalty", c), ("x", d)])
    assert both is c and both.feasibility["starts_agree"] is True
    assert "2 of 2 infeasible" in both.diagnostics["verdict"]["evidence"]
    e, f = result("undecided", "max_iterations"), result("undecided", "diverged")
    assert verdict_of(combine_starts([("penalty", e), ("x", f)])) == "undecided"
    one = result("infeasible", "infeasible")
    assert combine_starts([("penalty", one)]).diagnostics["verdict"]["evidence"] == \
        "infeasible evidence"  # one start: nothing added
    with pytest.raises(ValueError):
        combine_starts([])


def test_which_start_comes_second(monkeypatch):
    desc = {"sweep": {"point": "jump_vertical@height=0.1"}, "robot": {"name": "talos"}}
    chain = {"from": "jump_vertical@height=0.05", "xs": [], "us": [], "meta": {}}
    # after a continuation start: the saved penalty plan, else a penalty solve (None)
    assert solve.second_start(desc, chain, None, None) is None
    monkeypatch.setattr(solve, "load_warm_start",
                        lambda npz, js, d: {"xs": [1], "us": [2], "meta": {"status": "c"}})
    other = solve.second_start(desc, chain, ("p.npz", "p.json"), None)
    assert other["from"] == "penalty" and other["xs"] == [1]
    # after the penalty plan with no smaller point: no second start
    assert solve.second_start(desc, {"from": "penalty"}, None, []) is solve.NO_START
    assert solve.second_start(desc, None, None, None) is solve.NO_START


def test_second_start_applies_to_undecided_and_infeasible_sweep_points_only():
    cfg = {"name": "constrained", "algorithm": "sqp", "sweep_starts": 2}
    point = {"sweep": {"point": "p"}}
    assert solve.second_start_applies(point, cfg, result("infeasible", "infeasible"))
    assert solve.second_start_applies(point, cfg, result("undecided", "max_iterations"))
    assert not solve.second_start_applies(point, cfg, result("feasible", "feasible_found"))
    assert not solve.second_start_applies({"experiment": "jump_vertical"}, cfg,
                                          result("infeasible", "infeasible"))
    assert not solve.second_start_applies(point, dict(cfg, sweep_starts=1),
                                          result("infeasible", "infeasible"))
    assert not solve.second_start_applies(point, dict(cfg, algorithm="stagewise"),
                                          result("infeasible", "infeasible"))


def two_points(tmp_path, cfg: dict) -> dict:
    """The velocity-limited jump at 0.1 of its limits as two points of one sweep (0.05, 0.06)
    with the solver config ``cfg`` in ``tmp_path / "constrained.yaml"``: {value: (npz, json)}
    of their solutions to be, beside ``{value}.problem.json``."""
    import yaml

    from conftest import scaled, velocity_limited_description
    from wbto.pipeline.io import write_json
    (tmp_path / "constrained.yaml").write_text(yaml.safe_dump(cfg))
    base = scaled(velocity_limited_description(), 0.1)
    files = {}
    for value in (0.05, 0.06):
        desc = dict(base, sweep={"point": f"jump_vertical@height={value:g}",
                                 "experiment": "jump_vertical", "key": "jump.height",
                                 "value": value, "limits": ["joint_velocity"]},
                    provenance={"config_sha256": "scale-0.1"})
        write_json(tmp_path / f"{value}.problem.json", desc)
        files[value] = tuple(tmp_path / f"{value}.{ext}" for ext in ("npz", "json"))
    return files


def test_a_point_above_an_infeasible_one_is_solved_from_both_plans(tmp_path):
    """Through the pipeline stage: the velocity-limited jump at 0.1 of its limits as two points
    of one sweep. The smaller is certified infeasible from its penalty plan (no smaller point:
    one start). The larger finds no feasible smaller point, so it starts from its penalty plan
    and, still not feasible, again from the smaller point's certified plan; its JSON records
    both starts and its verdict states how many agree."""
    from conftest import config
    from wbto.analysis.io import load_json
    from wbto.analysis.limits import verdict

    cfg = dict(config("solvers", "constrained"), verbose=False, max_iterations=100,
               globalisation={"method": "none"}, sweep_starts=2,
               sweep_first_iterations=0)  # both starts with the whole budget: certified ~61
    files = two_points(tmp_path, cfg)
    first = solve.run(tmp_path / "0.05.problem.json", tmp_path / "constrained.yaml",
                      *files[0.05])
    assert verdict(first)["verdict"] == "infeasible"
    assert "starts" not in first["warm_start"]  # nothing to start from but its penalty plan
    solve.run(tmp_path / "0.06.problem.json", tmp_path / "constrained.yaml", *files[0.06],
              warm_start_neighbours=[(*files[0.05], tmp_path / "0.05.problem.json")])
    meta = load_json(files[0.06][1])
    starts = meta["warm_start"]["starts"]
    assert [s["start"] for s in starts] == ["penalty", "jump_vertical@height=0.05"]
    assert all(s["verdict"] == "infeasible" for s in starts)
    assert verdict(meta)["verdict"] == "infeasible"
    assert meta["feasibility"]["starts_agree"] is True
    assert "2 of 2 infeasible" in meta["feasibility"]["evidence"]


def test_a_sweep_plan_stopped_at_its_first_feasible_iterate_achieves_its_task():
    """``feasible_found`` (the sweep's stop at the first gap-free plan within every row) counts
    as solved in the task checks; a solve that ran out of iterations does not."""
    from wbto.analysis.solution import task_achievement
    base = {"physics_check": {"passed": True}}
    ok, errors = task_achievement({}, dict(base, status="feasible_found"))
    assert ok and errors["status"]["ok"]
    ok, errors = task_achievement({}, dict(base, status="max_iterations"))
    assert not ok and not errors["status"]["ok"]


def test_the_first_start_gets_its_budget_and_goes_on_when_neither_start_decides(tmp_path):
    """``sweep_first_iterations``: the first start of a point with a second one stops after its
    budget; when the second start does not decide either, the first one continues from its end
    point with the rest of ``max_iterations`` (the velocity-limited jump at 0.1 of its limits
    is certified only after about 60 iterations, so 3 + 6 + 3 iterations decide nothing)."""
    from conftest import config
    from wbto.analysis.io import load_json

    assert solve.first_start_budget({"sweep": {"point": "p"}}, {
        "algorithm": "sqp", "sweep_starts": 2, "sweep_first_iterations": 40,
        "max_iterations": 100}) == 40
    for cfg in ({"algorithm": "sqp", "sweep_starts": 1, "sweep_first_iterations": 40},
                {"algorithm": "stagewise", "sweep_starts": 2, "sweep_first_iterations": 40},
                {"algorithm": "sqp", "sweep_starts": 2, "sweep_first_iterations": 0},
                {"algorithm": "sqp", "sweep_starts": 2, "sweep_first_iterations": 100}):
        assert solve.first_start_budget({"sweep": {"point": "p"}},
                                        dict(cfg, max_iterations=100)) == 0
    cfg = dict(config("solvers", "constrained"), verbose=False, max_iterations=6,
               globalisation={"method": "none"}, sweep_starts=2, sweep_first_iterations=3)
    files = two_points(tmp_path, cfg)
    solve.run(tmp_path / "0.05.problem.json", tmp_path / "constrained.yaml", *files[0.05])
    assert load_json(files[0.05][1])["iterations"] == 6  # no second start: the whole budget
    solve.run(tmp_path / "0.06.problem.json", tmp_path / "constrained.yaml", *files[0.06],
              warm_start_neighbours=[(*files[0.05], tmp_path / "0.05.problem.json")])
    starts = load_json(files[0.06][1])["warm_start"]["starts"]
    assert [(s["start"], s["status"], s["iterations"]) for s in starts] == [
        ("penalty", "max_iterations", 3), ("jump_vertical@height=0.05", "max_iterations", 6),
        ("penalty, continued", "max_iterations", 3)]
    assert all(s["verdict"] == "undecided" for s in starts)


def test_after_a_certificate_the_second_start_gets_the_capped_budget(monkeypatch):
    """A first start certified infeasible: the second start checks it with the first start's
    budget (``sweep_first_iterations``), not the whole ``max_iterations``; an undecided first
    start leaves the second one the whole budget."""
    budgets = []

    def fake(desc, cfg, penalty_cfg, warm):
        budgets.append((warm["from"], cfg["max_iterations"]))
        verdict = first if warm["from"] == "chain" else "undecided"
        status = {"infeasible": "infeasible", "undecided": "max_iterations"}[verdict]
        r = result(verdict, status, iterations=cfg["max_iterations"])
        r.warm_start, r.xs, r.us = {"from": warm["from"]}, [], []
        return None, None, r

    monkeypatch.setattr(solve, "solve_description", fake)
    desc = {"sweep": {"point": "jump_forward@length=0.4"}, "experiment": "jump_forward"}
    cfg = {"name": "constrained", "algorithm": "sqp", "sweep_starts": 2,
           "sweep_first_iterations": 50, "max_iterations": 100}
    other = lambda: {"from": "penalty", "xs": [], "us": [], "meta": {}}  # noqa: E731
    for first, expected in (("infeasible", [("chain", 50), ("penalty", 50)]),
                            ("undecided", [("chain", 50), ("penalty", 100),
                                           ("chain, continued", 50)])):
        budgets.clear()
        _, _, res = solve.solve_from_starts(desc, cfg, {}, {"from": "chain"}, other)
        assert budgets == expected, first
        assert verdict_of(res) == first


def test_limits_penalised_weights_only_the_sweeps_unweighted_limit_terms():
    """The cold start's description: the penalty terms of the sweep's limit kinds without a
    weight of their own get the cold weight; weighted ones, other kinds, costs and the input
    stay as they are."""
    def term(kind, weight, role="penalty"):
        return {"kind": kind, "weight": weight, "role": role}

    desc = {"sweep": {"limits": ["joint_velocity", "apex"]},
            "knots": [{"terms": [term("joint_velocity", 0.0), term("apex", 0.0),
                                 term("joint_position", 0.0), term("cop", 1e3),
                                 term("joint_velocity", 0.0, "cost")]}],
            "terminal": {"terms": [term("joint_velocity", 5.0)]},
            "segments": [{"terminal": {"terms": [term("apex", 0.0)]}}]}
    out = solve.limits_penalised(desc, 1e6)
    assert [t["weight"] for t in out["knots"][0]["terms"]] == [1e6, 1e6, 0.0, 1e3, 0.0]
    assert out["terminal"]["terms"][0]["weight"] == 5.0
    assert out["segments"][0]["terminal"]["terms"][0]["weight"] == 1e6
    assert desc["knots"][0]["terms"][0]["weight"] == 0.0  # a copy


def test_the_cold_second_start(monkeypatch):
    """``sweep_second_start: cold``: after a continuation start the other start is the cold
    one (its weight from the config, else 1e6); after the penalty or the cold start, the plan
    of the nearest smaller point as before."""
    desc = {"sweep": {"point": "jump_vertical@height=0.1"}, "robot": {"name": "talos"}}
    chain = {"from": "jump_vertical@height=0.05", "xs": [], "us": [], "meta": {}}
    cfg = {"sweep_second_start": "cold", "sweep_cold_limit_weight": 1e3}
    assert solve.second_start(desc, chain, ("p.npz", "p.json"), None, cfg) == \
        {"from": "cold", "limit_weight": 1e3}
    assert solve.second_start(desc, chain, None, None, {"sweep_second_start": "cold"}) == \
        {"from": "cold", "limit_weight": 1e6}
    assert solve.second_start(desc, {"from": "cold"}, None, [], cfg) is solve.NO_START


def test_a_cold_start_is_solved_from_the_initial_guess(tmp_path):
    """``warm_start: cold`` through the pipeline stage: the velocity-limited jump with its
    velocity terms unweighted (as a sweep adds them) is started by a penalty solve of the
    description with those terms at the cold weight, recorded in ``warm_start``; the SQP finds
    a plan within every row from it."""
    import yaml

    from conftest import config, velocity_limited_description
    from wbto.analysis.io import load_json
    from wbto.analysis.limits import verdict
    from wbto.pipeline.io import write_json

    desc = velocity_limited_description(joint_position=True)
    for knot in desc["knots"]:
        for t in knot["terms"]:
            if t.get("kind") in ("joint_velocity", "joint_position"):
                t["weight"] = 0.0
    desc["provenance"] = {"config_sha256": "cold-test"}
    desc["sweep"] = {"point": "jump_vertical@height=0.03", "experiment": "jump_vertical",
                     "key": "jump.height", "value": 0.03,
                     "limits": ["joint_position", "joint_velocity"]}
    write_json(tmp_path / "problem.json", desc)
    cfg = dict(config("solvers", "constrained"), verbose=False, warm_start="cold",
               sweep_starts=1, sweep_cold_limit_weight=1e4)
    (tmp_path / "constrained.yaml").write_text(yaml.safe_dump(cfg))
    solve.run(tmp_path / "problem.json", tmp_path / "constrained.yaml", tmp_path / "s.npz",
              tmp_path / "s.json")
    meta = load_json(tmp_path / "s.json")
    ws = meta["warm_start"]
    assert ws["from"] == "cold" and ws["solver"] == "penalty" and ws["limit_weight"] == 1e4
    assert ws["iterations"] > 0 and not ws["from_file"]
    assert verdict(meta)["verdict"] == "feasible", verdict(meta)
