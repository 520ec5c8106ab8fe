"""jump_obstacles: the builder (a sequence of jumps, boxes half-way, references that clear
them) and the solve of a sequence, each problem from the previous final state."""
import json
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
import yaml

from conftest import ROOT, config
from wbto.pipeline import generate, solve
from wbto.pipeline.sequence import SequenceResult, segment_description
from wbto.problems import build_problem
from wbto.problems.jump import build_jump, sole_box_distance
from wbto.robots import load_robot


@pytest.fixture(scope="module")
def obstacles(talos):
    return build_jump(talos, config("experiments", "jump_obstacles"))


def test_three_jumps_as_segments(obstacles):
    """Three segments of 45 ground + 45 flight (h = 0.25 m) + touchdown + 25 recovery + 30
    standing knots of 10 ms (the default splits the 3 knots before each take-off and after each
    touchdown into 10: 27 more each), phases prefixed per jump, each segment with its own
    terminal entry whose target is 0.60 m farther."""
    segs = obstacles["segments"]
    assert [s["name"] for s in segs] == ["jump1", "jump2", "jump3"]
    assert [s["first_knot"] for s in segs] == [0, 200, 400]
    assert all(s["knots"] == 146 + 2 * 27 for s in segs) and len(obstacles["knots"]) == 600
    flights = [p for p in obstacles["phases"] if not p["contacts"]]
    assert [p["name"] for p in flights] == ["jump1_flight", "jump2_flight", "jump3_flight"]
    assert all(p["knots"] == round(2 * np.sqrt(2 * 0.25 / 9.81) / 0.01) == 45 for p in flights)
    x0 = [np.array(s["x0"]) for s in segs]
    assert np.allclose(np.diff([x[0] for x in x0]), 0.60)
    targets = [s["terminal"]["terms"][0]["residual"]["reference"][0] for s in segs]
    assert np.allclose(np.array(targets) - np.array([x[0] for x in x0]), 0.60)
    assert obstacles["terminal"] == segs[-1]["terminal"]


def test_boxes_half_way_and_cleared(talos, obstacles):
    """One 0.20 x 1.0 x 0.10 m box per jump, centred half-way between take-off and landing,
    standing on the ground; every swing-sole reference stays at least `clearance` from it."""
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, talos.q_nominal)
    mid = np.mean([data.oMf[f.frame_id].translation for f in talos.feet.values()], axis=0)
    boxes = obstacles["scene"]["boxes"]
    assert [b["name"] for b in boxes] == ["box1", "box2", "box3"]
    for j, box in enumerate(boxes):
        assert box["size"] == [0.20, 1.00, 0.10]
        assert box["center"] == pytest.approx([mid[0] + 0.6 * j + 0.3, mid[1], 0.05])
    distances = []
    for knot in obstacles["knots"]:
        for term in knot["terms"]:
            if term["name"].startswith("foot_"):
                r = term["residual"]
                M = pin.SE3(np.array(r["rotation"]), np.array(r["translation"]))
                foot = talos.feet[r["foot"]]
                distances.append(min(sole_box_distance(M, foot.length, foot.width, b)
                                     for b in boxes))
    assert len(distances) == 3 * 45 * 2
    assert min(distances) == pytest.approx(obstacles["task"]["reference_clearance"]
                                           ["min_distance_m"])
    assert min(distances) >= 0.02


def test_linear_reference_through_the_box_is_rejected(talos):
    """The thesis's piecewise-linear path brings the toe into the box's near edge: the builder
    names the key and the distance."""
    exp = config("experiments", "jump_obstacles")
    exp["jump"]["swing_profile"] = "linear"
    with pytest.raises(ValueError, match=r"obstacles\.clearance: .* -0\.0\d+ m from box1"):
        build_jump(talos, exp)


