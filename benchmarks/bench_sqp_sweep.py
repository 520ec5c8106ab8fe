"""The whole-horizon SQP of mode constrained (wbto.solvers.sqp) on the limit study's sweep points.

Usage (project venv, the compiled core built; the problems and penalty plans of the points built
first, e.g. ``snakemake --cores 2 data/solutions/rh5/jump_vertical@height=0.3/penalty.json``)::

    python benchmarks/bench_sqp_sweep.py --robots rh5 talos \
        --points jump_vertical@height=0.05 jump_forward@length=0.1 \
        [--restoration l1 squared] [--max-iterations 100] [--start penalty] \
        [--out benchmarks/sqp_sweep.csv]

Each point is solved from its saved penalty plan (``data/solutions/{robot}/{point}/penalty.npz``)
or, with ``--start ballistic`` (``nominal``, ``rollout``), cold from that initial guess (a second
start for the same verdict), with the rows of mode constrained (every limit hard), the compiled knots and QP, in this
process, one point after the other. One CSV row per solve: verdict, status, iterations, time,
the largest violation, the kinds and knots carrying it at an infeasible verdict, the KKT
residual reached and the load average (the machine may be shared).
"""
from __future__ import annotations

import argparse
import csv
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("robot", "point", "start", "restoration", "status", "verdict", "iterations", "time_s", "cost",
          "max_violation", "violated_kinds", "violated_knots", "primal", "dual",
          "stationarity", "rows_moved", "tightening", "qp_iterations", "loadavg_1min",
          "revision")


def revision() -> str:
    """The git revision of the checkout (``+dirty`` with uncommitted changes; the benchmark
    CSVs, which a run beside this one may be writing, do not count)."""
    import subprocess
    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout
    rev = git("rev-parse", "--short=12", "HEAD").strip() or "unknown"
    return rev + ("+dirty" if git("status", "--porcelain", "--untracked-files=no", "--", ".",
                                   ":(exclude)benchmarks/*.csv").strip()
                  else "")


def portable(path: Path) -> str:
    """``path`` relative to the checkout when inside it."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def generate_point(robot_name: str, point: str) -> dict:
    """The problem description of a sweep point not built by the workflow (e.g. RH5 h = 0.03
    m), generated as the boundary rule generates its midpoints: the experiment config of
    configs/ with the sweep's key set to the value and its limits applied."""
    from wbto.config import check, load_config
    from wbto.pipeline.generate import describe
    from wbto.pipeline.sweep import parse_point, point_config
    from wbto.provenance import provenance
    parsed = parse_point(point)
    if parsed is None:
        raise SystemExit(f"{point}: not a sweep point name (experiment@leaf=value)")
    cfgs = ROOT / "configs"
    spec = load_config(cfgs / "config.yaml", "project")["sweeps"][parsed["experiment"]]
    robot_cfg = load_config(cfgs / "robots" / f"{robot_name}.yaml", "robot")
    exp = load_config(cfgs / "experiments" / f"{parsed['experiment']}.yaml", "experiment")
    cfg = check(point_config(exp, spec["key"], parsed["value"], spec.get("limits", [])),
                "experiment", f"{point}")
    desc = describe(robot_cfg, cfg)
    desc["sweep"] = {"point": point, "experiment": parsed["experiment"], "key": spec["key"],
                     "value": parsed["value"], "limits": list(spec.get("limits", []))}
    desc["provenance"] = provenance(robot_cfg, cfg)
    print(f"{robot_name} {point}: problem generated from configs/ (not built by the workflow)",
          flush=True)
    return desc


