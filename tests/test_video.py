"""Videos of a MuJoCo validation (wbto.simulation.video): frame times, the ghost, the force
arrows, the MP4 (decoded back, byte-identical twice), configs/video.yaml and its schema, and the
workflow script's path without GL (workflow/scripts/video.py).

A tiny synthetic validation of Talos (standing, 0.3 s) stands in for a simulated one; views of
64 x 48 pixels. The GL tests skip, with the reason, only when no GL context can be created."""
import copy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

import conftest
from wbto.config import ConfigError, load_config
from wbto.simulation import render, video

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = load_config(ROOT / "configs" / "video.yaml", "video")
WIDTH, HEIGHT = 64, 48
SAMPLES, PLAN_SAMPLES = 301, 200  # 1 kHz: 0.3 s, the plan 0.2 s of it
GHOST_OFFSET = (0.5, 0.0, 0.0)  # the plan 0.5 m ahead of the robot: side by side in the views


def small_settings(**changes) -> dict:
    """configs/video.yaml with small views and no anti-aliasing (fast); ``changes`` by key."""
    out = copy.deepcopy(SETTINGS)
    out["view"].update(width_px=WIDTH, height_px=HEIGHT, multisamples=0)
    out["progress_interval_s"] = 0.01
    out["force_arrows"].update(scale_m_per_n=0.001, width_m=0.08)  # 600 N: 0.6 m, visible
    for key, value in changes.items():
        out[key] = value
    return out


def synthetic_validation(robot, ghost_offset=GHOST_OFFSET, force=(0.0, 0.0, 600.0)) -> dict:
    """Validation arrays of the nominal standing robot; the plan moved by ``ghost_offset``, the
    left sole pushed by ``force`` (N, world), the right one free."""
    q = np.asarray(robot.q_nominal, float)
    t = 1e-3 * np.arange(SAMPLES)

    def tile(x):
        return np.tile(np.asarray(x, float), (SAMPLES, 1))

    return {"t": t, "q_sim": tile(q[7:]), "q_ref": tile(q[7:]), "base_sim": tile(q[:3]),
            "base_ref": tile(q[:3] + np.asarray(ghost_offset)), "base_quat_sim": tile(q[3:7]),
            "base_quat_ref": tile(q[3:7]), "contact_force_left": tile(force),
            "contact_force_right": tile(np.zeros(3)), "in_plan": np.arange(SAMPLES) < PLAN_SAMPLES}