def test_sole_box_distance():
    box = {"center": [0.0, 0.0, 0.05], "size": [0.2, 1.0, 0.1]}
    flat = lambda x, z: pin.SE3(np.eye(3), np.array([x, 0.0, z]))
    assert sole_box_distance(flat(0.0, 0.13), 0.2, 0.1, box) == pytest.approx(0.03)
    assert sole_box_distance(flat(0.0, 0.07), 0.2, 0.1, box) == pytest.approx(-0.03)
    assert sole_box_distance(flat(0.25, 0.0), 0.2, 0.1, box) == pytest.approx(0.05)
    assert sole_box_distance(flat(0.23, 0.13), 0.2, 0.1, box) == pytest.approx(np.hypot(0.03,
                                                                                       0.03))


def test_single_jumps_have_no_segments(talos):
    desc = build_jump(talos, config("experiments", "jump_forward"))
    assert "segments" not in desc and "scene" not in desc


def test_segment_description_slices(obstacles):
    seg = obstacles["segments"][1]
    x0 = np.arange(len(obstacles["x0"]), dtype=float)
    sub = segment_description(obstacles, seg, x0)
    assert sub["knots"] == obstacles["knots"][200:400]
    assert sub["x0"] == list(x0) and sub["terminal"] == seg["terminal"]
    assert [p["first_knot"] for p in sub["phases"]] == [0, 72, 117, 118, 170]
    assert [p["name"] for p in sub["phases"]][0] == "jump2_ground"
    n_contact = sum(k["kind"] == "contact" for k in sub["knots"])
    assert len(sub["initial_guess"]["us"]) == n_contact == 199
    assert "segments" not in sub


def test_sequence_result_joins_the_plans():
    def result(x0, n, status="converged"):
        xs = [np.full(2, x0 + i) for i in range(n + 1)]
        return SimpleNamespace(status=status, xs=xs, us=[np.zeros(1)] * n,
                               K=[np.zeros((1, 2))] * n, k=[np.zeros(1)] * n, iterations=3,
                               cost=1.5, stop=1e-9, max_gap=0.0, message="ok",
                               timings={"total": 1.0}, history=[{"iter": 0}], diagnostics={})
    joined = SequenceResult(["a", "b"], [result(0, 3), result(3, 2, "max_iterations")])
    assert len(joined.xs) == 6 and len(joined.us) == 5
    assert [float(x[0]) for x in joined.xs] == [0, 1, 2, 3, 4, 5]
    assert joined.status == "max_iterations" and joined.iterations == 6
    assert joined.cost == 3.0 and joined.timings == {"total": 2.0}
    assert [h["segment"] for h in joined.history] == ["a", "b"]


def test_short_sequence_end_to_end(tmp_path):
    """Two short forward jumps of 5 cm solved in sequence: the second problem starts from the
    first one's final state (a continuous plan), both converge, each jump lands its length and
    the joined plan passes the physics check."""
    exp = config("experiments", "jump_obstacles")
    ground, flight, touchdown, recovery, standing = exp["phases"]
    exp["jump"].update(length=0.05, height=0.03, count=2)
    exp.pop("obstacles")
    exp["phases"] = [dict(ground, duration=0.15), flight, touchdown,
                     dict(recovery, duration=0.05), dict(standing, duration=0.05)]
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(exp))
    solver = dict(config("solvers", "penalty"), verbose=False, max_iterations=150)
    (tmp_path / "penalty.yaml").write_text(yaml.safe_dump(solver))
    cfg = ROOT / "configs"
    generate.run(cfg / "config.yaml", cfg / "robots/talos.yaml", tmp_path / "exp.yaml",
                 tmp_path / "p.json")
    meta = solve.run(tmp_path / "p.json", tmp_path / "penalty.yaml", tmp_path / "s.npz",
                     tmp_path / "s.json")
    desc = json.loads((tmp_path / "p.json").read_text())
    arrays = dict(np.load(tmp_path / "s.npz"))
    assert [s["status"] for s in meta["sequence"]] == ["converged", "converged"]
    n1 = desc["segments"][0]["knots"]
    assert arrays["xs"].shape[0] == len(desc["knots"]) + 1
    # the second problem started from the first one's last state: the rollout of the joined
    # controls from x0 through both jumps reproduces the joined states
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    problem = build_problem(desc, robot)
    us = [u if s.nu else np.zeros(0) for u, s in zip(arrays["us"], problem.stages)]
    assert np.max(np.abs(np.array(problem.rollout(us)) - arrays["xs"])) < 1e-8
    assert arrays["us"].shape[0] == len(desc["knots"]) and n1 == len(desc["knots"]) // 2
    jumps = meta["jump"]["jumps"]
    assert [j["landing_displacement_m"] for j in jumps] == pytest.approx([0.05, 0.05], abs=0.01)
    assert meta["physics_check"]["passed"]
    assert meta["task_achieved"], {k: v for k, v in meta["task_errors"].items() if not v["ok"]}
    # the same inputs give byte-identical files
    solve.run(tmp_path / "p.json", tmp_path / "penalty.yaml", tmp_path / "s2.npz",
              tmp_path / "s2.json")
    assert (tmp_path / "s2.npz").read_bytes() == (tmp_path / "s.npz").read_bytes()
    assert (tmp_path / "s2.json").read_bytes() == (tmp_path / "s.json").read_bytes()


