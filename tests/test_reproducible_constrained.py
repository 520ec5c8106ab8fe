"""Mode constrained is bit-reproducible across processes in its cold start (AL phase, stagewise
QPs) and in its infeasibility verdict (minimum-violation solve): two processes with different
hash seeds give byte-identical trajectories and iteration logs (issue 8)."""
import os
import subprocess
import sys
import textwrap

from conftest import ROOT

RUN = textwrap.dedent("""
    import hashlib, json, sys
    import numpy as np
    sys.path.insert(0, sys.argv[1])
    from conftest import config
    from wbto.pipeline.generate import describe
    from wbto.pipeline.solve import solve_description
    exp = config("experiments", "jump_vertical")
    ground, flight, touchdown, recovery = exp["phases"][:4]
    exp["phases"] = [dict(ground, duration=0.15), flight, touchdown,
                     dict(recovery, duration=0.05)]
    exp["jump"]["height"] = 0.03
    if sys.argv[2] == "tight":  # joint velocity limits at 10 %: certified infeasible
        exp["applied_limits"] = ["torque", "joint_velocity"]
        exp["weights"]["joint_limit_penalty"] = 100.0
    desc = describe(config("robots", "talos"), exp)
    if sys.argv[2] == "tight":
        for knot in desc["knots"]:
            for term in knot["terms"]:
                if term.get("kind") == "joint_velocity":
                    a = term["activation"]
                    a["lower"] = [0.1 * v for v in a["lower"]]
                    a["upper"] = [0.1 * v for v in a["upper"]]
    cfg = dict(config("solvers", "constrained"), verbose=False, max_iterations=100,
               warm_start="none" if sys.argv[2] == "cold" else "penalty",
               globalisation={"method": "auto" if sys.argv[2] == "cold" else "none"})
    _, problem, res = solve_description(desc, cfg)
    h = hashlib.sha256()
    for a in list(res.xs) + list(res.us):
        h.update(np.ascontiguousarray(a, float).tobytes())
    log = json.dumps([res.history, getattr(res, "feasibility", None) and
                      {k: v for k, v in res.feasibility.items() if k != "time_s"},
                      res.warm_start.get("al_phase")], sort_keys=True)
    print(json.dumps({"status": res.status, "cost": res.cost.hex(), "traj": h.hexdigest(),
                      "log": hashlib.sha256(log.encode()).hexdigest()}))
""")


def run(case, seed):
    env = dict(os.environ, PYTHONHASHSEED=seed)
    out = subprocess.run([sys.executable, "-c", RUN, str(ROOT / "tests"), case], env=env,
                         check=True, capture_output=True, text=True, cwd=ROOT)
    return out.stdout.strip().splitlines()[-1]


def test_cold_start_is_bit_reproducible_across_processes():
    first, second = run("cold", "0"), run("cold", "4242")
    assert '"status": "converged"' in first
    assert first == second


def test_infeasibility_verdict_is_bit_reproducible_across_processes():
    first, second = run("tight", "1"), run("tight", "999")
    assert '"status": "infeasible"' in first
    assert first == second
