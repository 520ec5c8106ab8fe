"""Rigid-contact (KKT) forward dynamics of a floating-base robot, with analytic derivatives.

For the set of 6D sole contacts of a phase, the joint accelerations ``a`` (nv,) and the contact
wrenches ``lambda`` (6 nc,) solve the KKT system of Gauss's principle of least constraint

    [M  J']  [ a      ]   [ S' u - b             ]
    [J  0 ]  [-lambda ] = [ -(dJ v) - beta J v    ]

with Baumgarte stabilisation (``alpha`` on the placement error, ``beta`` on the contact
velocity). Pinocchio's ``constraintDynamics`` solves it and
``computeConstraintDynamicsDerivatives`` gives its analytic derivatives. Without contacts the
dynamics are ABA with ``computeABADerivatives``. Wrenches are expressed in the sole (LOCAL) frame:
``(f_x, f_y, f_z, tau_x, tau_y, tau_z)`` acting on the robot.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin


def rigid_contact_models(model: pin.Model, frame_ids, placements, alpha: float, beta: float):
    """6D ``RigidConstraintModel`` per sole frame, its reference placement in the world."""
    models = pin.StdVec_RigidConstraintModel()
    for fid, oMref in zip(frame_ids, placements):
        frame = model.frames[fid]
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, frame.parentJoint,
                                      frame.placement, 0, oMref, pin.ReferenceFrame.LOCAL)
        gains = cm.m_baumgarte_parameters
        gains.Kp, gains.Kd = float(alpha), float(beta)
        cm.m_baumgarte_parameters = gains
        models.append(cm)
    return models


PROXIMAL_SETTINGS = (1e-12, 1e-12, 0, 1)  # accuracy, mu, max iterations of Pinocchio's solver


def constraint_buffers(model: pin.Model, contact_models):
    """(pin.Data, constraint datas, proximal settings) initialised for ``contact_models``."""
    data = model.createData()
    datas = pin.StdVec_RigidConstraintData()
    for cm in contact_models:
        datas.append(cm.createData())
    if len(contact_models):
        pin.initConstraintDynamics(model, data, contact_models, datas)
    return data, datas, pin.ProximalSettings(*PROXIMAL_SETTINGS)


@dataclass(frozen=True)
class ContactDynamicsModel:
    """Forward dynamics with the rigid contacts ``frame_ids`` (possibly none)."""

    model: pin.Model
    frame_ids: tuple
    placements: tuple  # pin.SE3 reference placement of each contact
    alpha: float = 0.0
    beta: float = 0.0

    @property
    def nc(self) -> int:
        return len(self.frame_ids)

    def create_data(self) -> "ContactDynamicsData":
        return ContactDynamicsData(self)


class ContactDynamicsData:
    def __init__(self, m: ContactDynamicsModel):
        nv, nu = m.model.nv, m.model.nv - 6
        self.contact_models = rigid_contact_models(m.model, m.frame_ids, m.placements,
                                                   m.alpha, m.beta)
        self.pin, self.contact_datas, self.settings = constraint_buffers(m.model,
                                                                         self.contact_models)
        self.tau = np.zeros(nv)
        self.a = np.zeros(nv)
        self.forces = np.zeros(6 * m.nc)  # (6 nc,)
        self.da_dx = np.zeros((nv, 2 * nv))
        self.da_du = np.zeros((nv, nu))
        self.df_dx = np.zeros((6 * m.nc, 2 * nv))
        self.df_du = np.zeros((6 * m.nc, nu))


def contact_dynamics(m: ContactDynamicsModel, d: ContactDynamicsData, q, v, u) -> None:
    """Fill ``d.a`` (nv,) and ``d.forces`` (6 nc,)."""
    d.tau[6:] = u
    if m.nc:
        d.a[:] = pin.constraintDynamics(m.model, d.pin, q, v, d.tau, d.contact_models,
                                        d.contact_datas, d.settings)
        for i, cd in enumerate(d.contact_datas):
            d.forces[6 * i:6 * i + 6] = cd.contact_force.vector
    else:
        d.a[:] = pin.aba(m.model, d.pin, q, v, d.tau)


def contact_dynamics_diff(m: ContactDynamicsModel, d: ContactDynamicsData, q, v, u) -> None:
    """Fill ``da_dx`` (nv, 2nv), ``da_du`` (nv, nu), ``df_dx`` (6nc, 2nv), ``df_du`` (6nc, nu).

    ``contact_dynamics`` must have been called at the same point.
    """
    nv = m.model.nv
    if m.nc:
        ddq_dq, ddq_dv, ddq_dtau, dl_dq, dl_dv, dl_dtau = pin.computeConstraintDynamicsDerivatives(
            m.model, d.pin, d.contact_models, d.contact_datas, d.settings)
        d.da_dx[:, :nv], d.da_dx[:, nv:] = ddq_dq, ddq_dv
        d.da_du[:] = ddq_dtau[:, 6:]
        d.df_dx[:, :nv], d.df_dx[:, nv:] = dl_dq, dl_dv
        d.df_du[:] = dl_dtau[:, 6:]
    else:
        pin.computeABADerivatives(m.model, d.pin, q, v, d.tau)
        d.da_dx[:, :nv], d.da_dx[:, nv:] = d.pin.ddq_dq, d.pin.ddq_dv
        minv = np.array(d.pin.Minv)
        minv = np.triu(minv) + np.triu(minv, 1).T
        d.da_du[:] = minv[:, 6:]
