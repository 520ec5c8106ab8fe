"""Offscreen snapshots of a saved plan: MuJoCo's renderer on an EGL context (motion snapshots).

A plan's knots are shown as rendered frames of the MuJoCo model of :func:`.mjcf.build_model`
(with meshes), posed by :class:`.mapping.StateMap` (Pinocchio ``q`` -> ``qpos``) and
``mj_forward``. Only visual elements are added to a copy of that model's spec: a checker floor
texture, a light grey sky, a directional light with shadows and an offscreen buffer of the image
size; the sole boxes (geom group 2) and the URDF collision shapes of links that have a visual
shape are hidden. Obstacle boxes of the plan's scene (``boxes``, see :func:`.mjcf.scene_boxes`)
are drawn (and framed by the camera) like the robot.

Frames (:func:`frame_knots`): ``n`` knots evenly spaced over the motion (first and last
included); each touchdown knot (``knot_kind == "impulse"``) replaces the nearest of them, so the
landing is always shown. Frames are knot states, never interpolated.

Camera (:func:`fit_camera`): one fixed side camera for all frames, looking along +y (world +x to
the right, z up, 8 deg downward), at the smallest distance at which the robot of every frame
(the corners of its geoms' bounding boxes) lies inside the image with a 4 % margin, centred.
The frames thus share one framing: the forward displacement and the jump height are seen
against the floor. The image width follows the robot's extent across the view (height given).
Obstacle boxes count as robot geoms here: the camera frames them too.

GL: the context is created here, explicitly, from the backend that ``MUJOCO_GL`` names, EGL
when the user did not set it (:func:`gl_backend`). ``MUJOCO_GL=egl`` is deliberately *not*
written into the environment before ``mujoco`` is imported: on a machine without the GL
libraries ``import mujoco`` itself then fails (PyOpenGL raises ``AttributeError`` while mujoco
sets up its default context), which would break every MuJoCo stage, and ``wbto.simulation``
imports ``mujoco`` before this module runs anyway. For the same reason :class:`mujoco.Renderer`
is not used (its backend is fixed when ``mujoco`` is first imported); :class:`SnapshotRenderer`
does the same with ``MjvScene``/``MjrContext``/``mjr_render``/``mjr_readPixels``. When no
context can be created, :class:`RenderUnavailable` says why and what to install, in one line.

The videos of the validations (:mod:`.video`) use the same renderer: ``render(decorate=...)``
adds geoms to the scene before it is drawn (the plan's ghost, force arrows; ``ghosts`` makes
room for them) and ``overlays`` draws text over the image.
"""
from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from .mapping import StateMap
from .mjcf import FLOOR_NAME, build_model, prepare_urdf_text

#: what to install for each backend (Debian package names; `make` installs the EGL ones as root)
INSTALL_HINT = {
    "egl": "install the EGL/OpenGL libraries (Debian: apt-get install libegl1 libopengl0 "
           "libegl-mesa0 libgl1-mesa-dri; `make` does it as root)",
    "osmesa": "install OSMesa (Debian: apt-get install libosmesa6) or unset MUJOCO_GL for EGL",
    "glfw": "GLFW needs a display; unset MUJOCO_GL (or set MUJOCO_GL=egl) for offscreen EGL",
}
SOLE_GROUP = 2  # geom group of the sole contact boxes (hidden in the snapshots)
HIDDEN_GROUP = 3  # URDF collision shapes of links that have a visual shape (hidden)
BACKGROUND_RGB = (0.97, 0.97, 0.97)  # sky (top and bottom), for a print figure


class RenderUnavailable(RuntimeError):
    """No OpenGL context for offscreen rendering; the message is one line: why, what to do."""


def gl_backend() -> str:
    """The GL backend used: the user's ``MUJOCO_GL`` (lower case), else ``egl``."""
    return (os.environ.get("MUJOCO_GL") or "egl").strip().lower()


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return f"{type(exc).__name__}: {text}"[:300]


