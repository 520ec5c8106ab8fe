"""The feasibility boundary of a sweep (chapter 5): the largest height / length of a jump that
stays within every limit, bisected between the grid points.

Per robot and swept experiment, the mode-constrained solutions of the grid points (continuation
along the sweep, :mod:`wbto.pipeline.continuation`) each get a **verdict**
(:func:`wbto.analysis.limits.verdict`):

* ``feasible``: converged, task achieved, every applied constraint kind violated by at most
  ``violation_tolerance`` (1e-6): a plan within every limit;
* ``infeasible``: the solver's status is ``infeasible``, i.e. the minimum-violation solve
  (:mod:`wbto.solvers.feasibility`) stopped at a stationary point of the violation that is still
  positive; the evidence (smallest violation, the kinds above the tolerance, the knots) is kept;
* ``undecided``: neither (e.g. ``max_iterations``, ``diverged``, a converged plan that misses its
  task, an inconclusive minimum-violation solve); the status it ended with is kept. Never called
  feasible or infeasible without that evidence.

:func:`grid_bracket` finds the largest feasible grid value and the smallest infeasible one above
it (cases ``bracketed``, ``above_grid``: every decided point feasible, the boundary lies above
the grid; ``below_grid``: none feasible; ``undecided``: no infeasible point above the largest
feasible one, or no decided point at all). :func:`bisect` halves the bracket until its width is
at most ``tolerance`` (config.yaml ``sweep_boundary.tolerance``), each midpoint solved by a
caller-given function from the last feasible plan; an undecided midpoint is stepped around (half
a tolerance below it, then again from that plan when it is feasible, then half a tolerance above
it), an undecided value beside it stops the bisection. Where the
grid does not bracket the boundary, :func:`search_below` (``below_grid``: halving the smallest
infeasible value towards 0) and :func:`search_above` (``above_grid``: steps past the largest
feasible value, doubling) go past the grid until a bracket exists, then bisect it.
:func:`confirm_upper` solves the bracket's upper end again from the feasible plan a tolerance
below it when its certificate came from farther away (a certificate is local); feasible there,
the bracket moves up. :func:`retry_undecided` solves each value still undecided once more from
the nearest feasible plan.
:func:`boundary` puts it together into the JSON of ``data/sweeps/{robot}/{experiment}_boundary
.json`` (keys: docs/sweeps.md); it holds no run times (byte-identical rebuilds).
"""
from __future__ import annotations

from ..analysis.limits import TOLERANCE, verdict

CASES = ("bracketed", "above_grid", "below_grid", "undecided")
METHODS = ("march", "bisect")
# a grid entry decided again by a later solve: the key it gets (true), else resolved_by: kind
MARKS = {"confirm": "confirmed", "retry": "retried"}


def grid_bracket(points: list) -> dict:
    """The bracket of the boundary on the grid. ``points``: ``[{value, verdict, ...}]`` (any
    order). Returns ``{case, largest_feasible_grid, smallest_infeasible_grid,
    undecided_in_bracket, infeasible_below_feasible, text}``: ``smallest_infeasible_grid`` is
    the smallest infeasible value above the largest feasible one; ``infeasible_below_feasible``
    lists infeasible values below it (the verdicts are not monotone in the value: reported, the
    largest feasible value is still the lower end)."""
    pts = sorted(points, key=lambda p: float(p["value"]))
    feas = [float(p["value"]) for p in pts if p["verdict"] == "feasible"]
    infeas = [float(p["value"]) for p in pts if p["verdict"] == "infeasible"]
    und = [float(p["value"]) for p in pts if p["verdict"] == "undecided"]
    lo = max(feas) if feas else None
    above = [v for v in infeas if lo is None or v > lo]
    hi = min(above) if above else None
    out = {"largest_feasible_grid": lo, "smallest_infeasible_grid": hi,
           "undecided_in_bracket": [], "infeasible_below_feasible":
               [v for v in infeas if lo is not None and v < lo]}
    if lo is None and hi is None:
        out.update(case="undecided", text="no grid point is decided (every solve ended "
                   "without a plan within the limits or an infeasibility certificate)")
    elif lo is None:
        out.update(case="below_grid", text=f"no grid point is feasible: the boundary lies below "
                   f"the smallest decided value {hi:g}"
                   + (f" (undecided: {', '.join(f'{v:g}' for v in und)})" if und else ""))
    elif not [v for v in infeas + und if v > lo]:
        out.update(case="above_grid", text=f"every grid point up to {lo:g} is feasible: the "
                   "boundary lies above the grid")
    elif hi is None:
        out.update(case="undecided", text=f"the points above the largest feasible value {lo:g} "
                   f"are undecided ({', '.join(f'{v:g}' for v in und if v > lo)}): no bracket")
    else:
        out.update(case="bracketed", text=f"feasible at {lo:g}, infeasible at {hi:g}",
                   undecided_in_bracket=[v for v in und if lo < v < hi])
    return out


