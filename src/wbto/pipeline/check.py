"""Stage ``check_physics``: a saved solution's Newton-Euler equations recomputed by MuJoCo.

Reads ``data/solutions/{robot}/{experiment}/{solver}.npz`` + ``.json`` and the robot config,
writes ``data/checks/{robot}/{experiment}/{solver}.json`` (the keys of
:func:`wbto.simulation.physics_check.newton_euler_residual` without the per-knot list, plus
``per_knot_relative``, identification and provenance keys). The check itself never raises on a
failing plan: :func:`failure_message` tells the caller (the workflow script exits with it).

The check JSON also has ``executability``: the contact admissibility of the plan
(:func:`wbto.analysis.admissibility.contact_admissibility`: unilaterality, friction, CoP and yaw
moment of every sole in contact, the soles held where they landed, joints within their range).
A plan that fails it is "not executable": flagged in the printed line and in the tables, but not
a failure of the check (the thesis's formulation is kept as a variant that fails it).

With obstacles (``scene.boxes`` in the solution JSON) the check JSON also has ``obstacles``,
the clearance of :func:`wbto.simulation.clearance.obstacle_clearance` (feet and shanks vs each
box at every knot). A plan that passes through a box is flagged there (``passed: false``) and
in the printed line, but that is not a failure of the check (:func:`failure_message`).
"""
from __future__ import annotations

import sys

from ..analysis.admissibility import contact_admissibility, summary
from ..analysis.io import load_npz
from ..provenance import provenance
from ..simulation.clearance import obstacle_clearance
from ..simulation.mjcf import scene_boxes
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
    arrays = load_arrays(solution_npz)
    check = newton_euler_residual(robot, arrays, sim_cfg, tolerance=tolerance)
    result = {
        "robot": {"name": robot.name, "reduction": robot.reduction},
        "experiment": meta.get("experiment"),
        "solver": meta.get("solver"),
        "plan_status": meta.get("status"),
        "plan_config_sha256": meta.get("config_sha256"),
        **check,
    }
    result["executability"] = contact_admissibility(robot, arrays)
    boxes = scene_boxes(meta)
    if boxes:
        result["obstacles"] = obstacle_clearance(robot, arrays["xs"], boxes, sim_cfg,
                                                 arrays.get("t"))
    result.update(provenance(robot_cfg, sim_cfg, {"tolerance": float(tolerance)}))
    write_json(out_json, result)
    print(f"[check_physics] {robot.name}/{result['experiment']}/{result['solver']}: base "
          f"residual {check['base_residual_max']:.2e} N|N m ({check['base_residual_relative']:.1e}"
          f" m g, knot {check['base_worst_knot']}), impulses {check['impulse_base_max_Ns']:.2e}"
          f" N s ({check['impulse_base_relative']:.1e} m g dt), joints "
          f"{check['joint_residual_max_Nm']:.2e} N m: "
          f"{'passed' if check['passed'] else 'FAILED'}", file=sys.stderr, flush=True)
    print(executability_line(result), file=sys.stderr, flush=True)
    if boxes:
        print(obstacle_line(result), file=sys.stderr, flush=True)
    return result


def executability_line(result: dict) -> str:
    """One line on the contact admissibility of a check result (flagged, never a failure: the
    thesis's formulation is kept as a variant that is not executable)."""
    report = result["executability"]
    s = summary(report)

    def num(value, scale=1.0, digits=2):
        return "n/a" if value is None else f"{scale * value:.{digits}f}"
    verdict = ("executable" if report["executable"] else
               f"NOT EXECUTABLE ({', '.join(report['failed'])}; not a check failure)")
    return (f"[check_physics] {result['robot']['name']}/{result['experiment']}/"
            f"{result['solver']}: soles sink {num(s['sink_mm'])} mm, slip {num(s['slip_mm'])} "
            f"mm, turn {num(s['rotation_deg'], digits=3)} deg, CoP margin "
            f"{num(s['cop_margin_mm'])} mm, joint margin {num(s['joint_margin_rad'], digits=3)}"
            f" rad: {verdict}")


def obstacle_line(result: dict) -> str:
    """One line on the obstacle clearance of a check result (flagged, never a failure)."""
    obs = result["obstacles"]
    worst = min(((d["min_distance_m"], name, group, d["knot"])
                 for name, groups in obs["boxes"].items() for group, d in groups.items()
                 if d["min_distance_m"] is not None), default=None)
    where = "" if worst is None else f" ({worst[1]}, {worst[2]}, knot {worst[3]})"
    verdict = ("clear" if obs["passed"] else
               f"FLAGGED: passes through a box at {obs['penetrating_knots']} knots "
               f"(not a check failure)")
    distance = "n/a" if obs["min_distance_m"] is None else f"{obs['min_distance_m']:.3f} m"
    return (f"[check_physics] {result['robot']['name']}/{result['experiment']}/"
            f"{result['solver']}: obstacle clearance {distance}{where}: {verdict}")
