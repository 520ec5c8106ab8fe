"""The third robot end to end: G1 (configured without code: offset sole frames, solved standing
posture, pattern reductions) solves the vertical jump in mode penalty and its plan passes the
physics check (Newton-Euler residual in MuJoCo). About 15 s."""
import json

import pytest

from conftest import ROOT
from wbto.pipeline import check, generate, solve


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("g1_jump")
    cfg = ROOT / "configs"
    generate.run(cfg / "config.yaml", cfg / "robots/g1.yaml",
                 cfg / "experiments/jump_vertical.yaml", out / "problem.json")
    meta = solve.run(out / "problem.json", cfg / "solvers/penalty.yaml", out / "sol.npz",
                     out / "sol.json")
    return out, meta


def test_g1_jump_vertical_converges(solved):
    out, meta = solved
    desc = json.loads((out / "problem.json").read_text())
    assert desc["robot"]["name"] == "g1" and len(desc["robot"]["actuated_joints"]) == 23
    assert meta["status"] == "converged" and meta["task_achieved"]
    assert meta["max_dynamics_gap"] < 1e-8


def test_g1_jump_vertical_passes_the_physics_check(solved):
    out, _ = solved
    result = check.run(out / "sol.npz", out / "sol.json", ROOT / "configs/robots/g1.yaml",
                       out / "check.json", ROOT / "configs/simulation.yaml")
    assert result["passed"] and result["max_relative"] < 1e-9