def test_a_plan_through_a_box_misses_its_task():
    """The clearance from the saved plan is a task check: a foot or shank inside a box at any
    knot makes the plan not count."""
    from wbto.analysis.solution import task_achievement
    base = {"status": "converged", "physics_check": {"passed": True}}
    clear = {"passed": True, "min_distance_m": 0.03}
    through = {"passed": False, "min_distance_m": -0.004}
    ok, errors = task_achievement({}, dict(base, obstacle_clearance=clear))
    assert ok and errors["obstacle_clearance_m"]["measured"] == 0.03
    ok, errors = task_achievement({}, dict(base, obstacle_clearance=through))
    assert not ok and not errors["obstacle_clearance_m"]["ok"]
    assert "obstacle_clearance_m" not in task_achievement({}, base)[1]


def test_sequence_warm_start_from_one_saved_solution_is_counted_once():
    def result(iters):
        return SimpleNamespace(status="converged", xs=[np.zeros(2)] * 3, us=[np.zeros(1)] * 2,
                               K=[np.zeros((1, 2))] * 2, k=[np.zeros(1)] * 2, iterations=iters,
                               cost=1.0, stop=0.0, max_gap=0.0, message="", timings={},
                               history=[], diagnostics={}, qp_iterations=5,
                               violation_per_kind={"cop": 1e-9},
                               warm_start={"solver": "penalty", "status": "converged",
                                           "iterations": 434, "from_file": True})
    joined = SequenceResult(["a", "b", "c"], [result(2), result(3), result(4)])
    assert joined.warm_start["iterations"] == 434 and joined.iterations == 9
    assert not hasattr(joined, "max_violation")  # not every segment reports one
    parts = [result(2), result(3), result(4)]
    for r, v in zip(parts, (1e-9, 3e-7, 2e-8)):
        r.max_violation = v
    assert SequenceResult(["a", "b", "c"], parts).max_violation == 3e-7
    assert [s["segment"] for s in joined.warm_start["segments"]] == ["a", "b", "c"]
    assert joined.qp_iterations == 15


def _segment(verdict, knots=()):
    feas = {"verdict": verdict, "evidence": f"its {verdict} evidence"}
    if verdict == "infeasible":
        feas["minimum_violation"] = {"max_violation": 0.02, "per_kind": {"touchdown": 0.02},
                                     "violated_knots": list(knots)}
    return SimpleNamespace(status="converged" if verdict == "feasible" else verdict,
                           xs=[np.zeros(2)] * 3, us=[np.zeros(1)] * 2,
                           K=[np.zeros((1, 2))] * 2, k=[np.zeros(1)] * 2, iterations=1,
                           cost=1.0, stop=0.0, max_gap=0.0, message="", timings={},
                           history=[], diagnostics={"verdict": feas}, feasibility=feas)