def _unavailable(backend: str, exc: BaseException) -> RenderUnavailable:
    hint = INSTALL_HINT.get(backend, INSTALL_HINT["glfw"])
    return RenderUnavailable(f"MuJoCo offscreen rendering unavailable (MUJOCO_GL={backend}): "
                             f"{_one_line(exc)}; {hint}")


def _missing_libraries(names) -> list:
    """The shared libraries of ``names`` (alternatives joined by '|') that do not load."""
    import ctypes

    missing = []
    for alternatives in names:
        for lib in alternatives.split("|"):
            try:
                ctypes.CDLL(lib)
                break
            except OSError:
                continue
        else:
            missing.append(alternatives.replace("|", " or "))
    return missing


def _gl_context_class(backend: str):
    if backend == "egl":
        missing = _missing_libraries(["libEGL.so.1", "libOpenGL.so.0|libGL.so.1"])
        if missing:
            raise OSError(f"{', '.join(missing)} not found")
        # PyOpenGL's note that its optional C accelerator is not installed: noise in the logs
        logging.getLogger("OpenGL.acceleratesupport").setLevel(logging.WARNING)
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    elif backend in ("glfw", "glx", "enable", "enabled", "on", "true", "1", ""):
        from mujoco.glfw import GLContext
    else:
        raise ValueError(f"unknown MUJOCO_GL value '{backend}' (use egl, osmesa or glfw)")
    return GLContext


# ------------------------------------------------------------------------------------------------
# model

def snapshot_model(robot, sim_cfg: dict | None = None, width: int = 1024,
                   height: int = 1024, boxes=()) -> mujoco.MjModel:
    """The MuJoCo model of :func:`build_model` (meshes on, obstacle ``boxes``) with the
    visual additions above."""
    cfg = dict(sim_cfg or {}, meshes=True)
    spec = build_model(robot, cfg, boxes=boxes).spec.copy()
    spec.visual.global_.offwidth = max(int(width), 1)
    spec.visual.global_.offheight = max(int(height), 1)
    spec.visual.headlight.ambient = [0.45, 0.45, 0.45]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.headlight.specular = [0.1, 0.1, 0.1]
    spec.visual.quality.shadowsize = 2048
    spec.add_texture(name="wbto_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_FLAT, rgb1=BACKGROUND_RGB,
                     rgb2=BACKGROUND_RGB, width=16, height=16)
    spec.add_texture(name="wbto_floor", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.82, 0.82, 0.84],
                     rgb2=[0.70, 0.70, 0.73], width=256, height=256)
    material = spec.add_material(name="wbto_floor", texuniform=True, texrepeat=[4, 4],
                                 reflectance=0.0)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "wbto_floor"
    floor = spec.geom(FLOOR_NAME)
    floor.material = "wbto_floor"
    floor.rgba = [1.0, 1.0, 1.0, 1.0]
    floor.size = [20.0, 20.0, 0.05]  # a finite plane to draw (nothing is simulated here)
    light = spec.worldbody.add_light(name="wbto_sun", pos=[-1.0, -2.0, 4.0],
                                     dir=[0.25, 0.5, -1.0], castshadow=True)
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    light.diffuse = [0.55, 0.55, 0.55]
    light.ambient = [0.1, 0.1, 0.1]
    light.specular = [0.15, 0.15, 0.15]
    model = spec.compile()
    for g in _collision_geoms(robot, model):
        model.geom_group[g] = HIDDEN_GROUP
    return model


def _collision_geoms(robot, model: mujoco.MjModel) -> list:
    """Geom ids of URDF ``<collision>`` shapes of links that also have a ``<visual>`` shape.

    :func:`build_model` renders every URDF shape (all in group 1); MuJoCo's URDF importer puts
    visual shapes in group 1 and collision shapes in group 0, so the URDF text is parsed again
    (no compile) and the geoms are matched by (link name, position among the link's geoms)."""
    text, _ = prepare_urdf_text(robot.urdf_path, robot.mesh_root, True,
                                getattr(robot, "urdf_text", None))
    groups = {body.name: [int(geom.group) for geom in body.geoms]
              for body in mujoco.MjSpec.from_string(text).bodies}
    hidden = []
    for b in range(model.nbody):
        urdf = groups.get(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b))
        if not urdf or 1 not in urdf:  # a link without a visual shape shows its collision one
            continue
        start = int(model.body_geomadr[b])
        for i in range(min(len(urdf), int(model.body_geomnum[b]))):
            if urdf[i] == 0:
                hidden.append(start + i)
    return hidden