def midpoint(lo: float, hi: float) -> float:
    """The bisection midpoint, rounded to 1e-6 (tidy point names)."""
    return round(0.5 * (float(lo) + float(hi)), 6)


def bisect(lo: float, hi: float, tolerance: float, solve, max_solves: int = 20) -> dict:
    """Bisect ``[lo, hi]`` (feasible at ``lo``, infeasible at ``hi``) until ``hi - lo <=
    tolerance``. ``solve(value, warm_from)`` solves the point at ``value`` warm-started from the
    last feasible value ``warm_from`` and returns a record with ``verdict`` (as
    :func:`verdict`). A feasible midpoint moves ``lo``, an infeasible one ``hi``. An undecided
    midpoint (a point on or next to the boundary, where the violation's minimum is nearly 0) is
    stepped around: the value half a tolerance below it is solved next (``kind: side``, from
    ``lo``); when that one is feasible, the undecided midpoint is solved again from its plan,
    half a tolerance away (``kind: retry``: a start much nearer than the one it had); when the
    midpoint is still undecided, the value half a tolerance above it follows (``kind: side``),
    so that when both sides decide, the interval between them is the tolerance wide with the
    undecided value inside it. An undecided side value stops the bisection (``stopped`` =
    ``undecided midpoint``). Returns ``{lo, hi, width, solves: [{step, value, warm_from,
    **record}], stopped}`` with ``stopped`` ``tolerance``, ``undecided midpoint`` or
    ``max_solves``."""
    if not tolerance > 0:
        raise ValueError(f"sweep_boundary.tolerance: {tolerance!r} must be > 0")
    if not lo < hi:
        raise ValueError(f"bisection needs lo < hi, got [{lo:g}, {hi:g}]")
    solves, stopped, queue = [], "tolerance", []  # queue: [(value, kind)] before the midpoints
    while hi - lo > tolerance * (1 + 1e-9):
        if len(solves) >= max_solves:
            stopped = "max_solves"
            break
        mid, kind = queue.pop(0) if queue else (midpoint(lo, hi), None)
        if kind is not None and not lo < mid < hi:
            continue  # the interval has moved past it
        rec = dict(solve(mid, lo))
        solves.append({"step": len(solves) + 1, "value": mid, "warm_from": lo,
                       **({"kind": kind} if kind else {}), **rec})
        if rec["verdict"] == "feasible":
            lo = mid
        elif rec["verdict"] == "infeasible":
            hi = mid
        elif kind == "side":
            stopped = "undecided midpoint"
            break
        elif kind is None:
            half = 0.5 * tolerance
            queue = [(round(mid - half, 6), "side"), (mid, "retry"), (round(mid + half, 6), "side")]
            continue
        if kind == "side" and queue and queue[0][1] == "retry" and rec["verdict"] != "feasible":
            queue.pop(0)  # no plan nearer the undecided midpoint than the one it had
        if kind == "retry" and rec["verdict"] != "undecided":
            queue = []  # decided from the nearer plan: the bisection goes on
    return {"lo": lo, "hi": hi, "width": round(hi - lo, 9), "solves": solves, "stopped": stopped}