def test_sequence_verdict_rests_on_its_first_segment_or_on_all():
    """A sequence is feasible when every segment is, infeasible only when its first segment is
    certified (it starts from the sequence's own state; the certificate's knots counted in the
    whole plan), undecided when a later segment fails: its start is one plan of the segment
    before among others."""
    from wbto.analysis.limits import verdict
    from wbto.analysis.limits import sequence_verdict

    names = ["jump1", "jump2", "jump3"]
    ok = sequence_verdict(names, [_segment("feasible").feasibility] * 3, [0, 146, 292])
    assert ok["verdict"] == "feasible" and "jump3: its feasible evidence" in ok["evidence"]
    bad = SequenceResult(names, [_segment("infeasible", [74]), _segment("undecided"),
                                 _segment("feasible")], [0, 146, 292])
    assert bad.feasibility["verdict"] == "infeasible"
    assert bad.feasibility["minimum_violation"]["violated_knots"] == [74]
    assert bad.diagnostics["verdict"]["verdict"] == "infeasible"
    assert "jump1" in bad.feasibility["evidence"]
    meta = {"status": bad.status, "feasibility": bad.feasibility,
            "diagnostics": bad.diagnostics, "max_violation": {"joint_velocity": 0.02}}
    v = verdict(meta)
    assert v["verdict"] == "infeasible" and v["smallest_violation"] == 0.02
    # a JSON with the segments' verdicts only (written before the sequence had its own)
    old = dict(meta, sequence=[{"name": n} for n in names], diagnostics={},
               feasibility={n: _segment(v, [74]).feasibility for n, v in
                            zip(names, ("infeasible", "undecided", "feasible"))})
    assert verdict(old)["verdict"] == "infeasible" and verdict(old)["violated_knots"] == [74]
    later = sequence_verdict(names, [_segment(v, [3]).feasibility for v in
                                     ("feasible", "infeasible", "feasible")], [0, 146, 292])
    assert later["verdict"] == "undecided" and "conditional" in later["evidence"]
    assert later["segments"] == {"jump1": "feasible", "jump2": "infeasible",
                                 "jump3": "feasible"}


def test_later_segments_are_not_solved_after_a_certified_first_one():
    """solve_sequence: once the first jump is certified infeasible the later ones are not
    solved (not_solved: the state held, zero controls); the joined plan still covers every
    knot, and its numbers are those of the solved jump."""
    from wbto.pipeline.sequence import solve_sequence

    desc = {"x0": [0.0, 0.0], "torque_bounds": {"lower": [-1.0]},
            "knots": [{"kind": "contact"}] * 4 + [{"kind": "impulse"}] + [{"kind": "contact"}],
            "segments": [{"name": "jump1", "first_knot": 0, "knots": 2},
                         {"name": "jump2", "first_knot": 2, "knots": 4}]}
    calls = []

    def solve_one(sub, *args):
        calls.append(sub["segment"])
        r = _segment("infeasible", [1])
        r.xs, r.us = [np.full(2, i) for i in range(3)], [np.zeros(1)] * 2
        r.K, r.k = [np.zeros((1, 2))] * 2, [np.zeros(1)] * 2
        r.max_violation, r.dual_infeasibility, r.qp_iterations = 0.3, 1.0, 7
        r.violation_per_kind, r.warm_start = {"touchdown": 0.3}, {"solver": "penalty"}
        return SimpleNamespace(model=SimpleNamespace(nv=1)), None, r

    import wbto.pipeline.sequence as sequence
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sequence, "segment_description",
                   lambda d, seg, x0: {"segment": seg["name"]})
        mp.setattr(sequence, "build_problem", lambda *a, **k: None)
        _, _, joined = solve_sequence(desc, solve_one, {"name": "constrained"})
    assert calls == ["jump1"]
    assert [s["status"] for s in joined.segments] == ["infeasible", "not_solved"]
    assert len(joined.xs) == 7 and len(joined.us) == 6 and joined.us[4].size == 0
    assert np.all(joined.xs[-1] == 2.0)  # the first jump's last state, held
    assert joined.cost == 1.0 and joined.max_violation == 0.3 and joined.qp_iterations == 7
    assert joined.feasibility["verdict"] == "infeasible"


