"""The AL phase's start values of the penalty parameters of a problem's constraint rows, from the
weights its description gives the same terms in the penalty formulation (docs/solver.md, "Cold
start")."""
from __future__ import annotations

import numpy as np


def al_penalty_rows(desc: dict, problem, floor: float = 1e-12) -> list | None:
    """Start values of the AL penalty parameters per constraint row (docs/solver.md, "Cold
    start"): the weights that the penalty formulation gives the same rows, ``weight * dt *
    activation weight`` on running knots, ``weight * activation weight`` on the impulse and
    terminal knots (``floor`` where that weight is smaller, 1e-12 by default), so that the first
    AL subproblem is the penalty problem up to those rows. ``None`` when the rows do not match
    the problem's."""
    def rows(terms, scale):
        out = []
        for t in terms:
            if t["role"] != "penalty":
                continue
            act = t["activation"]
            n = len(act.get("weights") or act.get("lower") or [])
            w = act.get("weights") or [1.0] * n
            # rows without weight (e.g. the touchdown orientation): a small start value
            out += [max(float(t["weight"]) * scale * float(v), floor) for v in w]
        return np.array(out, float)

    out = [rows(k["terms"], 1.0 if k["kind"] == "impulse" else float(k["dt"]))
           for k in desc["knots"]]
    out.append(rows(desc["terminal"]["terms"], 1.0))
    models = list(problem.stages) + [problem.terminal]
    if len(out) != len(models) or any(r.shape[0] != m.nc for r, m in zip(out, models)):
        return None
    return out
