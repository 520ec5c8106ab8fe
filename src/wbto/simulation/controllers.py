"""Tracking controllers for the validation stage.

``pd`` (the thesis controller): joint-space PD on joint positions and velocities plus the
planned torques as feed-forward, ``tau = u_ff + Kp (q_ref - q) + Kd (v_ref - v)``.
``feedback`` (stabilizer): the solver's Riccati gains, ``tau = u_ff + K (x ⊖ x_ref)`` with the
tangent difference in Pinocchio conventions, ``x ⊖ x_ref = (difference(q_ref, q), v - v_ref)``
(the sign convention of ``K`` in docs/data-format.md).
Gains come from the controller config (``configs/controllers/*.yaml``).

How the law reaches MuJoCo (``damping`` in the controller config). Each actuated joint has one
MuJoCo ``general`` actuator, ``force = ctrl + biasprm[1] q + biasprm[2] qdot``, clipped to the
torque limit by its forcerange (the thesis clips the total torque; with
``clip_to_torque_limits: false`` the limit is switched off).

* ``implicit`` (the default): biasprm = (0, -Kp, -Kd) and
  ``ctrl = u_ff + Kp q_ref + Kd v_ref``, so MuJoCo evaluates the PD law itself and the
  ``implicitfast`` integrator treats ``-Kd qdot`` implicitly. Computing the damping outside
  MuJoCo (explicit Euler in the damping) is unstable when ``Kd dt / I_eff > 2`` for a joint's
  effective inertia ``I_eff``: measured, the thesis robot's ankle roll in flight has
  ``Kd dt / I_eff = 2.9`` and its torque then flips between the limits at almost every 1 ms
  step.
* ``explicit`` (the former scheme, kept to reproduce it): biasprm = 0 and ``ctrl = tau`` computed
  from the measured state at the start of the step (zero-order hold over the step).

For ``feedback`` with ``implicit``, the non-positive diagonal joint-velocity entries of ``K``
(``K[i, nv + 6 + i]``, the joint's own damping) are moved into biasprm[2] at every step and the
rest of ``K (x ⊖ x_ref)`` stays in ``ctrl`` (explicit); the applied law is unchanged.
"""
from __future__ import annotations

import re

import numpy as np
import pinocchio as pin

from .interpolation import Reference


def _gain_pair(entry: dict, where: str) -> tuple:
    try:
        kp, kd = float(entry["kp"]), float(entry["kd"])
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{where}: needs kp and kd") from exc
    if kp < 0 or kd < 0 or not np.isfinite(kp + kd):
        raise ValueError(f"{where}: gains must be finite and non-negative")
    return kp, kd


def joint_gains(robot, controller_cfg: dict) -> tuple:
    """((nu,) kp, (nu,) kd) for ``robot.actuated_joints`` from the config's ``gains`` block.

    Resolution per joint: ``gains.default``, overridden by ``gains.robots.<robot>.default``,
    overridden by the first regular expression of ``gains.robots.<robot>.joints`` that matches
    the joint name (``re.fullmatch``). ``kp`` in N m / rad, ``kd`` in N m s / rad.
    """
    gains = controller_cfg.get("gains")
    if not gains or "default" not in gains:
        raise ValueError(f"controller '{controller_cfg.get('name')}': needs gains.default")
    kp0, kd0 = _gain_pair(gains["default"], "gains.default")
    per_robot = (gains.get("robots") or {}).get(robot.name) or {}
    if "default" in per_robot:
        kp0, kd0 = _gain_pair(per_robot["default"], f"gains.robots.{robot.name}.default")
    patterns = list((per_robot.get("joints") or {}).items())
    kp, kd = np.full(robot.nu, kp0), np.full(robot.nu, kd0)
    for i, name in enumerate(robot.actuated_joints):
        for pattern, entry in patterns:
            if re.fullmatch(pattern, name):
                kp[i], kd[i] = _gain_pair(entry, f"gains.robots.{robot.name}.joints.{pattern}")
                break
    return kp, kd


def controller_kind(controller_cfg: dict) -> str:
    """``kind`` of a controller config (``pd`` by default)."""
    return str(controller_cfg.get("kind", "pd"))


DAMPING_SCHEMES = ("implicit", "explicit")


