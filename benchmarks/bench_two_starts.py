"""Two starts per point on both sides of each feasibility boundary (issue 27's target: the same
verdict from the continuation chain and another start on at least four points on each side).

Usage (project venv; after ``make chapter5``, whose ``data/`` it reads)::

    python benchmarks/bench_two_starts.py --robots rh5 talos \
        --experiments jump_vertical jump_forward --per-side 4 \
        [--extra talos:jump_forward:0.55,0.6] [--jobs 2] [--out benchmarks/two_starts.csv]

For each robot and swept experiment it reads the boundary JSON
(``data/sweeps/{robot}/{experiment}_boundary.json``: the largest feasible value ``lo`` and the
smallest infeasible one ``hi``) and the constrained solutions of the study's points (grid,
search and bisection), and takes the ``--per-side`` decided points nearest the boundary on each
side (feasible at or below ``lo``, infeasible at or above ``hi``), plus the ``--extra`` values
(problems generated from configs/ as the boundary rule does).

Each point is then solved by the pipeline's own stage (``wbto.pipeline.solve.run``, one start
per solve: ``sweep_starts: 1``, the full ``max_iterations``) from each of two starts:

* ``chain``: the constrained plan of the nearest smaller point of the study within limits
  (else the sweep's origin), resampled (the continuation start);
* ``penalty``: the point's own penalty plan (saved by the workflow, else solved here);
* ``cold``: the penalty config's initial guess (``warm_start: none``), the issue's "cold start";
* ``limits``: the cold start of a sweep point (``warm_start: cold``,
  ``wbto.pipeline.solve.limits_penalised``): a penalty solve from the initial guess with the
  sweep's limit rows penalised (``sweep_cold_limit_weight``, ``--limit-weight``), then the SQP.

``--starts`` picks two or more of them (default: ``chain cold``).

A start the workflow already ran with a decided verdict (``warm_start.starts`` of the point's
solution JSON) is not solved again: its row says ``source: workflow``. One CSV row per start,
then a summary per boundary side: how many points have the same verdict from both starts.
Verdicts as the study's (``wbto.analysis.limits.verdict``).
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
FIELDS = ("robot", "experiment", "value", "point", "side", "start", "source", "verdict",
          "status", "iterations", "time_s", "largest_violation", "worst_kind", "loadavg_1min",
          "revision")


def study_points(robot: str, experiment: str) -> tuple:
    """(boundary JSON, {value: (npz, json, problem json)}) of the study's constrained solutions
    of one robot and sweep (grid, search and bisection points)."""
    from wbto.analysis.io import load_json
    folder = ROOT / "data" / "sweeps" / robot
    b = load_json(folder / f"{experiment}_boundary.json")
    out = {}
    for g in b["grid"]:
        sol = ROOT / "data" / "solutions" / robot / g["point"]
        out[float(g["value"])] = (sol / "constrained.npz", sol / "constrained.json",
                                  ROOT / "data" / "problems" / robot / f"{g['point']}.json")
    for s in b.get("bisection") or []:
        sol = folder / f"{experiment}_boundary" / s["point"]
        if (sol / "constrained.json").is_file():
            out.setdefault(float(s["value"]), (sol / "constrained.npz", sol / "constrained.json",
                                               sol / "problem.json"))
    return b, out


def origin_plan(robot: str, spec: dict):
    """(npz, json, problem json) of the sweep's origin point, or None."""
    o = spec.get("origin")
    if not o:
        return None
    from wbto.config import load_config
    from wbto.pipeline.sweep import point_id
    other = load_config(ROOT / "configs" / "config.yaml", "project")["sweeps"][o["sweep"]]
    point = point_id(o["sweep"], other["key"], float(o["value"]))
    sol = ROOT / "data" / "solutions" / robot / point
    return (sol / "constrained.npz", sol / "constrained.json",
            ROOT / "data" / "problems" / robot / f"{point}.json")


