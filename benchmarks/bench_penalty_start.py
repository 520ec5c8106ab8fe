"""How sensitive mode penalty (Box-FDDP) is to its start on a jump (issue 8, cold starts).

Usage (project venv)::

    python benchmarks/bench_penalty_start.py [--robot talos] [--experiment jump_vertical]
        [--runs nominal:0.1 nominal:0.2 rollout:0.1] [--out benchmarks/penalty_start.csv]

Each run ``GUESS:REG[:nocut]`` solves the penalty formulation with
``configs/solvers/penalty.yaml`` from the initial guess ``GUESS`` (``ballistic`` | ``nominal`` |
``rollout``) with ``regularization.initial`` set to ``REG``; ``nocut`` rolls every line-search
trial out in full (no early stop of rejected trials, ``BoxFDDP._cost_tail``). One row per run:
status, iterations, wall time, cost, largest gap, ``knot_evaluations`` (calls of the stages'
``calc``, all rollouts) and ``trials_cut``.
"""
from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

from wbto.config import load_config
from wbto.pipeline.generate import describe
from wbto.problems import build_problem, initial_guess
from wbto.robots import load_robot
from wbto.solvers import BoxFDDP, SolverSettings

ROOT = Path(__file__).resolve().parents[1]


def _counted(calc, calls):
    def wrapped(data, x, u):
        calls[0] += 1
        return calc(data, x, u)
    return wrapped


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="talos")
    ap.add_argument("--experiment", default="jump_vertical")
    ap.add_argument("--runs", nargs="+", default=["nominal:0.1", "nominal:0.2", "rollout:0.1"])
    ap.add_argument("--out", default=str(ROOT / "benchmarks/penalty_start.csv"))
    args = ap.parse_args(argv)
    desc = describe(load_config(ROOT / "configs/robots" / f"{args.robot}.yaml", "robot"),
                    load_config(ROOT / "configs/experiments" / f"{args.experiment}.yaml",
                                "experiment"))
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    problem = build_problem(desc, robot, roles=("cost", "penalty"))
    cfg = load_config(ROOT / "configs/solvers/penalty.yaml", "solver")
    rows = []
    calls = [0]
    for stage in problem.stages:  # count the knot evaluations of this problem's stages
        stage.calc = _counted(stage.calc, calls)
    for run in args.runs:
        guess, reg, *flags = run.split(":")
        settings = SolverSettings.from_config(dict(cfg, verbose=False))
        settings.reg_initial = float(reg)
        xs, us = initial_guess(desc, problem, guess)
        solver = BoxFDDP(problem, settings)
        if "nocut" in flags:
            solver._cost_tail = lambda: None
        calls[0] = 0
        t0 = time.perf_counter()
        res = solver.solve(xs, us)
        rows.append({"robot": args.robot, "experiment": args.experiment, "guess": guess,
                     "reg_initial": float(reg), "cut": "nocut" not in flags,
                     "status": res.status, "iterations": res.iterations,
                     "wall_time_s": round(time.perf_counter() - t0, 1), "cost": res.cost,
                     "max_gap": res.max_gap, "knot_evaluations": calls[0],
                     "trials_cut": solver.trials_cut})
        print(" ".join(f"{k}={v}" for k, v in rows[-1].items()), flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
