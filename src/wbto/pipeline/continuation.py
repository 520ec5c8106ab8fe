"""Continuation along a sweep: a plan of one sweep point as the warm start of another.

The mode-constrained solve of a sweep point (``jump_vertical@height=0.2``) starts from the
constrained plan of the neighbouring smaller point of the same sweep (``...@height=0.1``)
instead of its own penalty plan, whose joint velocities exceed the (now hard) limits by several
rad/s. The horizons differ (the flight lasts ``round(2 sqrt(2 h / g) / dt)`` knots), so the
neighbour's plan is **resampled phase-wise** onto the knots of the new description
(:func:`resample`): phases are matched by name and order; within a phase the states are
interpolated on the configuration manifold at the same normalised phase time (``pin.interpolate``
for q: the free-flyer moves along SE(3), its quaternion stays unit; linear for v) and the
controls at the normalised mid-time of their knot (linear); an impulse knot maps to the impulse
knot of the same phase (zero control). The resampled plan has dynamics gaps; the AL phase of
mode constrained closes them (``globalisation: auto``).

Which plan starts a point (:func:`select_warm_start`): the nearest smaller point of the same
sweep (same experiment and key) whose constrained plan is *within limits* (converged, task
achieved, every violation <= ``tolerance``), then the sweep's ``origin`` (the point of another
sweep that is this sweep at value 0: the vertical jump of a forward sweep's height); when none
is, the point's own penalty plan
(docs/sweeps.md, "Continuation": measured, a non-converged or infeasible neighbour is a worse
start than the last feasible one).
"""
from __future__ import annotations

import numpy as np

from ..analysis.io import load_json, load_npz
from ..analysis.limits import TOLERANCE, verdict, within_limits  # noqa: F401 (re-exported)

def phases_of(desc: dict) -> list:
    """``[(name, first_knot, knots, impulse)]`` of a description, in order (checked to tile the
    knots without holes)."""
    out, nxt = [], 0
    for p in desc["phases"]:
        first, n = int(p["first_knot"]), int(p["knots"])
        if first != nxt or n < 1:
            raise ValueError(f"phase {p['name']!r}: first knot {first}, {n} knots (expected "
                             f"first knot {nxt}, at least one knot)")
        out.append((p["name"], first, n, bool(p.get("impulse"))))
        nxt = first + n
    if nxt != len(desc["knots"]):
        raise ValueError(f"the phases cover {nxt} knots, the description has "
                         f"{len(desc['knots'])}")
    return out


def _snap(s: float) -> float:
    """``s``, or the integer next to it when closer than 1e-9 (the identity maps exactly)."""
    r = round(float(s))
    return float(r) if abs(float(s) - r) < 1e-9 else float(s)


def _weights(s: float, n: int) -> tuple:
    """(i, i + 1, w): position ``s`` in [0, n] between the integer points i and i + 1."""
    s = min(max(_snap(s), 0.0), float(n))
    i = min(int(np.floor(s)), max(n - 1, 0))
    return i, min(i + 1, n), s - i


def resample(xs, us, src: dict, dst: dict, model) -> tuple:
    """The plan (xs (N_src + 1, nx), us (N_src, nu)) of description ``src`` resampled onto the
    knots of ``dst``: (xs (N_dst + 1, nx), us (N_dst, nu)) as arrays.

    ``model``: the robot's ``pin.Model`` (nq = 7 + nu for the free-flyer). The phases of both
    descriptions must have the same names in the same order and the same impulse flags
    (ValueError otherwise). Phase ``p`` of ``n`` knots holds the states ``first .. first + n``
    (the last one is the first state of the next phase); the state ``i`` of the destination phase
    sits at the normalised time ``i / n_dst`` and is interpolated between the source states at
    ``i / n_dst * n_src``; the control of knot ``i`` at ``(i + 0.5) / n_dst``, between the source
    controls at ``(i + 0.5) / n_dst * n_src - 0.5`` (clamped to the phase). Resampling a
    description onto itself returns the plan unchanged."""
    import pinocchio as pin

    xs, us = np.asarray(xs, float), np.asarray(us, float)
    ps, pd = phases_of(src), phases_of(dst)
    names_s = [(n, imp) for n, _, _, imp in ps]
    names_d = [(n, imp) for n, _, _, imp in pd]
    if names_s != names_d:
        raise ValueError(f"the phases differ: {[n for n, _ in names_s]} (warm start) vs "
                         f"{[n for n, _ in names_d]} (problem)")
    if xs.shape[0] != len(src["knots"]) + 1 or us.shape[0] != len(src["knots"]):
        raise ValueError(f"the plan has {xs.shape[0]} states and {us.shape[0]} controls, its "
                         f"description {len(src['knots'])} knots")
    nq = model.nq
    if xs.shape[1] != nq + model.nv:
        raise ValueError(f"state size {xs.shape[1]} != nq + nv = {nq + model.nv} of the model")
    n_dst = len(dst["knots"])
    out_x = np.zeros((n_dst + 1, xs.shape[1]))
    out_u = np.zeros((n_dst, us.shape[1]))

    def state(a, b, w):
        if w == 0:
            return xs[a].copy()
        q = np.array(pin.interpolate(model, xs[a, :nq], xs[b, :nq], w))
        q[3:7] /= np.linalg.norm(q[3:7])  # unit quaternion (pin.interpolate keeps it)
        v = (1 - w) * xs[a, nq:] + w * xs[b, nq:]
        return np.concatenate([q, v])

    for (_, f_s, n_s, imp), (_, f_d, n_d, _) in zip(ps, pd):
        for i in range(n_d):
            a, b, w = _weights(i / n_d * n_s, n_s)
            out_x[f_d + i] = state(f_s + a, f_s + b, w)
            if imp:
                continue  # the impulse knot has no control (zero row)
            c = min(max(_snap((i + 0.5) / n_d * n_s - 0.5), 0.0), n_s - 1.0)
            a = int(np.floor(c))
            b, w = min(a + 1, n_s - 1), c - a
            out_u[f_d + i] = (1 - w) * us[f_s + a] + w * us[f_s + b]
    out_x[n_dst] = xs[-1]
    return out_x, out_u


