"""The wbc controller's 1 ms step: native (wbto._native) vs the Python reference (issue 26).

Usage (project venv, the compiled core built)::

    python benchmarks/bench_wbc.py [--experiment jump_vertical] [--short] [--repeats 5]
        [--out benchmarks/wbc_step.csv]

One plan per robot: ``--experiment`` (default ``jump_vertical``; ``--short``: the short jump of
tests/conftest.py, 0.15 s ground, 3 cm flight) generated and solved in mode penalty through
the pipeline stages, cached in ``benchmarks/results/wbc/{robot}/``; Talos, and RH5 when
``WBTO_RH5_DIR`` is set. Each plan is validated in MuJoCo (configs/simulation.yaml, 3 s hold)
with the wbc controller on both backends and with the pd controller on both simulation loops
(the Python step loop and mujoco.rollout, ``backend`` column ``steps`` / ``rollout``), the four
interleaved in every repeat (so that a change of the machine's load hits them alike). Per run: the
controller's own cost per step (``controller_us_per_step`` of the summary: the time of
``controller(k, q, v)`` around the call in the simulation loop, i.e. including the
Python-side call overhead) and the real-time factor of the whole loop; for the native step
also its own split (Pinocchio + building the QP, ProxQP's update, ProxQP's solve) and the mean
QP iterations. One CSV row per run; stdout: the medians per (robot, controller) and the
python / native ratio.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import sys
from pathlib import Path

import yaml

from wbto.config import load_config
from wbto.pipeline import generate, solve
from wbto.pipeline.simulate import load_plan
from wbto.robots import is_available, load_robot
import wbto.simulation.run as run
from wbto.simulation.run import simulate_plan

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from machine_info import cpu_model, package_versions  # noqa: E402

FIELDS = ["robot", "experiment", "repeat", "controller", "backend", "steps", "us_per_step",
          "real_time_factor", "wall_s", "upright", "joint_rmse_plan", "final_base_drift_m",
          "qp_failures", "mean_qp_iterations", "model_us", "qp_setup_us", "qp_solve_us",
          "loadavg_1min"]
#: (controller, backend): for pd the simulation loop (configs/simulation.yaml ``rollout``)
RUNS = (("wbc", "python"), ("wbc", "native"), ("pd", "steps"), ("pd", "rollout"))


def plan_for(robot_name: str, experiment: str, short: bool, folder: Path):
    """(robot, plan) of ``experiment`` solved in mode penalty (cached in ``folder``)."""
    folder.mkdir(parents=True, exist_ok=True)
    npz, meta_json = folder / "penalty.npz", folder / "penalty.json"
    robot_cfg_path = ROOT / "configs" / "robots" / f"{robot_name}.yaml"
    if not npz.exists():
        exp = yaml.safe_load((ROOT / "configs" / "experiments" / f"{experiment}.yaml").read_text())
        if short:  # tests/conftest.py write_short_jump
            ground, flight, touchdown, recovery = exp["phases"][:4]
            exp["jump"]["height"] = 0.03
            exp["phases"] = [dict(ground, duration=0.15), flight, touchdown,
                             dict(recovery, duration=0.05)]
        (folder / f"{experiment}.yaml").write_text(yaml.safe_dump(exp))
        solver = dict(yaml.safe_load((ROOT / "configs/solvers/penalty.yaml").read_text()),
                      verbose=False)
        (folder / "penalty.yaml").write_text(yaml.safe_dump(solver))
        generate.run(ROOT / "configs" / "config.yaml", robot_cfg_path,
                     folder / f"{experiment}.yaml", folder / "problem.json")
        solve.run(folder / "problem.json", folder / "penalty.yaml", npz, meta_json)
    meta = json.loads(meta_json.read_text())
    robot = load_robot(load_config(robot_cfg_path, "robot"), meta["robot"]["reduction"])
    return robot, load_plan(npz), meta.get("status")


_made = []


def _capture(*args, **kwargs):
    """run.make_controller, keeping the controller (its native step's time split)."""
    ctrl = _make_controller(*args, **kwargs)
    _made.append(ctrl)
    return ctrl


_make_controller = run.make_controller
run.make_controller = _capture


def split(ctrl) -> dict:
    """Native wbc: us per step in Pinocchio + building the QP, ProxQP's update, its solve."""
    step = getattr(ctrl, "_native", None)
    if step is None or not step.steps:
        return {}
    return {"mean_qp_iterations": step.qp_iterations / step.steps,
            "model_us": 1e6 * step.time_model / step.steps,
            "qp_setup_us": 1e6 * step.time_qp_setup / step.steps,
            "qp_solve_us": 1e6 * step.time_qp_solve / step.steps}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--experiment", default="jump_vertical")
    ap.add_argument("--short", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "wbc_step.csv"))
    args = ap.parse_args(argv)
    sim_cfg = load_config(ROOT / "configs" / "simulation.yaml", "simulation")
    sim_cfg["progress_interval"] = 1e9
    wbc = load_config(ROOT / "configs" / "controllers" / "wbc.yaml", "controller")
    pd = load_config(ROOT / "configs" / "controllers" / "pd.yaml", "controller")
    names = ["talos"] + (["rh5"] if os.environ.get("WBTO_RH5_DIR") else [])
    label = args.experiment + ("_short" if args.short else "")
    rows = []
    for name in names:
        robot_cfg = load_config(ROOT / "configs" / "robots" / f"{name}.yaml", "robot")
        if not is_available(robot_cfg):
            print(f"{name}: unavailable, skipped", flush=True)
            continue
        robot, plan, status = plan_for(name, args.experiment, args.short,
                                       ROOT / "benchmarks" / "results" / "wbc" / name / label)
        print(f"{name}: plan {label} ({status})", flush=True)
        for repeat in range(args.repeats):
            for kind, backend in RUNS:
                ctrl = pd if kind == "pd" else dict(wbc, backend=backend)
                cfg = dict(sim_cfg, rollout=backend == "rollout")
                _, summary = simulate_plan(robot, plan, ctrl, cfg)
                row = {"robot": name, "experiment": label, "repeat": repeat,
                       "controller": kind, "backend": backend or "",
                       "steps": round(summary["duration_s"] / summary["sim_dt"]),
                       "us_per_step": summary["controller_us_per_step"],
                       "real_time_factor": summary["real_time_factor"],
                       "wall_s": summary["wall_time_s"], "upright": summary["upright"],
                       "joint_rmse_plan": summary["joint_rmse"]["plan"],
                       "final_base_drift_m": summary["final_base_drift_m"],
                       "qp_failures": summary["gains"].get("qp_failures"),
                       "loadavg_1min": os.getloadavg()[0]}
                row.update(split(_made[-1]))
                rows.append(row)
                print(" ".join(f"{k}={row[k]:.4g}" if isinstance(row[k], float) else
                               f"{k}={row[k]}" for k in FIELDS if k in row), flush=True)
    out = Path(args.out)
    with out.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS, restval="")
        writer.writeheader()
        writer.writerows(rows)
    machine = {"cpu": cpu_model(), "nproc": os.cpu_count(), "packages": package_versions(),
               "command": " ".join(sys.argv)}
    out.with_suffix(".csv.machine.json").write_text(json.dumps(machine, indent=2) + "\n")
    print(f"wrote {len(rows)} rows to {out}\n")
    print("| robot | controller | us/step (median) | real-time factor (median) |")
    print("|---|---|---|---|")
    medians = {}
    for name in names:
        for kind, backend in RUNS:
            sel = [r for r in rows if r["robot"] == name and r["controller"] == kind
                   and r["backend"] == (backend or "")]
            if not sel:
                continue
            us = statistics.median(r["us_per_step"] for r in sel)
            rtf = statistics.median(r["real_time_factor"] for r in sel)
            medians[(name, kind, backend)] = us
            print(f"| {name} | {kind}{' ' + backend if backend else ''} | {us:.1f} | {rtf:.2f} |")
        if (name, "wbc", "native") in medians:
            ratio = medians[(name, "wbc", "python")] / medians[(name, "wbc", "native")]
            print(f"| {name} | wbc python / native | {ratio:.1f}x | |")
        rtf = {b: statistics.median(r["real_time_factor"] for r in rows if r["robot"] == name
                                    and r["controller"] == "pd" and r["backend"] == b)
               for b in ("steps", "rollout")}
        print(f"| {name} | pd rollout / steps (real-time factor) | | "
              f"{rtf['rollout'] / rtf['steps']:.1f}x |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