class Controller:
    """Base class. :meth:`configure` prepares the MuJoCo actuators once; then
    ``controller(k, q, v)`` -> (nu,) actuator ``ctrl`` for reference sample ``k`` and the measured
    Pinocchio state ``(q, v)``; MuJoCo's actuator force is the joint torque actually applied."""

    kind = "base"
    default_damping = "implicit"

    def __init__(self, robot, cfg: dict, reference: Reference):
        self.robot = robot
        self.cfg = cfg
        self.reference = reference
        self.name = str(cfg.get("name", self.kind))
        self.clip = bool(cfg.get("clip_to_torque_limits", True))
        self.limits = robot.torque_limits
        self.damping = str(cfg.get("damping", self.default_damping))
        if self.damping not in DAMPING_SCHEMES:
            raise ValueError(f"controller '{self.name}': damping '{self.damping}' not in "
                             f"{list(DAMPING_SCHEMES)}")
        self.implicit = self.damping == "implicit"
        self.mj_model = None

    def configure(self, mj_model) -> None:
        """Set the actuator bias (PD gains evaluated by MuJoCo) and the torque clipping."""
        if mj_model.nu != self.robot.nu:
            raise ValueError(f"MuJoCo model has {mj_model.nu} actuators, robot {self.robot.nu}")
        self.mj_model = mj_model
        mj_model.actuator_biasprm[:, :3] = 0.0
        mj_model.actuator_forcelimited[:] = 1 if self.clip else 0

    def gains_summary(self) -> dict:
        return {}

    def __call__(self, k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def open_loop_controls(self) -> np.ndarray | None:
        """(M, nu) ``ctrl`` of every sample when it does not depend on the measured state (the
        simulation then runs them in ``mujoco.rollout``), row k equal to ``self(k, q, v)`` bit
        for bit; None when it does."""
        return None


class PDController(Controller):
    """``tau = u_ff + Kp (q_ref - q) + Kd (v_ref - v)`` on the actuated joints."""

    kind = "pd"
    default_damping = "implicit"

    def __init__(self, robot, cfg: dict, reference: Reference):
        super().__init__(robot, cfg, reference)
        self.kp, self.kd = joint_gains(robot, cfg)
        self.feedforward = float(cfg.get("feedforward_scale", 1.0))

    def configure(self, mj_model) -> None:
        super().configure(mj_model)
        if self.implicit:
            mj_model.actuator_biasprm[:, 1] = -self.kp
            mj_model.actuator_biasprm[:, 2] = -self.kd

    def gains_summary(self) -> dict:
        names = self.robot.actuated_joints
        return {"kp": dict(zip(names, self.kp.tolist())), "kd": dict(zip(names, self.kd.tolist())),
                "damping": self.damping}

    def __call__(self, k, q, v):
        ref = self.reference
        if self.implicit:  # MuJoCo adds -Kp q - Kd qdot
            return self.feedforward * ref.u[k] + self.kp * ref.q[k, 7:] + self.kd * ref.v[k, 6:]
        return (self.feedforward * ref.u[k] + self.kp * (ref.q[k, 7:] - q[7:])
                + self.kd * (ref.v[k, 6:] - v[6:]))

    def open_loop_controls(self):
        """With implicit damping MuJoCo applies the state feedback: the ``ctrl`` of every
        sample at once (the same elementwise operations as :meth:`__call__`)."""
        if not self.implicit:
            return None
        ref = self.reference
        return self.feedforward * ref.u + self.kp * ref.q[:, 7:] + self.kd * ref.v[:, 6:]


class FeedbackController(Controller):
    """``tau = u_ff + s K (x ⊖ x_ref)`` with the plan's Riccati gains (``s = gain_scale``)."""

    kind = "feedback"
    default_damping = "implicit"

    def __init__(self, robot, cfg: dict, reference: Reference):
        super().__init__(robot, cfg, reference)
        if reference.K is None:
            raise ValueError("feedback controller: the plan has no gains K")
        self.scale = float(cfg.get("gain_scale", 1.0))
        self.feedforward = float(cfg.get("feedforward_scale", 1.0))
        self.model = robot.model
        self._dx = np.zeros(2 * robot.model.nv)
        nv, nu = robot.model.nv, robot.nu
        self._diag = (np.arange(nu), nv + 6 + np.arange(nu))

    def gains_summary(self) -> dict:
        return {"kp": None, "kd": None, "riccati_gain_scale": self.scale, "damping": self.damping}

    def __call__(self, k, q, v):
        ref = self.reference
        nv = self.model.nv
        self._dx[:nv] = pin.difference(self.model, ref.q[k], q)
        self._dx[nv:] = v - ref.v[k]
        tau = self.feedforward * ref.u[k] + self.scale * (ref.K[k] @ self._dx)
        if not self.implicit:
            return tau
        d = np.minimum(self.scale * ref.K[k][self._diag], 0.0)  # own joint damping, <= 0
        self.mj_model.actuator_biasprm[:, 2] = d
        return tau - d * v[6:]  # MuJoCo adds d qdot


CONTROLLERS = {"pd": PDController, "feedback": FeedbackController}
KINDS = ("pd", "feedback", "wbc")


def make_controller(robot, controller_cfg: dict, reference: Reference,
                    plan: dict | None = None) -> Controller:
    """The controller of :func:`controller_kind`: ``pd``, ``feedback`` or ``wbc`` (the
    whole-body QP of :mod:`.wbc`, which also needs the ``plan``'s contact flags and wrenches)."""
    kind = controller_kind(controller_cfg)
    if kind not in KINDS:
        raise ValueError(f"controller kind: '{kind}' not in {sorted(KINDS)}")
    if kind == "wbc":
        from .wbc import WholeBodyQPController
        if plan is None:
            raise ValueError("controller kind 'wbc' needs the plan (contact flags, wrenches)")
        return WholeBodyQPController(robot, controller_cfg, reference, plan)
    return CONTROLLERS[kind](robot, controller_cfg, reference)