# ------------------------------------------------------------------------------------------------
# frames and camera

def frame_knots(t, n: int, knot_kind=None) -> list:
    """Knot indices of ``n`` frames: evenly spaced in time over ``t`` (first and last knot
    included), each touchdown knot (``knot_kind == "impulse"``) replacing the nearest frame."""
    t = np.asarray(t, float)
    n = max(1, min(int(n), len(t)))
    targets = np.linspace(t[0], t[-1], n) if n > 1 else np.array([t[0]])
    knots = [int(np.argmin(np.abs(t - target))) for target in targets]
    if knot_kind is not None:
        for k in np.flatnonzero(np.asarray(knot_kind).astype(str) == "impulse"):
            if int(k) not in knots:
                nearest = int(np.argmin([abs(t[j] - t[k]) for j in knots]))
                knots[nearest] = int(k)
    return sorted(set(knots))


@dataclass(frozen=True)
class Camera:
    """A free MuJoCo camera (look-at point, distance m, azimuth and elevation deg) and the size
    (pixels) of the images it takes."""

    lookat: tuple
    distance: float
    width: int
    height: int
    azimuth: float = 90.0
    elevation: float = -8.0

    def mjv(self) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat
        cam.distance = self.distance
        cam.azimuth = self.azimuth
        cam.elevation = self.elevation
        return cam

    def as_dict(self) -> dict:
        return {"lookat": [float(x) for x in self.lookat], "distance_m": float(self.distance),
                "azimuth_deg": float(self.azimuth), "elevation_deg": float(self.elevation),
                "image_px": [int(self.width), int(self.height)]}


def _robot_geoms(model: mujoco.MjModel) -> np.ndarray:
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_NAME)
    ids = [g for g in range(model.ngeom) if g != floor and model.geom_rgba[g][3] > 0
           and model.geom_group[g] not in (SOLE_GROUP, HIDDEN_GROUP)]
    return np.array(ids, dtype=int)


_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def robot_points(model: mujoco.MjModel, data: mujoco.MjData, geoms) -> np.ndarray:
    """(8 n, 3) world corners of the bounding boxes of the ``n`` geoms at the posed ``data``."""
    points = [data.geom_xpos[g] + (model.geom_aabb[g][:3] + _CORNERS * model.geom_aabb[g][3:])
              @ data.geom_xmat[g].reshape(3, 3).T for g in geoms]
    return np.concatenate(points) if points else np.zeros((0, 3))


def _view_axes(azimuth: float, elevation: float) -> tuple:
    """(right, up, forward) unit vectors of a MuJoCo free camera."""
    az, el = np.radians(azimuth), np.radians(elevation)
    forward = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, forward), forward


