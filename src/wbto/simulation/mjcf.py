"""Build the MuJoCo model of a reduced robot from the same URDF as the Pinocchio model.

The URDF text is parsed by MuJoCo's URDF importer with a ``<mujoco><compiler .../></mujoco>``
extension (static bodies are not fused, inertias are taken from the URDF only, mesh paths are
absolute). The text is the robot's ``urdf_text`` when the robot config's ``model_fixes`` mended
its link inertias (the text the Pinocchio model was built from: both have the same inertias),
else the URDF file. Then, on the :class:`mujoco.MjSpec`:

* a free joint is added to the root body (the Pinocchio free-flyer);
* every joint that the reduction locks is removed and its locked angle is baked into the child
  body's placement, so that MuJoCo's kinematic tree equals the reduced Pinocchio model;
* the joint equalities that the importer makes of URDF ``<mimic>`` elements are removed when
  the reduction locks either joint (the Pinocchio model loads mimic joints as joints of their
  own); a mimic pair that the reduction keeps free is refused (:class:`MimicJointError`);
* joint damping / dry friction of the URDF are zeroed (the planner does not model them) and the
  armature is set from ``robot.model.armature``;
* all URDF geoms become visual only (no collisions); each foot gets a thin sole box (length x
  width of the sole rectangle, bottom face on the sole frame plane; the sole frame is a URDF
  frame or one that the robot config defines by a link and an offset, placed in the body of
  its link either way: :func:`_sole_placement`) and a ground plane is added:
  without obstacles the only contacts are sole-vs-floor;
* obstacles (``boxes``: the ``scene.boxes`` of a problem description, axis-aligned world boxes
  ``{"name", "center" (3,) m, "size" (3,) full edge lengths m}``) become static world box geoms
  ``obstacle_<name>``. They collide with the soles and with the URDF ``<collision>`` geoms of
  each leg's shank (the bodies from the knee joint's child body down to, not including, the
  foot) and foot (the subtree of the last joint above the sole: the foot link, the sole link
  and its fixed children), which are then collision geoms too (bit 2) but still collide
  neither with the floor nor with each other (:func:`leg_geoms` finds them by the kinematic
  tree, see there). Without boxes nothing of this is added or changed;
* one ``general`` actuator on each actuated joint, in the order of ``robot.actuated_joints``:
  unit gain, affine bias (zero until a controller sets its PD gains, see
  :meth:`wbto.simulation.controllers.Controller.configure`), unlimited ctrl and
  forcerange = +- the torque limit (the total joint torque is clipped).
"""
from __future__ import annotations

import re
import sys
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

#: Mesh formats that MuJoCo loads.
SUPPORTED_MESH_EXTENSIONS = (".stl", ".obj", ".msh")
FREE_JOINT_NAME = "root_freejoint"
FLOOR_NAME = "floor"

OBSTACLE_PREFIX = "obstacle_"

# geom collision bits: soles collide with the floor (and obstacles); leg geoms with obstacles only
_SOLE_CONTYPE, _FLOOR_CONAFFINITY = 1, 1
_LEG_CONTYPE = 2
_NETFORCE = 3  # MuJoCo contact sensor reduction "netforce" (one world-frame net force)
_OBSTACLE_CONAFFINITY = _SOLE_CONTYPE | _LEG_CONTYPE


