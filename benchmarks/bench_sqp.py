"""The whole-horizon SQP of mode constrained (wbto.solvers.sqp, issue 27) on robot problems.

Usage (project venv, the compiled core built; tests/ on the path for its problem builders)::

    python benchmarks/bench_sqp.py [--cases velocity jump short] [--scales 1.0 0.8 0.7 0.1]
        [--max-iterations 150] [--backend native] [--out benchmarks/sqp.csv]

Cases, all Talos from the ``ballistic`` guess, the compiled knots
(``wbto.problems.native.native_shooting_problem``):

- ``velocity``: the velocity-limited short jump of tests/test_infeasibility_jump.py (37 knots,
  joint velocity limits as hard rows) at each ``--scales`` factor of the limits;
- ``jump``: the catalogue's vertical jump (130 knots);
- ``short``: its short form of tests/test_native_agreement.py (29 knots).

One CSV row per solve: status, verdict, iterations, time, cost, the KKT residual reached,
the interior-point iterations and the load average (the machine may be shared).
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

FIELDS = ("case", "scale", "backend", "status", "verdict", "iterations", "time_s", "cost",
          "primal", "dual", "complementarity", "qp_iterations", "loadavg_1min")


def problems(cases, scales):
    """(case, scale, problem, xs, us) with the Python problem converted to compiled knots."""
    from conftest import config, scaled, velocity_limited_description
    from test_native_agreement import robot_config, short_experiment
    from wbto.pipeline.generate import describe
    from wbto.problems import build_problem, initial_guess
    from wbto.problems.native import native_shooting_problem
    from wbto.robots import load_robot
    exp = config("experiments", "jump_vertical")
    robot = load_robot(config("robots", "talos"), exp["reduction"])
    descs = []
    if "velocity" in cases:
        base = velocity_limited_description()
        descs += [("velocity", sc, scaled(base, sc)) for sc in scales]
    if "jump" in cases:
        descs.append(("jump", 1.0, describe(robot_config("talos"), exp)))
    if "short" in cases:
        descs.append(("short", 1.0, describe(robot_config("talos"), short_experiment(exp))))
    for case, scale, desc in descs:
        prob = build_problem(desc, robot, roles=("cost",), constraint_roles=("penalty",))
        xs, us = initial_guess(desc, prob, "ballistic")
        yield case, scale, native_shooting_problem(prob), xs, us


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["velocity", "jump", "short"],
                    choices=["velocity", "jump", "short"])
    ap.add_argument("--scales", nargs="+", type=float, default=[1.0, 0.8, 0.7, 0.1])
    ap.add_argument("--max-iterations", type=int, default=150)
    ap.add_argument("--backend", default="native", choices=["native", "python"])
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "sqp.csv")
    args = ap.parse_args()
    from wbto.solvers.sqp import SQPSettings, WholeHorizonSQP
    with open(args.out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, FIELDS)
        writer.writeheader()
        for case, scale, prob, xs, us in problems(args.cases, args.scales):
            settings = SQPSettings(max_iterations=args.max_iterations, backend=args.backend)
            t0 = time.perf_counter()
            res = WholeHorizonSQP(prob, settings).solve(xs, us)
            elapsed = time.perf_counter() - t0
            kkt = res.diagnostics["kkt"]
            row = dict(case=case, scale=scale, backend=args.backend, status=res.status,
                       verdict=res.diagnostics["verdict"]["verdict"],
                       iterations=res.iterations, time_s=round(elapsed, 3), cost=res.cost,
                       primal=kkt.get("primal"), dual=kkt.get("dual"),
                       complementarity=kkt.get("complementarity"),
                       qp_iterations=res.diagnostics["qp_iterations"],
                       loadavg_1min=os.getloadavg()[0])
            writer.writerow(row)
            fh.flush()
            print(f"{case} {scale}: {res.status} ({row['verdict']}), {res.iterations} it., "
                  f"{elapsed:.1f} s, cost {res.cost:.7f}", flush=True)


if __name__ == "__main__":
    main()
