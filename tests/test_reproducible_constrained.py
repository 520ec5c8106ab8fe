"""Mode constrained is bit-reproducible across processes in its cold start (AL phase, stagewise
QPs) and in its infeasibility verdict (minimum-violation solve): two processes with different
hash seeds give byte-identical trajectories and iteration logs (issue 8)."""
import os
import subprocess
import sys
import textwrap

from conftest import ROOT, solve_in_new_process

RUN = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[1])
    from conftest import config, describe, solve_digest
    from wbto.pipeline.solve import solve_description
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


def run_cold(seed):
    env = dict(os.environ, PYTHONHASHSEED=seed)
    out = subprocess.run([sys.executable, "-c", RUN, str(ROOT / "tests")], env=env,
                         check=True, capture_output=True, text=True, cwd=ROOT)
    return out.stdout.strip().splitlines()[-1]


def test_cold_start_is_bit_reproducible_across_processes():
    first, second = run_cold("0"), run_cold("4242")
    assert '"status": "converged"' in first
    assert first == second


def test_infeasibility_verdict_is_bit_reproducible_across_processes(velocity_limited_jump,
                                                                    tmp_path):
    """The joint velocity limits at 10 %: certified infeasible. The first process is the
    session fixture's solve (conftest, shared with tests/test_infeasibility_jump.py), the
    second the same function in a new process with another hash seed."""
    first = velocity_limited_jump(0.1)
    second = solve_in_new_process(0.1, tmp_path, hash_seed="999")
    assert first.hash_seed != second.hash_seed
    assert '"status": "infeasible"' in first.digest
    assert first.digest == second.digest
