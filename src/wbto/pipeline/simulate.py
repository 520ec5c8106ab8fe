"""Pipeline stage ``simulate``: track a saved plan in MuJoCo -> validation npz + json."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from wbto.analysis.io import load_json, load_npz
from wbto.config import load_config
from wbto.provenance import provenance
from wbto.robots import load_robot
from wbto.robots.loader import PROJECT_ROOT
from wbto.simulation.mjcf import scene_boxes
from wbto.simulation.run import simulate_plan

from .io import atomic_write, portable_path, write_timing

PLAN_KEYS = ("t", "xs", "us", "K", "knot_kind", "in_contact_left", "in_contact_right",
             "wrench_left", "wrench_right")


def default_simulation_config(robot_cfg_path) -> Path:
    """``simulation.yaml`` of the config folder holding ``robots/<robot>.yaml``."""
    candidate = Path(robot_cfg_path).resolve().parents[1] / "simulation.yaml"
    return candidate if candidate.is_file() else PROJECT_ROOT / "configs" / "simulation.yaml"


def plan_inputs(solution_json, robot_cfg_path, sim_cfg_path=None) -> tuple:
    """(solution metadata, robot config, robot, simulation config, its path) of a stage that
    consumes a saved plan (simulate, check_physics); configs read through the validator, the
    plan must be for the configured robot. ``sim_cfg_path`` defaults to
    :func:`default_simulation_config`."""
    meta = load_json(solution_json)
    robot_cfg = load_config(robot_cfg_path, "robot")
    sim_path = Path(sim_cfg_path) if sim_cfg_path else default_simulation_config(robot_cfg_path)
    sim_cfg = load_config(sim_path, "simulation")
    if meta["robot"]["name"] != robot_cfg["name"]:
        raise ValueError(f"plan is for robot '{meta['robot']['name']}', config is "
                         f"'{robot_cfg['name']}'")
    return meta, robot_cfg, load_robot(robot_cfg, meta["robot"]["reduction"]), sim_cfg, sim_path


def load_plan(solution_npz) -> dict:
    arrays = load_npz(solution_npz)
    return {key: arrays[key] for key in PLAN_KEYS if key in arrays}


def run(solution_npz, solution_json, robot_cfg_path, controller_cfg_path, out_npz, out_json,
        sim_cfg_path=None, timing_json=None) -> dict:
    """Simulate one solution with one controller; writes ``out_npz`` and ``out_json`` (and the
    wall-clock time and real-time factor to ``timing_json``, when given).

    Returns the JSON summary. ``sim_cfg_path`` defaults to the ``simulation.yaml`` next to the
    robot config's folder. The obstacle boxes of the solution JSON (``scene.boxes``) stand in
    the MuJoCo scene; the summary then reports their contacts (``obstacle_contacts``).
    """
    meta, robot_cfg, robot, sim_cfg, sim_path = plan_inputs(solution_json, robot_cfg_path,
                                                            sim_cfg_path)
    controller_cfg = load_config(controller_cfg_path, "controller")
    plan = load_plan(solution_npz)
    status = meta.get("status")
    if status != "converged":
        print(f"[simulate] plan status is '{status}', simulating anyway", file=sys.stderr)

    arrays, summary = simulate_plan(robot, plan, controller_cfg, sim_cfg,
                                    boxes=scene_boxes(meta))

    result = dict(summary)
    timing = {"real_time_factor": result.pop("real_time_factor", None),
              "wall_time_s": result.pop("wall_time_s", None),
              "controller_us_per_step": result.pop("controller_us_per_step", None)}
    result.update({
        "robot": {"name": robot.name, "reduction": robot.reduction},
        "experiment": meta.get("experiment"),
        "solver": meta.get("solver"),
        "plan_status": status,
        "plan_config_sha256": meta.get("config_sha256"),
        "actuated_joints": list(robot.actuated_joints),
        "simulation_config": portable_path(sim_path),
    })
    result.update(provenance(robot_cfg, controller_cfg, sim_cfg))

    atomic_write(Path(out_npz), lambda f: np.savez_compressed(f, **arrays))
    text = json.dumps(result, indent=2, sort_keys=False, allow_nan=False) + "\n"
    atomic_write(Path(out_json), lambda f: f.write(text.encode()))
    write_timing(timing_json, {"output": portable_path(out_json), **timing})
    return result