def load_point(robot_name: str, point: str, start: str = "penalty", generate: bool = False):
    """(native problem, xs, us) of a sweep point from its problem JSON and, with ``start``
    ``penalty``, its penalty plan; else the initial guess ``start`` (ballistic | nominal |
    rollout, :func:`wbto.problems.initial_guess`) of the penalised problem, a cold start;
    ``generate``: the problem generated from configs/ even where data/ holds one."""
    from wbto.analysis.io import load_json, load_npz
    from wbto.problems import build_problem, initial_guess
    from wbto.problems.native import native_shooting_problem
    from wbto.robots import load_robot
    path = ROOT / "data" / "problems" / robot_name / f"{point}.json"
    if generate:  # from configs/, whatever data/ holds (it may be of an older revision)
        desc = generate_point(robot_name, point)
    elif not path.is_file():  # a bisection or search point of the boundary rule
        found = sorted((ROOT / "data" / "sweeps" / robot_name).glob(f"*_boundary/{point}/"
                                                                   "problem.json"))
        desc = load_json(found[0]) if found else generate_point(robot_name, point)
    else:
        desc = load_json(path)
    robot = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    prob = build_problem(desc, robot, roles=("cost",), constraint_roles=("penalty",))
    saved = ROOT / "data" / "solutions" / robot_name / point / "penalty.npz"
    if start == "penalty" and saved.is_file():
        plan = load_npz(saved)
        xs, us = list(plan["xs"]), list(plan["us"])
    elif start == "penalty":  # not built: solved here as the pipeline would
        from wbto.config import load_config
        from wbto.pipeline.solve import box_fddp
        from wbto.solvers import SolverSettings
        cfg = dict(load_config(ROOT / "configs" / "solvers" / "penalty.yaml", "solver"),
                   verbose=False)
        penalised = build_problem(desc, robot, roles=("cost", "penalty"))
        guess = initial_guess(desc, penalised, cfg.get("initial_guess", "rollout"))
        plan = box_fddp(penalised, SolverSettings.from_config(cfg)).solve(*guess)
        print(f"{robot_name} {point}: penalty plan solved here ({plan.status}, "
              f"{plan.iterations} it.)", flush=True)
        xs, us = list(plan.xs), list(plan.us)
    else:
        xs, us = initial_guess(desc, build_problem(desc, robot, roles=("cost", "penalty")),
                               start)
    us = [u if st.nu else np.zeros(0) for u, st in zip(us, prob.stages)]
    return native_shooting_problem(prob), list(xs), us


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=["talos"])
    ap.add_argument("--points", nargs="+", required=True)
    ap.add_argument("--restoration", nargs="+", default=["l1"], choices=["l1", "squared"])
    ap.add_argument("--max-iterations", type=int, default=100)
    ap.add_argument("--start", default="penalty", choices=["penalty", "ballistic", "nominal",
                                                          "rollout"],
                    help="the point's penalty plan (default) or a cold start from that guess")
    ap.add_argument("--start-from", type=Path, default=None,
                    help="an npz plan of another point with the same knots (e.g. "
                         "data/sweeps/rh5/jump_forward_boundary/jump_forward@length=0.025/"
                         "constrained.npz): a third start; the start column names it")
    ap.add_argument("--generate", action="store_true",
                    help="generate the problems from configs/ (not data/problems/)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "sqp_sweep.csv")
    args = ap.parse_args()
    from wbto.config import load_config
    from wbto.solvers.sqp import SQPSettings, WholeHorizonSQP
    # the settings of configs/solvers/constrained.yaml (as the pipeline's sweep points), with
    # this run's iteration budget and restoration (before 2026-12-24 evening: the defaults of
    # SQPSettings, which had the same values)
    # (for_description: a sweep point's settings, sweep_stop included)
    from wbto.pipeline.solve import for_description
    solver_cfg = for_description(
        load_config(ROOT / "configs" / "solvers" / "constrained.yaml", "solver"),
        {"sweep": {"point": "any"}})
    rev = revision()
    with open(args.out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, FIELDS)
        writer.writeheader()
        for robot in args.robots:
            for point in args.points:
                prob, xs, us = load_point(robot, point, args.start, args.generate)
                start = args.start
                if args.start_from is not None:
                    from wbto.analysis.io import load_npz
                    plan = load_npz(args.start_from)
                    if len(plan["xs"]) != len(xs):
                        raise SystemExit(f"{args.start_from}: {len(plan['xs'])} states, the "
                                         f"point has {len(xs)}")
                    xs = list(plan["xs"])
                    us = [u if len(ref) else np.zeros(0) for u, ref in zip(plan["us"], us)]
                    start = portable(args.start_from)
                for restoration in args.restoration:
                    settings = replace(SQPSettings.from_config(solver_cfg),
                                       max_iterations=args.max_iterations,
                                       restoration=restoration, verbose=False)
                    t0 = time.perf_counter()
                    res = WholeHorizonSQP(prob, settings).solve(xs, us)
                    elapsed = time.perf_counter() - t0
                    kkt, cert = res.diagnostics["kkt"], res.diagnostics.get("certificate")
                    rows = cert["rows"] if cert else []
                    row = dict(robot=robot, point=point, start=start,
                               restoration=restoration,
                               status=res.status, verdict=res.diagnostics["verdict"]["verdict"],
                               iterations=res.iterations, time_s=round(elapsed, 3),
                               cost=res.cost, max_violation=res.diagnostics["max_violation"],
                               violated_kinds=" ".join(sorted({r["kind"] for r in rows})),
                               violated_knots=" ".join(str(k) for k in
                                                       sorted({r["knot"] for r in rows})),
                               primal=kkt.get("primal"), dual=kkt.get("dual"),
                               stationarity=cert["stationarity"] if cert else None,
                               rows_moved=cert.get("rows_moved") if cert else None,
                               tightening=cert.get("tightening") if cert else None,
                               qp_iterations=res.diagnostics["qp_iterations"],
                               loadavg_1min=os.getloadavg()[0], revision=rev)
                    writer.writerow(row)
                    fh.flush()
                    print(f"{robot} {point} {start} {restoration}: {res.status} ({row['verdict']}), "
                          f"{res.iterations} it., {elapsed:.1f} s, max violation "
                          f"{row['max_violation']:.3g} {row['violated_kinds']}", flush=True)


if __name__ == "__main__":
    main()
