"""Interpolate a plan (knots ``t``, ``xs``, ``us``, ``K``) to the simulation rate.

States are splined with :class:`scipy.interpolate.CubicSpline` piecewise between impulses: an
impulse knot (``knot_kind == 'impulse'``) has the same time as the next knot, the state before it
is the pre-impulse state and the next knot the post-impulse one (same ``q``, jumped ``v``). The
trajectory is cut there into segments that are splined separately; at the impulse time itself the
post-impulse segment is used. The base quaternion is splined component-wise (after fixing the sign
of consecutive knots) and renormalised.

Controls and gains live on the intervals ``[t[k], t[k+1])`` of the non-impulse knots (impulse
knots carry zero torques and are dropped): ``controls='cubic'`` splines them through the knot
times, ``'pchip'`` with the shape-preserving cubic (no overshoot where the torques jump, e.g. at a
take-off resolved in 1 ms knots: the ``cubic`` spline rang there, measured, docs/validation.md),
``'linear'`` interpolates linearly, ``'zoh'`` holds each over its interval (the planner's own
discretisation). After
the last knot the reference can be held for ``hold_s`` seconds: last configuration, zero
velocity, last torques and gains.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator

TIME_EPS = 1e-9


@dataclass
class Reference:
    """A reference trajectory sampled at a fixed rate."""

    t: np.ndarray  # (M,)
    q: np.ndarray  # (M, nq) Pinocchio configuration
    v: np.ndarray  # (M, nv)
    u: np.ndarray  # (M, nu) feed-forward torques
    K: np.ndarray | None  # (M, nu, 2 nv) feedback gains, or None
    in_plan: np.ndarray  # (M,) bool, False during the hold after the plan
    dt: float
    a: np.ndarray | None = None  # (M, nv) derivative of the velocity spline (0 in the hold)

    def __len__(self) -> int:
        return len(self.t)


def state_split(nx: int) -> tuple:
    """(nq, nv) of a floating-base state of size ``nx = nq + nv`` with ``nv = nq - 1``."""
    if (nx + 1) % 2:
        raise ValueError(f"state size {nx} is not nq + (nq - 1)")
    nq = (nx + 1) // 2
    return nq, nq - 1


def segments(t: np.ndarray, knot_kind=None) -> list:
    """Lists of knot indices, cut after every impulse knot or repeated time stamp."""
    t = np.asarray(t, float)
    n = len(t)
    kinds = [str(k) for k in knot_kind] if knot_kind is not None else []
    cuts = set()
    for k in range(n - 1):
        impulse = k < len(kinds) and kinds[k] == "impulse"
        if impulse or t[k + 1] - t[k] <= TIME_EPS:
            if abs(t[k + 1] - t[k]) > TIME_EPS:
                raise ValueError(f"impulse knot {k} at t={t[k]} does not share the next time")
            cuts.add(k)
        elif t[k + 1] < t[k]:
            raise ValueError(f"knot times decrease at knot {k}")
    out, start = [], 0
    for k in sorted(cuts):
        out.append(list(range(start, k + 1)))
        start = k + 1
    out.append(list(range(start, n)))
    return out


def _spline(times: np.ndarray, values: np.ndarray, query: np.ndarray) -> np.ndarray:
    if len(times) == 1:
        return np.repeat(values[:1], len(query), axis=0)
    return CubicSpline(times, values, axis=0)(query)


def _continuous_quaternions(quats: np.ndarray) -> np.ndarray:
    quats = np.array(quats, float)
    for i in range(1, len(quats)):
        if quats[i] @ quats[i - 1] < 0.0:
            quats[i] = -quats[i]
    return quats


def _interpolate_states(t, xs, nq, query, kinds) -> tuple:
    q_out = np.zeros((len(query), nq))
    v_out = np.zeros((len(query), xs.shape[1] - nq))
    a_out = np.zeros_like(v_out)
    segs = segments(t, kinds)
    starts = np.array([t[s[0]] for s in segs])
    which = np.searchsorted(starts, query + TIME_EPS, side="right") - 1
    which = np.clip(which, 0, len(segs) - 1)
    for i, seg in enumerate(segs):
        sel = which == i
        if not np.any(sel):
            continue
        ts, x = t[seg], xs[seg]
        q = np.array(x[:, :nq])
        q[:, 3:7] = _continuous_quaternions(q[:, 3:7])
        qi = _spline(ts, q, query[sel])
        qi[:, 3:7] /= np.linalg.norm(qi[:, 3:7], axis=1, keepdims=True)
        q_out[sel] = qi
        v_out[sel] = _spline(ts, x[:, nq:], query[sel])
        if len(ts) > 1:
            a_out[sel] = CubicSpline(ts, x[:, nq:], axis=0)(query[sel], 1)
    return q_out, v_out, a_out



def _interpolate_controls(times, values, query, method) -> np.ndarray:
    """Controls known at ``times`` (strictly increasing), held after the last one."""
    flat = values.reshape(len(values), -1)
    if method == "zoh":
        idx = np.clip(np.searchsorted(times, query + TIME_EPS, side="right") - 1, 0, len(times) - 1)
        out = flat[idx]
    elif method == "cubic":
        inside = np.clip(query, times[0], times[-1])
        out = _spline(times, flat, inside)
    elif method == "pchip":
        inside = np.clip(query, times[0], times[-1])
        out = PchipInterpolator(times, flat, axis=0)(inside) if len(times) > 1 else \
            np.repeat(flat[:1], len(query), axis=0)
    elif method == "linear":
        out = np.stack([np.interp(query, times, col) for col in flat.T], axis=1)
    else:
        raise ValueError(f"controls: unknown interpolation '{method}' (pchip, cubic, linear or "
                         "zoh)")
    return out.reshape((len(query),) + values.shape[1:])


def knot_accelerations(t: np.ndarray, xs: np.ndarray, nq: int, kinds: list,
                       query: np.ndarray) -> np.ndarray:
    """(M, nv) the plan's own accelerations ``(v[k+1] - v[k]) / (t[k+1] - t[k])`` of the running
    knot ``k`` whose interval holds each query time (the solver's integrator keeps them constant
    over the knot); impulse knots (zero duration) are skipped, after the last knot: 0."""
    v = np.asarray(xs, float)[:, nq:]
    run = np.array([k for k in range(len(t) - 1) if kinds[k] != "impulse"], dtype=int)
    acc = (v[run + 1] - v[run]) / (t[run + 1] - t[run])[:, None]
    idx = np.searchsorted(t[run], query + TIME_EPS, side="right") - 1
    out = acc[np.clip(idx, 0, len(run) - 1)]
    out[query > t[-1] - TIME_EPS] = 0.0
    return out


def running_knot_at(plan: dict, times: np.ndarray) -> np.ndarray:
    """(M,) index of the running knot whose interval ``[t_i, t_i+1)`` holds each time (impulse
    knots share the next knot's time and are skipped); after the last knot, the last one."""
    t = np.asarray(plan["t"], float)
    kinds = [str(k) for k in plan.get("knot_kind", ["contact"] * (len(t) - 1))]
    running = np.array([i for i, kind in enumerate(kinds) if kind != "impulse"], dtype=int)
    idx = np.searchsorted(t[running], np.asarray(times) + TIME_EPS, side="right") - 1
    return running[np.clip(idx, 0, len(running) - 1)]


def contact_schedule(plan: dict, times: np.ndarray) -> np.ndarray:
    """(M, 2) bool: planned contact of the (left, right) foot at each sample time (the flags of
    :func:`running_knot_at`)."""
    k = running_knot_at(plan, times)
    return np.stack([np.asarray(plan["in_contact_left"], bool)[k],
                     np.asarray(plan["in_contact_right"], bool)[k]], axis=1)


def first_double_support_after_step(plan: dict, times: np.ndarray):
    """Index into ``times`` of the first sample in double support that follows a sample in
    single support (the touchdown that ends a step), or None (no step)."""
    flags = contact_schedule(plan, times).sum(axis=1)
    after_single = np.flatnonzero((flags[1:] == 2) & (flags[:-1] == 1))
    return int(after_single[0]) + 1 if len(after_single) else None


ACCELERATIONS = ("spline", "knots")


def interpolate_plan(plan: dict, dt: float = 0.001, hold_s: float = 0.0,
                     controls: str = "cubic", gains: bool = True,
                     accelerations: str = "spline") -> Reference:
    """Sample ``plan`` (keys ``t``, ``xs``, ``us``, optional ``K`` and ``knot_kind``) every ``dt``.

    The samples run from ``t[0]`` to ``t[-1]`` (inclusive when it falls on the grid) and then
    ``hold_s`` seconds more holding the last reference. ``accelerations``: ``spline`` = the
    derivative of the velocity spline, ``knots`` = :func:`knot_accelerations`.
    """
    if accelerations not in ACCELERATIONS:
        raise ValueError(f"accelerations: '{accelerations}' not in {list(ACCELERATIONS)}")
    t = np.asarray(plan["t"], float)
    xs = np.asarray(plan["xs"], float)
    us = np.asarray(plan["us"], float)
    n = len(t) - 1
    if xs.shape[0] != n + 1 or us.shape[0] != n:
        raise ValueError(f"plan sizes: t {t.shape}, xs {xs.shape}, us {us.shape}")
    kinds = plan.get("knot_kind")
    kinds = [str(k) for k in kinds] if kinds is not None else ["contact"] * n
    nq, nv = state_split(xs.shape[1])

    duration = t[-1] - t[0]
    m_plan = int(np.floor(duration / dt + 1e-6)) + 1
    m_hold = int(np.floor(hold_s / dt + 1e-6))
    query = t[0] + dt * np.arange(m_plan)

    q, v, a = _interpolate_states(t, xs, nq, query, kinds)
    if accelerations == "knots":
        a = knot_accelerations(t, xs, nq, kinds, query)

    ctrl_knots = np.array([k for k in range(n) if kinds[k] != "impulse"], dtype=int)
    if len(ctrl_knots) == 0:
        raise ValueError("plan has no non-impulse knots")
    u = _interpolate_controls(t[ctrl_knots], us[ctrl_knots], query, controls)
    K = None
    if gains and plan.get("K") is not None:
        K = _interpolate_controls(t[ctrl_knots], np.asarray(plan["K"], float)[ctrl_knots], query,
                                  controls)

    if m_hold:
        hold_t = query[-1] + dt * np.arange(1, m_hold + 1)
        query = np.concatenate([query, hold_t])
        q = np.concatenate([q, np.repeat(xs[-1:, :nq], m_hold, axis=0)])
        v = np.concatenate([v, np.zeros((m_hold, nv))])
        a = np.concatenate([a, np.zeros((m_hold, nv))])
        u = np.concatenate([u, np.repeat(us[ctrl_knots[-1:]], m_hold, axis=0)])
        if K is not None:
            K = np.concatenate([K, np.repeat(K[-1:], m_hold, axis=0)])
    in_plan = np.arange(len(query)) < m_plan
    return Reference(t=query, q=q, v=v, u=u, K=K, in_plan=in_plan, dt=float(dt), a=a)
