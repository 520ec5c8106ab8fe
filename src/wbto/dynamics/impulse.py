"""Impact (impulse) dynamics at a touchdown, with analytic derivatives.

With restitution ``e`` the post-impact velocity ``v+`` (nv,) and contact impulses ``Lambda``
(6 nc,) solve

    [M  J'] [ v+      ]   [ M v-     ]
    [J  0 ] [-Lambda  ] = [ -e J v-  ]

(Pinocchio ``impulseDynamics`` and ``computeImpulseDynamicsDerivatives``). The configuration does
not change across the impact. Impulses are in the sole (LOCAL) frame, N s and N m s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .contact import constraint_buffers, rigid_contact_models


@dataclass(frozen=True)
class ImpulseDynamicsModel:
    model: pin.Model
    frame_ids: tuple
    placements: tuple
    restitution: float = 0.0

    @property
    def nc(self) -> int:
        return len(self.frame_ids)

    def create_data(self) -> "ImpulseDynamicsData":
        return ImpulseDynamicsData(self)


class ImpulseDynamicsData:
    def __init__(self, m: ImpulseDynamicsModel):
        nv = m.model.nv
        self.contact_models = rigid_contact_models(m.model, m.frame_ids, m.placements, 0.0, 0.0)
        self.pin, self.contact_datas, self.settings = constraint_buffers(m.model,
                                                                         self.contact_models)
        self.v_plus = np.zeros(nv)
        self.impulses = np.zeros(6 * m.nc)
        self.dvplus_dx = np.zeros((nv, 2 * nv))
        self.dimpulse_dx = np.zeros((6 * m.nc, 2 * nv))


def impulse_dynamics(m: ImpulseDynamicsModel, d: ImpulseDynamicsData, q, v) -> None:
    """Fill ``d.v_plus`` (nv,) and ``d.impulses`` (6 nc,)."""
    d.v_plus[:] = pin.impulseDynamics(m.model, d.pin, q, v, d.contact_models, d.contact_datas,
                                      m.restitution, d.settings)
    for i, cd in enumerate(d.contact_datas):
        d.impulses[6 * i:6 * i + 6] = cd.contact_force.vector


def impulse_dynamics_diff(m: ImpulseDynamicsModel, d: ImpulseDynamicsData, q, v) -> None:
    """Fill ``dvplus_dx`` (nv, 2nv) and ``dimpulse_dx`` (6nc, 2nv)."""
    nv = m.model.nv
    # Pinocchio's impulse derivatives accumulate into work buffers of a reused Data (measured:
    # O(1) errors on the second call), so they are evaluated on fresh buffers at (q, v).
    d.pin, d.contact_datas, _ = constraint_buffers(m.model, d.contact_models)
    impulse_dynamics(m, d, q, v)
    pin.computeImpulseDynamicsDerivatives(m.model, d.pin, d.contact_models, d.contact_datas,
                                          m.restitution, d.settings)
    # Pinocchio stores the derivatives of the velocity jump v+ - v-: add the identity for v+.
    d.dvplus_dx[:, :nv] = d.pin.ddq_dq
    d.dvplus_dx[:, nv:] = d.pin.ddq_dv + np.eye(nv)
    d.dimpulse_dx[:, :nv], d.dimpulse_dx[:, nv:] = d.pin.dlambda_dq, d.pin.dlambda_dv