def recorded_starts(json_path) -> list:
    """[(start kind, verdict, iterations, status)] of the starts the workflow ran on a point:
    ``chain`` for the plan of another point (or the origin), ``penalty`` for its own plan."""
    from wbto.analysis.io import load_json
    from wbto.analysis.limits import verdict
    meta = load_json(json_path)
    ws = meta.get("warm_start") or {}
    starts = ws.get("starts")
    if not starts:
        starts = [{"start": ws.get("from") or "penalty", "verdict": verdict(meta)["verdict"],
                   "iterations": meta.get("iterations"), "status": meta.get("status")}]
    out = []
    for s in starts:
        name = s["start"]
        if name.endswith(", continued"):
            continue  # the same start, more iterations
        # (the workflow's cold start, from: cold, is this script's start `limits`)
        kind = {"penalty": "penalty", "cold": "limits"}.get(name, "chain")
        out.append((kind, s["verdict"],
                    s.get("iterations"), s.get("status")))
    return out


def solve_one(task: dict) -> dict:
    """Solve one point from one start with the pipeline's stage; the row of the CSV."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from wbto.analysis.limits import verdict
    from wbto.config import load_config
    from wbto.pipeline import solve as solve_stage
    from wbto.pipeline.io import write_json
    import yaml
    work = Path(tempfile.mkdtemp(prefix="two_starts_"))
    cfg = dict(load_config(ROOT / "configs" / "solvers" / "constrained.yaml", "solver"),
               sweep_starts=1, verbose=False)
    if task["start"] == "cold":
        cfg["warm_start"] = "none"
    elif task["start"] == "limits":
        cfg["warm_start"] = "cold"
        if task.get("limit_weight"):
            cfg["sweep_cold_limit_weight"] = task["limit_weight"]
    (work / "solver.yaml").write_text(yaml.safe_dump(cfg))
    if task.get("desc") is not None:  # a value beyond the study's points: generated here
        problem = work / "problem.json"
        write_json(problem, task["desc"])
    else:
        problem = Path(task["problem"])
    t0 = time.perf_counter()
    meta = solve_stage.run(
        problem, work / "solver.yaml", work / "constrained.npz", work / "constrained.json",
        warm_start_cfg_path=ROOT / "configs" / "solvers" / "penalty.yaml",
        warm_start_solution=task.get("penalty") if task["start"] == "penalty" else None,
        warm_start_neighbours=task.get("neighbours") if task["start"] == "chain" else None)
    v = verdict(meta)
    return dict(task["row"], source="benchmark", verdict=v["verdict"], status=v["status"],
                iterations=v["iterations"], time_s=round(time.perf_counter() - t0, 1),
                largest_violation=v["largest_violation"], worst_kind=v["worst_kind"],
                loadavg_1min=os.getloadavg()[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=["rh5", "talos"])
    ap.add_argument("--experiments", nargs="+", default=["jump_vertical", "jump_forward"])
    ap.add_argument("--per-side", type=int, default=4)
    ap.add_argument("--starts", nargs="+", default=["chain", "cold"],
                    choices=["chain", "penalty", "cold", "limits"])
    ap.add_argument("--limit-weight", type=float, default=None,
                    help="start limits: the limit rows' weight (default: constrained.yaml's)")
    ap.add_argument("--extra", nargs="*", default=[],
                    help="robot:experiment:v1,v2 values beyond the study's points")
    ap.add_argument("--jobs", type=int, default=1, help="solves in parallel (processes)")
    ap.add_argument("--dry-run", action="store_true", help="list the solves, run none")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "two_starts.csv")
    args = ap.parse_args()
    from bench_sqp_sweep import generate_point, revision
    from wbto.config import load_config
    from wbto.pipeline.sweep import point_id
    sweeps = load_config(ROOT / "configs" / "config.yaml", "project")["sweeps"]
    extra = {}
    for e in args.extra:
        robot, experiment, values = e.split(":")
        extra.setdefault((robot, experiment), []).extend(float(v) for v in values.split(","))
    rev, rows, tasks = revision(), [], []
    for robot in args.robots:
        for experiment in args.experiments:
            spec = sweeps[experiment]
            b, plans = study_points(robot, experiment)
            lo, hi = b.get("largest_feasible"), b.get("smallest_infeasible")
            from wbto.analysis.io import load_json
            from wbto.analysis.limits import verdict
            verdicts = {v: verdict(load_json(p[1]))["verdict"] for v, p in plans.items()}
            feas = sorted((v for v, d in verdicts.items() if d == "feasible"
                           and (lo is None or v <= lo + 1e-9)), reverse=True)[:args.per_side]
            infeas = sorted(v for v, d in verdicts.items() if d == "infeasible"
                            and (hi is None or v >= hi - 1e-9))[:args.per_side]
            chosen = [(v, "feasible") for v in feas] + [(v, "infeasible") for v in infeas]
            # extra values: on the side of the boundary they lie on (between: "bracket")
            chosen += [(v, "infeasible" if hi is not None and v >= hi else "feasible"
                        if lo is not None and v <= lo else "bracket")
                       for v in extra.get((robot, experiment), []) if v not in plans]
            origin = origin_plan(robot, spec)
            for value, side in sorted(chosen):
                point = point_id(experiment, spec["key"], value)
                below = sorted((v for v in plans if v < value - 1e-9), reverse=True)
                neighbours = [plans[v] for v in below] + ([origin] if origin else [])
                row = dict(robot=robot, experiment=experiment, value=value, point=point,
                           side=side, revision=rev)
                desc, penalty, problem = None, None, None
                if value in plans:
                    problem = plans[value][2]
                    pen = ROOT / "data" / "solutions" / robot / point
                    if (pen / "penalty.json").is_file():
                        penalty = (pen / "penalty.npz", pen / "penalty.json")
                    done = {k: (vd, it, st) for k, vd, it, st in recorded_starts(plans[value][1])
                            if vd != "undecided"}
                else:
                    desc, done = generate_point(robot, point), {}
                for start in args.starts:
                    r = dict(row, start=start)
                    if start in done:
                        vd, it, st = done[start]
                        rows.append(dict(r, source="workflow", verdict=vd, iterations=it,
                                         status=st))
                    else:
                        tasks.append(dict(row=r, start=start, problem=problem, desc=desc,
                                          penalty=penalty, neighbours=neighbours,
                                          limit_weight=args.limit_weight))
    print(f"{len(rows)} starts from the workflow's solutions, {len(tasks)} to solve",
          flush=True)
    for r in rows:
        print(f"  from the workflow: {r['robot']} {r['point']} ({r['side']}) from {r['start']}: "
              f"{r['verdict']} ({r['iterations']} it.)", flush=True)
    for t in tasks:
        print(f"  to solve: {t['row']['robot']} {t['row']['point']} ({t['row']['side']}) from "
              f"{t['start']}", flush=True)
    if args.dry_run:
        return
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", newline="") as fh, \
            ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        w = csv.DictWriter(fh, FIELDS)
        w.writeheader()
        w.writerows(rows)
        futures = [pool.submit(solve_one, t) for t in tasks]
        for task, future in zip(tasks, futures):  # each row written as it comes
            try:
                out = future.result()
            except Exception as err:  # one failed solve does not lose the others
                out = dict(task["row"], source="benchmark", verdict="error",
                           status=f"{type(err).__name__}: {err}"[:200])
            rows.append(out)
            w.writerow(out)
            fh.flush()
            print(f"{out['robot']} {out['point']} {out['start']}: {out['verdict']} "
                  f"({out['status']}, {out.get('iterations')} it., {out.get('time_s')} s)",
                  flush=True)
    rows.sort(key=lambda r: (r["robot"], r["experiment"], r["value"], r["start"]))
    summary = {}
    for r in rows:
        summary.setdefault((r["robot"], r["experiment"], r["value"], r["side"]), []).append(
            r["verdict"])
    sides = {}
    for (robot, exp, value, side), vs in sorted(summary.items()):
        agree = len(vs) == len(args.starts) and len(set(vs)) == 1 and vs[0] != "undecided"
        sides.setdefault((robot, exp, side), []).append(agree)
        print(f"{robot} {exp} {value:g} ({side}): {' / '.join(vs)}"
              f"{'  agree' if agree else ''}")
    for (robot, exp, side), a in sorted(sides.items()):
        print(f"{robot} {exp} {side} side: {sum(a)} of {len(a)} points with the same verdict "
              f"from the starts {', '.join(args.starts)}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
