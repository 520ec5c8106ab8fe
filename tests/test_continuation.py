"""Continuation along a sweep (wbto.pipeline.continuation): phase-wise resampling of a plan onto
another point's knots, and which plan starts a point (neighbour / fallback)."""
import copy

import numpy as np
import pytest

from conftest import config
from wbto.pipeline import continuation, generate
from wbto.pipeline.continuation import resample, select_warm_start, within_limits
from wbto.pipeline.solve import choose_warm_start
from wbto.pipeline.sweep import point_config


def point_desc(height, length=None):
    exp = config("experiments", "jump_vertical")
    exp["phases"] = [dict(exp["phases"][0], duration=0.15), exp["phases"][1],
                     exp["phases"][2], dict(exp["phases"][3], duration=0.05)]
    cfg = point_config(exp, "jump.height", height, ["joint_velocity"])
    desc = generate.describe(config("robots", "talos"), cfg)
    desc["sweep"] = {"point": f"jump_vertical@height={height:g}", "experiment": "jump_vertical",
                     "key": "jump.height", "value": float(height), "limits": ["joint_velocity"]}
    desc["provenance"] = {"config_sha256": f"hash-{height:g}"}
    return desc


@pytest.fixture(scope="module")
def descs():
    return {h: point_desc(h) for h in (0.02, 0.1)}


def random_plan(desc, model, seed=0):
    """A plan on the knots of ``desc``: random joint states around q0, unit quaternions of a
    random rotation, random velocities and controls (zero at the impulse knot)."""
    import pinocchio as pin

    rng = np.random.default_rng(seed)
    n = len(desc["knots"])
    q0 = np.asarray(desc["x0"])[:model.nq]
    xs = []
    for _ in range(n + 1):
        q = pin.integrate(model, q0, 0.3 * rng.standard_normal(model.nv))
        xs.append(np.concatenate([q, rng.standard_normal(model.nv)]))
    us = rng.standard_normal((n, model.nv - 6))
    us[[k["kind"] == "impulse" for k in desc["knots"]]] = 0.0
    return np.array(xs), us


def test_flight_knots_differ(descs):
    """The premise: the flight phase of the two heights has different numbers of knots."""
    f = {h: [p["knots"] for p in d["phases"] if p["name"] == "flight"][0]
         for h, d in descs.items()}
    assert f[0.02] < f[0.1]


def test_identity_resampling_is_exact(descs, talos):
    d = descs[0.1]
    xs, us = random_plan(d, talos.model)
    x2, u2 = resample(xs, us, d, d, talos.model)
    assert np.array_equal(x2, xs) and np.array_equal(u2, us)


@pytest.mark.parametrize("src,dst", [(0.02, 0.1), (0.1, 0.02)])
def test_shapes_phases_and_unit_quaternions(descs, talos, src, dst):
    a, b = descs[src], descs[dst]
    xs, us = random_plan(a, talos.model, seed=1)
    x2, u2 = resample(xs, us, a, b, talos.model)
    n = len(b["knots"])
    assert x2.shape == (n + 1, xs.shape[1]) and u2.shape == (n, us.shape[1])
    assert np.allclose(np.linalg.norm(x2[:, 3:7], axis=1), 1.0, atol=1e-12)
    # phase boundaries map onto phase boundaries: first state of each phase, the terminal
    pa = {p["name"]: p["first_knot"] for p in a["phases"]}
    for p in b["phases"]:
        assert np.array_equal(x2[p["first_knot"]], xs[pa[p["name"]]]), p["name"]
    assert np.array_equal(x2[-1], xs[-1])
    # the impulse knot keeps a zero control; controls stay within the source's range
    imp = [k["kind"] == "impulse" for k in b["knots"]]
    assert sum(imp) == 1 and not u2[imp].any()
    assert u2.max() <= us.max() + 1e-12 and u2.min() >= us.min() - 1e-12


