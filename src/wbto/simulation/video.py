"""MP4 video of a saved MuJoCo validation: the simulated robot, the plan as a ghost, the forces.

Input: the arrays of a validation npz (docs/data-format.md; ``M`` samples at 1 kHz, ``nu``
actuated joints): ``t`` (M,), ``q_sim``/``q_ref`` (M, nu), ``base_sim``/``base_ref`` (M, 3),
``base_quat_sim``/``base_quat_ref`` (M, 4) (x, y, z, w), ``contact_force_left``/``_right``
(M, 3) world-frame floor forces on the soles and ``in_plan`` (M,). Nothing is simulated here:
the saved samples pose the robot.

Frames (:func:`frame_samples`): one every ``1 / fps`` s of simulated time (real-time playback)
from the first sample to ``hold_shown_s`` after the end of the plan, each the nearest sample.
Each frame is two views side by side (:meth:`VideoRenderer.frame`), both rendered by
:class:`.render.SnapshotRenderer` (the snapshot model, EGL):

- a fixed side camera, fitted once by :func:`.render.fit_camera` to the robot of every frame,
  simulated and planned (so a robot that falls, or drifts from its plan, stays in view);
- a tracking camera at a fixed distance, azimuth and elevation, looking at the simulated base
  smoothed by a centred moving average (:func:`smoothed_base`).

In both, the simulated robot is opaque and the plan (``q_ref``, ``base_ref``,
``base_quat_ref``) a transparent ghost of the same robot: its geoms are added to the scene with
``mjv_addGeoms`` from a second ``MjData`` and given the ghost's alpha (and colour). The floor
force on each sole in contact is an arrow from the sole (simulated pose; its centre moved by
``force_arrows.offset_m``, in front of the toes by default, where the leg does not hide it)
along the force, its length proportional to the force. A text overlay names the run and shows
the time and the phase (plan, hold). Every tunable is in ``configs/video.yaml`` (``settings``
below).

Encoding (:func:`encode`): the raw RGB frames are piped to the static ffmpeg of
``imageio-ffmpeg``: H.264 (libx264, yuv420p, one thread), bit-exact flags and no metadata, so
that the same inputs give the same bytes.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from scipy.ndimage import uniform_filter1d

from .render import Camera, SnapshotRenderer

SIDES = ("left", "right")
REQUIRED = ("t", "q_sim", "q_ref", "base_sim", "base_ref", "base_quat_sim", "base_quat_ref",
            "contact_force_left", "contact_force_right", "in_plan")


# ------------------------------------------------------------------------------------------------
# arrays -> frames

def check_arrays(arrays: dict) -> None:
    """Raise ``ValueError`` naming what is missing or inconsistent in validation ``arrays``."""
    missing = [key for key in REQUIRED if key not in arrays]
    if missing:
        hint = (" (validations from before the base orientation was saved: simulate again)"
                if any(key.startswith("base_quat") for key in missing) else "")
        raise ValueError(f"validation arrays lack {', '.join(missing)}{hint}")
    m = len(arrays["t"])
    if m == 0:
        raise ValueError("validation arrays are empty (no sample)")
    widths = {"base_sim": 3, "base_ref": 3, "base_quat_sim": 4, "base_quat_ref": 4,
              "contact_force_left": 3, "contact_force_right": 3}
    for key in REQUIRED[1:]:
        shape = np.shape(arrays[key])
        if shape[0] != m or (key in widths and shape[1:] != (widths[key],)):
            raise ValueError(f"validation array {key} has shape {shape}, expected ({m}, "
                             f"{widths.get(key, 'nu')})")


def configurations(arrays: dict, which: str) -> np.ndarray:
    """(M, 7 + nu) Pinocchio configurations (base position, quaternion x y z w, joints) of the
    simulated (``which="sim"``) or planned (``"ref"``) robot."""
    return np.hstack([np.asarray(arrays[f"base_{which}"], float),
                      np.asarray(arrays[f"base_quat_{which}"], float),
                      np.asarray(arrays[f"q_{which}"], float)])


def nearest_samples(t, times) -> np.ndarray:
    """(F,) index of the sample of ``t`` (M,) nearest to each of ``times`` (F,)."""
    t, times = np.asarray(t, float), np.asarray(times, float)
    if len(t) == 1:
        return np.zeros(len(times), dtype=int)
    right = np.clip(np.searchsorted(t, times), 1, len(t) - 1)
    left = right - 1
    return np.where(times - t[left] <= t[right] - times, left, right).astype(int)


def frame_samples(t, in_plan, fps: int, hold_shown_s: float) -> np.ndarray:
    """(F,) sample indices of the frames: every ``1 / fps`` s of ``t`` (M,) from ``t[0]`` to
    ``hold_shown_s`` after the last sample of the plan (``in_plan`` (M,) bool), at most to
    ``t[-1]``."""
    t = np.asarray(t, float)
    in_plan = np.asarray(in_plan, bool)
    plan_end = float(t[in_plan][-1]) if in_plan.any() else float(t[0])
    end = min(float(t[-1]), plan_end + float(hold_shown_s))
    count = int(np.floor((end - t[0]) * fps + 1e-9)) + 1
    return nearest_samples(t, t[0] + np.arange(count) / float(fps))


def smoothed_base(t, base, window_s: float) -> np.ndarray:
    """(M, 3) centred moving average over ``window_s`` of the base positions ``base`` (M, 3)
    sampled at ``t`` (M,) (the ends repeat the first and last sample)."""
    base = np.asarray(base, float)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    size = 2 * int(round(float(window_s) / dt / 2)) + 1  # odd: centred on each sample
    return uniform_filter1d(base, size=size, axis=0, mode="nearest") if size > 1 else base


def tracking_lookat(arrays: dict, samples, camera_cfg: dict) -> np.ndarray:
    """(F, 3) look-at points of the tracking camera at the frame ``samples`` (F,): the smoothed
    simulated base; its height fixed at the initial base height unless ``follow_height``."""
    lookat = smoothed_base(arrays["t"], arrays["base_sim"], camera_cfg["smoothing_s"])[samples]
    if not camera_cfg["follow_height"]:
        lookat[:, 2] = float(np.asarray(arrays["base_sim"], float)[0, 2])
    return lookat


def phase_of(arrays: dict, k: int) -> str:
    """'plan' or 'hold' at sample ``k``."""
    return "plan" if bool(np.asarray(arrays["in_plan"])[k]) else "hold"


def title_of(info: dict) -> str:
    """'robot / experiment / solver / controller' of a validation JSON (missing: '?')."""
    robot = info.get("robot") or {}
    name = robot.get("name") if isinstance(robot, dict) else robot
    return " / ".join(str(x or "?") for x in (name, info.get("experiment"),
                                               info.get("solver"), info.get("controller")))


# ------------------------------------------------------------------------------------------------
# rendering

class VideoRenderer:
    """Frames ((height, 2 width, 3) uint8) of one validation; see the module docstring.

    ``with VideoRenderer(robot, arrays, settings) as r: image = r.frame(0)``; ``settings`` is
    the ``configs/video.yaml`` mapping, ``boxes`` the obstacles of the scene, ``title`` the text
    overlay's first line. GL is needed only to render (:class:`.render.RenderUnavailable`)."""

    def __init__(self, robot, arrays: dict, settings: dict, sim_cfg: dict | None = None,
                 boxes=(), title: str = ""):
        check_arrays(arrays)
        self.settings, self.title = settings, title
        self.arrays = arrays
        self.width = int(settings["view"]["width_px"])
        self.height = int(settings["view"]["height_px"])
        self.samples = frame_samples(arrays["t"], arrays["in_plan"], int(settings["fps"]),
                                     float(settings["hold_shown_s"]))
        self.q_sim = configurations(arrays, "sim")
        self.q_ref = configurations(arrays, "ref")
        self.forces = {side: np.asarray(arrays[f"contact_force_{side}"], float)
                       for side in SIDES}
        self.renderer = SnapshotRenderer(robot, sim_cfg, self.width, self.height, boxes,
                                         ghosts=1)
        model = self.renderer.model
        model.vis.quality.offsamples = int(settings["view"]["multisamples"])  # before GL opens
        self.ghost_data = mujoco.MjData(model)
        self.soles = {side: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"sole_{side}")
                      for side in SIDES}
        self.side_camera = self._side_camera()
        self.lookat = tracking_lookat(arrays, self.samples, settings["tracking_camera"])

    def __len__(self) -> int:
        return len(self.samples)

    def __enter__(self):
        self.renderer.open()
        return self

    def __exit__(self, *exc):
        self.renderer.close()

    # --- cameras --------------------------------------------------------------------------------
    def _side_camera(self) -> Camera:
        cfg = self.settings["side_camera"]
        qs = np.concatenate([self.q_sim[self.samples], self.q_ref[self.samples]])
        return self.renderer.fit_camera(qs, self.height, self.width,
                                        azimuth=float(cfg["azimuth_deg"]),
                                        elevation=float(cfg["elevation_deg"]),
                                        margin=float(cfg["margin"]))

    def tracking_camera(self, i: int) -> Camera:
        """The tracking camera of frame ``i``."""
        cfg = self.settings["tracking_camera"]
        return Camera(lookat=tuple(float(x) for x in self.lookat[i]),
                      distance=float(cfg["distance_m"]), width=self.width, height=self.height,
                      azimuth=float(cfg["azimuth_deg"]), elevation=float(cfg["elevation_deg"]))

    # --- decorations ----------------------------------------------------------------------------
    def _add_ghost(self, scene: mujoco.MjvScene, k: int) -> None:
        """Append the planned robot at sample ``k`` to ``scene``, transparent."""
        model, cfg = self.renderer.model, self.settings["ghost"]
        self.ghost_data.qpos[:] = self.renderer.state_map.qpos(self.q_ref[k])
        mujoco.mj_kinematics(model, self.ghost_data)
        first = scene.ngeom
        mujoco.mjv_addGeoms(model, self.ghost_data, self.renderer.option, mujoco.MjvPerturb(),
                            mujoco.mjtCatBit.mjCAT_DYNAMIC.value, scene)
        for g in range(first, scene.ngeom):
            rgba = scene.geoms[g].rgba
            if cfg["rgb"] is not None:
                rgba[:3] = cfg["rgb"]
            rgba[3] = float(cfg["alpha"])

    def sole_points(self, offset=(0.0, 0.0, 0.0)) -> dict:
        """World point (3,) of each sole in the posed (simulated) robot: the centre of its
        bottom face moved by ``offset`` (3,) m along the sole's axes (x forward, y outward:
        +y for the left sole, -y for the right one, z up)."""
        model, data = self.renderer.model, self.renderer.data
        points = {}
        for side, g in self.soles.items():
            if g < 0:
                continue
            axes = data.geom_xmat[g].reshape(3, 3)
            local = np.array(offset, float) * [1.0, 1.0 if side == "left" else -1.0, 1.0]
            local[2] -= model.geom_size[g][2]
            points[side] = data.geom_xpos[g] + axes @ local
        return points

    def _add_arrows(self, scene: mujoco.MjvScene, k: int) -> None:
        """Append one arrow per sole in contact at sample ``k`` (force above the threshold)."""
        cfg = self.settings["force_arrows"]
        rgba = np.asarray(cfg["rgba"], np.float32)
        for side, start in self.sole_points(cfg["offset_m"]).items():
            force = self.forces[side][k]
            if np.linalg.norm(force) <= float(cfg["min_force_n"]) \
                    or scene.ngeom >= scene.maxgeom:
                continue
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                                np.eye(3).ravel(), rgba)
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, float(cfg["width_m"]),
                                 start, start + float(cfg["scale_m_per_n"]) * force)
            scene.ngeom += 1

    def _overlays(self, k: int, view: str) -> list:
        """mjr_overlay texts of ``view`` ('side' or 'tracking') at sample ``k``."""
        if not self.settings["overlay"]:
            return []
        grid = mujoco.mjtGridPos
        if view == "side":
            time_text = f"t = {float(self.arrays['t'][k]):.2f} s   {phase_of(self.arrays, k)}"
            return [(grid.mjGRID_TOPLEFT, self.title, ""),
                    (grid.mjGRID_BOTTOMLEFT, time_text, "")]
        return [(grid.mjGRID_TOPLEFT, "opaque: MuJoCo\nghost: plan\narrows: floor forces", "")]

    # --- frames ---------------------------------------------------------------------------------
    def frame(self, i: int, ghost: bool = True, forces: bool = True) -> np.ndarray:
        """(height, 2 width, 3) uint8 image of frame ``i``: side view | tracking view."""
        k = int(self.samples[i])

        def decorate(scene):
            if ghost:
                self._add_ghost(scene, k)
            if forces:
                self._add_arrows(scene, k)

        views = [self.renderer.render(self.q_sim[k], camera, decorate, self._overlays(k, view))
                 for view, camera in (("side", self.side_camera),
                                      ("tracking", self.tracking_camera(i)))]
        return np.ascontiguousarray(np.concatenate(views, axis=1))

    def frames(self):
        """Every frame in order (a generator)."""
        for i in range(len(self)):
            yield self.frame(i)


