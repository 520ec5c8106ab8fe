"""Load a robot description from a robot config into a reduced Pinocchio model.

The robot config (``configs/robots/*.yaml``) names the URDF, the nominal posture, the sole frames
and rectangles, the friction coefficient and the model reductions (which joints stay free). The
loader builds the full floating-base model, computes the nominal configuration, locks every joint
that the reduction does not keep free at its nominal value, and returns an immutable
:class:`Robot`.
"""
from __future__ import annotations

import importlib.metadata
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

PROJECT_ROOT = Path(__file__).resolve().parents[3]


class RobotUnavailable(RuntimeError):
    """The robot's description files cannot be found on this machine."""


@dataclass(frozen=True)
class Foot:
    """A foot: its sole frame (z along the contact normal) and sole rectangle."""

    name: str
    frame: str
    frame_id: int
    length: float  # (m) along the frame's x axis
    width: float  # (m) along the frame's y axis


@dataclass(frozen=True)
class Robot:
    """Immutable description of a reduced floating-base robot.

    ``model`` has ``nq = 7 + nu`` and ``nv = 6 + nu``; the actuated joints are ``v[6:]``.
    """

    name: str
    reduction: str
    model: pin.Model
    urdf_path: Path
    mesh_root: Path  # folder that package:// or relative mesh paths resolve against
    q_nominal: np.ndarray  # (nq,)
    locked_joints: dict  # joint name -> locked angle (rad)
    actuated_joints: tuple  # (nu,) joint names in the order of v[6:]
    feet: dict = field(default_factory=dict)  # "left"/"right" -> Foot
    friction_coefficient: float = 0.7

    @property
    def nu(self) -> int:
        return self.model.nv - 6

    @property
    def x_nominal(self) -> np.ndarray:
        """(nq + nv,) nominal state at rest."""
        return np.concatenate([self.q_nominal, np.zeros(self.model.nv)])

    @property
    def torque_limits(self) -> np.ndarray:
        """(nu,) symmetric torque limits from the URDF (N m)."""
        return np.array(self.model.effortLimit[6:])

    @property
    def velocity_limits(self) -> np.ndarray:
        """(nu,) symmetric joint velocity limits from the URDF (rad/s)."""
        return np.array(self.model.velocityLimit[6:])

    @property
    def position_limits(self) -> tuple:
        """((nu,), (nu,)) lower and upper joint position limits (rad)."""
        return (np.array(self.model.lowerPositionLimit[7:]),
                np.array(self.model.upperPositionLimit[7:]))

    @property
    def mass(self) -> float:
        return float(sum(inertia.mass for inertia in self.model.inertias))


def example_robot_data_dir() -> Path:
    """The ``robots`` folder installed by the example-robot-data wheel."""
    dist = importlib.metadata.distribution("example-robot-data")
    path = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not path.is_dir():
        raise RobotUnavailable(f"example-robot-data robots folder not found at {path}")
    return path


def robot_root(robot_cfg: dict) -> Path:
    """Folder against which the config's ``urdf``/``srdf`` paths resolve.

    Raises :class:`RobotUnavailable` when the folder does not exist.
    """
    source = robot_cfg["source"]
    if source == "example-robot-data":
        return example_robot_data_dir()
    if source == "directory":
        env = robot_cfg.get("dir_env")
        if env and os.environ.get(env):
            path = Path(os.environ[env]).expanduser().resolve()
            if not path.is_dir():
                raise RobotUnavailable(f"{env}={os.environ[env]} is not a folder")
            return path
        path = (PROJECT_ROOT / robot_cfg["default_dir"]).resolve()
        if path.is_dir():
            return path
        raise RobotUnavailable(
            f"robot '{robot_cfg['name']}': set {env} to the folder of its URDF "
            f"(default {robot_cfg['default_dir']} does not exist)")
    raise ValueError(f"robots.source: unknown value '{source}'")


def is_available(robot_cfg: dict) -> bool:
    try:
        robot_root(robot_cfg)
        return True
    except RobotUnavailable:
        return False


def _mesh_root(root: Path, source: str) -> Path:
    # example-robot-data meshes are written package://example-robot-data/robots/...
    return root.parents[1] if source == "example-robot-data" else root