def test_halfway_state_is_the_manifold_midpoint(descs, talos):
    """Doubling a phase's knots puts the odd states at pin.interpolate(., ., 0.5)."""
    import pinocchio as pin

    a = descs[0.1]
    b = copy.deepcopy(a)
    # the ground phase with twice the knots (phases after it shifted)
    g = b["phases"][0]["knots"]
    b["knots"] = b["knots"][:g] * 2 + b["knots"][g:]
    b["phases"][0]["knots"] = 2 * g
    for p in b["phases"][1:]:
        p["first_knot"] += g
    xs, us = random_plan(a, talos.model, seed=2)
    x2, _ = resample(xs, us, a, b, talos.model)
    nq = talos.model.nq
    mid = pin.interpolate(talos.model, xs[3, :nq], xs[4, :nq], 0.5)
    assert np.allclose(x2[7, :nq], mid, atol=1e-12)
    assert np.allclose(x2[7, nq:], 0.5 * (xs[3, nq:] + xs[4, nq:]))


def test_other_phases_are_rejected(descs, talos):
    a = descs[0.1]
    b = copy.deepcopy(a)
    b["phases"][1]["name"] = "air"
    xs, us = random_plan(a, talos.model)
    with pytest.raises(ValueError, match="phases differ"):
        resample(xs, us, a, b, talos.model)


# ------------------------------------------------------------------ warm-start selection

def meta(value, status="converged", vel=0.0, task=True, experiment="jump_vertical",
         key="jump.height", solver="constrained"):
    return {"status": status, "task_achieved": task, "solver": solver, "iterations": 7,
            "experiment": experiment, "robot": {"name": "talos"},
            "problem_config_sha256": f"hash-{value:g}",
            "max_violation": {"joint_position": 0.0, "joint_velocity": vel, "torque": 0.0,
                              "friction": 0.0, "cop": 0.0},
            "sweep": {"point": f"{experiment}@{key.split('.')[-1]}={value:g}",
                      "experiment": experiment, "key": key, "value": value}}


def test_within_limits():
    assert within_limits(meta(0.1))
    assert not within_limits(meta(0.1, vel=2e-6))
    assert not within_limits(meta(0.1, status="infeasible"))
    assert not within_limits(meta(0.1, task=False))
    m = meta(0.1)
    del m["max_violation"]["joint_velocity"]
    assert not within_limits(m)  # a plan without the hard joint limits is not the question


def test_nearest_within_limits_is_chosen(descs):
    d = descs[0.1]
    cands = [{"point": "a", "meta": meta(0.05, status="max_iterations", vel=0.3)},
             {"point": "b", "meta": meta(0.03, status="infeasible", vel=1.0)},
             {"point": "c", "meta": meta(0.02)},
             {"point": "d", "meta": meta(0.01)}]
    chosen, skipped = select_warm_start(cands, d)
    assert chosen["point"] == "c"
    assert [s["point"] for s in skipped] == ["jump_vertical@height=0.05",
                                             "jump_vertical@height=0.03"]
    assert [s["status"] for s in skipped] == ["max_iterations", "infeasible"]
    chosen, skipped = select_warm_start(cands[:2], d)
    assert chosen is None and len(skipped) == 2
    # the SQP's feasible plan without a KKT point (status cost_stalled, its data within every
    # limit, every task check met but the status) is a plan within limits to start from
    stalled = meta(0.05, status="cost_stalled", task=False)
    stalled.update(max_dynamics_gap=0.0, task_errors={"status": {"ok": False},
                                                      "apex": {"ok": True}},
                   diagnostics={"verdict": {"verdict": "feasible", "evidence": "trajectory"}})
    chosen, skipped = select_warm_start([{"point": "s", "meta": stalled}] + cands[1:], d)
    assert chosen["point"] == "s" and skipped == []


@pytest.mark.parametrize("bad,words", [
    (dict(experiment="jump_forward", key="jump.length"), "not a point of the sweep"),
    (dict(key="jump.length"), "not a point of the sweep"),
    (dict(solver="penalty"), "continuation takes constrained plans"),
])
def test_other_sweeps_are_rejected(descs, bad, words):
    with pytest.raises(ValueError, match=words):
        select_warm_start([{"point": "x", "meta": meta(0.05, **bad)}], descs[0.1])


