"""Map Pinocchio states (reduced model) to MuJoCo ``qpos``/``qvel`` and back, by joint name.

Pinocchio: ``q = (p, quat (x, y, z, w), joints)``, ``v = (base linear velocity in the base frame,
base angular velocity in the base frame, joint velocities)``.
MuJoCo free joint: ``qpos = (p, quat (w, x, y, z))``, ``qvel = (linear velocity in the world
frame, angular velocity in the body frame)``; hinge joints follow MuJoCo's tree order.
Hence ``qvel = A(q) v`` with ``A`` = blockdiag(R(q), I, I) followed by a joint permutation.
"""
from __future__ import annotations

import mujoco
import numpy as np

from .mjcf import FREE_JOINT_NAME


class StateMap:
    """Name-based map between a reduced Pinocchio model and its MuJoCo model."""

    def __init__(self, robot, mj_model: mujoco.MjModel):
        self.nq, self.nv = robot.model.nq, robot.model.nv
        if mj_model.nq != self.nq or mj_model.nv != self.nv:
            raise ValueError(f"size mismatch: pinocchio nq={self.nq} nv={self.nv}, "
                             f"mujoco nq={mj_model.nq} nv={mj_model.nv}")
        free = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, FREE_JOINT_NAME)
        if free < 0 or mj_model.jnt_qposadr[free] != 0 or mj_model.jnt_dofadr[free] != 0:
            raise ValueError("the MuJoCo free joint must be the first joint")
        self.root_body = int(mj_model.jnt_bodyid[free])
        self.joint_names = tuple(robot.actuated_joints)
        qadr, vadr = [], []
        for name in self.joint_names:
            jid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                raise ValueError(f"joint '{name}' is not in the MuJoCo model")
            qadr.append(mj_model.jnt_qposadr[jid])
            vadr.append(mj_model.jnt_dofadr[jid])
        #: MuJoCo qpos / qvel address of each actuated joint, in Pinocchio (actuated) order
        self.qpos_adr = np.array(qadr, dtype=int)
        self.qvel_adr = np.array(vadr, dtype=int)
        # Pinocchio q / v as one gather from qpos / qvel (the base velocity is rotated after)
        self._q_from_qpos = np.concatenate([[0, 1, 2, 4, 5, 6, 3], self.qpos_adr])
        self._v_from_qvel = np.concatenate([np.arange(6), self.qvel_adr])
        for name, idx_q in zip(self.joint_names, range(7, self.nq)):
            pin_idx = robot.model.joints[robot.model.getJointId(name)].idx_q
            if pin_idx != idx_q:
                raise ValueError(f"pinocchio joint '{name}' is not one-dof in actuated order")

    # --------------------------------------------------------------------------------------------
    @staticmethod
    def base_rotation(q: np.ndarray) -> np.ndarray:
        """(3, 3) world rotation of the base for a Pinocchio configuration."""
        x, y, z, w = np.asarray(q[3:7], float).tolist()
        s = 2.0 / (x * x + y * y + z * z + w * w)  # normalises the quaternion
        return np.array([[1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
                         [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
                         [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)]])

    def qpos(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo ``qpos`` of a Pinocchio ``q``."""
        q = np.asarray(q, float)
        out = np.zeros(self.nq)
        out[:3] = q[:3]
        out[3:7] = [q[6], q[3], q[4], q[5]]
        out[self.qpos_adr] = q[7:]
        return out

    def qvel(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo ``qvel`` of a Pinocchio ``(q, v)``."""
        v = np.asarray(v, float)
        out = np.zeros(self.nv)
        out[:3] = self.base_rotation(q) @ v[:3]
        out[3:6] = v[3:6]
        out[self.qvel_adr] = v[6:]
        return out

    def q(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio ``q`` of a MuJoCo ``qpos``: position, quaternion (w, x, y, z) -> (x, y, z, w),
        the joints in Pinocchio order."""
        return np.asarray(qpos, float)[self._q_from_qpos]

    def v(self, qpos: np.ndarray, qvel: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio ``v`` of a MuJoCo ``(qpos, qvel)`` (``q``: its Pinocchio ``q``, if known):
        the linear base velocity rotated into the base frame, the joints in Pinocchio order."""
        qvel = np.asarray(qvel, float)
        out = qvel[self._v_from_qvel]
        out[:3] = self.base_rotation(self.q(qpos) if q is None else q).T @ qvel[:3]
        return out

    def to_mujoco(self, q: np.ndarray, v: np.ndarray) -> tuple:
        return self.qpos(q), self.qvel(q, v)

    def to_pinocchio(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple:
        q = self.q(qpos)
        return q, self.v(qpos, qvel, q)

    def velocity_map(self, q: np.ndarray) -> np.ndarray:
        """(nv, nv) matrix ``A`` with ``qvel = A v``; forces map as ``tau_pin = A^T tau_mj``."""
        a = np.zeros((self.nv, self.nv))
        a[:3, :3] = self.base_rotation(q)
        a[3:6, 3:6] = np.eye(3)
        a[self.qvel_adr, np.arange(6, self.nv)] = 1.0
        return a

    def joint_torques_to_mujoco(self, tau: np.ndarray) -> np.ndarray:
        """Full MuJoCo generalized force (nv,) of actuated torques given in Pinocchio order."""
        out = np.zeros(self.nv)
        out[self.qvel_adr] = tau
        return out
