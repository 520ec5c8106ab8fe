"""Cost accumulation of a knot: the structured ``CostSum`` against the generic reference.

Usage (from the repository root, project venv)::

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_cost_sum.py \
        [--out benchmarks/cost_sum.csv] [--repeats 7] [--calls 200]

Per problem (Talos forward jump and dynamic walk, RH5's when ``WBTO_RH5_DIR`` is set; penalty
formulation, knots at the rollout of the initial guess), per knot kind (double support, single
support, flight, impulse, terminal; the first knot of each kind), interleaved in one process:
``accumulate_reference`` (every cost with its full Jacobians) and ``CostSum.accumulate`` (the
derivatives), ``Cost.value`` summed and ``CostSum.value`` (the forward pass), and the stage's
whole ``calc_diff``. Each number is the median over ``--repeats`` blocks of ``--calls`` calls
(microseconds per call); the CSV has one row per problem, knot and measure, with the ratio.
"""
from __future__ import annotations

import argparse
import csv
import os
import statistics
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from machine_info import cpu_model, package_versions

ROOT = Path(__file__).resolve().parents[1]


def _problem(robot: str, experiment: str):
    from wbto.config import load_config
    from wbto.pipeline.generate import describe
    from wbto.problems import build_problem, initial_guess
    from wbto.robots import load_robot
    desc = describe(load_config(ROOT / "configs" / "robots" / f"{robot}.yaml", "robot"),
                    load_config(ROOT / "configs" / "experiments" / f"{experiment}.yaml",
                                "experiment"))
    model = load_robot(desc["robot"]["config"], desc["robot"]["reduction"])
    problem = build_problem(desc, model, roles=("cost", "penalty"))
    xs, us = initial_guess(desc, problem, "rollout")
    return problem, xs, us


def _knots(problem):
    """{label: knot index} of the first knot of each kind (terminal: -1)."""
    out = {}
    for k, st in enumerate(problem.stages):
        if st.kind == "impulse":
            label = "impulse"
        else:
            label = {0: "flight", 1: "single_support"}.get(len(st.contact_frames),
                                                           "double_support")
        out.setdefault(label, k)
    out["terminal"] = -1
    return out


def _median_us(fn, repeats: int, calls: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(times)


def measure(robot, experiment, repeats, calls) -> list:
    from wbto.costs.sum import accumulate_reference
    problem, xs, us = _problem(robot, experiment)
    rows = []
    for label, k in _knots(problem).items():
        stage = problem.terminal if k < 0 else problem.stages[k]
        data = stage.create_data()
        if k < 0:
            stage.calc(data, xs[-1])
            stage.calc_diff(data, xs[-1])
            diff = lambda: stage.calc_diff(data, xs[-1])  # noqa: E731
            scale, nu = 1.0, 0
        else:
            stage.calc(data, xs[k], us[k])
            stage.calc_diff(data, xs[k], us[k])
            diff = lambda: stage.calc_diff(data, xs[k], us[k])  # noqa: E731
            scale, nu = (stage.dt if stage.kind == "contact" else 1.0), stage.nu
        ctx = data.ctx
        ref = SimpleNamespace(Lx=np.zeros_like(data.Lx), Lxx=np.zeros_like(data.Lxx),
                              Lu=np.zeros(nu), Luu=np.zeros((nu, nu)),
                              Lxu=np.zeros((data.Lx.shape[0], nu)))
        pairs = {
            "derivatives": (lambda: accumulate_reference(stage.costs, ctx, ref, scale, bool(nu)),
                            lambda: stage.cost_sum.accumulate(ctx, data, scale, bool(nu))),
            "value": (lambda: sum(c.value(ctx) for c in stage.costs),
                      lambda: stage.cost_sum.value(ctx)),
        }
        for measure_name, (a, b) in pairs.items():
            ta, tb = [], []
            for _ in range(repeats):  # interleaved
                ta.append(_median_us(a, 1, calls))
                tb.append(_median_us(b, 1, calls))
            ra, rb = statistics.median(ta), statistics.median(tb)
            rows.append({"robot": robot, "experiment": experiment, "knot": label,
                         "knot_index": k, "costs": len(stage.costs), "measure": measure_name,
                         "reference_us": round(ra, 2), "cost_sum_us": round(rb, 2),
                         "ratio": round(ra / rb, 3)})
        rows.append({"robot": robot, "experiment": experiment, "knot": label, "knot_index": k,
                     "costs": len(stage.costs), "measure": "calc_diff (whole stage)",
                     "reference_us": "", "cost_sum_us": round(_median_us(diff, repeats, calls), 2),
                     "ratio": ""})
        print(f"[bench] {robot}/{experiment} {label:15s} " + ", ".join(
            f"{r['measure']} {r['reference_us']} -> {r['cost_sum_us']} us" for r in rows
            if r["knot"] == label and r["robot"] == robot and r["experiment"] == experiment),
            flush=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "cost_sum.csv"))
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=200)
    a = ap.parse_args()
    problems = [("talos", "jump_forward"), ("talos", "walk_dynamic")]
    if os.environ.get("WBTO_RH5_DIR"):
        problems += [("rh5", "jump_forward"), ("rh5", "walk_dynamic")]
    rows = []
    for robot, experiment in problems:
        rows += measure(robot, experiment, a.repeats, a.calls)
    with open(a.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    info = {"cpu": cpu_model(), "loadavg_1min": os.getloadavg()[0], **package_versions()}
    Path(a.out).with_suffix(".machine.txt").write_text(
        "".join(f"{k}: {v}\n" for k, v in info.items()))
    print(f"[bench] wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
