"""Mode constrained is bit-reproducible across processes in its cold start (AL phase, stagewise
QPs) and in its infeasibility verdict (minimum-violation solve): two processes with different
hash seeds give byte-identical trajectories and iteration logs (issue 8)."""
import os
import subprocess
import sys
import textwrap

from conftest import ROOT, solve_digest

RUN = textwrap.dedent("""
    import sys
    from pathlib import Path
    sys.path.insert(0, sys.argv[1])
    from conftest import (config, describe, solve_digest, solve_velocity_limited,
                          velocity_limited_description)
    from wbto.pipeline.solve import solve_description
    if sys.argv[2] == "tight":  # joint velocity limits at 10 %: certified infeasible
        res = solve_velocity_limited(velocity_limited_description(), 0.1, Path(sys.argv[3])).result
    else:
        exp = config("experiments", "jump_vertical")
        ground, flight, touchdown, recovery = exp["phases"][:4]
        exp["phases"] = [dict(ground, duration=0.15), flight, touchdown,
                         dict(recovery, duration=0.05)]
        exp["jump"]["height"] = 0.03
        desc = describe(config("robots", "talos"), exp)
        cfg = dict(config("solvers", "constrained"), verbose=False, max_iterations=100,
                   warm_start="none", globalisation={"method": "auto"})
        _, problem, res = solve_description(desc, cfg)
    print(solve_digest(res))
""")


def run(case, seed, folder):
    env = dict(os.environ, PYTHONHASHSEED=seed)
    out = subprocess.run([sys.executable, "-c", RUN, str(ROOT / "tests"), case, str(folder)],
                         env=env, check=True, capture_output=True, text=True, cwd=ROOT)
    return out.stdout.strip().splitlines()[-1]


def test_cold_start_is_bit_reproducible_across_processes(tmp_path):
    first, second = run("cold", "0", tmp_path), run("cold", "4242", tmp_path)
    assert '"status": "converged"' in first
    assert first == second


def test_infeasibility_verdict_is_bit_reproducible_across_processes(velocity_limited_jump,
                                                                    tmp_path):
    """The first process is this one (pytest's: its own hash seed, random unless
    PYTHONHASHSEED is set; the solve is the session fixture's, after whatever ran before it),
    the second a new process with a fixed, different seed: the same function on the same
    problem (conftest.solve_velocity_limited)."""
    first = solve_digest(velocity_limited_jump(0.1).result)
    seed = "999" if os.environ.get("PYTHONHASHSEED") != "999" else "1"
    assert seed != os.environ.get("PYTHONHASHSEED")
    second = run("tight", seed, tmp_path)
    assert '"status": "infeasible"' in first
    assert first == second