def test_each_segment_from_two_starts(monkeypatch):
    """solve_sequence with a second start (a sequence sweep point, ``experiment_start``): each
    segment is solved from its slice of the first plan with its slice of the second as
    ``other``, the slices keeping their ``from``."""
    from wbto.pipeline.sequence import solve_sequence
    import wbto.pipeline.sequence as sequence

    desc = {"x0": [0.0, 0.0], "torque_bounds": {"lower": [-1.0]},
            "knots": [{"kind": "contact"}] * 4,
            "segments": [{"name": "jump1", "first_knot": 0, "knots": 2},
                         {"name": "jump2", "first_knot": 2, "knots": 2}]}
    plan = {"xs": np.arange(5.0)[:, None] * np.ones(2), "us": np.zeros((4, 1)), "meta": {}}
    first, second = dict(plan, **{"from": "jump_obstacles"}), dict(plan, **{"from": "penalty"})
    seen = []

    def solve_one(sub, cfg, pen, warm, other):
        seen.append((sub["segment"], warm["from"], warm["xs"][0, 0], other["from"],
                     other["xs"][0, 0]))
        r = _segment("feasible", [])
        r.xs, r.us = list(warm["xs"]), list(warm["us"])
        r.K, r.k = [np.zeros((1, 2))] * 2, [np.zeros(1)] * 2
        return SimpleNamespace(model=SimpleNamespace(nv=1)), None, r

    monkeypatch.setattr(sequence, "segment_description",
                        lambda d, seg, x0: {"segment": seg["name"]})
    monkeypatch.setattr(sequence, "build_problem", lambda *a, **k: None)
    solve_sequence(desc, solve_one, {"name": "constrained"}, None, first, second)
    assert seen == [("jump1", "jump_obstacles", 0.0, "penalty", 0.0),
                    ("jump2", "jump_obstacles", 2.0, "penalty", 2.0)]


def test_experiment_start_is_checked_against_the_point(tmp_path):
    """load_experiment_start: the experiment's plan must solve the problem file given with it
    and that problem must have the point's knots and segments."""
    from wbto.pipeline.io import write_json

    def problem(experiment, kinds, sha, sweep=None):
        d = {"experiment": experiment, "knots": [{"kind": k} for k in kinds],
             "segments": [{"first_knot": 0, "knots": len(kinds)}],
             "provenance": {"config_sha256": sha}}
        return dict(d, sweep=sweep) if sweep else d

    point = problem("jump_obstacles", ["contact", "impulse"], "p", {"point": "x"})
    write_json(tmp_path / "base.json", problem("jump_obstacles", ["contact", "impulse"], "b"))
    write_json(tmp_path / "other.json", problem("jump_obstacles", ["contact", "contact"], "o"))
    np.savez(tmp_path / "s.npz", xs=np.zeros((3, 2)), us=np.zeros((2, 1)))
    write_json(tmp_path / "s.json", {"problem_config_sha256": "b", "solver": "constrained"})
    write_json(tmp_path / "o.json", {"problem_config_sha256": "o", "solver": "constrained"})
    warm = solve.load_experiment_start(tmp_path / "s.npz", tmp_path / "s.json",
                                       tmp_path / "base.json", point)
    assert warm["from"] == "jump_obstacles" and warm["xs"].shape == (3, 2)
    with pytest.raises(ValueError, match="solves another problem"):
        solve.load_experiment_start(tmp_path / "s.npz", tmp_path / "s.json",
                                    tmp_path / "other.json", point)
    with pytest.raises(ValueError, match="same knots"):
        solve.load_experiment_start(tmp_path / "s.npz", tmp_path / "o.json",
                                    tmp_path / "other.json", point)