@dataclass
class MujocoRobot:
    """A compiled MuJoCo model of a reduced robot and the names needed to map states."""

    model: mujoco.MjModel
    spec: mujoco.MjSpec
    root_body: str
    sole_geoms: dict  # "left"/"right" -> geom id
    floor_geom: int
    dropped_meshes: tuple  # mesh files that were not loaded (unsupported or degenerate)
    box_geoms: dict = field(default_factory=dict)  # obstacle name -> geom id (boxes only)
    #: "left"/"right" -> {"foot": geom ids, "shank": geom ids} (boxes only; see leg_geoms)
    leg_geoms: dict = field(default_factory=dict)

    @cached_property
    def actuator_force_sensor(self) -> int:
        """Address in ``sensordata`` of the actuator forces (nu,), in actuator order (MuJoCo's
        ``actuatorfrc`` sensors, one per actuator: ``data.actuator_force`` of the step)."""
        adr = [int(self.model.sensor_adr[mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_SENSOR, f"actuator_force_{i}")])
            for i in range(self.model.nu)]
        if adr and adr != list(range(adr[0], adr[0] + len(adr))):
            raise ValueError("the actuator force sensors are not contiguous")
        return adr[0] if adr else 0

    @cached_property
    def sole_sensors(self) -> dict:
        """"left"/"right" -> address in ``sensordata`` of the floor force on that sole (3,)."""
        return {side: int(self.model.sensor_adr[mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_SENSOR, f"floor_force_{side}")])
            for side in self.sole_geoms}


# ------------------------------------------------------------------------------------------------
# URDF text preparation

def _resolve_mesh(filename: str, urdf_path: Path, mesh_root: Path) -> Path:
    if filename.startswith("package://"):
        return (Path(mesh_root) / filename[len("package://"):]).resolve()
    if filename.startswith("file://"):
        return Path(filename[len("file://"):]).resolve()
    path = Path(filename)
    return path if path.is_absolute() else (urdf_path.parent / path).resolve()


def _mesh_is_loadable(path: Path) -> bool:
    """True when ``path`` exists, has a supported format and (for STL) at least 4 vertices."""
    if path.suffix.lower() not in SUPPORTED_MESH_EXTENSIONS or not path.is_file():
        return False
    if path.suffix.lower() != ".stl":
        return True
    raw = path.read_bytes()
    if len(raw) < 84:
        return False
    ntri = int(np.frombuffer(raw[80:84], dtype="<u4")[0])
    if len(raw) != 84 + 50 * ntri:  # ASCII STL or corrupt: MuJoCo reads binary STL only
        return False
    tris = np.frombuffer(raw[84:], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                   ("a", "<u2")]))
    vertices = tris["v"].reshape(-1, 3)
    # four distinct vertices among the first 64 settle it; only then the full (slow) count
    if len(np.unique(vertices[:64], axis=0)) >= 4:
        return True
    return len(np.unique(vertices, axis=0)) >= 4


def prepare_urdf_text(urdf_path: Path, mesh_root: Path, meshes: bool = True,
                      text: str | None = None) -> tuple:
    """(URDF text ready for MuJoCo, tuple of dropped mesh files).

    ``text``: the URDF text to prepare (a mended one, see ``Robot.urdf_text``); default the
    file ``urdf_path``, against whose folder relative mesh paths resolve either way. Mesh URIs
    (``package://`` against ``mesh_root``, relative against the URDF folder) become absolute
    paths; unloadable meshes (unsupported format, missing, fewer than 4 vertices) are removed
    together with their ``<visual>``/``<collision>`` element. With ``meshes=False`` every visual
    and collision element is removed (fastest; the dynamics only need the inertias).
    """
    urdf_path = Path(urdf_path)
    text = urdf_path.read_text() if text is None else text
    dropped = []

    def keep_element(match: re.Match) -> str:
        element = match.group(0)
        if not meshes:
            return ""
        found = re.search(r'filename\s*=\s*"([^"]*)"', element)
        if found is None:  # primitive shape
            return element
        path = _resolve_mesh(found.group(1), urdf_path, mesh_root)
        if not _mesh_is_loadable(path):
            dropped.append(str(path))
            return ""
        return element[:found.start(1)] + str(path) + element[found.end(1):]

    text = re.sub(r"<(visual|collision)\b.*?</\1\s*>", keep_element, text, flags=re.S)
    extension = ('<mujoco><compiler fusestatic="false" discardvisual="false" strippath="false" '
                 'inertiafromgeom="false" balanceinertia="false" boundmass="0" boundinertia="0" '
                 'angle="radian"/></mujoco>')
    text = re.sub(r"(<robot\b[^>]*>)", lambda m: m.group(1) + extension, text, count=1)
    return text, tuple(sorted(set(dropped)))


