"""Residuals: what is measured. A cost or a constraint decides what is done with it.

A residual maps the evaluation context of a knot to ``r`` (nr,) and its Jacobians
``Rx`` (nr, ndx) and ``Ru`` (nr, nu) in tangent coordinates.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin


@dataclass
class KnotContext:
    """What residuals may read at one knot (filled by the stage before they are evaluated).

    ``forces`` (6 nc,) are the contact wrenches (impulses at an impact knot) in the sole frames,
    ordered like ``contact_frames``; ``df_dx`` (6nc, ndx) and ``df_du`` (6nc, nu) their
    derivatives. ``pin_data`` holds frame placements (``calc``) and joint Jacobians
    (``calc_diff``) at ``q``.
    """

    model: pin.Model
    pin_data: pin.Data
    x: np.ndarray
    u: np.ndarray
    contact_frames: tuple = ()
    forces: np.ndarray = field(default_factory=lambda: np.zeros(0))
    df_dx: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    df_du: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def q(self):
        return self.x[:self.model.nq]

    @property
    def v(self):
        return self.x[self.model.nq:]

    def contact_slice(self, frame_id: int) -> slice:
        i = self.contact_frames.index(frame_id)
        return slice(6 * i, 6 * i + 6)


class Residual(ABC):
    nr: int
    ndx: int
    nu: int
    #: True when ``r`` depends on ``q`` only: ``Rx[:, nv:] = 0`` and ``Ru = 0``
    configuration_only = False
    #: (nr,) distinct tangent indices when ``r`` is a selection of ``dx``: ``Rx`` = those rows
    #: of the identity, ``Ru = 0`` (else None)
    tangent_rows = None

    @abstractmethod
    def calc(self, ctx: KnotContext) -> np.ndarray:
        """(nr,) residual value."""

    @abstractmethod
    def calc_diff(self, ctx: KnotContext) -> tuple:
        """((nr, ndx), (nr, nu)) Jacobians ``Rx``, ``Ru``."""

    def describe(self) -> dict:
        """JSON-serialisable parameters (for the problem description)."""
        return {"type": type(self).__name__}