def march(lo: float, step: float, solve, max_solves: int = 32) -> dict:
    """From the feasible value ``lo``, step up by ``step`` (the tolerance), each value solved
    from the plan one step below it (``solve(value, warm_from)``, ``kind: march``), until one is
    infeasible: its certificate then comes from a plan a tolerance away, the bracket ``[lo,
    hi]`` is a step wide. That end is probed once, two steps above it, from the plan at ``lo``
    (``kind: probe``); feasible there, the march goes on from the probe's value (the
    certificate was local), else it stops (``stopped``: ``tolerance``). An undecided value is
    stepped around as in :func:`bisect` (``side`` half a step below it from ``lo``, ``retry``
    of it from that plan when feasible, ``side`` half a step above it); an undecided side
    stops the march (``undecided midpoint``). A march step certified only by its other start
    (the record's ``first_start_verdict``, the verdict from the plan below, is not
    ``infeasible``: e.g. the cold start certified where the plan below ended undecided) is
    stepped around the same way: the march's certificate is the one from the plan below.
    Every certificate of the result is thus from a plan at most a step below it, and every
    feasible value was reached from the one before, so no midpoint is solved from far away (the
    bisection's confirmations). Returns the dict of :func:`bisect` (``stopped`` also
    ``max_solves``)."""
    if not step > 0:
        raise ValueError(f"sweep_boundary.tolerance: {step!r} must be > 0")
    solves, hi, stopped, queue, probed = [], None, "max_solves", [], set()

    def record(value, kind):
        rec = dict(solve(value, lo))
        solves.append({"step": len(solves) + 1, "value": value, "warm_from": lo,
                       "kind": kind, **rec})
        if kind == "march" and rec["verdict"] == "infeasible" and \
                rec.get("first_start_verdict", "infeasible") != "infeasible":
            return "undecided"  # not certified from the plan below: stepped around
        return rec["verdict"]

    while len(solves) < max_solves:
        if queue:
            value, kind = queue.pop(0)
        elif hi is not None:
            if hi in probed:
                stopped = "tolerance"
                break
            probed.add(hi)
            value, kind = round(hi + 2.0 * step, 6), "probe"
        else:
            value, kind = round(lo + step, 6), "march"
        verdict = record(value, kind)
        if verdict == "feasible":
            lo, queue = value, ([q for q in queue if q[0] > value] if kind == "side" else [])
            if kind == "probe":
                hi = None  # the end's certificate was local: march on from the probe
            continue
        if verdict == "infeasible":
            if kind == "probe":
                stopped = "tolerance"
                break
            hi, queue = value, []
            continue
        if kind == "probe":
            stopped = "tolerance"  # the end stands on its certificate
            break
        if kind == "side":
            stopped = "undecided midpoint"
            break
        if kind == "march":
            half = round(0.5 * step, 6)
            queue = [(round(value - half, 6), "side"), (value, "retry"),
                     (round(value + half, 6), "side")]
        # an undecided retry: the side above it follows (still in the queue)
    width = round(hi - lo, 9) if hi is not None else None
    return {"lo": lo, "hi": hi, "width": width, "solves": solves, "stopped": stopped}


def _probe(solve, value, warm_from, solves) -> dict:
    """Solve one point past the grid and record it in ``solves`` (``kind``: search)."""
    rec = dict(solve(value, warm_from))
    solves.append({"step": len(solves) + 1, "value": value, "warm_from": warm_from,
                   "kind": "search", **rec})
    return rec


def _then_bisect(lo, hi, tolerance, solve, max_solves, solves, stopped) -> dict:
    """Bisect ``[lo, hi]`` after the search ``solves`` (numbered on) when it found a bracket."""
    if lo is None or hi is None or stopped != "bracketed":
        width = None if hi is None else round(hi - (lo or 0.0), 9)
        return {"lo": lo, "hi": hi, "width": width, "solves": solves, "stopped": stopped}
    res = bisect(lo, hi, tolerance, solve, max_solves - len(solves))
    for s in res["solves"]:
        s["step"] += len(solves)
    res["solves"] = solves + res["solves"]
    return res


