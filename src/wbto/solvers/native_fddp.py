"""Box-FDDP on the compiled core: the same algorithm, settings, statuses and results as
:class:`wbto.solvers.fddp.BoxFDDP` (the readable reference), run in C++ (src/native/fddp.cpp)
on a compiled problem (``wbto._native.Problem``). ``tests/test_native_agreement.py`` solves the
catalogue with both and compares status, iterations, costs and trajectories."""
from __future__ import annotations

import dataclasses
import sys

import numpy as np

from ..native import load
from .fddp import SolverResult, SolverSettings, iteration_line


class NativeBoxFDDP:
    """Solver of a compiled problem with box-bounded controls (``solve`` as BoxFDDP's)."""

    def __init__(self, native_problem, settings: SolverSettings | None = None):
        self.settings = settings or SolverSettings()
        opts = {f.name: getattr(self.settings, f.name) for f in dataclasses.fields(self.settings)
                if f.name != "backend"}
        # the iteration lines are printed here, through sys.stderr (the CLI's progress bar wraps
        # it), not by the C++ solver on file descriptor 2
        opts["verbose"] = False
        self._solver = load().BoxFDDP(native_problem, opts)
        self.problem = native_problem
        self.trials_cut = 0
        self.timings = {}

    def solve(self, xs_init=None, us_init=None, callback=None) -> SolverResult:
        xs = [] if xs_init is None else [np.asarray(x, float) for x in xs_init]
        us = [] if us_init is None else [np.asarray(u, float) for u in us_init]
        verbose = self.settings.verbose

        def each(entry):
            if verbose:
                print(iteration_line(entry), file=sys.stderr, flush=True)
            if callback is not None:
                callback(entry)
        out = self._solver.solve(xs, us, each if (verbose or callback is not None) else None)
        self.trials_cut = int(out["trials_cut"])
        self.timings = dict(out["timings"])
        return SolverResult(status=out["status"], xs=list(out["xs"]), us=list(out["us"]),
                            K=list(out["K"]), k=list(out["k"]),
                            iterations=int(out["iterations"]), cost=float(out["cost"]),
                            stop=float(out["stop"]), max_gap=float(out["max_gap"]),
                            timings=dict(out["timings"]), history=list(out["history"]),
                            message=out["message"], diagnostics=dict(out["diagnostics"]))

    def time_sweeps(self, xs, us, reg: float) -> dict:
        """Seconds of one sweep of calc, calc_diff, backward and forward at (xs, us)."""
        return dict(self._solver.time_sweeps([np.asarray(x, float) for x in xs],
                                             [np.asarray(u, float) for u in us], float(reg)))