# ------------------------------------------------------------------------------------------------
# encoding

def ffmpeg_command(width: int, height: int, fps: int, encoder: dict, out) -> list:
    """The ffmpeg call that reads raw RGB frames (``width`` x ``height``) on stdin and writes a
    reproducible H.264 MP4 to ``out``."""
    import imageio_ffmpeg

    return [imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-hide_banner", "-loglevel", "error",
            "-y", "-filter_threads", "1",
            "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{int(width)}x{int(height)}",
            "-framerate", str(int(fps)), "-i", "pipe:0",
            "-an", "-map_metadata", "-1", "-map_chapters", "-1",
            "-c:v", "libx264", "-preset", str(encoder["preset"]), "-crf", str(int(encoder["crf"])),
            "-pix_fmt", "yuv420p", "-threads", "1",
            "-fflags", "+bitexact", "-flags:v", "+bitexact", "-movflags", "+faststart",
            "-f", "mp4", str(out)]


def encode(frames, path, width: int, height: int, fps: int, encoder: dict,
           on_frame=None) -> int:
    """Write ``frames`` (an iterable of (height, width, 3) uint8 images) to the MP4 ``path``
    (atomically: a temporary file next to it, then renamed); returns the number of frames.
    ``on_frame(count)`` is called after each frame. Raises ``RuntimeError`` with ffmpeg's
    message when it fails, ``ValueError`` for a frame of another size."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if width % 2 or height % 2:
        raise ValueError(f"frame size {width}x{height}: H.264 4:2:0 needs even sizes")
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.mp4")  # created by ffmpeg (umask)
    count = 0
    with tempfile.TemporaryFile() as errors:
        proc = subprocess.Popen(ffmpeg_command(width, height, fps, encoder, tmp),
                                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=errors)
        try:
            for image in frames:
                if image.shape != (height, width, 3) or image.dtype != np.uint8:
                    raise ValueError(f"frame {count} is {image.shape} {image.dtype}, expected "
                                     f"({height}, {width}, 3) uint8")
                proc.stdin.write(np.ascontiguousarray(image).tobytes())
                count += 1
                if on_frame is not None:
                    on_frame(count)
            proc.stdin.close()
            status = proc.wait()
        except BrokenPipeError:
            status = proc.wait()
        except BaseException:
            proc.kill()
            proc.wait()
            tmp.unlink(missing_ok=True)
            raise
        if status != 0 or count == 0:
            errors.seek(0)
            message = " ".join(errors.read().decode(errors="replace").split())[:500]
            tmp.unlink(missing_ok=True)
            raise RuntimeError(f"ffmpeg failed (exit {status}) writing {path}: "
                               f"{message or 'no frame written'}")
    os.replace(tmp, path)
    return count


class Progress:
    """Progress lines on ``stream``: frames done / total, at most every ``interval_s`` wall
    seconds (and at the last frame)."""

    def __init__(self, label: str, total: int, interval_s: float, stream=None):
        self.label, self.total, self.interval = label, int(total), float(interval_s)
        self.stream = stream if stream is not None else sys.stderr
        self.start = self.last = time.perf_counter()

    def __call__(self, done: int) -> None:
        now = time.perf_counter()
        if now - self.last < self.interval and done < self.total:
            return
        self.last = now
        print(f"[video] {self.label}: frame {done} / {self.total}, {now - self.start:.0f} s "
              f"({(now - self.start) / max(done, 1):.2f} s per frame)", file=self.stream,
              flush=True)


def render_video(robot, arrays: dict, settings: dict, path, sim_cfg: dict | None = None,
                 boxes=(), title: str = "", stream=None) -> dict:
    """Render the validation ``arrays`` to the MP4 ``path`` (see the module docstring);
    returns what was written and how long it took: ``frames``, ``width_px``, ``height_px``,
    ``fps``, ``video_s`` (simulated seconds shown), ``wall_s``, ``seconds_per_frame`` and
    ``seconds_per_video_second``. Progress goes to ``stream`` (default: stderr). Raises
    :class:`.render.RenderUnavailable` when no GL context can be created."""
    video = VideoRenderer(robot, arrays, settings, sim_cfg, boxes, title)
    fps = int(settings["fps"])
    progress = Progress(title or str(path), len(video), settings["progress_interval_s"], stream)
    start = time.perf_counter()
    with video:
        count = encode(video.frames(), path, 2 * video.width, video.height, fps,
                       settings["encoder"], progress)
    wall = time.perf_counter() - start
    return {"frames": count, "width_px": 2 * video.width, "height_px": video.height,
            "fps": fps, "video_s": count / fps, "wall_s": wall,
            "seconds_per_frame": wall / count, "seconds_per_video_second": wall * fps / count}
