"""Stage ``check_physics``: a saved solution's Newton-Euler equations recomputed by MuJoCo.

Reads ``data/solutions/{robot}/{experiment}/{solver}.npz`` + ``.json`` and the robot config,
writes ``data/checks/{robot}/{experiment}/{solver}.json`` (the keys of
:func:`wbto.simulation.physics_check.newton_euler_residual` without the per-knot list, plus
``per_knot_relative``, identification and provenance keys). The check itself never raises on a
failing plan: :func:`failure_message` tells the caller (the workflow script exits with it).
"""
from __future__ import annotations

import sys


from ..analysis.io import load_npz
from ..provenance import provenance
from ..simulation.physics_check import DEFAULT_TOLERANCE, newton_euler_residual
from .io import write_json
from .simulate import plan_inputs

PLAN_KEYS = ("t", "xs", "us", "knot_kind", "wrench_left", "wrench_right", "in_contact_left",
             "in_contact_right")


def load_arrays(solution_npz) -> dict:
    arrays = load_npz(solution_npz)
    return {key: arrays[key] for key in PLAN_KEYS if key in arrays}


def failure_message(result: dict) -> str | None:
    """One line describing a failed check, or None when it passed."""
    if result["passed"]:
        return None
    return (f"physics check failed for {result['robot']['name']}/{result['experiment']}/"
            f"{result['solver']}: base residual {result['max_relative']:.3g} m g at knot "
            f"{result['worst_knot']} > tolerance {result['tolerance']:g} m g "
            f"(running {result['base_residual_max']:.3g} N|N m, impulse "
            f"{result['impulse_base_max_Ns']:.3g} N s; m g = {result['weight_N']:.1f} N)")


def run(solution_npz, solution_json, robot_cfg_path, out_json, sim_cfg_path=None,
        tolerance: float = DEFAULT_TOLERANCE) -> dict:
    """Check one solution; writes ``out_json`` (also when the check fails) and returns it."""
    meta, robot_cfg, robot, sim_cfg, _ = plan_inputs(solution_json, robot_cfg_path, sim_cfg_path)
    check = newton_euler_residual(robot, load_arrays(solution_npz), sim_cfg, tolerance=tolerance)
    result = {
        "robot": {"name": robot.name, "reduction": robot.reduction},
        "experiment": meta.get("experiment"),
        "solver": meta.get("solver"),
        "plan_status": meta.get("status"),
        "plan_config_sha256": meta.get("config_sha256"),
        **check,
    }
    result.update(provenance(robot_cfg, sim_cfg, {"tolerance": float(tolerance)}))
    write_json(out_json, result)
    print(f"[check_physics] {robot.name}/{result['experiment']}/{result['solver']}: base "
          f"residual {check['base_residual_max']:.2e} N|N m ({check['base_residual_relative']:.1e}"
          f" m g, knot {check['base_worst_knot']}), impulses {check['impulse_base_max_Ns']:.2e}"
          f" N s ({check['impulse_base_relative']:.1e} m g dt), joints "
          f"{check['joint_residual_max_Nm']:.2e} N m: "
          f"{'passed' if check['passed'] else 'FAILED'}", file=sys.stderr, flush=True)
    return result