def test_the_origin_of_the_sweep_starts_after_its_own_points(descs):
    """A forward sweep whose ``origin`` is a vertical point: that plan (value 0 of the sweep)
    starts a forward point when no smaller forward point is within limits; another vertical
    point is still rejected."""
    d = copy.deepcopy(descs[0.1])
    d["experiment"] = "jump_forward"
    d["sweep"] = {"point": "jump_forward@length=0.2", "experiment": "jump_forward",
                  "key": "jump.length", "value": 0.2, "origin": "jump_vertical@height=0.1"}
    fwd = dict(experiment="jump_forward", key="jump.length")
    cands = [{"point": "f", "meta": meta(0.1, status="infeasible", vel=1.0, **fwd)},
             {"point": "o", "meta": meta(0.1)}]
    chosen, skipped = select_warm_start(cands, d)
    assert chosen["point"] == "o" and [s["point"] for s in skipped] == \
        ["jump_forward@length=0.1"]
    chosen, _ = select_warm_start([{"point": "f", "meta": meta(0.1, **fwd)}] + cands[1:], d)
    assert chosen["point"] == "f"  # a point of its own sweep within limits comes first
    with pytest.raises(ValueError, match="not a point of the sweep"):
        select_warm_start([{"point": "v", "meta": meta(0.05)}], d)
    other = meta(0.1)
    other["robot"] = {"name": "rh5"}
    with pytest.raises(ValueError, match="not a point of the sweep"):
        select_warm_start([{"point": "r", "meta": other}], d)


def test_larger_neighbour_is_rejected(descs):
    with pytest.raises(ValueError, match="not smaller"):
        select_warm_start([{"point": "x", "meta": meta(0.2)}], descs[0.1])


def write_solution(folder, desc, m, model, seed=0):
    """A hand-made solution (npz + json) and its problem JSON in ``folder``."""
    from wbto.pipeline.io import write_json, write_npz

    folder.mkdir(parents=True, exist_ok=True)
    xs, us = random_plan(desc, model, seed)
    write_npz(folder / "constrained.npz", {"xs": xs, "us": us})
    write_json(folder / "constrained.json", m)
    write_json(folder / "problem.json", desc)
    return (folder / "constrained.npz", folder / "constrained.json", folder / "problem.json")


def test_choose_warm_start_neighbour_then_penalty(tmp_path, descs, talos):
    """From hand-made solution JSONs: the converged neighbour is resampled (``from`` = its
    point); when it is not within limits, this problem's penalty solution (``from`` = penalty,
    hash-checked)."""
    from wbto.pipeline.io import write_json, write_npz

    d = descs[0.1]
    ok = write_solution(tmp_path / "n1", descs[0.02], meta(0.02), talos.model)
    warm = choose_warm_start(d, None, [ok])
    assert warm["from"] == "jump_vertical@height=0.02" and warm["skipped"] == []
    assert warm["xs"].shape == (len(d["knots"]) + 1, ok and warm["xs"].shape[1])
    # a wrong problem file for the neighbour: the hash check names it
    bad_hash = dict(meta(0.02), problem_config_sha256="other")
    bad = write_solution(tmp_path / "n2", descs[0.02], bad_hash, talos.model)
    with pytest.raises(ValueError, match="config hash"):
        choose_warm_start(d, None, [bad])
    # not within limits: fallback to the penalty solution of the same problem
    xs, us = random_plan(d, talos.model, seed=3)
    write_npz(tmp_path / "penalty.npz", {"xs": xs, "us": us})
    write_json(tmp_path / "penalty.json", {"status": "converged", "iterations": 3,
                                           "problem_config_sha256": "hash-0.1"})
    failed = write_solution(tmp_path / "n3", descs[0.02], meta(0.02, status="infeasible",
                                                               vel=0.5), talos.model)
    warm = choose_warm_start(d, (tmp_path / "penalty.npz", tmp_path / "penalty.json"), [failed])
    assert warm["from"] == "penalty" and np.array_equal(warm["xs"], xs)
    assert warm["skipped"][0]["status"] == "infeasible"
    # the same-problem hash check stays
    write_json(tmp_path / "penalty.json", {"status": "converged", "iterations": 3,
                                           "problem_config_sha256": "stale"})
    with pytest.raises(ValueError, match="solves another problem"):
        choose_warm_start(d, (tmp_path / "penalty.npz", tmp_path / "penalty.json"), [failed])


def test_kinds_match_the_hard_table():
    """The kinds a plan must meet are those of the hard-limit table."""
    from wbto.analysis.limits import HARD_KINDS

    assert continuation.within_limits is within_limits
    assert set(HARD_KINDS) == {"joint_position", "joint_velocity", "torque",
                                       "friction", "cop"}
