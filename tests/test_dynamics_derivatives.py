"""Contact (KKT) and impulse dynamics: analytic derivatives against finite differences."""
import numpy as np
import pinocchio as pin
import pytest

from wbto.dynamics import (ContactDynamicsModel, ImpulseDynamicsModel, MultibodyState,
                           contact_dynamics, contact_dynamics_diff, impulse_dynamics,
                           impulse_dynamics_diff)

EPS = 1e-7


def random_point(robot, seed):
    rng = np.random.default_rng(seed)
    m = robot.model
    q = pin.integrate(m, robot.q_nominal, 0.05 * rng.standard_normal(m.nv))
    v = 0.3 * rng.standard_normal(m.nv)
    u = 10.0 * rng.standard_normal(robot.nu)
    return np.concatenate([q, v]), u


def soles(robot, n):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_nominal)
    fids = tuple(f.frame_id for f in robot.feet.values())[:n]
    return fids, tuple(pin.SE3(data.oMf[f]) for f in fids)


def jacobians_fd(fun, state, x, u):
    f0 = fun(x, u)
    Jx = np.zeros((f0.size, state.ndx))
    Ju = np.zeros((f0.size, u.size))
    for i in range(state.ndx):
        e = np.zeros(state.ndx)
        e[i] = EPS
        Jx[:, i] = (fun(state.integrate(x, e), u) - f0) / EPS
    for i in range(u.size):
        e = np.zeros(u.size)
        e[i] = EPS
        Ju[:, i] = (fun(x, u + e) - f0) / EPS
    return Jx, Ju


def rel_err(A, B):
    return np.abs(A - B).max() / max(np.abs(B).max(), 1.0)


@pytest.mark.parametrize("ncontacts,alpha,beta,seed", [(2, 0.0, 100.0, 0), (2, 10.0, 50.0, 1),
                                                       (1, 0.0, 100.0, 2), (0, 0.0, 0.0, 3)])
def test_contact_dynamics_derivatives(talos, ncontacts, alpha, beta, seed):
    state = MultibodyState(talos.model)
    fids, placements = soles(talos, ncontacts)
    model = ContactDynamicsModel(talos.model, fids, placements, alpha, beta)
    x, u = random_point(talos, seed)
    nq = talos.model.nq

    def fun(x, u):
        d = model.create_data()
        contact_dynamics(model, d, x[:nq], x[nq:], u)
        return np.concatenate([d.a, d.forces])

    data = model.create_data()
    contact_dynamics(model, data, x[:nq], x[nq:], u)
    contact_dynamics_diff(model, data, x[:nq], x[nq:], u)
    Jx, Ju = jacobians_fd(fun, state, x, u)
    assert rel_err(np.vstack([data.da_dx, data.df_dx]), Jx) < 1e-5
    assert rel_err(np.vstack([data.da_du, data.df_du]), Ju) < 1e-5


def test_baumgarte_gains_act_on_the_contact(talos):
    """The velocity gain changes the accelerations when the soles move."""
    fids, placements = soles(talos, 2)
    x, u = random_point(talos, 4)
    nq = talos.model.nq
    out = []
    for beta in (0.0, 100.0):
        model = ContactDynamicsModel(talos.model, fids, placements, 0.0, beta)
        d = model.create_data()
        contact_dynamics(model, d, x[:nq], x[nq:], u)
        out.append(d.a.copy())
    assert np.abs(out[0] - out[1]).max() > 1e-3


@pytest.mark.parametrize("seed", [0, 1])
def test_impulse_dynamics_derivatives(talos, seed):
    state = MultibodyState(talos.model)
    fids, placements = soles(talos, 2)
    model = ImpulseDynamicsModel(talos.model, fids, placements, 0.0)
    x, u = random_point(talos, seed)
    nq = talos.model.nq

    def fun(x, u):
        d = model.create_data()
        impulse_dynamics(model, d, x[:nq], x[nq:])
        return np.concatenate([d.v_plus, d.impulses])

    data = model.create_data()
    for _ in range(2):  # reused buffers must give the same derivatives (regression)
        impulse_dynamics(model, data, x[:nq], x[nq:])
        impulse_dynamics_diff(model, data, x[:nq], x[nq:])
    Jx, _ = jacobians_fd(fun, state, x, u)
    assert rel_err(np.vstack([data.dvplus_dx, data.dimpulse_dx]), Jx) < 1e-5


def test_impulse_stops_the_soles(talos):
    """After a plastic impact (e = 0) the sole velocities vanish."""
    fids, placements = soles(talos, 2)
    model = ImpulseDynamicsModel(talos.model, fids, placements, 0.0)
    x, _ = random_point(talos, 5)
    nq = talos.model.nq
    d = model.create_data()
    impulse_dynamics(model, d, x[:nq], x[nq:])
    data = talos.model.createData()
    pin.forwardKinematics(talos.model, data, x[:nq], d.v_plus)
    for fid in fids:
        vel = pin.getFrameVelocity(talos.model, data, fid, pin.ReferenceFrame.LOCAL).vector
        assert np.abs(vel).max() < 1e-8
