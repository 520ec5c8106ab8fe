"""Pipeline stage ``push_study``: the largest push a controller survives on a saved plan.

Per push situation of ``push_study.at`` (config.yaml): ``hold`` (``delay_s`` into the final
hold) for every motion, ``double_support`` (``delay_s`` after the first touchdown that ends a
single support) for the motions with steps (walks, one-leg balancing; skipped, with the reason,
for the others). Each is a bisection of the push's weight fraction in ``[0, upper]`` to
``tolerance`` (:func:`wbto.simulation.push.largest_push`); every simulation is a full plan +
hold run of :func:`wbto.simulation.run.simulate_plan`. Writes one JSON (no run times: those go
to ``timing_json``).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from wbto.config import load_config
from wbto.provenance import provenance
from wbto.simulation.interpolation import first_double_support_after_step
from wbto.simulation.mjcf import scene_boxes
from wbto.simulation.push import largest_push

from .io import atomic_write, portable_path, write_timing
from .simulate import load_plan, plan_inputs

SITUATIONS = ("hold", "double_support")


def run(solution_npz, solution_json, robot_cfg_path, controller_cfg_path, out_json,
        study: dict, sim_cfg_path=None, timing_json=None) -> dict:
    """Bisect the largest survived push per situation of ``study`` (the config.yaml
    ``push_study`` block: ``push`` {duration_s, direction, delay_s}, ``at``, ``upper``,
    ``tolerance``); writes ``out_json`` and returns it."""
    meta, robot_cfg, robot, sim_cfg, sim_path = plan_inputs(solution_json, robot_cfg_path,
                                                            sim_cfg_path)
    controller_cfg = load_config(controller_cfg_path, "controller")
    plan = load_plan(solution_npz)
    sim_cfg = dict(sim_cfg, progress_interval=1e9)  # one line per simulation instead
    boxes = scene_boxes(meta)
    name = f"{robot.name}/{meta.get('experiment')}/{controller_cfg['name']}"
    results, wall = {}, {}
    for at in study["at"]:
        if at not in SITUATIONS:
            raise ValueError(f"push_study.at: '{at}' not in {list(SITUATIONS)}")
        if at == "double_support" and ("in_contact_left" not in plan or
                                       first_double_support_after_step(plan, plan["t"]) is None):
            results[at] = {"case": "not_applicable",
                           "reason": "the motion has no double support after a step"}
            continue
        push = dict(study["push"], at=at)
        t0 = time.perf_counter()
        results[at] = largest_push(
            robot, plan, controller_cfg, sim_cfg, push, float(study["upper"]),
            float(study["tolerance"]), boxes=boxes,
            progress=lambda msg, at=at: print(f"[push] {name} at {at}: {msg}", file=sys.stderr,
                                              flush=True))
        results[at]["push"] = push
        wall[at] = time.perf_counter() - t0
    result = {"robot": {"name": robot.name, "reduction": robot.reduction},
              "experiment": meta.get("experiment"), "solver": meta.get("solver"),
              "controller": controller_cfg["name"], "plan_status": meta.get("status"),
              "plan_config_sha256": meta.get("config_sha256"),
              "upper": float(study["upper"]), "tolerance": float(study["tolerance"]),
              "results": results, "simulation_config": portable_path(sim_path)}
    result.update(provenance(robot_cfg, controller_cfg, sim_cfg))
    text = json.dumps(result, indent=2, allow_nan=False) + "\n"
    atomic_write(Path(out_json), lambda f: f.write(text.encode()))
    write_timing(timing_json, {"output": portable_path(out_json), "wall_s": wall})
    return result