def search_below(hi: float, tolerance: float, solve, max_solves: int = 20,
                 start: float | None = None) -> dict:
    """No grid value is feasible, the smallest infeasible one is ``hi``: halve it towards 0
    until a value is feasible (then bisect between it and the infeasible value above it) or
    the infeasible value is at most ``tolerance`` (the boundary then lies in ``[0, hi]``:
    ``lo`` None, ``stopped`` = ``tolerance``). Each value is solved with ``solve(value,
    start)``: ``start`` 0.0 when the sweep has an origin (its plan at value 0), else None (no
    feasible plan to start from). ``stopped``: as :func:`bisect`, or ``undecided probe``.
    Returns the dict of :func:`bisect`, the search solves first (``kind`` search)."""
    if not tolerance > 0:
        raise ValueError(f"sweep_boundary.tolerance: {tolerance!r} must be > 0")
    solves, lo, stopped = [], None, "tolerance"
    while hi > tolerance * (1 + 1e-9):
        if len(solves) >= max_solves:
            stopped = "max_solves"
            break
        value = round(0.5 * hi, 6)
        rec = _probe(solve, value, start, solves)
        if rec["verdict"] == "feasible":
            lo, stopped = value, "bracketed"
            break
        if rec["verdict"] != "infeasible":
            stopped = "undecided probe"
            break
        hi = value
    # no feasible value down to the tolerance: _then_bisect returns [None, hi], width hi
    return _then_bisect(lo, hi, tolerance, solve, max_solves, solves, stopped)


def search_above(lo: float, step: float, tolerance: float, solve, max_solves: int = 20) -> dict:
    """Every decided grid value is feasible, the largest is ``lo``: try ``lo + step``, then
    steps doubling (``lo + 2 step``, ``lo + 4 step``, ... from the last feasible value), each
    from the last feasible plan (``solve(value, warm_from)``), until one is infeasible; then
    bisect. ``step``: the grid's last spacing. Returns the dict of :func:`bisect`, the search
    solves first (``kind`` search); ``stopped`` also ``undecided probe``."""
    if not step > 0:
        raise ValueError(f"the search step above the grid must be > 0, got {step!r}")
    solves, hi, stopped = [], None, "max_solves"
    while len(solves) < max_solves:
        value = round(lo + step, 6)
        rec = _probe(solve, value, lo, solves)
        if rec["verdict"] == "infeasible":
            hi, stopped = value, "bracketed"
            break
        if rec["verdict"] != "feasible":
            stopped = "undecided probe"
            break
        lo, step = value, 2.0 * step
    return _then_bisect(lo, hi, tolerance, solve, max_solves, solves, stopped)


def recheck_below(grid: list, solve) -> tuple:
    """(grid, solves): every grid point below the largest feasible one whose verdict is not
    ``feasible`` solved again from the plan of the nearest feasible point above it
    (``solve(value, warm_from)`` with ``warm_from`` > value). The certificate of ``infeasible``
    is a stationary point of the violation reached from the point's own starts, local; the
    plan of a feasible point above it is a start those did not try (verdicts that are not
    monotone in the value point to such a local certificate). A feasible re-solve makes the
    point feasible, a
    certified one makes an undecided point infeasible; the grid entries keep ``grid_verdict``
    (the grid solve's) and ``rechecked`` where a re-solve changed them. ``solves``: ``[{step,
    value, warm_from, kind: recheck, **record}]``."""
    feasible = sorted(float(p["value"]) for p in grid if p["verdict"] == "feasible")
    out, solves = [], []
    for e in sorted(grid, key=lambda p: float(p["value"])):
        value = float(e["value"])
        if e["verdict"] != "feasible" and feasible and value < feasible[-1]:
            above = min(v for v in feasible if v > value)
            rec = dict(solve(value, above))
            solves.append({"step": len(solves) + 1, "value": value, "warm_from": above,
                           "kind": "recheck", **rec})
            if rec["verdict"] == "feasible" or (rec["verdict"] == "infeasible"
                                                and e["verdict"] == "undecided"):
                e = dict(e, verdict=rec["verdict"], grid_verdict=e["verdict"], rechecked=True)
        out.append(e)
    return out, solves


def _start_value(entry: dict, experiment: str | None = None):
    """The value whose plan started the solve that decided ``entry`` (a bisection record:
    ``warm_from``; a grid entry: the point named by ``warm_start_from``), None when it started
    from its own penalty plan or is unknown."""
    if "warm_from" in entry:
        return entry["warm_from"]
    from .sweep import parse_point
    parsed = parse_point(str(entry.get("warm_start_from") or ""))
    if parsed is None or (experiment and parsed["experiment"] != experiment):
        return None
    return parsed["value"]


