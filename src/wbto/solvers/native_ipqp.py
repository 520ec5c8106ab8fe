"""The compiled twin of :func:`wbto.solvers.ipqp.solve_lq_qp` (``src/native/ipqp.cpp``): the same
QP, the same interior point, the same :class:`~wbto.solvers.ipqp.IPResult`
(tests/test_native_ipqp.py checks that both agree)."""
from __future__ import annotations

from dataclasses import asdict

from ..native import load
from .ipqp import IPResult, IPSettings, LQKnot


def solve_lq_qp_native(knots: list[LQKnot], settings: IPSettings | None = None) -> IPResult:
    st = settings or IPSettings()
    out = load().solve_lq_qp([vars(kn) for kn in knots], asdict(st))
    return IPResult(**out)
