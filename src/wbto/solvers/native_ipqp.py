"""The compiled twin of :func:`wbto.solvers.ipqp.solve_lq_qp` (``src/native/ipqp.cpp``): the same
QP, the same interior point, the same :class:`~wbto.solvers.ipqp.IPResult`
(tests/test_native_ipqp.py checks that both agree)."""
from __future__ import annotations

from dataclasses import asdict

import numpy as np

from ..native import load
from .ipqp import IPResult, IPSettings, LQKnot, failed_result, invalid_data


def check_shapes(knots: list[LQKnot]) -> None:
    """ValueError naming the knot and the field when the shapes of ``knots`` do not fit
    together (the compiled code reads them without bounds checks: a row block of 0 rows beside
    1 bound read past its end and crashed the process)."""
    for k, kn in enumerate(knots):
        ndx, nu, p = np.shape(kn.Q)[0], np.shape(kn.R)[0], np.size(kn.lo)
        want = {"Q": (ndx, ndx), "q": (ndx,), "R": (nu, nu), "S": (ndx, nu), "r": (nu,),
                "G_x": (p, ndx), "G_u": (p, nu), "hi": (p,), "price": (p,),
                "du_lo": (nu,), "du_hi": (nu,)}
        if kn.price2 is not None:
            want["price2"] = (p,)
        if kn.A is not None:
            nxt = np.shape(kn.A)[0]
            want.update(A=(nxt, ndx), B=(nxt, nu), c=(nxt,))
        for name, shape in want.items():
            got = np.shape(getattr(kn, name))
            if got != shape:
                raise ValueError(f"QP knot {k}: {name} has shape {got}, expected {shape} "
                                 f"(ndx {ndx}, nu {nu}, {p} rows)")


def solve_lq_qp_native(knots: list[LQKnot], settings: IPSettings | None = None) -> IPResult:
    st = settings or IPSettings()
    check_shapes(knots)
    reason = invalid_data(knots)
    if reason:  # as the NumPy reference: failed at once
        return failed_result(knots, reason)
    out = load().solve_lq_qp([vars(kn) for kn in knots], asdict(st))
    return IPResult(**out)