def same_sweep(meta: dict, desc: dict) -> bool:
    """Whether a solution belongs to the same experiment and sweep key as a description."""
    a, b = meta.get("sweep") or {}, desc.get("sweep") or {}
    return bool(a and b and a.get("experiment") == b.get("experiment")
                and a.get("key") == b.get("key")
                and meta.get("experiment") == desc.get("experiment")
                and (meta.get("robot") or {}).get("name") == desc["robot"]["name"])


def is_origin(meta: dict, desc: dict) -> bool:
    """Whether a solution is the plan of the ``origin`` of a description's sweep (the point of
    another sweep that is this sweep's experiment with its key at 0,
    :func:`wbto.pipeline.sweep.origin_point`), for the same robot."""
    origin = (desc.get("sweep") or {}).get("origin")
    return bool(origin and (meta.get("sweep") or {}).get("point") == origin
                and (meta.get("robot") or {}).get("name") == desc["robot"]["name"])


def continues(meta: dict, desc: dict) -> bool:
    """Whether a solution's plan may start a description's solve by continuation: a point of
    the same sweep (:func:`same_sweep`) or its origin (:func:`is_origin`)."""
    return same_sweep(meta, desc) or is_origin(meta, desc)


def select_warm_start(candidates: list, desc: dict, tolerance: float = TOLERANCE) -> tuple:
    """(chosen candidate or None, skipped): ``candidates`` are ``{"point", "meta", ...}`` of
    the smaller points of the sweep, nearest first, and last the sweep's origin (its value
    counts as 0); the first whose plan is feasible
    (:func:`wbto.analysis.limits.verdict`: within every limit, converged or the SQP's gap-free
    plan within every row) and of the same sweep or its origin (:func:`continues`) is chosen. ``skipped``
    lists ``{point, status, verdict, reason}`` of the ones passed over (the solution JSON records them).
    A candidate of another experiment or key raises ValueError (a wiring error)."""
    skipped = []
    for c in candidates:
        meta = c["meta"]
        if not continues(meta, desc):
            raise ValueError(f"warm start {c.get('point')}: not a point of the sweep "
                             f"{(desc.get('sweep') or {}).get('experiment')} / "
                             f"{(desc.get('sweep') or {}).get('key')} of "
                             f"{desc['robot']['name']} (its sweep: {meta.get('sweep')})")
        if meta.get("solver") != "constrained":
            raise ValueError(f"warm start {c.get('point')}: mode {meta.get('solver')}, "
                             "continuation takes constrained plans")
        value = 0.0 if is_origin(meta, desc) else float(meta["sweep"]["value"])
        if value >= float(desc["sweep"]["value"]):
            raise ValueError(f"warm start {c.get('point')}: value {value:g} is not smaller "
                             f"than {float(desc['sweep']['value']):g}")
        if verdict(meta, tolerance)["verdict"] == "feasible":
            # within every limit, or the SQP's feasible plan without a KKT point whose data
            # agree (wbto.analysis.limits.verdict): a plan within limits to start from
            return c, skipped
        skipped.append({"point": meta["sweep"]["point"], "status": meta.get("status"),
                        "verdict": verdict(meta, tolerance)["verdict"],
                        "reason": "not within limits"})
    return None, skipped


def load_neighbours(paths: list) -> list:
    """Candidates of :func:`select_warm_start` from ``[(npz, json, problem json)]``: ``{point,
    meta, npz, problem}`` (arrays and description loaded only for the chosen one)."""
    out = []
    for npz, js, prob in paths:
        meta = load_json(js)
        out.append({"point": (meta.get("sweep") or {}).get("point", str(js)), "meta": meta,
                    "npz": npz, "problem": prob, "json": js})
    return out


def continuation_warm_start(candidate: dict, desc: dict, model) -> dict:
    """The warm start ``{xs, us, meta, from}`` of ``desc`` from a chosen candidate: its plan
    resampled onto the knots of ``desc``."""
    src = candidate.get("desc") or load_json(candidate["problem"])
    if src.get("provenance", {}).get("config_sha256") != \
            candidate["meta"].get("problem_config_sha256"):
        raise ValueError(f"warm start {candidate['point']}: its problem {candidate['problem']} "
                         "is not the one its solution solved (config hash): rebuild it")
    arrays = candidate.get("arrays") or load_npz(candidate["npz"])
    xs, us = resample(arrays["xs"], arrays["us"], src, desc, model)
    return {"xs": xs, "us": us, "meta": candidate["meta"], "from": candidate["point"]}


def screened_by(skipped: list) -> str | None:
    """The nearest point passed over (``skipped`` of :func:`select_warm_start`) that is
    certified infeasible, else None: the point being solved lies above it with no plan within
    limits between them (the solve then gets the ``screening`` budgets, docs/sweeps.md)."""
    return next((s["point"] for s in skipped if s.get("verdict") == "infeasible"), None)
