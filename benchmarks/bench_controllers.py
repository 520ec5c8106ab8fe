"""The MuJoCo validation's controllers side by side on saved plans (issue 12, stabilizers).

Usage (project venv)::

    python benchmarks/bench_controllers.py --roots data/solutions [more roots]
        [--controllers pd feedback wbc] [--solver penalty] [--push 0.1]
        [--loops rollout steps] [--out benchmarks/controllers.csv]

For every ``{root}/{robot}/{experiment}/{solver}.npz`` (sweep points excluded) and every
controller config ``configs/controllers/{name}.yaml``, one simulation with
``configs/simulation.yaml`` (3 s hold) and, with ``--push F``, one more with a push of
``F`` x the weight for 0.1 s along +y, 0.5 s into the hold. One row per run: upright, fall
time, joint RMSE over the plan, final base drift, largest base deviation, wall time, real-time
factor and the controller's own cost per 1 ms step (all simulation stages otherwise equal).
``--loops``: the simulation loop setting (``rollout`` in configs/simulation.yaml: true for
``rollout``, false for ``steps``), each run once per loop, interleaved; the ``loop`` column is
the loop that ran (a state-dependent controller or obstacles: always ``steps``).
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

from wbto.config import load_config
from wbto.pipeline.simulate import load_plan
from wbto.robots import is_available, load_robot
from wbto.simulation.mjcf import scene_boxes
from wbto.simulation.run import simulate_plan

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ["robot", "experiment", "solver", "controller", "push_weight_fraction", "upright",
          "fallen_at_s", "joint_rmse_plan", "final_base_drift_m", "max_base_deviation_m",
          "loop", "wall_s", "real_time_factor", "controller_us_per_step", "qp_failures"]


def plans(roots, solver):
    for root in roots:
        for npz in sorted(Path(root).glob(f"*/*/{solver}.npz")):
            if "@" not in npz.parent.name:
                yield npz, npz.with_suffix(".json")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--roots", nargs="+", default=[str(ROOT / "data" / "solutions")])
    ap.add_argument("--controllers", nargs="+", default=["pd", "feedback", "wbc"])
    ap.add_argument("--solver", default="penalty")
    ap.add_argument("--push", type=float, default=None)
    ap.add_argument("--loops", nargs="+", choices=["rollout", "steps"], default=["rollout"])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "controllers.csv"))
    args = ap.parse_args(argv)
    sim_cfg = load_config(ROOT / "configs" / "simulation.yaml", "simulation")
    sim_cfg["progress_interval"] = 1e9
    controllers = {name: load_config(ROOT / "configs" / "controllers" / f"{name}.yaml",
                                     "controller") for name in args.controllers}
    robots, rows = {}, []
    for npz, meta_path in plans(args.roots, args.solver):
        meta = json.loads(meta_path.read_text())
        name, reduction = meta["robot"]["name"], meta["robot"]["reduction"]
        robot_cfg = load_config(ROOT / "configs" / "robots" / f"{name}.yaml", "robot")
        if not is_available(robot_cfg):
            continue
        key = (name, reduction)
        if key not in robots:
            robots[key] = load_robot(robot_cfg, reduction)
        plan = load_plan(npz)
        pushes = [None] + ([args.push] if args.push is not None else [])
        for ctrl_name, ctrl in controllers.items():
            for push, loop in ((p, lp) for p in pushes for lp in args.loops):
                cfg = dict(sim_cfg, rollout=loop == "rollout")
                if push is not None:
                    cfg["push"] = {"weight_fraction": push, "duration_s": 0.1,
                                   "direction": [0, 1, 0], "at": "hold", "delay_s": 0.5}
                t0 = time.perf_counter()
                _, summary = simulate_plan(robots[key], plan, ctrl, cfg, boxes=scene_boxes(meta))
                wall = time.perf_counter() - t0
                row = {"robot": name, "experiment": meta["experiment"], "solver": args.solver,
                       "controller": ctrl_name, "push_weight_fraction": push or 0.0,
                       "upright": summary["upright"], "fallen_at_s": summary["fallen_at_s"],
                       "joint_rmse_plan": summary["joint_rmse"]["plan"],
                       "final_base_drift_m": summary["final_base_drift_m"],
                       "max_base_deviation_m": summary["max_base_deviation"],
                       "loop": summary["loop"],
                       "wall_s": wall, "real_time_factor": summary["real_time_factor"],
                       "controller_us_per_step": summary["controller_us_per_step"],
                       "qp_failures": summary["gains"].get("qp_failures")}
                rows.append(row)
                print(" ".join(f"{k}={row[k]:.4g}" if isinstance(row[k], float) else
                               f"{k}={row[k]}" for k in FIELDS), flush=True)
    out = Path(args.out)
    with out.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {len(rows)} rows to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