def _latest(grid: list, solves: list, decided: bool = False) -> dict:
    """{value: entry} of the grid entries, then the solves in order (the last one per value
    wins); ``decided``: only the solves whose verdict is feasible or infeasible."""
    out = {float(e["value"]): e for e in grid}
    for r in solves:
        if not decided or r["verdict"] in ("feasible", "infeasible"):
            out[float(r["value"])] = r
    return out


def confirm_upper(res: dict, grid: list, tolerance: float, solve, max_solves: int,
                  step: float, experiment: str | None = None) -> dict:
    """The upper end of a bisected bracket confirmed from the feasible plan at its lower end,
    then probed above. ``res``: the dict of :func:`bisect` (or a search), ``grid``: the grid
    entries.

    * **Confirmation**: when the certificate at ``hi`` came from a start farther than
      ``tolerance`` below it (a grid point solved from the grid point below and from its own
      penalty plan), ``hi`` is solved again from the plan at ``lo``, a tolerance away (``kind:
      confirm``): the certificate is local, and a plan that near is the start most likely to
      reach a plan within every row (measured, docs/sweeps.md: a vertical jump of 0.10 m
      certified from its penalty plan, feasible in 25 iterations from the plan at 0.09375 m).
    * **Probe**: an end that stands (certified from a plan within the tolerance below it) is
      probed once, two tolerances above it, from the plan at ``lo`` (``kind: probe``): a
      certificate can be contradicted by a feasible value above it (measured: a forward jump
      of 0.40 m certified from three starts, 0.45 m feasible from the plan at 0.3875 m).

    A feasible confirmation or probe moves the bracket up: bisected again between that value
    and the smallest infeasible value above it (or searched above it with ``step`` when there
    is none), then confirmed and probed again; an undecided one leaves the bracket on its
    certificate. Returns ``res`` with the solves appended (numbered on) and ``lo``, ``hi``,
    ``width``, ``stopped`` updated."""
    solves, probed = list(res["solves"]), set()
    while res["stopped"] == "tolerance" and res["lo"] is not None and res["hi"] is not None:
        lo, hi = res["lo"], res["hi"]
        decided = _latest(grid, solves, decided=True)
        start = _start_value(decided.get(hi, {}), experiment)
        if start is not None and 0.0 <= hi - start <= tolerance * (1 + 1e-9):
            if hi in probed:
                break  # decided from a plan within the tolerance below it, and probed above
            value, kind = round(hi + 2.0 * tolerance, 6), "probe"
            probed.add(hi)
        else:
            value, kind = hi, "confirm"
        if len(solves) >= max_solves:
            res = dict(res, stopped="max_solves")
            break
        rec = dict(solve(value, lo))
        solves.append({"step": len(solves) + 1, "value": value, "warm_from": lo,
                       "kind": kind, **rec})
        if rec["verdict"] != "feasible":
            if kind == "probe" or rec["verdict"] == "undecided":
                break
            continue  # confirmed from the plan at lo: now probed above
        above = sorted(v for v, e in decided.items()
                       if v > value and e["verdict"] == "infeasible")
        more = (bisect(value, above[0], tolerance, solve, max_solves - len(solves)) if above
                else search_above(value, step, tolerance, solve, max_solves - len(solves)))
        for r in more["solves"]:
            r["step"] = len(solves) + 1
            solves.append(r)
        res = dict(more)
    return dict(res, solves=solves)


def retry_undecided(res: dict, grid: list, tolerance: float, solve, max_solves: int) -> dict:
    """Every value of the study still undecided at the end (a grid point or a solve of
    ``res``) solved once more from the nearest feasible plan: the one below it when it lies
    within two tolerances, else the nearest one above it (``kind: retry``); a value with
    neither, or already solved from that plan, stays undecided. The bracket is not changed
    (a retry above it that is feasible is reported by its row, as a verdict not monotone in
    the value). Returns ``res`` with the solves appended (numbered on)."""
    solves = list(res["solves"])
    latest = _latest(grid, solves)
    tried = {(float(r["value"]), r.get("warm_from")) for r in solves}
    for value in sorted(v for v, e in latest.items() if e["verdict"] == "undecided"):
        feasible = sorted(v for v, e in latest.items() if e["verdict"] == "feasible")
        below = [v for v in feasible if v < value and value - v <= 2 * tolerance + 1e-12]
        above = [v for v in feasible if v > value]
        start = below[-1] if below else (above[0] if above else None)
        if start is None or (value, start) in tried:
            continue
        if len(solves) >= max_solves:
            return dict(res, solves=solves, stopped=res["stopped"])
        rec = dict(solve(value, start))
        solves.append({"step": len(solves) + 1, "value": value, "warm_from": start,
                       "kind": "retry", **rec})
        latest[value] = solves[-1]
    return dict(res, solves=solves)