# ------------------------------------------------------------------------------------------------
# model building

def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def _lock_joint(spec: mujoco.MjSpec, name: str, angle: float) -> None:
    """Remove hinge ``name`` and bake the rotation by ``angle`` into its body's placement."""
    joint = spec.joint(name)
    if joint is None:
        raise ValueError(f"locked joint '{name}' is not a MuJoCo joint")
    if joint.type != mujoco.mjtJoint.mjJNT_HINGE:
        raise ValueError(f"locked joint '{name}': only hinge joints can be locked")
    body = joint.parent
    axis = np.asarray(joint.axis, float)
    axis = axis / np.linalg.norm(axis)
    p = np.asarray(joint.pos, float)
    q_rot = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q_rot, axis, angle - float(joint.ref))
    r_rot = np.zeros(9)
    mujoco.mju_quat2Mat(r_rot, q_rot)
    q_body = np.asarray(body.quat, float) / np.linalg.norm(body.quat)
    r_body = np.zeros(9)
    mujoco.mju_quat2Mat(r_body, q_body)
    # child placement: T_body * Trans(p) * Rot(axis, angle) * Trans(-p)
    body.pos = np.asarray(body.pos, float) + r_body.reshape(3, 3) @ (p - r_rot.reshape(3, 3) @ p)
    body.quat = _quat_mul(q_body, q_rot)
    spec.delete(joint)


class MimicJointError(ValueError):
    """A URDF ``<mimic>`` pair that the reduction keeps free (``joint`` mimics ``mimicked``):
    MuJoCo would tie them, the planner's model moves them independently."""

    def __init__(self, joint: str, mimicked: str, reduction: str):
        super().__init__(f"joint '{joint}' mimics joint '{mimicked}' in the URDF and reduction "
                         f"'{reduction}' keeps both free: the planner's model (Pinocchio) moves "
                         f"them independently, MuJoCo would tie them; lock one of them "
                         f"(reductions.{reduction})")
        self.joint, self.mimicked, self.reduction = joint, mimicked, reduction


def _drop_mimic_equalities(spec: mujoco.MjSpec, reduction: str) -> None:
    """Remove the joint equalities (URDF ``<mimic>``) of which a joint is locked or absent;
    raise :class:`MimicJointError` for one whose joints are both kept."""
    joints = {j.name for j in spec.joints}
    for eq in list(spec.equalities):
        if eq.type != mujoco.mjtEq.mjEQ_JOINT:
            continue
        names = [n for n in (eq.name1, eq.name2) if n]
        if all(n in joints for n in names):
            if len(names) == 2:
                raise MimicJointError(names[0], names[1], reduction)
            continue
        spec.delete(eq)


def _sole_placement(robot, body_names: set, frame_name: str) -> tuple:
    """(MuJoCo body name, pin.SE3 of the sole frame in that body) for a Pinocchio frame."""
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.q_nominal)
    fid = model.getFrameId(frame_name)
    cur = fid
    while True:
        frame = model.frames[cur]
        if frame.type == pin.FrameType.BODY and frame.name in body_names:
            break
        if cur == frame.parentFrame or frame.parentFrame >= len(model.frames):
            raise ValueError(f"sole frame '{frame_name}': no MuJoCo body among its parents")
        cur = frame.parentFrame
    body = model.frames[cur].name
    return body, data.oMf[cur].actInv(data.oMf[fid])