def fit_camera(points, height: int, width: int | None = None, fovy_deg: float = 45.0,
               azimuth: float = 90.0, elevation: float = -8.0, margin: float = 0.04,
               aspect_range: tuple = (0.45, 1.6)) -> Camera:
    """The camera (``azimuth``, ``elevation``) that sees every point of ``points`` ((k, 3)
    world, e.g. :func:`robot_points` of every frame) inside the image, ``margin`` (fraction of
    the image) from its edges, from the smallest distance (bisection), the points' projection
    centred in the image (the look-at point moved once across the view, then the distance
    fitted again).

    ``width=None``: the width follows the points' extent across / up the view (clipped to
    ``aspect_range``), so that the robot fills the frame."""
    points = np.asarray(points, float).reshape(-1, 3)
    right, up, forward = _view_axes(azimuth, elevation)
    lookat = (points.min(0) + points.max(0)) / 2
    if width is None:
        rel = points - lookat
        aspect = np.ptp(rel @ right) / max(np.ptp(rel @ up), 1e-9)
        width = 2 * int(round(height * float(np.clip(aspect, *aspect_range)) / 2))
    width, height = int(width), int(height)
    tan_y = np.tan(np.radians(fovy_deg) / 2) * (1.0 - 2.0 * margin)
    tan_x = tan_y * width / height

    def view(lookat, distance):  # tangent coordinates (across, up) of the points, depth
        rel = points - (lookat - distance * forward)
        z = rel @ forward
        return (rel @ right) / np.maximum(z, 1e-9), (rel @ up) / np.maximum(z, 1e-9), z

    def fits(lookat, distance):
        u, v, z = view(lookat, distance)
        return bool(np.all(z > 1e-6) and np.all(np.abs(u) <= tan_x)
                    and np.all(np.abs(v) <= tan_y))

    def fit(lookat):
        near, far = 0.0, 1.0
        while not fits(lookat, far):
            near, far = far, 2.0 * far
        for _ in range(40):
            mid = 0.5 * (near + far)
            near, far = (near, mid) if fits(lookat, mid) else (mid, far)
        return far

    distance = fit(lookat)
    u, v, _ = view(lookat, distance)
    lookat = lookat + distance * (right * (u.min() + u.max()) / 2 + up * (v.min() + v.max()) / 2)
    distance = fit(lookat)
    return Camera(lookat=tuple(float(x) for x in lookat), distance=float(distance), width=width,
                  height=height, azimuth=float(azimuth), elevation=float(elevation))


# ------------------------------------------------------------------------------------------------
# rendering

