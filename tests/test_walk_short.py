"""A short two-step walk on Talos through the pipeline stages (generate -> JSON -> solve) in
both solver modes: it converges, lands on its footsteps and ends at rest."""
import json

import numpy as np
import pytest
import yaml

from conftest import ROOT, config
from wbto.pipeline import generate, solve


def write_short_walk(folder):
    """walk_dynamic cut short: two 0.10 m steps, 0.90 s single support, 0.15 s double supports
    (82 knots; with 0.45 s single support the sole does not reach its apex)."""
    exp = config("experiments", "walk_dynamic_thesis")  # the thesis's formulation, as measured
    exp["id"] = "walk_dynamic"
    exp["reduction"] = "fixed_arms"
    exp["walk"]["footsteps"] = [{"foot": "right", "forward": 0.10}, {"foot": "left", "forward": 0.10}]
    exp["walk"]["timing"] = {"initial": 0.15, "single_support": 0.90, "double_support": 0.15,
                             "final": 0.15, "standing": 0.15}
    path = folder / "walk_dynamic.yaml"
    path.write_text(yaml.safe_dump(exp))
    solvers = {}
    for mode in ("penalty", "constrained"):
        solvers[mode] = folder / f"{mode}.yaml"
        solvers[mode].write_text(yaml.safe_dump(dict(config("solvers", mode), verbose=False,
                                                     max_iterations=100)))
    return path, solvers


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk")
    exp, solvers = write_short_walk(out)
    generate.run(ROOT / "configs/config.yaml", ROOT / "configs/robots/talos.yaml", exp,
                 out / "problem.json")
    metas = {"penalty": solve.run(out / "problem.json", solvers["penalty"], out / "penalty.npz",
                                  out / "penalty.json")}
    metas["constrained"] = solve.run(out / "problem.json", solvers["constrained"],
                                     out / "constrained.npz", out / "constrained.json",
                                     warm_start_solution=(out / "penalty.npz",
                                                          out / "penalty.json"))
    desc = json.loads((out / "problem.json").read_text())
    arrays = {m: dict(np.load(out / f"{m}.npz")) for m in metas}
    return desc, metas, arrays


@pytest.mark.parametrize("mode", ["penalty", "constrained"])
def test_short_walk_converges_and_achieves_its_task(solved, mode):
    _, metas, _ = solved
    meta = metas[mode]
    assert meta["status"] == "converged"
    assert meta["physics_check"]["passed"]
    assert meta["task_achieved"], {k: v for k, v in meta["task_errors"].items() if not v["ok"]}
    assert meta["walk"]["touchdown_height_max_m"] is not None


def test_constrained_walk_meets_every_applied_constraint(solved):
    _, metas, _ = solved
    viol = dict(metas["constrained"]["max_violation"])
    # cop_distance (m) is not a constraint row: the distance of the CoP from its region, which
    # a tiny normal force makes large while the linear CoP rows (N m) hold
    viol.pop("cop_distance")
    assert set(viol) == {"friction", "joint_position", "joint_velocity", "torque", "cop"}
    assert max(viol.values()) <= 1e-6, viol


def test_soles_land_on_the_footsteps(solved):
    desc, _, arrays = solved
    for mode, a in arrays.items():
        for step in desc["task"]["footsteps"]:
            p = a[f"foot_{step['foot']}"][step["knot"]]
            target = np.array(step["placement"]["translation"])
            assert abs(p[2]) <= 1e-4, (mode, step, p)
            assert np.linalg.norm(p - target) <= 1e-3, (mode, step, p)
        # the walk moved the feet forward by the two steps and ended at rest
        assert np.isclose(a["foot_left"][-1, 0] - a["foot_left"][0, 0], 0.10, atol=1e-3)
        assert np.isclose(a["foot_right"][-1, 0] - a["foot_right"][0, 0], 0.10, atol=1e-3)
