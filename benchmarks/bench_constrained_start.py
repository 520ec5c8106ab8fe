"""Cold vs warm start of mode ``constrained`` on the jumps and walks (issue 8).

Usage (from the repository root, with the project's venv; RH5 needs ``WBTO_RH5_DIR``)::

    python benchmarks/bench_constrained_start.py [--out benchmarks/results/constrained_start.csv]
        [--repeats 3] [--robots talos rh5] [--experiments jump_vertical jump_forward]
        [--starts penalty nominal rollout]

Starts: ``penalty`` = the workflow's warm start (Box-FDDP with ``configs/solvers/penalty.yaml``
from its initial guess, then the constrained solve from that solution; the penalty time is
reported separately); ``nominal`` / ``rollout`` = cold start (``warm_start: none``) from
``initial_guess(desc, penalised, start)``. Each run is the workflow's own
``wbto.pipeline.solve.solve_description`` (AL start values, the restart of ``wbto.solvers.restart.solve_with_restart``).
Each run is a fresh Python process with one BLAS thread. ``iterations`` counts the stagewise-QP
iterations; a cold start adds the AL phase (``al_outer`` outer iterations, ``al_inner_iterations``
Box-FDDP iterations, ``al_time_s``, included in ``solve_time_s``). A sequence (``jump_obstacles``)
is solved segment by segment (``wbto.pipeline.sequence.solve_sequence``), times and iterations
summed. The CSV holds one row per run; stdout a
Markdown table of medians per (robot, experiment, start).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ["robot", "experiment", "start", "repeat", "status", "iterations", "solve_time_s",
          "warm_start_time_s", "warm_start_iterations", "total_time_s", "cost", "max_violation",
          "max_gap", "dual_infeasibility", "qp_iterations", "al_status", "al_outer",
          "al_inner_iterations", "al_time_s", "polish_status", "message"]
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def one_run(robot: str, experiment: str, start: str, solver_cfg_path: str | None) -> dict:
    import numpy as np  # noqa: F401

    from wbto.config import load_config
    from wbto.pipeline.generate import describe
    from wbto.pipeline.sequence import solve_sequence
    from wbto.pipeline.solve import PENALTY_CONFIG, solve_description

    robot_cfg = load_config(ROOT / "configs/robots" / f"{robot}.yaml", "robot")
    exp_cfg = load_config(ROOT / "configs/experiments" / f"{experiment}.yaml", "experiment")
    desc = describe(robot_cfg, exp_cfg)
    cfg = load_config(solver_cfg_path or ROOT / "configs/solvers/constrained.yaml", "solver")
    pen_cfg = dict(load_config(PENALTY_CONFIG, "solver"), verbose=False)
    if start == "penalty":
        cfg = dict(cfg, verbose=False, warm_start="penalty")
    else:  # cold: the penalty config's initial guess set to `start`
        cfg = dict(cfg, verbose=False, warm_start="none")
        pen_cfg["initial_guess"] = start
    row = {"robot": robot, "experiment": experiment, "start": start}
    t0 = time.perf_counter()
    # the workflow's own path (wbto.pipeline.solve): the penalty solve for the warm start, the
    # AL start values, the restart with the AL phase (wbto.solvers.restart)
    if desc.get("segments"):  # jump_obstacles: its jumps in order, as the workflow solves them
        _, _, res = solve_sequence(desc, solve_description, cfg, pen_cfg)
    else:
        _, _, res = solve_description(desc, cfg, penalty_cfg=pen_cfg)
    total = time.perf_counter() - t0
    warm = res.warm_start or {}
    row["warm_start_time_s"] = warm.get("solve_time_s", 0.0)
    row["warm_start_iterations"] = warm.get("iterations", 0)
    row["solve_time_s"] = res.timings["total"]
    row["total_time_s"] = total
    row.update(status=res.status, iterations=res.iterations, cost=res.cost,
               max_violation=res.max_violation, max_gap=res.max_gap,
               dual_infeasibility=res.dual_infeasibility, qp_iterations=res.qp_iterations,
               message=res.message[:120])
    al = getattr(res, "al_phase", None)
    if al:
        row.update(al_status=al["status"], al_outer=al["outer"],
                   al_inner_iterations=al["inner_iterations"], al_time_s=al["time_s"],
                   polish_status=al.get("polish_status", res.status))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks/results/constrained_start.csv"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--robots", nargs="+", default=["talos", "rh5"])
    ap.add_argument("--experiments", nargs="+", default=["jump_vertical", "jump_forward"])
    ap.add_argument("--starts", nargs="+", default=["penalty", "nominal", "rollout"])
    ap.add_argument("--solver-config", default=None, help="constrained settings (YAML)")
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(one_run(*args.worker, args.solver_config)))
        return 0
    env = dict(os.environ, **{v: "1" for v in THREAD_VARS})
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = []
    with out.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, FIELDS)
        writer.writeheader()
        for robot in args.robots:
            for exp in args.experiments:
                for start in args.starts:
                    for rep in range(args.repeats):
                        cmd = [sys.executable, __file__, "--worker", robot, exp, start]
                        if args.solver_config:
                            cmd += ["--solver-config", args.solver_config]
                        try:
                            p = subprocess.run(cmd, env=env, capture_output=True, text=True,
                                               timeout=args.timeout, cwd=ROOT)
                            row = json.loads(p.stdout.strip().splitlines()[-1]) \
                                if p.returncode == 0 else {
                                    "robot": robot, "experiment": exp, "start": start,
                                    "status": "error", "message": p.stderr[-200:]}
                        except subprocess.TimeoutExpired:
                            row = {"robot": robot, "experiment": exp, "start": start,
                                   "status": "timeout"}
                        row["repeat"] = rep
                        rows.append(row)
                        writer.writerow({k: row.get(k, "") for k in FIELDS})
                        fh.flush()
                        print(json.dumps(row), file=sys.stderr, flush=True)
    print("| robot | experiment | start | runs | status | iterations | solve (s) | "
          "penalty warm start (s) | total (s) | cost | violation |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    keys = sorted({(r["robot"], r["experiment"], r["start"]) for r in rows},
                  key=lambda k: (k[0], k[1], ["penalty", "nominal", "rollout"].index(k[2])
                                 if k[2] in ("penalty", "nominal", "rollout") else 9))
    for key in keys:
        rs = [r for r in rows if (r["robot"], r["experiment"], r["start"]) == key]
        ok = [r for r in rs if "solve_time_s" in r]
        if not ok:
            print(f"| {' | '.join(key)} | {len(rs)} | {rs[0]['status']} | | | | | | |")
            continue
        med = lambda f: statistics.median(float(r[f]) for r in ok)
        print(f"| {' | '.join(key)} | {len(rs)} | {'/'.join(sorted({r['status'] for r in rs}))}"
              f" | {int(med('iterations'))} | {med('solve_time_s'):.2f} | "
              f"{med('warm_start_time_s'):.2f} | {med('total_time_s'):.2f} | "
              f"{med('cost'):.8g} | {med('max_violation'):.1e} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
