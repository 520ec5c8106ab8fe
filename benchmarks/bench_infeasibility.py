"""Verdicts of mode constrained on the short Talos jump with scaled joint velocity limits.

Usage (project venv)::

    python benchmarks/bench_infeasibility.py [--scales 0.1 0.6 0.7 0.8 1.0]
        [--out benchmarks/infeasibility.csv] [--globalisation none]

The short vertical jump of the tests (3 cm, 0.15 s ground, 0.05 s recovery) with the joint
velocity limits applied as hard rows and multiplied by each scale; mode constrained with its
default config (``warm_start: penalty``, at most 100 iterations, ``globalisation`` as given).
One row per scale: status, iterations, wall time, cost, the solver's violation per kind and,
when the minimum-violation solve ran, its verdict, iterations and smallest violation per kind.
"""
from __future__ import annotations

import argparse
import copy
import csv
import json
import time
from pathlib import Path

import yaml

from wbto.pipeline.generate import describe
from wbto.pipeline.solve import solve_description

ROOT = Path(__file__).resolve().parents[1]


def config(kind, name):
    return yaml.safe_load((ROOT / "configs" / kind / f"{name}.yaml").read_text())


def short_jump():
    exp = config("experiments", "jump_vertical")
    ground, flight, touchdown, recovery = exp["phases"][:4]
    exp["phases"] = [dict(ground, duration=0.15), flight, touchdown, dict(recovery, duration=0.05)]
    exp["jump"]["height"] = 0.03
    exp["applied_limits"] = ["torque", "joint_velocity"]
    exp["weights"]["joint_limit_penalty"] = 100.0
    return describe(config("robots", "talos"), exp)


def scaled(desc, scale):
    desc = copy.deepcopy(desc)
    for knot in desc["knots"]:
        for term in knot["terms"]:
            if term.get("kind") == "joint_velocity":
                act = term["activation"]
                act["lower"] = [scale * v for v in act["lower"]]
                act["upper"] = [scale * v for v in act["upper"]]
    return desc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scales", nargs="+", type=float, default=[0.1, 0.6, 0.7, 0.8, 1.0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks/infeasibility.csv"))
    ap.add_argument("--globalisation", default="none", choices=["auto", "none"])
    args = ap.parse_args(argv)
    desc = short_jump()
    cfg = dict(config("solvers", "constrained"), verbose=False, max_iterations=100,
               globalisation={"method": args.globalisation})
    rows = []
    for scale in args.scales:
        t0 = time.perf_counter()
        _, _, res = solve_description(scaled(desc, scale), cfg)
        f = getattr(res, "feasibility", None) or {}
        mv = f.get("minimum_violation", {})
        rows.append({"scale": scale, "status": res.status, "iterations": res.iterations,
                     "wall_time_s": round(time.perf_counter() - t0, 1), "cost": res.cost,
                     "max_violation": res.max_violation,
                     "violation_per_kind": json.dumps(res.violation_per_kind, sort_keys=True),
                     "verdict": f.get("verdict", ""), "mv_iterations": f.get("iterations", ""),
                     "mv_max_violation": mv.get("max_violation", ""),
                     "mv_per_kind": json.dumps(mv.get("per_kind", {}), sort_keys=True)})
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
