"""Stage ``generate``: configs -> problem description ``data/problems/{robot}/{experiment}.json``."""
from __future__ import annotations

import sys
from pathlib import Path

from ..config import check, load_config
from ..problems import BUILDERS
from ..provenance import provenance
from ..robots import load_robot
from .io import write_json
from .sweep import point_config


def describe(robot_cfg: dict, exp_cfg: dict) -> dict:
    """The problem description of an experiment on a robot (see docs/data-format.md)."""
    robot = load_robot(robot_cfg, exp_cfg["reduction"])
    builder = BUILDERS.get(exp_cfg["motion"])
    if builder is None:
        raise ValueError(f"motion: '{exp_cfg['motion']}' has no problem builder "
                         f"(available: {sorted(BUILDERS)})")
    desc = builder(robot, exp_cfg)
    head = {"experiment": exp_cfg["id"], "chapter": exp_cfg["chapter"],
            "motion": exp_cfg["motion"],
            "robot": {"name": robot.name, "reduction": robot.reduction, "config": robot_cfg,
                      "actuated_joints": list(robot.actuated_joints), "mass": robot.mass,
                      # the nominal posture as the loader resolved it (SRDF, joint angles or
                      # the standing-posture solve), base placement first
                      "q_nominal": [float(x) for x in robot.q_nominal]},
            "experiment_config": exp_cfg}
    if "model_fixes" in robot_cfg:  # what the config's model_fixes mended ([] when nothing)
        head["robot"]["model_fixes"] = [dict(record) for record in robot.model_fixes]
    return {**head, **desc}


def run(project_cfg_path, robot_cfg_path, experiment_cfg_path, out_json, point=None) -> None:
    """Write the description of an experiment, or of one of its sweep points (``point`` =
    ``{point, experiment, key, value}`` from :func:`wbto.pipeline.sweep.sweep_points`): the
    experiment config with ``key`` set to ``value``, validated like any experiment config."""
    robot_cfg = load_config(robot_cfg_path, "robot")
    exp_cfg = load_config(experiment_cfg_path, "experiment")
    if point is not None:
        exp_cfg = check(point_config(exp_cfg, point["key"], point["value"],
                                     point.get("limits", ())), "experiment",
                        f"{experiment_cfg_path} with {point['key']} = {point['value']:g} "
                        f"(sweep point {point['point']})")
    desc = describe(robot_cfg, exp_cfg)
    if point is not None:
        desc["sweep"] = dict(point)
    desc["provenance"] = provenance(robot_cfg, exp_cfg)
    write_json(Path(out_json), desc)
    name = point["point"] if point is not None else desc["experiment"]
    print(f"[generate] {desc['robot']['name']}/{name}: {len(desc['knots'])} knots, "
          f"{len(desc['phases'])} phases -> {out_json}", file=sys.stderr)
