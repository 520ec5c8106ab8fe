"""Tracking controllers for the validation stage.

``pd`` (the thesis controller): joint-space PD on joint positions and velocities plus the
planned torques as feed-forward, ``tau = u_ff + Kp (q_ref - q) + Kd (v_ref - v)``.
``feedback`` (stabilizer): the solver's Riccati gains, ``tau = u_ff + K (x ⊖ x_ref)`` with the
tangent difference in Pinocchio conventions, ``x ⊖ x_ref = (difference(q_ref, q), v - v_ref)``
(the sign convention of ``K`` in docs/data-format.md).
Both clip the torques to the robot's limits (``clip_to_torque_limits``).
Gains come from the controller config (``configs/controllers/*.yaml``).
"""
from __future__ import annotations

import re

import numpy as np
import pinocchio as pin

from .interpolation import Reference


def gain_vector(robot, spec, what: str) -> np.ndarray:
    """(nu,) gains for ``robot.actuated_joints`` from a config value.

    ``spec`` is a number (all joints), a list (one per actuated joint, in order) or a mapping
    regular expression -> number matched with ``re.fullmatch`` on the joint name (first match
    wins; every joint must match one key).
    """
    names = robot.actuated_joints
    if isinstance(spec, (int, float)):
        out = np.full(len(names), float(spec))
    elif isinstance(spec, (list, tuple)):
        if len(spec) != len(names):
            raise ValueError(f"{what}: {len(spec)} values for {len(names)} actuated joints")
        out = np.asarray(spec, float)
    elif isinstance(spec, dict):
        out = np.zeros(len(names))
        for i, name in enumerate(names):
            for pattern, value in spec.items():
                if re.fullmatch(pattern, name):
                    out[i] = float(value)
                    break
            else:
                raise ValueError(f"{what}: no key matches joint '{name}' (add a '.*' fallback)")
    else:
        raise ValueError(f"{what}: expected a number, list or mapping, got {spec!r}")
    if np.any(out < 0) or not np.all(np.isfinite(out)):
        raise ValueError(f"{what}: gains must be finite and non-negative")
    return out


def joint_gains(robot, controller_cfg: dict) -> tuple:
    """((nu,) kp, (nu,) kd) from ``kp``/``kd`` (or ``gains.kp``/``gains.kd``) of a config."""
    block = controller_cfg.get("gains") or {}
    try:
        kp = controller_cfg["kp"] if "kp" in controller_cfg else block["kp"]
        kd = controller_cfg["kd"] if "kd" in controller_cfg else block["kd"]
    except KeyError as exc:
        raise ValueError(f"controller '{controller_cfg.get('name')}': needs kp and kd") from exc
    return gain_vector(robot, kp, "kp"), gain_vector(robot, kd, "kd")


def controller_kind(controller_cfg: dict) -> str:
    """``kind`` of a controller config (``pd`` unless ``use_feedback_gains``)."""
    if "kind" in controller_cfg:
        return str(controller_cfg["kind"])
    return "feedback" if controller_cfg.get("use_feedback_gains", False) else "pd"


class Controller:
    """Base class: ``controller(k, q, v)`` -> (nu,) torques for reference sample ``k``."""

    kind = "base"

    def __init__(self, robot, cfg: dict, reference: Reference):
        self.robot = robot
        self.cfg = cfg
        self.reference = reference
        self.name = str(cfg.get("name", self.kind))
        self.clip = bool(cfg.get("clip_to_torque_limits", True))
        self.limits = robot.torque_limits

    def _finish(self, tau: np.ndarray) -> np.ndarray:
        return np.clip(tau, -self.limits, self.limits) if self.clip else tau

    def gains_summary(self) -> dict:
        return {}

    def __call__(self, k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class PDController(Controller):
    """``tau = u_ff + Kp (q_ref - q) + Kd (v_ref - v)`` on the actuated joints."""

    kind = "pd"

    def __init__(self, robot, cfg: dict, reference: Reference):
        super().__init__(robot, cfg, reference)
        self.kp, self.kd = joint_gains(robot, cfg)
        self.feedforward = 1.0 if cfg.get("feedforward", True) else 0.0

    def gains_summary(self) -> dict:
        names = self.robot.actuated_joints
        return {"kp": dict(zip(names, self.kp.tolist())), "kd": dict(zip(names, self.kd.tolist()))}

    def __call__(self, k, q, v):
        ref = self.reference
        tau = (self.feedforward * ref.u[k] + self.kp * (ref.q[k, 7:] - q[7:])
               + self.kd * (ref.v[k, 6:] - v[6:]))
        return self._finish(tau)


class FeedbackController(Controller):
    """``tau = u_ff + s K (x ⊖ x_ref)`` with the plan's Riccati gains (``s = feedback_scale``)."""

    kind = "feedback"

    def __init__(self, robot, cfg: dict, reference: Reference):
        super().__init__(robot, cfg, reference)
        if reference.K is None:
            raise ValueError("feedback controller: the plan has no gains K")
        self.scale = float(cfg.get("feedback_scale", 1.0))
        self.feedforward = 1.0 if cfg.get("feedforward", True) else 0.0
        self.model = robot.model
        self._dx = np.zeros(2 * robot.model.nv)

    def gains_summary(self) -> dict:
        return {"kp": None, "kd": None, "riccati_gain_scale": self.scale}

    def __call__(self, k, q, v):
        ref = self.reference
        nv = self.model.nv
        self._dx[:nv] = pin.difference(self.model, ref.q[k], q)
        self._dx[nv:] = v - ref.v[k]
        return self._finish(self.feedforward * ref.u[k] + self.scale * (ref.K[k] @ self._dx))


CONTROLLERS = {"pd": PDController, "feedback": FeedbackController}


def make_controller(robot, controller_cfg: dict, reference: Reference) -> Controller:
    """The controller of :func:`controller_kind` (``pd`` or ``feedback``)."""
    kind = controller_kind(controller_cfg)
    if kind not in CONTROLLERS:
        raise ValueError(f"controller kind: '{kind}' not in {sorted(CONTROLLERS)}")
    return CONTROLLERS[kind](robot, controller_cfg, reference)