def boundary(grid: list, tolerance: float, solve, meta: dict, max_solves: int = 20,
             start: float | None = None, method: str = "bisect") -> dict:
    """The boundary JSON of one robot and swept experiment. ``grid``: ``[{value, point,
    **verdict}]`` of the grid points; ``solve``: as in :func:`bisect`, with ``warm_from`` None
    for a value below every feasible one (no plan to start from); ``meta``: ``{robot,
    experiment, key}`` and anything else to keep (e.g. the violation tolerance). ``case`` is the
    grid's (:func:`grid_bracket`); ``bracketed`` is bisected, ``below_grid`` and
    ``above_grid`` are searched past the grid first (``past_grid``: below | above, the search
    solves first in ``bisection`` with ``kind`` search; ``start``: as :func:`search_below`).
    Keys: docs/sweeps.md, "The boundary
    JSON". First the grid points below a feasible one that are not feasible are re-solved
    from above (:func:`recheck_below`; ``kind`` recheck in ``bisection``, ``rechecked``).
    ``method`` (config.yaml ``sweep_boundary.method``): ``bisect`` as above, or ``march``: from
    the largest feasible grid value (whatever the grid's case, unless none is feasible) the
    values a tolerance apart are solved one after the other (:func:`march`), each from the
    plan below it, so its upper end needs no confirmation; without a feasible grid value the
    search below the grid comes first, as with ``bisect``."""
    if method not in METHODS:
        raise ValueError(f"sweep_boundary.method: '{method}' is not available (allowed: "
                         f"{list(METHODS)})")
    grid, rechecks = recheck_below(grid, solve)
    br = grid_bracket(grid)
    out = dict(meta)
    out.update({"tolerance": float(tolerance), "method": method, "case": br["case"],
                "case_text": br["text"],
                "grid": sorted(grid, key=lambda p: float(p["value"])),
                "bracket_grid": {"feasible": br["largest_feasible_grid"],
                                 "infeasible": br["smallest_infeasible_grid"]},
                "undecided_in_bracket": br["undecided_in_bracket"],
                "infeasible_below_feasible": br["infeasible_below_feasible"],
                "past_grid": None})
    lo, hi = br["largest_feasible_grid"], br["smallest_infeasible_grid"]
    values = [float(p["value"]) for p in out["grid"]]
    # the step of a search above the grid: its last spacing
    step = values[-1] - values[-2] if len(values) > 1 else (values[-1] if values else tolerance)
    marched = method == "march" and lo is not None
    if marched:
        if br["case"] == "above_grid":
            out["past_grid"] = "above"
        res = march(lo, tolerance, solve, max_solves - len(rechecks))
    elif br["case"] == "bracketed":
        res = bisect(lo, hi, tolerance, solve, max_solves)
    elif br["case"] == "below_grid":
        out["past_grid"] = "below"
        res = search_below(hi, tolerance, solve, max_solves, start)
    elif br["case"] == "above_grid":
        out["past_grid"] = "above"
        res = search_above(lo, step, tolerance, solve, max_solves)
    else:
        res = {"lo": lo, "hi": hi, "solves": [], "stopped": f"not run ({br['case']})",
               "width": round(hi - lo, 9) if lo is not None and hi is not None else None}
    if not marched:
        res = confirm_upper(res, out["grid"], tolerance, solve, max_solves - len(rechecks),
                            step, meta.get("experiment"))
    res = retry_undecided(res, out["grid"], tolerance, solve, max_solves - len(rechecks))
    lo, hi = res["lo"], res["hi"]
    if lo is not None and hi is not None:
        res["width"] = round(hi - lo, 9)
    for r in res["solves"]:
        # a grid point found feasible by a later solve (a plan within every row proves it,
        # whatever the certificates), or decided by a retry
        if r["verdict"] == "feasible" or (r.get("kind") == "retry" and
                                          r["verdict"] != "undecided"):
            out["grid"] = [dict(e, verdict=r["verdict"], grid_verdict=e.get(
                "grid_verdict", e["verdict"]), **({MARKS[r["kind"]]: True} if r.get("kind") in MARKS
                                                else {"resolved_by": r.get("kind") or
                                                      "bisection"}))
                           if float(e["value"]) == float(r["value"]) and e["verdict"] !=
                           r["verdict"] else e for e in out["grid"]]
    if lo is not None:  # every value certified infeasible below the largest feasible one
        feasible = {float(r["value"]) for r in out["grid"] + res["solves"]
                    if r["verdict"] == "feasible"}
        out["infeasible_below_feasible"] = sorted(
            {float(r["value"]) for r in out["grid"] + res["solves"]
             if r["verdict"] == "infeasible" and float(r["value"]) < lo} - feasible)
    if hi is not None and lo is None and res["stopped"] == "tolerance":
        interval = [0.0, hi]  # infeasible down to hi <= tolerance: the boundary is below it
    else:
        interval = [lo, hi] if lo is not None and hi is not None else None
    for i, rec in enumerate(res["solves"], start=len(rechecks) + 1):
        rec["step"] = i
    out.update(bisection=rechecks + res["solves"], bisection_stopped=res["stopped"],
               rechecked=[r["value"] for r in rechecks],
               largest_feasible=lo, smallest_infeasible=hi, interval=interval,
               interval_width=res["width"] if interval is not None else None,
               resolved=res["stopped"] == "tolerance")
    return out