class SnapshotRenderer:
    """Offscreen RGB renderer of a robot posed by Pinocchio configurations, for images up to
    ``max_width`` x ``max_height`` pixels.

    ``with SnapshotRenderer(robot, sim_cfg) as r: img = r.render(q, r.fit_camera(qs, 480))``;
    :meth:`open` (or the first :meth:`render`) raises :class:`RenderUnavailable` when no GL
    context can be created; everything else works without GL. ``boxes``: obstacles drawn."""

    def __init__(self, robot, sim_cfg: dict | None = None, max_width: int = 1024,
                 max_height: int = 1024, boxes=(), ghosts: int = 0):
        self.max_width, self.max_height = int(max_width), int(max_height)
        self.model = snapshot_model(robot, sim_cfg, self.max_width, self.max_height, boxes)
        self.data = mujoco.MjData(self.model)
        self.state_map = StateMap(robot, self.model)
        self.geoms = _robot_geoms(self.model)
        self._gl = self._context = None
        # ``ghosts``: room for that many more copies of the robot (``decorate`` of render)
        self._scene = mujoco.MjvScene(
            self.model, maxgeom=max(1000, 2 * self.model.ngeom) + int(ghosts) * self.model.ngeom)
        self._option = mujoco.MjvOption()
        self._option.geomgroup[SOLE_GROUP] = 0
        self._option.geomgroup[HIDDEN_GROUP] = 0

    # --- GL -------------------------------------------------------------------------------------
    def open(self) -> "SnapshotRenderer":
        if self._context is not None:
            return self
        backend = gl_backend()
        try:
            self._gl = _gl_context_class(backend)(self.max_width, self.max_height)
            self._gl.make_current()
            self._context = mujoco.MjrContext(self.model,
                                              mujoco.mjtFontScale.mjFONTSCALE_100.value)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        except Exception as exc:  # any failure to get a context: missing library, no device
            self.close()
            raise _unavailable(backend, exc) from exc
        return self

    def close(self) -> None:
        if self._context is not None:
            self._context.free()
            self._context = None
        if self._gl is not None:
            try:
                self._gl.free()
            except Exception:  # noqa: BLE001 (a half-created context)
                pass
            self._gl = None

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    # --- posing and drawing ---------------------------------------------------------------------
    def pose(self, q) -> None:
        """Set ``qpos`` from a Pinocchio configuration and run ``mj_forward``."""
        self.data.qpos[:] = self.state_map.qpos(q)
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def points(self, qs) -> np.ndarray:
        """World corners of the geom bounding boxes of the robot in every configuration."""
        points = []
        for q in qs:
            self.pose(q)
            points.append(robot_points(self.model, self.data, self.geoms))
        return np.concatenate(points)

    def fit_camera(self, qs, height: int, width: int | None = None, **kwargs) -> Camera:
        """The fixed camera of :func:`fit_camera` that frames the configurations ``qs``."""
        camera = fit_camera(self.points(qs), height, width,
                            fovy_deg=float(self.model.vis.global_.fovy), **kwargs)
        if camera.width > self.max_width or camera.height > self.max_height:
            raise ValueError(f"image {camera.width}x{camera.height} px exceeds the renderer's "
                             f"{self.max_width}x{self.max_height}")
        return camera

    @property
    def option(self) -> mujoco.MjvOption:
        """The visualisation options of the scene (sole boxes and hidden shapes off)."""
        return self._option

    def render(self, q, camera: Camera, decorate=None, overlays=()) -> np.ndarray:
        """(height, width, 3) uint8 image of configuration ``q``.

        ``decorate(scene)``, when given, adds geoms to the ``MjvScene`` of ``q`` before it is
        drawn (a ghost robot, arrows: :mod:`.video`); ``overlays``: ``(mjtGridPos, text, text2)``
        tuples drawn over the image by ``mjr_overlay``."""
        self.open()
        self.pose(q)
        rect = mujoco.MjrRect(0, 0, camera.width, camera.height)
        mujoco.mjv_updateScene(self.model, self.data, self._option, None, camera.mjv(),
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        if decorate is not None:
            decorate(self._scene)
        mujoco.mjr_render(rect, self._scene, self._context)
        for gridpos, text, text2 in overlays:
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, gridpos, rect, text, text2,
                               self._context)
        image = np.empty((camera.height, camera.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(image, None, rect, self._context)
        return np.flipud(image).copy()


@dataclass
class Snapshots:
    """Rendered frames of a plan (``images`` None when not rendered) and what they show."""

    knots: list
    times: np.ndarray       # (n,) s
    base: np.ndarray        # (n, 3) base position (world)
    camera: Camera
    images: np.ndarray | None = None  # (n, height, width, 3) uint8
    seconds_per_frame: float | None = None


def plan_frames(arrays: dict, n: int) -> tuple:
    """(knots, times, (n, nq) configurations) of the ``n`` frames of a saved plan."""
    knots = frame_knots(arrays["t"], n, arrays.get("knot_kind"))
    return knots, np.asarray(arrays["t"], float)[knots], np.asarray(arrays["xs"], float)[knots]


def render_plan(robot, arrays: dict, n: int = 6, height: int = 480, width: int | None = None,
                sim_cfg: dict | None = None, render: bool = True, boxes=()) -> Snapshots:
    """Frames of a saved plan (``t``, ``xs``, ``knot_kind``) with the fixed side camera
    (``width=None``: from the robot's extent, see :func:`fit_camera`) and the obstacle
    ``boxes`` of its scene (drawn, framed by the camera).

    With ``render=False`` only the frames and the camera are computed (no GL). Raises
    :class:`RenderUnavailable` when rendering was asked for and no GL context can be made."""
    max_width = int(width) if width else 2 * int(round(height * 1.6 / 2))
    renderer = SnapshotRenderer(robot, sim_cfg, max_width, int(height), boxes)
    knots, times, xs = plan_frames(arrays, n)
    qs = xs[:, :robot.model.nq]
    shots = Snapshots(knots=knots, times=times, base=qs[:, :3].copy(),
                      camera=renderer.fit_camera(qs, height, width))
    if not render:
        return shots
    with renderer:
        start = time.perf_counter()
        shots.images = np.array([renderer.render(q, shots.camera) for q in qs])
        shots.seconds_per_frame = (time.perf_counter() - start) / len(qs)
    return shots