def _rename_clashing_fixed_joint_frames(model: pin.Model) -> None:
    """Give a fixed joint that shares its name with its child link the name ``<name>_joint``.

    Some URDFs (RH5: ``LLAnkle_FT``) name a fixed joint like its link; frame look-ups and model
    reduction need unique names, so the link (BODY frame) keeps the name.
    """
    body_names = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    for i, frame in enumerate(model.frames):
        if frame.type == pin.FrameType.FIXED_JOINT and frame.name in body_names:
            frame.name = frame.name + "_joint"
            model.frames[i] = frame


def full_model(robot_cfg: dict) -> tuple:
    """(full free-flyer model, urdf path, mesh root) of the config's URDF."""
    root = robot_root(robot_cfg)
    urdf = root / robot_cfg["urdf"]
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    _rename_clashing_fixed_joint_frames(model)
    return model, urdf, _mesh_root(root, robot_cfg["source"])


def nominal_configuration(model: pin.Model, robot_cfg: dict, root: Path) -> np.ndarray:
    """(nq,) nominal configuration of the full model."""
    nominal = robot_cfg["nominal"]
    if "srdf_configuration" in nominal:
        pin.loadReferenceConfigurations(model, str(root / robot_cfg["srdf"]), False)
        names = [entry.key() for entry in model.referenceConfigurations]
        key = nominal["srdf_configuration"]
        if key not in names:
            raise ValueError(f"nominal.srdf_configuration: '{key}' not in SRDF ({names})")
        q = np.array(model.referenceConfigurations[key])
    else:
        q = pin.neutral(model)
        q[:3] = nominal.get("base_position", [0.0, 0.0, 0.0])
        for name, value in nominal.get("joints", {}).items():
            if not model.existJointName(name):
                raise ValueError(f"nominal.joints: '{name}' is not a joint of {robot_cfg['name']}")
            q[model.joints[model.getJointId(name)].idx_q] = value
    if nominal.get("align_feet_to_ground", False):
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        heights = [data.oMf[model.getFrameId(foot["frame"])].translation[2]
                   for foot in robot_cfg["feet"].values()]
        q[2] -= float(np.mean(heights))
    return q


def load_robot(robot_cfg: dict, reduction: str) -> Robot:
    """Build the reduced robot named by ``reduction`` (a key of ``robot_cfg['reductions']``)."""
    if reduction not in robot_cfg["reductions"]:
        raise ValueError(f"reduction: '{reduction}' not in {sorted(robot_cfg['reductions'])}")
    model, urdf, mesh_root = full_model(robot_cfg)
    root = robot_root(robot_cfg)
    q_full = nominal_configuration(model, robot_cfg, root)
    free = set(robot_cfg["reductions"][reduction])
    unknown = sorted(j for j in free if not model.existJointName(j))
    if unknown:
        raise ValueError(f"reductions.{reduction}: unknown joints {unknown}")
    locked_ids, locked = [], {}
    for jid in range(2, model.njoints):
        name = model.names[jid]
        if name not in free:
            locked_ids.append(jid)
            locked[name] = float(q_full[model.joints[jid].idx_q])
    reduced = pin.buildReducedModel(model, locked_ids, q_full)
    q_nominal = np.concatenate([q_full[:7], [q_full[model.joints[model.getJointId(n)].idx_q]
                                             for n in reduced.names[2:]]])
    feet = {}
    for side, spec in robot_cfg["feet"].items():
        if not reduced.existFrame(spec["frame"]):
            raise ValueError(f"feet.{side}.frame: '{spec['frame']}' is not a frame")
        feet[side] = Foot(side, spec["frame"], reduced.getFrameId(spec["frame"]),
                          float(robot_cfg["sole"]["length"]), float(robot_cfg["sole"]["width"]))
    return Robot(
        name=robot_cfg["name"], reduction=reduction, model=reduced, urdf_path=urdf,
        mesh_root=mesh_root, q_nominal=q_nominal, locked_joints=locked,
        actuated_joints=tuple(reduced.names[2:]), feet=feet,
        friction_coefficient=float(robot_cfg["friction_coefficient"]))
