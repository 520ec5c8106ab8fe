"""Screening of sweep points beyond a certified infeasible one (wbto.pipeline.solve.screened,
continuation.screened_by): which points get the reduced budgets, and that the budgets reach the
solver settings."""
import copy

import pytest

from conftest import ROOT
from wbto.config import ConfigError, check, load_config
from wbto.pipeline.continuation import screened_by, select_warm_start
from wbto.pipeline.solve import screened
from wbto.solvers.constrained import ConstrainedSettings

CONSTRAINED = ROOT / "configs" / "solvers" / "constrained.yaml"


def meta(value, status, mv=None):
    """A constrained solution JSON of ``jump_vertical@height=value`` (hand-made); ``mv`` the
    largest violation of its minimum-violation solve with the verdict ``infeasible``."""
    m = {"status": status, "task_achieved": status == "converged", "solver": "constrained",
         "iterations": 9, "experiment": "jump_vertical", "robot": {"name": "talos"},
         "max_violation": {"joint_position": 0.0, "joint_velocity": 0.0 if mv is None else 0.4,
                           "torque": 0.0, "friction": 0.0, "cop": 0.0},
         "sweep": {"point": f"jump_vertical@height={value:g}", "experiment": "jump_vertical",
                   "key": "jump.height", "value": value}}
    if mv is not None:
        m["feasibility"] = {"verdict": "infeasible",
                            "minimum_violation": {"max_violation": mv,
                                                  "per_kind": {"joint_velocity": mv},
                                                  "violated_knots": [40]}}
    return m


DESC = {"robot": {"name": "talos"}, "experiment": "jump_vertical",
        "sweep": {"point": "jump_vertical@height=0.3", "experiment": "jump_vertical",
                  "key": "jump.height", "value": 0.3}}


def test_skipped_points_carry_their_verdict():
    cands = [{"point": "a", "meta": meta(0.2, "max_iterations")},
             {"point": "b", "meta": meta(0.1, "infeasible", mv=0.03)},
             {"point": "c", "meta": meta(0.05, "converged")}]
    chosen, skipped = select_warm_start(cands, DESC)
    assert chosen["point"] == "c"
    assert [(s["point"], s["verdict"]) for s in skipped] == [
        ("jump_vertical@height=0.2", "undecided"), ("jump_vertical@height=0.1", "infeasible")]
    assert screened_by(skipped) == "jump_vertical@height=0.1"


def test_no_screening_without_a_certificate():
    # an `infeasible` status without the minimum-violation certificate is not evidence, and a
    # feasible point between the certified one and this point ends the chain of skipped points
    no_cert = meta(0.2, "infeasible")
    cands = [{"point": "a", "meta": no_cert}, {"point": "c", "meta": meta(0.1, "converged")},
             {"point": "b", "meta": meta(0.05, "infeasible", mv=0.03)}]
    chosen, skipped = select_warm_start(cands, DESC)
    assert chosen["point"] == "c" and [s["verdict"] for s in skipped] == ["undecided"]
    assert screened_by(skipped) is None
    assert screened_by([]) is None


def test_certificate_below_the_tolerance_does_not_screen():
    # a minimum-violation end point within the violation tolerance is no infeasibility
    cands = [{"point": "b", "meta": meta(0.1, "infeasible", mv=5e-7)}]
    _, skipped = select_warm_start(cands, DESC)
    assert skipped[0]["verdict"] == "undecided" and screened_by(skipped) is None


def test_budgets_reach_the_solver_settings():
    cfg = load_config(CONSTRAINED, "solver")
    before = copy.deepcopy(cfg)
    budget = cfg["screening"]
    new, record = screened(cfg, "jump_vertical@height=0.1")
    assert cfg == before  # the loaded config is not changed
    assert record == {"after": "jump_vertical@height=0.1", **budget}
    full, small = ConstrainedSettings.from_config(cfg), ConstrainedSettings.from_config(new)
    assert small.max_iterations == budget["max_iterations"] < full.max_iterations
    assert small.al_max_inner_total == budget["max_inner_total"] < full.al_max_inner_total
    assert (small.feasibility_max_iterations == budget["infeasibility_max_iterations"]
            < full.feasibility_max_iterations)
    # everything else is the same solver
    same = {k: v for k, v in small.__dict__.items()
            if k not in ("max_iterations", "al_max_inner_total", "feasibility_max_iterations")}
    assert same == {k: full.__dict__[k] for k in same}
    # a config without a screening block keeps its budgets
    del cfg["screening"]
    assert screened(cfg, "x") == (cfg, None)


@pytest.mark.parametrize("bad,words", [
    ({"max_iterations": 0, "max_inner_total": 400, "infeasibility_max_iterations": 200},
     "max_iterations"),
    ({"max_iterations": 20, "max_inner_total": 400}, "infeasibility_max_iterations"),
    ({"max_iterations": 20, "max_inner_total": 400, "infeasibility_max_iterations": 200,
      "max_outer": 3}, "max_outer"),
])
def test_bad_screening_block_is_named(bad, words):
    cfg = dict(load_config(CONSTRAINED, "solver"), screening=bad)
    with pytest.raises(ConfigError, match=words) as err:
        check(cfg, "solver", "constrained.yaml")
    assert "screening" in str(err.value)


def test_hard_table_marks_screened_points():
    from conftest import load_script

    table = load_script("workflow/scripts/tables/limits_hard_table.py", "wbto_hard_screening")
    plain = meta(0.2, "diverged")
    screened_meta = dict(meta(0.3, "diverged"), warm_start={
        "from": "jump_vertical@height=0.05",
        "screening": {"after": "jump_vertical@height=0.1", "max_iterations": 20}})
    sweep = lambda m: m["sweep"]  # noqa: E731
    rows, _ = table.hard_rows([("talos", sweep(plain), plain, None),
                               ("talos", sweep(screened_meta), screened_meta, None)], 1e-6)
    assert not rows[0][1].endswith("(screened)") and rows[1][1].endswith("(screened)")
    assert "Screened" in table.hard_table(table.tables.frame(rows, table.HEADER), 1e-6)