# ------------------------------------------------------------------ the workflow stage

def grid_entries(solution_jsons, tolerance: float = TOLERANCE) -> list:
    """``[{value, point, **verdict}]`` of the constrained solution JSONs of the grid points
    (their ``sweep`` block names the point)."""
    from ..analysis.io import load_json

    out = []
    for path in solution_jsons:
        meta = load_json(path)
        sweep = meta.get("sweep") or {}
        if "value" not in sweep:
            raise ValueError(f"{path}: not the solution of a sweep point (no 'sweep' block)")
        out.append({"value": float(sweep["value"]), "point": sweep["point"],
                    **verdict(meta, tolerance)})
    return out


def run(robot_cfg_path, experiment_cfg_path, solver_cfg_path, penalty_cfg_path, spec: dict,
        grid_solutions: list, grid_problems: list, out_json, solves_dir, tolerance: float,
        max_solves: int = 20, timing_json=None, timing_dir=None,
        violation_tolerance: float = TOLERANCE, origin=None, method: str = "bisect") -> dict:
    """The stage ``sweep_boundary``: the boundary JSON of one robot and swept experiment.

    ``spec``: the sweep ``{experiment, key, values, limits}``; ``grid_solutions``: ``[(npz,
    json)]`` of the grid points' constrained solutions and ``grid_problems`` their problem
    JSONs (same order). Each bisection midpoint is generated like a grid point
    (:func:`wbto.pipeline.sweep.point_config`, its description has the ``sweep`` block) into
    ``solves_dir/{point}/problem.json`` and solved in mode constrained into
    ``solves_dir/{point}/constrained.npz/.json``, warm-started by continuation from the last
    feasible plan (grid point or midpoint); ``origin`` = (npz, json, problem json): the
    constrained plan of the sweep's origin (the sweep at value 0), the start of the search
    below the grid (None: the sweep has none); ``method``: as :func:`boundary`. Run times: ``timing_json`` (the stage) and
    ``timing_dir/{point}.json`` (each solve), never in ``out_json``."""
    import sys
    import time
    from pathlib import Path

    from ..analysis.io import load_json
    from ..config import check, load_config
    from ..provenance import provenance
    from . import solve as solve_stage
    from .generate import describe
    from .io import portable_path, write_json, write_timing
    from .sweep import point_config, point_id

    t0 = time.perf_counter()
    robot_cfg = load_config(robot_cfg_path, "robot")
    exp_cfg = load_config(experiment_cfg_path, "experiment")
    experiment, key = spec["experiment"], spec["key"]
    if len(grid_solutions) != len(grid_problems):
        raise ValueError(f"{len(grid_solutions)} grid solutions but {len(grid_problems)} "
                         "problems")
    grid = grid_entries([js for _, js in grid_solutions], violation_tolerance)
    name = load_json(grid_solutions[0][1])["robot"]["name"] if grid_solutions else "?"
    plans = {e["value"]: (npz, js, prob)
             for e, (npz, js), prob in zip(grid, grid_solutions, grid_problems)}
    for e in grid:
        print(f"[boundary] {name}/{e['point']}: {e['verdict']} ({e['status']})",
              file=sys.stderr, flush=True)
    if origin is not None:
        plans[0.0] = tuple(origin)  # the sweep at value 0 (the plan of another sweep's point)
    solves_dir = Path(solves_dir)
    timings = []

    def solve_point(value, warm_from):
        point = point_id(experiment, key, value)
        sweep = {"point": point, "experiment": experiment, "key": key, "value": float(value),
                 "limits": list(spec.get("limits", []))}
        if spec.get("origin"):
            sweep["origin"] = spec["origin"]  # as the grid points (wbto.pipeline.sweep)
        cfg = check(point_config(exp_cfg, key, value, sweep["limits"]), "experiment",
                    f"{experiment_cfg_path} with {key} = {value:g} (bisection point {point})")
        desc = describe(robot_cfg, cfg)
        desc["sweep"] = sweep
        desc["provenance"] = provenance(robot_cfg, cfg)
        folder = solves_dir / point
        folder.mkdir(parents=True, exist_ok=True)
        write_json(folder / "problem.json", desc)
        print(f"[boundary] {name}/{point}: solving (warm start: "
              + ("the plan of the sweep's origin " + str(spec.get("origin")) + ")"
                 if warm_from == 0.0 and origin is not None else
                 f"the plan at {warm_from:g})" if warm_from is not None else
                 "its own penalty plan: no feasible value below it)"),
              file=sys.stderr, flush=True)
        start = time.perf_counter()
        above = warm_from is not None and float(warm_from) > float(value)  # a recheck
        meta = solve_stage.run(
            folder / "problem.json", solver_cfg_path, folder / "constrained.npz",
            folder / "constrained.json", warm_start_cfg_path=penalty_cfg_path,
            timing_json=(Path(timing_dir) / f"{point}.json") if timing_dir else None,
            warm_start_neighbours=([plans[warm_from]] if warm_from is not None and not above
                                   else None),
            warm_start_plan=plans[warm_from] if above else None)
        rec = {"point": point, **verdict(meta, violation_tolerance)}
        starts = (meta.get("warm_start") or {}).get("starts")
        if starts:  # the verdict of the first start (the plan below), for the march
            rec["first_start_verdict"] = starts[0]["verdict"]
        timings.append({"point": point, "value": float(value),
                        "wall_s": time.perf_counter() - start,
                        "solve_time_s": meta.get("solve_time_s")})
        print(f"[boundary] {name}/{point}: {rec['verdict']} ({rec['status']}, "
              f"{rec['iterations']} iterations, {timings[-1]['wall_s']:.0f} s)",
              file=sys.stderr, flush=True)
        if rec["verdict"] == "feasible":
            plans[float(value)] = (folder / "constrained.npz", folder / "constrained.json",
                                   folder / "problem.json")
        return rec

    solves_dir.mkdir(parents=True, exist_ok=True)
    out = boundary(grid, tolerance, solve_point,
                   {"robot": name, "experiment": experiment, "key": key,
                    "leaf": key.rsplit(".", 1)[-1], "unit": "m", "origin": spec.get("origin"),
                    "violation_tolerance": float(violation_tolerance),
                    "max_solves": int(max_solves)}, max_solves,
                   start=0.0 if origin is not None else None, method=method)
    print(f"[boundary] {name}/{experiment}: {out['case']}: {out['case_text']}; largest "
          f"feasible {out['largest_feasible']}, interval {out['interval']}",
          file=sys.stderr, flush=True)
    write_json(Path(out_json), out)
    write_timing(timing_json, {"output": portable_path(out_json), "solves": timings,
                               "total_s": time.perf_counter() - t0})
    return out
