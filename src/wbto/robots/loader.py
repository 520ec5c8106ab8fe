"""Load a robot description from a robot config into a reduced Pinocchio model.

The robot config (``configs/robots/*.yaml``) names the URDF, the nominal posture, the sole frames
and rectangles, the friction coefficient and the model reductions (which joints stay free). The
loader builds the full floating-base model, applies the config's joint-limit overrides
(``joint_limits``) and rotor inertias (``rotor_inertia``: armature = rotor inertia x gear ratio^2),
computes the nominal configuration, locks every joint that the reduction does not keep free at
its nominal value, and returns an immutable :class:`Robot`.
"""
from __future__ import annotations

import difflib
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
        """(nu,) symmetric torque limits (N m): URDF, or the config's ``joint_limits``."""
        return np.array(self.model.effortLimit[6:])

    @property
    def velocity_limits(self) -> np.ndarray:
        """(nu,) symmetric joint velocity limits (rad/s): URDF, or the config's ``joint_limits``."""
        return np.array(self.model.velocityLimit[6:])

    @property
    def position_limits(self) -> tuple:
        """((nu,), (nu,)) lower and upper joint position limits (rad): URDF, or the config's
        ``joint_limits``."""
        return (np.array(self.model.lowerPositionLimit[7:]),
                np.array(self.model.upperPositionLimit[7:]))

    @property
    def armature(self) -> np.ndarray:
        """(nu,) joint armature (kg m^2) = rotor inertia x gear ratio^2 (0 without rotor data)."""
        return np.array(self.model.armature[6:])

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

    Raises :class:`RobotUnavailable` when the description is absent from this machine (the
    variable ``dir_env`` is unset or names a path that does not exist, and ``default_dir`` does
    not exist): its targets are skipped. Raises :class:`FileNotFoundError` (or
    :class:`NotADirectoryError`) when a folder is given but is not a robot description (no URDF
    in it): that is a configuration error, not a skip.
    """
    source = robot_cfg["source"]
    name = robot_cfg.get("name", "robot")
    urdf = robot_cfg.get("urdf", "")
    if source == "example-robot-data":
        path = example_robot_data_dir()
        if urdf and not (path / urdf).is_file():
            raise FileNotFoundError(f"robot '{name}': example-robot-data has no {urdf} "
                                    f"({path / urdf} does not exist)")
        return path
    if source == "directory":
        env = robot_cfg.get("dir_env")
        if env and os.environ.get(env):
            raw = os.environ[env]
            path = Path(raw).expanduser().resolve()
            if not path.exists():
                raise RobotUnavailable(f"robot '{name}': {env}={raw} does not exist")
            if not path.is_dir():
                raise NotADirectoryError(f"robot '{name}': {env}={raw} is not a folder (set "
                                         f"{env} to the folder that contains {urdf})")
            origin = f"{env}={raw}"
        else:
            path = (PROJECT_ROOT / robot_cfg["default_dir"]).resolve()
            if not path.is_dir():
                raise RobotUnavailable(
                    f"robot '{name}': set {env} to the folder of its URDF "
                    f"(default {robot_cfg['default_dir']} does not exist)")
            origin = f"the default folder {path} ({env} is not set)"
        if urdf and not (path / urdf).is_file():
            raise FileNotFoundError(
                f"robot '{name}': {origin} has no {urdf} ({path / urdf} does not exist); set "
                f"{env} to the folder that contains {urdf}, or unset it to skip {name}")
        return path
    raise ValueError(f"robots.source: unknown value '{source}'")


def is_available(robot_cfg: dict) -> bool:
    """True when the robot's description folder and URDF exist. A folder that exists but has
    no URDF is not available either; :func:`wbto.config.validate_all` reports it as an error."""
    try:
        robot_root(robot_cfg)
        return True
    except (RobotUnavailable, OSError):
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


def apply_joint_limits(model: pin.Model, robot_cfg: dict) -> None:
    """Override the URDF limits of the joints named in the config's ``joint_limits``.

    ``joint_limits: {<joint>: {position: [lo, hi], velocity: v, torque: t}}`` (each entry
    optional): lower/upper position limit at the joint's ``idx_q``, velocity and effort limit at
    its ``idx_v``. Raises ValueError naming the key, the value and what is allowed.
    """
    name = robot_cfg.get("name", "robot")
    limits = robot_cfg.get("joint_limits") or {}
    allowed_keys = ("position", "torque", "velocity")
    for joint, spec in limits.items():
        key = f"joint_limits.{joint}"
        if not model.existJointName(joint) or model.getJointId(joint) < 2:
            close = difflib.get_close_matches(str(joint), list(model.names)[2:], n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ValueError(f"{name}: {key}: unknown joint '{joint}' (allowed: the one-dof "
                             f"joints of the URDF{hint})")
        jmodel = model.joints[model.getJointId(joint)]
        if jmodel.nq != 1 or jmodel.nv != 1:
            raise ValueError(f"{name}: {key}: joint '{joint}' is not a one-dof joint")
        if not isinstance(spec, dict) or not spec:
            raise ValueError(f"{name}: {key} = {spec!r} is invalid: must be a mapping with "
                             f"keys {', '.join(allowed_keys)}")
        extra = sorted(set(spec) - set(allowed_keys))
        if extra:
            raise ValueError(f"{name}: {key}.{extra[0]}: unknown key (allowed keys: "
                             f"{', '.join(allowed_keys)})")
        if "position" in spec:
            pos = spec["position"]
            ok = (isinstance(pos, (list, tuple)) and len(pos) == 2
                  and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in pos))
            if not ok:
                raise ValueError(f"{name}: {key}.position = {pos!r} is invalid: must be a list "
                                 f"[lower, upper] of two numbers (rad)")
            lo, hi = float(pos[0]), float(pos[1])
            if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
                raise ValueError(f"{name}: {key}.position = {list(pos)} is invalid: must be "
                                 f"finite with lower <= upper")
            lower, upper = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
            lower[jmodel.idx_q], upper[jmodel.idx_q] = lo, hi
            model.lowerPositionLimit, model.upperPositionLimit = lower, upper
        # Pinocchio 4 keeps lower and upper velocity / effort limits (velocityLimit and
        # effortLimit are the deprecated names of the upper ones) and buildReducedModel checks
        # lower <= upper; its URDF parser stores the lower velocity limit as +v (the lower
        # effort limit as -t), so the sign of the lower limit as loaded is kept.
        for field_name, kind, unit in (("velocity", "Velocity", "rad/s"),
                                       ("torque", "Effort", "N m")):
            if field_name not in spec:
                continue
            value = spec[field_name]
            if (not isinstance(value, (int, float)) or isinstance(value, bool)
                    or not np.isfinite(value) or value <= 0):
                raise ValueError(f"{name}: {key}.{field_name} = {value!r} is invalid: must be "
                                 f"a number > 0 ({unit})")
            lower = np.array(getattr(model, f"lower{kind}Limit"))
            upper = np.array(getattr(model, f"upper{kind}Limit"))
            i = jmodel.idx_v
            lower[i] = float(value) if lower[i] >= 0 else -float(value)
            upper[i] = float(value)
            setattr(model, f"lower{kind}Limit", lower)
            setattr(model, f"upper{kind}Limit", upper)


def apply_rotor_inertia(model: pin.Model, robot_cfg: dict, root: Path) -> None:
    """Set ``model.armature`` = rotor inertia x gear ratio^2 from the config's ``rotor_inertia``.

    ``rotor_inertia: {source: srdf}`` reads the SRDF's ``<rotor_params>`` with
    :func:`pinocchio.loadRotorParameters` (fills ``rotorInertia`` and ``rotorGearRatio``);
    ``{source: none}`` (or no key) leaves every armature at 0.
    """
    spec = robot_cfg.get("rotor_inertia") or {"source": "none"}
    source = spec.get("source") if isinstance(spec, dict) else spec
    if source == "none":
        model.armature = np.zeros(model.nv)
        return
    if source != "srdf":
        raise ValueError(f"{robot_cfg.get('name', 'robot')}: rotor_inertia.source = {source!r} "
                         f"is invalid: must be one of srdf, none")
    if "srdf" not in robot_cfg:
        raise ValueError(f"{robot_cfg.get('name', 'robot')}: rotor_inertia.source = 'srdf' "
                         f"needs the key srdf")
    pin.loadRotorParameters(model, str(root / robot_cfg["srdf"]), False)
    model.armature = np.asarray(model.rotorInertia) * np.asarray(model.rotorGearRatio) ** 2


def _copy_rotor_parameters(full: pin.Model, reduced: pin.Model) -> None:
    """Copy armature / rotor inertia / gear ratio to the reduced model, joint by joint name."""
    armature = np.zeros(reduced.nv)
    inertia = np.zeros(reduced.nv)
    gear = np.ones(reduced.nv)
    for jid in range(1, reduced.njoints):
        src = full.joints[full.getJointId(reduced.names[jid])]
        dst = reduced.joints[jid]
        if src.nv != dst.nv:
            raise ValueError(f"joint '{reduced.names[jid]}': nv differs after reduction")
        s, d = slice(src.idx_v, src.idx_v + src.nv), slice(dst.idx_v, dst.idx_v + dst.nv)
        armature[d] = full.armature[s]
        inertia[d] = full.rotorInertia[s]
        gear[d] = full.rotorGearRatio[s]
    reduced.armature = armature
    reduced.rotorInertia = inertia
    reduced.rotorGearRatio = gear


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
    apply_joint_limits(model, robot_cfg)
    apply_rotor_inertia(model, robot_cfg, root)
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
    _copy_rotor_parameters(model, reduced)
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
