"""Solver faults end as statuses with diagnostics, never as tracebacks (issue 7); mode
constrained writes the same npz whatever PYTHONHASHSEED; a failed re-solve keeps a valid
solution."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, write_short_jump
from test_solver_constrained import double_integrator
from wbto.pipeline import generate, solve
from wbto.solvers import BoxFDDP, SolverSettings
from wbto.solvers.constrained import ConstrainedFDDP, ConstrainedSettings
from wbto.solvers.lq import ConstrainedLQStage

CFG = ROOT / "configs"


class NaNDiff(ConstrainedLQStage):
    """A stage whose dynamics Jacobian turns NaN (e.g. a singular contact model)."""

    def calc_diff(self, data, x, u):
        super().calc_diff(data, x, u)
        data.Fx = np.full_like(self.A, np.nan)


class BlowUp(ConstrainedLQStage):
    """A stage whose rollout is non-finite for any control but the initial one."""

    def calc(self, data, x, u):
        super().calc(data, x, u)
        if np.any(np.abs(u - 0.0) > 1e-12):
            data.xnext = np.full_like(data.xnext, np.inf)


def problem(cls=None, knot=3):
    prob = double_integrator(N=10)
    if cls is None:
        return prob
    s = prob.stages[knot]
    bad = cls(s.A, s.B, s.c, s.Q, s.R, s.S, s.q, s.r, s.u_lower, s.u_upper, D=s.D, E=s.E,
              g_lower=s.g_lower, g_upper=s.g_upper)
    return prob.__class__(prob.x0, prob.stages[:knot] + (bad,) + prob.stages[knot + 1:],
                          prob.terminal, prob.state)


SOLVERS = {"penalty": lambda p, **kw: BoxFDDP(p, SolverSettings(verbose=False, **kw)),
           "constrained": lambda p, **kw: ConstrainedFDDP(p, ConstrainedSettings(
               verbose=False, **kw))}


@pytest.mark.parametrize("mode", SOLVERS)
def test_nan_derivatives(mode):
    res = SOLVERS[mode](problem(NaNDiff)).solve()
    assert res.status == "numerical_failure"
    d = res.diagnostics
    assert d["iteration"] == 1 and d["knot"] == 3 and d["where"] == "calc_diff"
    assert "Fx" in d["nonfinite"]


@pytest.mark.parametrize("mode", SOLVERS)
def test_nan_stop_tolerance(mode):
    res = SOLVERS[mode](problem(), stop_tolerance=float("nan")).solve()
    assert res.status == "numerical_failure" and res.iterations == 0
    assert res.diagnostics["nonfinite"] == ["settings.stop_tolerance"]


@pytest.mark.parametrize("mode", SOLVERS)
def test_nan_initial_state(mode):
    prob = problem()
    xs = prob.rollout([np.zeros(1)] * prob.horizon)
    xs[5] = np.array([np.nan, 0.0])
    res = SOLVERS[mode](prob).solve(xs, [np.zeros(1)] * prob.horizon)
    assert res.status == "numerical_failure"
    assert res.diagnostics["where"] == "initial" and res.diagnostics["knot"] == 5


@pytest.mark.parametrize("mode", SOLVERS)
def test_nonfinite_rollouts_diverge(mode):
    """Every trial rollout is non-finite: rejected steps raise the regularisation until it
    exceeds its maximum."""
    res = SOLVERS[mode](problem(BlowUp, knot=0), reg_max=1e-3).solve()
    assert res.status == "diverged"
    assert res.diagnostics["last_nonfinite_trial"]["knot"] == 0


def test_proxqp_exception(monkeypatch):
    def boom(*args, **kwargs):
        raise RuntimeError("ProxQP failed")
    monkeypatch.setattr(ConstrainedFDDP, "_proxqp", boom)
    res = SOLVERS["constrained"](problem()).solve()
    assert res.status == "numerical_failure"
    assert res.diagnostics["where"] == "stage_qp" and "ProxQP failed" in res.message


# ----- pipeline ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def short_jump(tmp_path_factory):
    """The short Talos vertical jump of tests/test_physics_check.py (problem + configs)."""
    out = tmp_path_factory.mktemp("jump")
    exp, _ = write_short_jump(out)  # penalty.yaml and constrained.yaml in `out`
    generate.run(CFG / "config.yaml", CFG / "robots/talos.yaml", exp, out / "problem.json")
    return out


def test_constrained_independent_of_hash_seed(short_jump):
    """Two processes with different PYTHONHASHSEED write byte-identical npz files."""
    code = ("import sys; from wbto.pipeline import solve; "
            "solve.run(*sys.argv[1:3], sys.argv[3] + '.npz', sys.argv[3] + '.json', "
            "warm_start_solution=(sys.argv[4] + '.npz', sys.argv[4] + '.json'))")
    d = short_jump
    solve.run(d / "problem.json", d / "penalty.yaml", d / "warm.npz", d / "warm.json")
    for seed in ("0", "1"):
        env = dict(os.environ, PYTHONHASHSEED=seed, OPENBLAS_NUM_THREADS="1")
        subprocess.run([sys.executable, "-c", code, str(d / "problem.json"),
                        str(d / "constrained.yaml"), str(d / f"seed{seed}"), str(d / "warm")],
                       check=True, env=env, capture_output=True)
    assert json.loads((d / "seed0.json").read_text())["status"] == "converged"
    assert (d / "seed0.npz").read_bytes() == (d / "seed1.npz").read_bytes()


def test_failed_solve_is_recorded_and_keeps_valid_outputs(short_jump):
    d = short_jump
    if not (d / "warm.json").exists():
        solve.run(d / "problem.json", d / "penalty.yaml", d / "warm.npz", d / "warm.json")
    valid_json, valid_npz = (d / "warm.json").read_bytes(), (d / "warm.npz").read_bytes()
    desc = json.loads((d / "problem.json").read_text())
    desc["x0"][0] = float("nan")  # same problem hash, a non-finite start
    (d / "bad.json").write_text(json.dumps(desc))
    meta = solve.run(d / "bad.json", d / "penalty.yaml", d / "warm.npz", d / "warm.json")
    assert meta["status"] == "numerical_failure" and meta["task_achieved"] is False
    assert meta["diagnostics"]["where"] == "initial"
    # the converged solution stays; the failure is written next to it, strict JSON
    assert (d / "warm.json").read_bytes() == valid_json
    assert (d / "warm.npz").read_bytes() == valid_npz
    failed = json.loads((d / "warm.failed.json").read_text(),
                        parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert failed["status"] == "numerical_failure" and "cost" in failed["nonfinite_fields"]
    assert failed["cost"] is None and failed["diagnostics"]["iteration"] == 0
    # Snakemake deletes the outputs before re-running the rule: restored from .valid/
    (d / "warm.json").unlink()
    (d / "warm.npz").unlink()
    solve.run(d / "bad.json", d / "penalty.yaml", d / "warm.npz", d / "warm.json")
    assert (d / "warm.json").read_bytes() == valid_json
    assert (d / "warm.npz").read_bytes() == valid_npz
    # without a valid predecessor the failure is the output
    solve.run(d / "bad.json", d / "penalty.yaml", d / "new.npz", d / "new.json")
    assert json.loads((d / "new.json").read_text())["status"] == "numerical_failure"


def test_all_finite_fast_path_and_overflow():
    """The finite-sum shortcut of the solvers' checks: an overflowing sum of finite entries is
    still finite, a NaN or an inf anywhere is not."""
    import numpy as np
    from wbto.solvers.faults import all_finite, check_finite, NumericalFailure
    big = np.full(4, 1e308)
    assert all_finite(big, np.ones((2, 2)))
    assert all_finite(big, -big)
    assert not all_finite(np.ones(3), np.array([1.0, np.nan]))
    assert not all_finite(np.array([np.inf]), np.array([-np.inf]))
    assert all_finite(None, np.zeros(0))
    check_finite("backward", 3, Qu=big)
    try:
        check_finite("backward", 3, Qu=np.ones(2), Quu=np.array([[np.nan]]))
    except NumericalFailure as err:
        assert err.nonfinite == ["Quu"] and "knot 3" in err.text
    else:
        raise AssertionError("NaN not reported")