def changed(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels that differ by more than 10 grey levels in a channel."""
    return float(np.any(np.abs(a.astype(int) - b.astype(int)) > 10, axis=2).mean())


def open_or_skip(renderer):
    try:
        return renderer.__enter__()
    except render.RenderUnavailable as exc:
        pytest.skip(f"no GL context for offscreen rendering: {exc}")


@pytest.fixture(scope="module")
def frames(talos):
    """(robot's frame, without ghost, without arrows, robot alone far away) of frame 0."""
    arrays = synthetic_validation(talos)
    renderer = video.VideoRenderer(talos, arrays, small_settings(overlay=False), {"meshes": True})
    open_or_skip(renderer)
    try:
        full = renderer.frame(0)
        no_ghost = renderer.frame(0, ghost=False)
        no_arrow = renderer.frame(0, forces=False)
        bare = renderer.frame(0, ghost=False, forces=False)
    finally:
        renderer.__exit__()
    return SimpleNamespace(full=full, no_ghost=no_ghost, no_arrow=no_arrow, bare=bare,
                           renderer=renderer)


# ---------------------------------------------------------------- no GL needed

def test_frame_samples_real_time_and_hold_cut():
    t = 1e-3 * np.arange(3001)  # 3 s
    in_plan = t < 1.0 - 1e-9  # the plan's last sample at 0.999 s
    samples = video.frame_samples(t, in_plan, fps=30, hold_shown_s=0.5)
    assert samples[0] == 0 and np.all(np.diff(samples) >= 33) and np.all(np.diff(samples) <= 34)
    assert t[samples[-1]] == pytest.approx(1.4667, abs=1e-3)  # <= 0.999 + 0.5 s, every 1/30 s
    assert len(samples) == 45
    assert len(video.frame_samples(t, in_plan, 30, 600.0)) == 91  # the hold: to t[-1]
    assert list(video.nearest_samples(t, [0.0104, 0.0106, 5.0])) == [10, 11, 3000]


def test_tracking_camera_follows_smoothed_base(talos):
    arrays = synthetic_validation(talos)
    arrays["base_sim"][:, 0] = np.linspace(0.0, 0.3, SAMPLES)  # walking forward
    samples = video.frame_samples(arrays["t"], arrays["in_plan"], 30, 1.0)
    cfg = dict(SETTINGS["tracking_camera"], smoothing_s=0.05, follow_height=False)
    lookat = video.tracking_lookat(arrays, samples, cfg)
    assert lookat.shape == (len(samples), 3)
    assert np.allclose(lookat[3:-3, 0], arrays["base_sim"][samples[3:-3], 0], atol=1e-9)
    assert np.allclose(lookat[:, 2], talos.q_nominal[2])


def test_missing_orientation_is_named(talos):
    arrays = synthetic_validation(talos)
    del arrays["base_quat_sim"]
    with pytest.raises(ValueError, match="base_quat_sim.*simulate again"):
        video.check_arrays(arrays)
    arrays = synthetic_validation(talos)
    arrays["q_ref"] = arrays["q_ref"][:-1]
    with pytest.raises(ValueError, match="q_ref has shape"):
        video.check_arrays(arrays)


def test_ffmpeg_command_is_reproducible():
    cmd = video.ffmpeg_command(128, 48, 30, SETTINGS["encoder"], "out.mp4")
    text = " ".join(cmd)
    for flags in ("-c:v libx264", "-pix_fmt yuv420p", "-threads 1", "-fflags +bitexact",
                  "-flags:v +bitexact", "-map_metadata -1", "-s 128x48", "-framerate 30"):
        assert flags in text
    with pytest.raises(ValueError, match="even"):
        video.encode([], "x.mp4", 127, 48, 30, SETTINGS["encoder"])


@pytest.mark.parametrize("change, key, words", [
    (lambda d: d["view"].__setitem__("width_px", 641), "view.width_px", ["641", "multiple of 2"]),
    (lambda d: d["ghost"].__setitem__("alpha", 1.5), "ghost.alpha", ["1.5", "must be <= 1"]),
    (lambda d: d.__setitem__("fps", 0), "fps", ["0", "must be >= 1"]),
    (lambda d: d["force_arrows"].__setitem__("scale_m_per_n", -1), "force_arrows.scale_m_per_n",
     ["must be >= 0"]),
    (lambda d: d["tracking_camera"].pop("distance_m"), "tracking_camera.distance_m",
     ["missing required key"]),
    (lambda d: d["encoder"].__setitem__("preset", "fastest"), "encoder.preset",
     ["'fastest'", "one of"]),
    (lambda d: d.__setitem__("fsp", 30), "fsp", ["unknown key", "fps"]),
])
def test_config_rejects_bad_values_naming_the_key(tmp_path, change, key, words):
    data = yaml.safe_load((ROOT / "configs" / "video.yaml").read_text())
    change(data)
    path = tmp_path / "video.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        load_config(path, "video")
    assert info.value.key == key
    for word in words:
        assert word in str(info.value), str(info.value)


def test_script_without_gl_fails_with_one_line(talos, tmp_path, capfd):
    script = conftest.load_script("workflow/scripts/video.py", "wbto_video_script")
    reason = "MuJoCo offscreen rendering unavailable (MUJOCO_GL=egl): test; install EGL"
    arrays = synthetic_validation(talos)
    np.savez(tmp_path / "pd.npz", **arrays)
    (tmp_path / "pd.json").write_text('{"robot": {"name": "talos"}, "controller": "pd"}')
    (tmp_path / "sol.json").write_text(
        '{"robot": {"name": "talos", "reduction": "arms_free"}, "experiment": "tiny"}')
    smk = SimpleNamespace(
        input=SimpleNamespace(npz=str(tmp_path / "pd.npz"), json=str(tmp_path / "pd.json"),
                              solution=str(tmp_path / "sol.json"),
                              robot=str(ROOT / "configs/robots/talos.yaml"),
                              simulation=str(ROOT / "configs/simulation.yaml"),
                              video=str(ROOT / "configs/video.yaml")),
        output=SimpleNamespace(mp4=str(tmp_path / "pd.mp4")),
        params=SimpleNamespace(timing=str(tmp_path / "timing.json")), log=[])

    def no_gl(*args, **kwargs):
        raise render.RenderUnavailable(reason)

    with pytest.raises(SystemExit) as info:
        script.main(smk, render_video=no_gl)
    assert info.value.code == 1
    err = capfd.readouterr().err
    assert f"wbto: {reason}" in err and "Traceback" not in err
    assert not (tmp_path / "pd.mp4").exists() and not (tmp_path / "timing.json").exists()


# ---------------------------------------------------------------- GL

def test_frame_has_two_views(frames):
    assert frames.full.shape == (HEIGHT, 2 * WIDTH, 3) and frames.full.dtype == np.uint8
    side, tracking = frames.bare[:, :WIDTH], frames.bare[:, WIDTH:]
    assert changed(side, tracking) > 0.02  # two different cameras


def test_ghost_is_drawn_and_transparent(frames):
    assert changed(frames.no_ghost, frames.full) > 0.01  # the plan, 0.5 m ahead, is visible


def test_force_arrow_appears_with_a_force(frames, talos):
    assert changed(frames.no_arrow, frames.full) > 0.002
    # no force: no arrow (the frame equals the one without arrows)
    arrays = synthetic_validation(talos, force=(0.0, 0.0, 0.0))
    renderer = video.VideoRenderer(talos, arrays, small_settings(overlay=False), {"meshes": True})
    with renderer:
        assert np.array_equal(renderer.frame(0), frames.no_arrow)


def test_mp4_decodes_and_is_byte_identical(talos, tmp_path, capfd):
    import imageio_ffmpeg

    arrays = synthetic_validation(talos)
    settings = small_settings()
    paths = [tmp_path / "a.mp4", tmp_path / "b" / "a.mp4"]
    try:
        stats = [video.render_video(talos, arrays, settings, p, {"meshes": True},
                                    title="talos / tiny / penalty / pd") for p in paths]
    except render.RenderUnavailable as exc:
        pytest.skip(f"no GL context for offscreen rendering: {exc}")
    assert stats[0]["frames"] == 10 and stats[0]["width_px"] == 2 * WIDTH  # 0.3 s at 30 fps
    assert "frame 10 / 10" in capfd.readouterr().err
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert not list(tmp_path.glob(".*tmp*"))  # no temporary file left
    reader = imageio_ffmpeg.read_frames(str(paths[0]))
    meta = next(reader)
    decoded = [np.frombuffer(f, np.uint8).reshape(HEIGHT, 2 * WIDTH, 3) for f in reader]
    assert tuple(meta["size"]) == (2 * WIDTH, HEIGHT) and meta["fps"] == 30
    assert len(decoded) == 10
    assert decoded[0].std() > 10  # a picture, not a blank frame
