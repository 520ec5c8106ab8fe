"""task_achieved / task_errors in the solution JSON: the plan against what the config asked."""
import copy
import json


from conftest import ROOT, write_short_jump
from wbto.analysis.solution import task_achievement
from wbto.pipeline import generate, solve

CFG = ROOT / "configs"


def test_short_jump_achieved_and_absurd_height_not(tmp_path):
    exp, solvers = write_short_jump(tmp_path, modes=("penalty",))
    generate.run(CFG / "config.yaml", CFG / "robots/talos.yaml", exp, tmp_path / "problem.json")
    meta = solve.run(tmp_path / "problem.json", solvers["penalty"],
                     tmp_path / "sol.npz", tmp_path / "sol.json")
    saved = json.loads((tmp_path / "sol.json").read_text())
    assert saved["status"] == "converged" and saved["task_achieved"] is True
    errors = saved["task_errors"]
    assert set(errors) == {"status", "physics_check_passed", "apex_height_m",
                           "landing_displacement_m", "landing_placement_error_m",
                           "touchdown_height_m", "final_max_abs_velocity"}
    assert all(e["ok"] for e in errors.values())
    assert abs(errors["apex_height_m"]["measured"] - 0.03) < 0.006
    # the same plan against a 1 m request (the measured case: "converged", the feet far lower)
    desc = json.loads((tmp_path / "problem.json").read_text())
    desc["task"] = dict(desc["task"], height=1.0)
    import numpy as np
    arrays = dict(np.load(tmp_path / "sol.npz"))
    achieved, errs = task_achievement(desc, meta, arrays)
    assert achieved is False and errs["apex_height_m"]["ok"] is False
    assert errs["apex_height_m"]["requested"] == 1.0 and errs["status"]["ok"]
    # a landing 10 cm off the requested length and a plan still moving are flagged
    desc["task"] = dict(desc["task"], height=0.03, length=0.1)
    moving = copy.deepcopy(meta)
    moving["final_state"]["max_abs_velocity"] = 0.2
    achieved, errs = task_achievement(desc, moving, arrays)
    assert not achieved
    assert not errs["landing_displacement_m"]["ok"] and not errs["final_max_abs_velocity"]["ok"]
    assert errs["apex_height_m"]["ok"] and errs["touchdown_height_m"]["ok"]
