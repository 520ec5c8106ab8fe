"""Load a robot description from a robot config into a reduced Pinocchio model.

The robot config (``configs/robots/*.yaml``) names the URDF, the nominal posture, the sole frames
and rectangles, the friction coefficient and the model reductions (which joints stay free). The
loader builds the full floating-base model, adds the sole frames the config defines (a link plus
a placement, :func:`add_sole_frames`), applies the config's joint-limit overrides
(``joint_limits``) and rotor inertias (``rotor_inertia``: armature = rotor inertia x gear ratio^2),
computes the nominal configuration (SRDF, joint angles, or a standing posture solved by inverse
kinematics: :func:`wbto.robots.posture.standing_posture`), locks every joint that the reduction
(names, regular expressions, globs: :func:`reduction_joints`) does not keep free at its nominal
value, and returns an immutable :class:`Robot`. With the config's ``model_fixes`` the URDF's
link inertias are mended first (:mod:`wbto.robots.fixes`, :func:`mended_urdf`): the Pinocchio
model is built from the mended text, which the Robot keeps (``urdf_text``) for the MuJoCo
builder.
"""
from __future__ import annotations

import copy
import difflib
import fnmatch
import importlib.metadata
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import fixes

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
    joint_groups: dict = field(default_factory=dict)  # label -> regex of joint names (config)
    #: the URDF text that the model was built from when the config's model_fixes mended it
    #: (None: the file ``urdf_path`` as it is); the MuJoCo builder parses the same text
    urdf_text: str | None = None
    #: what model_fixes mended: [{"link", "fix", "before", "after"}] (wbto.robots.fixes)
    model_fixes: tuple = ()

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

    Some URDFs name a fixed joint like its link (e.g. a force-torque sensor joint); frame
    look-ups and model reduction need unique names, so the link (BODY frame) keeps the name.
    """
    body_names = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    for i, frame in enumerate(model.frames):
        if frame.type == pin.FrameType.FIXED_JOINT and frame.name in body_names:
            frame.name = frame.name + "_joint"
            model.frames[i] = frame


def sole_frame_placement(spec: dict) -> pin.SE3:
    """Placement of a configured sole frame in its link: ``translation`` (m, default 0) and
    ``rpy`` (roll, pitch, yaw in rad, default 0; z the contact normal, x forward)."""
    rotation = pin.rpy.rpyToMatrix(*[float(a) for a in spec.get("rpy", (0.0, 0.0, 0.0))])
    return pin.SE3(rotation, np.array([float(x) for x in spec.get("translation", (0, 0, 0))]))


def add_sole_frames(model: pin.Model, robot_cfg: dict) -> None:
    """Add the sole frames that the config defines by a link (``feet.<side>.link``) and a
    placement in it (``translation``, ``rpy``) as operational frames named ``feet.<side>.frame``.

    A foot without ``link`` names a frame of the URDF, which is used as it is. Raises
    ValueError naming the key when the link is not a link of the URDF or the frame exists.
    """
    name = robot_cfg.get("name", "robot")
    for side, spec in robot_cfg["feet"].items():
        if "link" not in spec:
            continue
        link, frame = spec["link"], spec["frame"]
        links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        if link not in links:
            close = difflib.get_close_matches(str(link), links, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ValueError(f"{name}: feet.{side}.link: '{link}' is not a link of the URDF"
                             f"{hint}")
        if model.existFrame(frame):
            raise ValueError(f"{name}: feet.{side}.frame: '{frame}' is already a frame of the "
                             f"URDF (give a new name for a sole frame defined by a link)")
        parent = model.getFrameId(link, pin.FrameType.BODY)
        body = model.frames[parent]
        placement = body.placement * sole_frame_placement(spec)
        model.addFrame(pin.Frame(frame, body.parentJoint, parent, placement,
                                 pin.FrameType.OP_FRAME))


def _collision_points(urdf: Path, link: str) -> list:
    """[(kind, (k, 3) points in the link frame)] of the ``<collision>`` primitives of ``link``:
    a box's 8 corners, a sphere's centre (its contact point lies below it). Meshes, cylinders
    and capsules are not used."""
    import xml.etree.ElementTree as ET

    out = []
    for node in ET.parse(urdf).getroot().findall("link"):
        if node.get("name") != link:
            continue
        for col in node.findall("collision"):
            origin = col.find("origin")
            xyz = [float(x) for x in (origin.get("xyz", "0 0 0") if origin is not None
                                      else "0 0 0").split()]
            rpy = [float(x) for x in (origin.get("rpy", "0 0 0") if origin is not None
                                      else "0 0 0").split()]
            placement = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))
            geometry = col.find("geometry")
            box, sphere = geometry.find("box"), geometry.find("sphere")
            if box is not None:
                half = np.array([float(x) for x in box.get("size").split()]) / 2
                corners = [half * np.array([sx, sy, sz]) for sx in (-1, 1) for sy in (-1, 1)
                           for sz in (-1, 1)]
                out.append(("box", np.array([placement.act(c) for c in corners])))
            elif sphere is not None:
                out.append(("sphere", placement.translation.reshape(1, 3)))
    return out


def free_joint_sets(model: pin.Model, robot_cfg: dict) -> dict:
    """{reduction: set of the joints it keeps free} (:func:`reduction_joints`)."""
    return {r: set(reduction_joints(model, robot_cfg, r)) for r in robot_cfg["reductions"]}


_MENDED: dict = {}


def mended_urdf(robot_cfg: dict, urdf: Path, model: pin.Model | None = None) -> tuple:
    """(mended URDF text or None, records) of the config's ``model_fixes`` applied to ``urdf``
    (:func:`wbto.robots.fixes.mend_urdf_text`): None and [] without ``model_fixes`` or when
    nothing needs mending. ``model``: the unmended free-flyer model of ``urdf`` when the caller
    has it (the reductions' joints are read from it). Cached per file version and config."""
    spec = robot_cfg.get("model_fixes")
    if not spec:
        return None, []
    urdf = Path(urdf)
    stat = urdf.stat()
    key = (str(urdf.resolve()), stat.st_mtime_ns, stat.st_size,
           json.dumps(spec, sort_keys=True), json.dumps(robot_cfg["reductions"], sort_keys=True))
    if key not in _MENDED:
        if model is None:
            model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        text = urdf.read_text()
        mended, records = fixes.mend_urdf_text(text, spec, free_joint_sets(model, robot_cfg))
        _MENDED[key] = (mended if records else None, records)
    text, records = _MENDED[key]
    return text, copy.deepcopy(records)


def model_fix_records(robot_cfg: dict) -> list:
    """What the config's ``model_fixes`` mend in its URDF: ``[{"link", "fix", "before",
    "after"}]`` (``fix``: min_mass, before/after [mass] kg; min_inertia or balance, the principal
    moments kg m^2, before sorted ascending, after in the same axes); [] without
    ``model_fixes`` or when nothing needs it."""
    return mended_urdf(robot_cfg, robot_root(robot_cfg) / robot_cfg["urdf"])[1]


def urdf_text(robot_cfg: dict, urdf: Path) -> str:
    """The URDF text that the models of ``robot_cfg`` are built from: mended by
    ``model_fixes`` (:func:`mended_urdf`), else the file's."""
    text, _ = mended_urdf(robot_cfg, urdf)
    return text if text is not None else Path(urdf).read_text()


def urdf_model(urdf: Path, robot_cfg: dict) -> pin.Model:
    """The free-flyer model of ``urdf`` with the config's sole frames added, its link inertias
    mended by the config's ``model_fixes`` (:func:`mended_urdf`)."""
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    if robot_cfg.get("model_fixes"):
        text, _ = mended_urdf(robot_cfg, urdf, model)
        if text is not None:
            model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    _rename_clashing_fixed_joint_frames(model)
    add_sole_frames(model, robot_cfg)
    return model


def collision_rectangles(robot_cfg: dict, urdf: Path, model: pin.Model | None = None) -> dict:
    """{side: {"link", "length", "width", "centre"}} (m) of the sole rectangle that the
    collision geometry of each foot's link suggests: the bounding rectangle, in the sole
    frame's x-y plane, of the link's collision boxes (corners) and spheres (centres);
    ``centre`` is its centre (x, y) in the sole frame (0, 0 when the frame is centred on it).
    A side whose link has no box or sphere is left out. ``wbto robot check`` prints it next to
    the configured ``sole`` rectangle. ``model``: :func:`urdf_model` of ``urdf`` when the
    caller has it (else it is built)."""
    model = urdf_model(urdf, robot_cfg) if model is None else model
    out = {}
    for side, spec in robot_cfg["feet"].items():
        fid = model.getFrameId(spec["frame"])
        link_fid = fid
        while model.frames[link_fid].type != pin.FrameType.BODY:
            link_fid = model.frames[link_fid].parentFrame
        link = model.frames[link_fid].name
        # the sole frame in the link frame (both frames are placed in the same joint)
        sole_in_link = model.frames[link_fid].placement.actInv(model.frames[fid].placement)
        points = [p for _, pts in _collision_points(urdf, link) for p in pts]
        if not points:
            continue
        local = np.array([sole_in_link.actInv(p) for p in points])
        lo, hi = local[:, :2].min(axis=0), local[:, :2].max(axis=0)
        out[side] = {"link": link, "length": float(hi[0] - lo[0]),
                     "width": float(hi[1] - lo[1]), "centre": ((lo + hi) / 2).tolist()}
    return out


SOLE_DIGITS = 6  # a sole rectangle from the collision geometry is rounded to micrometres
SOLE_CENTRE_TOLERANCE = 1e-3  # (m) largest offset of that rectangle from the sole frame
SOLE_SIDES_TOLERANCE = 1e-3  # (m) largest difference of the two feet's rectangles


class SoleError(ValueError):
    """A ``sole: {from: collision}`` that the URDF cannot give: ``key`` is the config key to
    change, ``value`` its value, ``allowed`` what would be accepted."""

    def __init__(self, key: str, value, allowed: str):
        super().__init__(f"{key}: {value!r}: {allowed}")
        self.key, self.value, self.allowed = key, value, allowed


def resolve_sole(robot_cfg: dict, urdf: Path | None = None,
                 model: pin.Model | None = None) -> dict:
    """``robot_cfg`` with its ``sole`` rectangle resolved: unchanged when it gives ``length``
    and ``width``; with ``sole: {from: collision}``, ``length`` and ``width`` (m, rounded to
    :data:`SOLE_DIGITS` decimals) are those of :func:`collision_rectangles` and ``from`` is
    kept (a second resolution gives the same dict). Raises :class:`SoleError` when a foot's link
    has no box or sphere, when the rectangle is not centred on the sole frame (the frame's
    ``translation`` should be moved by the offset it names), when the feet differ, or when a
    given ``length``/``width`` disagrees with the geometry. ``model``: as for
    :func:`collision_rectangles`."""
    sole = robot_cfg.get("sole") or {}
    if sole.get("from") != "collision":
        return robot_cfg
    urdf = urdf if urdf is not None else robot_root(robot_cfg) / robot_cfg["urdf"]
    rects = collision_rectangles(robot_cfg, urdf, model)
    for side in robot_cfg["feet"]:
        if side not in rects:
            raise SoleError("sole.from", "collision", f"the link of feet.{side} has no "
                            f"collision box or sphere in {Path(urdf).name}: give sole.length "
                            f"and sole.width (m)")
        centre = rects[side]["centre"]
        if max(abs(c) for c in centre) > SOLE_CENTRE_TOLERANCE:
            raise SoleError(f"feet.{side}.translation", robot_cfg["feet"][side].get(
                "translation"), f"the collision rectangle of {rects[side]['link']} is centred "
                f"at ({centre[0]:+.4f}, {centre[1]:+.4f}) m in the sole frame: move the sole "
                f"frame by that much (within {SOLE_CENTRE_TOLERANCE} m), or give sole.length "
                f"and sole.width")
    sides = list(robot_cfg["feet"])
    resolved = {}
    for key in ("length", "width"):
        values = [rects[side][key] for side in sides]
        if max(values) - min(values) > SOLE_SIDES_TOLERANCE:
            raise SoleError("sole.from", "collision", f"the feet's collision rectangles differ "
                            f"in {key} ({', '.join(f'{v:.4f}' for v in values)} m): give "
                            f"sole.length and sole.width")
        resolved[key] = round(float(np.mean(values)), SOLE_DIGITS)
        if key in sole and abs(float(sole[key]) - resolved[key]) > 10.0 ** -SOLE_DIGITS:
            raise SoleError(f"sole.{key}", sole[key], f"the collision geometry gives "
                            f"{resolved[key]} m: give either sole.from or sole.{key}")
    return {**robot_cfg, "sole": {"from": "collision", **resolved}}


def full_model(robot_cfg: dict) -> tuple:
    """(full free-flyer model with the configured sole frames and the inertias that
    ``model_fixes`` mends, urdf path, mesh root) of the config's URDF."""
    root = robot_root(robot_cfg)
    urdf = root / robot_cfg["urdf"]
    return urdf_model(urdf, robot_cfg), urdf, _mesh_root(root, robot_cfg["source"])


def configured_model(robot_cfg: dict) -> tuple:
    """(full model with the config's sole frames, joint limits and rotor inertia; the config
    with its sole rectangle resolved (:func:`resolve_sole`); urdf path; mesh root; (nq,) nominal
    configuration) of ``robot_cfg``: what :func:`load_robot` reduces and ``wbto robot check``
    inspects."""
    model, urdf, mesh_root = full_model(robot_cfg)
    robot_cfg = resolve_sole(robot_cfg, urdf, model)
    root = robot_root(robot_cfg)
    apply_joint_limits(model, robot_cfg)
    apply_rotor_inertia(model, robot_cfg, root)
    return model, robot_cfg, urdf, mesh_root, nominal_configuration(model, robot_cfg, root)


def one_dof_joints(model: pin.Model) -> list:
    """Names of the one-dof joints of a free-flyer model, in model order."""
    return [model.names[j] for j in range(2, model.njoints)
            if model.joints[j].nq == 1 and model.joints[j].nv == 1]


def match_joints(model: pin.Model, spec, key: str, robot: str = "robot") -> list:
    """Joint names (model order) selected by ``spec``: a list of joint names, or a mapping with
    any of ``names`` (joint names), ``regex`` (regular expressions, re.fullmatch) and ``glob``
    (shell patterns, fnmatch.fnmatchcase), whose selections are united. Raises ValueError
    naming ``key`` for an unknown name or a pattern that selects no joint."""
    joints = one_dof_joints(model)
    as_list = isinstance(spec, (list, tuple))
    spec = {"names": list(spec)} if as_list else dict(spec)
    chosen = set()
    for i, joint in enumerate(spec.get("names") or []):
        if joint not in joints:
            close = difflib.get_close_matches(str(joint), joints, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            where = f"{key}[{i}]" if as_list else f"{key}.names[{i}]"
            raise ValueError(f"{robot}: {where} = '{joint}' is not a one-dof joint of the "
                             f"URDF{hint}")
        chosen.add(joint)
    for kind, test in (("regex", lambda p, j: re.fullmatch(p, j) is not None),
                       ("glob", lambda p, j: fnmatch.fnmatchcase(j, p))):
        for i, pattern in enumerate(spec.get(kind) or []):
            try:
                hits = [j for j in joints if test(pattern, j)]
            except re.error as exc:
                raise ValueError(f"{robot}: {key}.{kind}[{i}] = '{pattern}' is not a valid "
                                 f"regular expression ({exc})") from None
            if not hits:
                raise ValueError(f"{robot}: {key}.{kind}[{i}] = '{pattern}' matches no joint "
                                 f"(joints: {', '.join(joints[:6])}, ...)")
            chosen.update(hits)
    return [j for j in joints if j in chosen]


def reduction_joints(model: pin.Model, robot_cfg: dict, reduction: str) -> list:
    """The joints that reduction ``reduction`` keeps free (model order), see
    :func:`match_joints`."""
    return match_joints(model, robot_cfg["reductions"][reduction], f"reductions.{reduction}",
                        robot_cfg.get("name", "robot"))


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
    ``{source: config, armature: [{joints: <selection>, value: kg m^2}, ...]}`` gives the
    armature (reflected rotor inertia) per joint selection (names, regex, glob; the first entry
    that selects a joint sets it, unselected joints get 0); ``{source: none}`` (or no key)
    leaves every armature at 0.
    """
    spec = robot_cfg.get("rotor_inertia") or {"source": "none"}
    source = spec.get("source") if isinstance(spec, dict) else spec
    name = robot_cfg.get("name", "robot")
    if source == "none":
        model.armature = np.zeros(model.nv)
        return
    if source == "config":
        if "armature" not in spec:
            raise ValueError(f"{name}: rotor_inertia.source = 'config' needs the key "
                             f"rotor_inertia.armature")
        armature = np.zeros(model.nv)
        done = set()
        for i, entry in enumerate(spec["armature"]):
            for joint in match_joints(model, entry["joints"],
                                      f"rotor_inertia.armature[{i}].joints", name):
                if joint not in done:  # the first entry that selects a joint sets it
                    armature[model.joints[model.getJointId(joint)].idx_v] = float(entry["value"])
                    done.add(joint)
        model.armature = armature
        model.rotorInertia = armature.copy()  # given as reflected inertia: gear ratio 1
        model.rotorGearRatio = np.ones(model.nv)
        return
    if source != "srdf":
        raise ValueError(f"{name}: rotor_inertia.source = {source!r} "
                         f"is invalid: must be one of srdf, config, none")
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
    """(nq,) nominal configuration of the full model: the SRDF's ``srdf_configuration`` (else
    the neutral one), with ``base_position``, ``base_rpy`` (roll, pitch, yaw of the base in the
    world, rad) and ``joints`` set on top of it; with ``standing`` the legs are then solved for
    flat soles on the ground from there (:func:`wbto.robots.posture.standing_posture`);
    ``align_feet_to_ground`` shifts the base so that the mean sole height is 0."""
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
        q[:3] = 0.0
    if "base_position" in nominal:
        q[:3] = nominal["base_position"]
    if "base_rpy" in nominal:
        q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(*map(float, nominal["base_rpy"]))).coeffs()
    for name, value in nominal.get("joints", {}).items():
        if not model.existJointName(name):
            raise ValueError(f"nominal.joints: '{name}' is not a joint of {robot_cfg['name']}")
        q[model.joints[model.getJointId(name)].idx_q] = value
    if "standing" in nominal:
        from .posture import standing_posture
        q = standing_posture(model, robot_cfg, q)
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
    model, robot_cfg, urdf, mesh_root, q_full = configured_model(robot_cfg)
    free = set(reduction_joints(model, robot_cfg, reduction))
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
    text, records = mended_urdf(robot_cfg, urdf)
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
        friction_coefficient=float(robot_cfg["friction_coefficient"]),
        joint_groups=dict(robot_cfg.get("joint_groups") or {}), urdf_text=text,
        model_fixes=tuple(records))