def scene_boxes(description: dict | None) -> list:
    """The obstacle boxes (``scene.boxes``) of a problem description or solution JSON, checked:
    ``[{"name": str, "center": [x, y, z] m, "size": [lx, ly, lz] m}]`` (world frame, axis
    aligned, full edge lengths > 0, unique names); ``[]`` when it has none."""
    boxes = ((description or {}).get("scene") or {}).get("boxes") or []
    out, names = [], set()
    for i, box in enumerate(boxes):
        name = str(box.get("name") or f"box{i + 1}")
        center = np.asarray(box.get("center"), float).reshape(-1)
        size = np.asarray(box.get("size"), float).reshape(-1)
        if name in names or center.shape != (3,) or size.shape != (3,) \
                or not np.all(np.isfinite(center)) or not np.all(size > 0):
            raise ValueError(f"scene.boxes[{i}] ('{name}'): needs a unique name, a finite "
                             f"center (3,) and a positive size (3,)")
        names.add(name)
        out.append({"name": name, "center": center.tolist(), "size": size.tolist()})
    return out


def _subtree(body) -> list:
    out = [body]
    for child in body.bodies:
        out += _subtree(child)
    return out


def _knee(robot, chain: list):
    """The knee body of a leg: of the jointed bodies ``chain`` (hip first, ankle last), the one
    whose joint origin at the nominal posture is farthest from both the first and the last
    joint origin (hip and ankle joints share, nearly, one point each)."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.q_nominal)
    points = [data.oMi[model.getJointId(body.joints[0].name)].translation for body in chain]
    reach = [min(np.linalg.norm(p - points[0]), np.linalg.norm(p - points[-1])) for p in points]
    return chain[int(np.argmax(reach))]


def leg_geoms(robot, spec: mujoco.MjSpec, collision: dict, sole_geoms: dict) -> dict:
    """{side: {"foot": [geoms], "shank": [geoms]}} of the legs of ``spec`` (MjsGeom objects).

    The chain of a leg is the path of bodies from the free-floating root down to the body of
    its sole geom (``sole_geoms[side]``); its jointed bodies run from the hip to the ankle. The
    foot is the subtree of the last jointed body (foot link, sole link, their fixed children);
    the shank is the subtree of the knee body (:func:`_knee`) without the foot. Each group
    holds the URDF ``<collision>`` geoms of its bodies (``collision``: body name -> indices of
    its collision geoms among its geoms); the foot also holds the sole box.
    """
    out = {}
    for side, sole in sole_geoms.items():
        chain, body = [], sole.parent
        while body.parent.name != spec.worldbody.name:
            chain.append(body)
            body = body.parent
        jointed = [b for b in reversed(chain) if len(b.joints) == 1]
        if len(jointed) < 3:
            raise ValueError(f"{side} leg: {len(jointed)} joints from the root to the sole, "
                             f"no knee to find (obstacles need shank geoms)")
        foot = _subtree(jointed[-1])
        foot_names = {b.name for b in foot}
        shank = [b for b in _subtree(_knee(robot, jointed)) if b.name not in foot_names]

        def geoms(bodies):
            return [list(b.geoms)[i] for b in bodies for i in collision.get(b.name, ())]
        out[side] = {"foot": geoms(foot) + [sole], "shank": geoms(shank)}
    return out


def _add_obstacles(spec: mujoco.MjSpec, robot, boxes: list, collision: dict, sole_geoms: dict,
                   params: dict) -> tuple:
    """Box geoms of ``boxes`` in the world body and collision bits on the leg geoms;
    ({name: box geom}, leg geoms of :func:`leg_geoms`). ``params``: geom contact attributes."""
    legs = leg_geoms(robot, spec, collision, sole_geoms)
    bare = [f"{side} {group}" for side, groups in legs.items()
            for group, geoms in groups.items() if len(geoms) <= (group == "foot")]
    if bare:  # no geoms, or the sole box only
        print(f"[wbto.simulation] {robot.name}: no collision geometry on the {', '.join(bare)} "
              f"(meshes off?): obstacles do not touch it", file=sys.stderr)
    for side, groups in legs.items():
        for geom in groups["foot"] + groups["shank"]:
            if geom is not sole_geoms[side]:  # the sole box keeps its own bits
                geom.contype, geom.conaffinity = _LEG_CONTYPE, 0
                for key, value in params.items():
                    setattr(geom, key, value)
    out = {}
    for box in scene_boxes({"scene": {"boxes": list(boxes)}}):
        geom = spec.worldbody.add_geom(name=OBSTACLE_PREFIX + box["name"],
                                       type=mujoco.mjtGeom.mjGEOM_BOX, pos=box["center"],
                                       size=[0.5 * x for x in box["size"]])
        geom.contype, geom.conaffinity = 0, _OBSTACLE_CONAFFINITY
        for key, value in params.items():
            setattr(geom, key, value)
        geom.rgba = [0.55, 0.42, 0.3, 1.0]
        out[box["name"]] = geom
    return out, legs


def build_model(robot, sim_cfg: dict | None = None, boxes=()) -> MujocoRobot:
    """Compile the MuJoCo model of ``robot`` (a :class:`wbto.robots.Robot`).

    ``sim_cfg`` is the ``configs/simulation.yaml`` mapping (keys used: ``dt``, ``integrator``,
    ``meshes``, ``joint_limits``, ``contact``); missing keys take MuJoCo-neutral defaults.
    ``boxes``: obstacle boxes (see :func:`scene_boxes`); without any the model is the same as
    before obstacles existed. With ``meshes`` off no URDF geom is loaded: only the soles touch
    the boxes (one line on stderr says so).
    """
    cfg = dict(sim_cfg or {})
    contact = dict(cfg.get("contact", {}))
    text, dropped = prepare_urdf_text(robot.urdf_path, robot.mesh_root, cfg.get("meshes", True),
                                      getattr(robot, "urdf_text", None))
    if dropped:
        print(f"[wbto.simulation] {robot.name}: dropped {len(dropped)} unloadable meshes "
              f"(visual only)", file=sys.stderr)
    spec = mujoco.MjSpec.from_string(text)
    spec.modelname = f"{robot.name}_{robot.reduction}"

    roots = list(spec.worldbody.bodies)
    if len(roots) != 1:
        raise ValueError(f"expected one root link below the world, found {[b.name for b in roots]}")
    root = roots[0]
    root.add_freejoint(name=FREE_JOINT_NAME)

    # joints: lock, zero URDF damping/friction, armature, limits
    for name, angle in robot.locked_joints.items():
        _lock_joint(spec, name, angle)
    _drop_mimic_equalities(spec, robot.reduction)
    model = robot.model
    if np.any(np.asarray(model.armature[:6]) != 0.0):
        raise ValueError("free-flyer armature must be zero (MuJoCo free joint is world-aligned)")
    spec_joints = {j.name: j for j in spec.joints}
    for name in robot.actuated_joints:
        if name not in spec_joints:
            raise ValueError(f"actuated joint '{name}' missing in the MuJoCo model")
    for joint in spec.joints:
        if joint.name == FREE_JOINT_NAME:
            continue
        if joint.name not in robot.actuated_joints:
            raise ValueError(f"MuJoCo joint '{joint.name}' is neither actuated nor locked")
        joint.damping = np.zeros_like(np.asarray(joint.damping, float))
        joint.stiffness = np.zeros_like(np.asarray(joint.stiffness, float))
        joint.frictionloss = 0.0
        jmodel = model.joints[model.getJointId(joint.name)]
        joint.armature = float(model.armature[jmodel.idx_v])
        if not cfg.get("joint_limits", True):
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        else:  # the robot's limits, with its config's overrides (joint_limits)
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [float(model.lowerPositionLimit[jmodel.idx_q]),
                           float(model.upperPositionLimit[jmodel.idx_q])]

    # geoms: URDF geoms are visual only (the importer put <collision> geoms in group 0)
    collision = {b.name: [i for i, g in enumerate(b.geoms) if g.group == 0]
                 for b in spec.bodies}
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0
        geom.group = 1
        geom.density = 0.0

    mu = float(robot.friction_coefficient)
    friction = [mu, float(contact.get("torsional_friction", 0.005)),
                float(contact.get("rolling_friction", 0.0001))]
    solref = [float(x) for x in contact.get("solref", [0.02, 1.0])]
    solimp = [float(x) for x in contact.get("solimp", [0.9, 0.95, 0.001, 0.5, 2.0])]
    thickness = float(contact.get("sole_thickness", 0.01))
    body_names = {b.name for b in spec.bodies}
    sole_names, sole_specs = {}, {}
    for side, foot in robot.feet.items():
        body_name, placement = _sole_placement(robot, body_names, foot.frame)
        centre = placement.translation + placement.rotation @ np.array([0.0, 0.0, thickness / 2])
        quat = pin.Quaternion(placement.rotation).coeffs()  # x, y, z, w
        geom = spec.body(body_name).add_geom(
            name=f"sole_{side}", type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[foot.length / 2, foot.width / 2, thickness / 2], pos=centre,
            quat=[quat[3], quat[0], quat[1], quat[2]])
        geom.contype, geom.conaffinity = _SOLE_CONTYPE, 0
        geom.condim = int(contact.get("condim", 3))
        geom.friction = friction
        geom.solref, geom.solimp = solref, solimp
        geom.density = 0.0
        geom.group = 2
        geom.rgba = [0.8, 0.3, 0.2, 0.6]
        sole_names[side] = f"sole_{side}"
        sole_specs[side] = geom
    floor = spec.worldbody.add_geom(name=FLOOR_NAME, type=mujoco.mjtGeom.mjGEOM_PLANE,
                                    size=[0.0, 0.0, 0.05])
    floor.contype, floor.conaffinity = 0, _FLOOR_CONAFFINITY
    floor.condim = int(contact.get("condim", 3))
    floor.friction = friction
    floor.solref, floor.solimp = solref, solimp
    floor.rgba = [0.6, 0.6, 0.65, 1.0]
    box_specs, leg_specs = {}, {}
    if boxes:
        params = {"condim": int(contact.get("condim", 3)), "friction": friction,
                  "solref": solref, "solimp": solimp}
        box_specs, leg_specs = _add_obstacles(spec, robot, boxes, collision, sole_specs, params)

    # one actuator per actuated joint, in the order of robot.actuated_joints: a `general`
    # actuator with unit gain and an affine bias, force = ctrl + biasprm[1] q + biasprm[2] qdot,
    # clipped to +- the torque limit (forcerange). The bias is zero here (a plain motor); the
    # controller sets biasprm = (0, -kp, -kd) on the compiled model so that the PD law is
    # evaluated by MuJoCo and implicitfast integrates its -kd qdot term implicitly (see
    # wbto.simulation.controllers). ctrl is not limited: it is u_ff + kp q_ref + kd v_ref.
    limits = robot.torque_limits
    for name, limit in zip(robot.actuated_joints, limits):
        gain = np.zeros(10)
        gain[0] = 1.0
        spec.add_actuator(name=f"motor_{name}", target=name,
                          trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          dyntype=mujoco.mjtDyn.mjDYN_NONE,
                          gaintype=mujoco.mjtGain.mjGAIN_FIXED, gainprm=gain,
                          biastype=mujoco.mjtBias.mjBIAS_AFFINE, biasprm=np.zeros(10),
                          ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE,
                          forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                          forcerange=[-float(limit), float(limit)])

    # options
    spec.option.timestep = float(cfg.get("dt", 0.001))
    spec.option.gravity = np.asarray(model.gravity.linear, float)
    integrator = str(cfg.get("integrator", "implicitfast")).upper()
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator}")
    spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{str(contact.get('cone', 'elliptic')).upper()}")
    spec.option.impratio = float(contact.get("impratio", 1.0))
    # the floor's force on each sole, summed over their contacts, world frame (MuJoCo's contact
    # sensor: geom1 = floor, geom2 = sole, data force, reduce netforce, one slot), computed in
    # mj_step / mj_forward for the state it starts from (sole_contact_forces reads it)
    for side, name in sole_names.items():
        spec.add_sensor(name=f"floor_force_{side}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=FLOOR_NAME,
                        reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=name,
                        intprm=[1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE), _NETFORCE, 1])
    # each actuator's force (data.actuator_force), for the records of a rollout
    for i, actuator in enumerate(spec.actuators):
        spec.add_sensor(name=f"actuator_force_{i}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=actuator.name)

    mj_model = spec.compile()
    return MujocoRobot(
        model=mj_model, spec=spec, root_body=root.name,
        sole_geoms={side: mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, name)
                    for side, name in sole_names.items()},
        floor_geom=mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_NAME),
        dropped_meshes=dropped,
        box_geoms={name: geom.id for name, geom in box_specs.items()},
        leg_geoms={side: {group: tuple(g.id for g in geoms) for group, geoms in groups.items()}
                   for side, groups in leg_specs.items()})


def sole_contact_forces(mj: MujocoRobot, data: mujoco.MjData) -> dict:
    """World-frame contact force (3,) exerted by the floor on each sole ("left"/"right") at the
    state of the last ``mj_step`` / ``mj_forward``; contacts with obstacles are not counted (see
    :func:`obstacle_contacts`).

    Read from the model's contact sensors (:func:`build_model`: floor -> sole, net force, world
    frame), which MuJoCo computes inside the step; :func:`sole_contact_forces_reference` sums the
    contacts one at a time (``mj_contactForce``), and a test checks that both agree."""
    return {side: data.sensordata[adr:adr + 3].copy() for side, adr in mj.sole_sensors.items()}


def sole_contact_forces_reference(mj: MujocoRobot, data: mujoco.MjData) -> dict:
    """:func:`sole_contact_forces` one contact at a time through ``mj_contactForce`` (any cone):
    the readable reference of the fast path."""
    out = {side: np.zeros(3) for side in mj.sole_geoms}
    n = data.ncon
    by_geom = {gid: side for side, gid in mj.sole_geoms.items()}
    wrench = np.zeros(6)
    for i in range(n):
        geom_a, geom_b = int(data.contact.geom1[i]), int(data.contact.geom2[i])
        side = by_geom.get(geom_a, by_geom.get(geom_b))
        if side is None or mj.floor_geom not in (geom_a, geom_b):
            continue
        mujoco.mj_contactForce(mj.model, data, i, wrench)
        frame = data.contact.frame[i].reshape(3, 3)  # rows: normal, tangent1, tangent2 (world)
        # mj_contactForce: force in the contact frame whose normal points from geom1 to geom2;
        # a positive normal force pushes geom2 away from geom1
        force = frame.T @ wrench[:3]
        out[side] += force if geom_b == mj.sole_geoms[side] else -force
    return out


def obstacle_contacts(mj: MujocoRobot, data: mujoco.MjData) -> list:
    """[(obstacle name, other geom id, penetration m >= 0)] of the contacts in ``data`` that
    involve an obstacle box (``con.dist`` < 0 is a penetration; margins are zero)."""
    by_geom = {gid: name for name, gid in mj.box_geoms.items()}
    out = []
    for i in range(data.ncon if by_geom else 0):
        con = data.contact[i]
        name = by_geom.get(con.geom1, by_geom.get(con.geom2))
        if name is not None:
            other = con.geom2 if con.geom1 in by_geom else con.geom1
            out.append((name, int(other), max(0.0, -float(con.dist))))
    return out
