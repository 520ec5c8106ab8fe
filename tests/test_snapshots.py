"""Motion snapshots: offscreen rendering of a plan (wbto.simulation.render) and the figure
script's composition, including its path without GL (workflow/scripts/figures/snapshots.py)."""
import json
from pathlib import Path

import numpy as np
import pytest

import conftest
from wbto.analysis import plotting, sidecar
from wbto.simulation import render

ROOT = Path(__file__).resolve().parents[1]
WIDTH, HEIGHT = 64, 48


def load_script():
    return conftest.load_script("workflow/scripts/figures/snapshots.py", "wbto_fig_snapshots")


def tiny_plan(robot, knots: int = 3, impulse=None) -> dict:
    """The nominal state repeated (zero velocity), 0.1 s apart; knot ``impulse`` a touchdown."""
    x = np.concatenate([robot.q_nominal, np.zeros(robot.model.nv)])
    kinds = np.array(["contact"] * (knots - 1))
    if impulse is not None:
        kinds[impulse] = "impulse"
    return {"t": 0.1 * np.arange(knots), "xs": np.tile(x, (knots, 1)), "knot_kind": kinds,
            "in_contact_left": np.ones(knots - 1, bool),
            "in_contact_right": np.ones(knots - 1, bool)}


@pytest.fixture(scope="module")
def renderer(talos):
    return render.SnapshotRenderer(talos, {"meshes": True}, WIDTH, HEIGHT)


def test_frame_knots_evenly_spaced_with_touchdown():
    t = 0.01 * np.arange(101)
    kinds = np.array(["contact"] * 100)
    assert render.frame_knots(t, 5, kinds) == [0, 25, 50, 75, 100]
    kinds[43] = "impulse"
    assert render.frame_knots(t, 5, kinds) == [0, 25, 43, 75, 100]  # replaces 50, the nearest
    assert render.frame_knots(t, 1) == [0]


def test_camera_holds_points():
    box = np.array([[-0.2, -0.3, 0.0], [0.5, 0.3, 1.8]])
    points = np.array([[x, y, z] for x in box[:, 0] for y in box[:, 1] for z in box[:, 2]])
    cam = render.fit_camera(points, HEIGHT, elevation=0.0)
    assert cam.height == HEIGHT and 0.45 * HEIGHT - 2 <= cam.width <= 1.6 * HEIGHT + 2
    assert np.allclose(cam.lookat, [0.15, 0.0, 0.9])  # symmetric view: the box centre
    closer = render.fit_camera(points, HEIGHT, cam.width, elevation=0.0, margin=0.0)
    assert closer.distance < cam.distance  # the margin moves the camera back


def test_render_frames(renderer, talos):
    q0 = np.array(talos.q_nominal, float)
    q1 = q0.copy()
    q1[0] += 0.3  # the base 0.3 m forward
    away = q0.copy()
    away[0] += 1e3  # out of view: the background only
    camera = renderer.fit_camera([q0, q1], HEIGHT, WIDTH)
    assert (camera.width, camera.height) == (WIDTH, HEIGHT)
    try:
        with renderer:
            images = [renderer.render(q, camera) for q in (q0, q1, away)]
    except render.RenderUnavailable as exc:
        pytest.skip(f"no GL context for offscreen rendering: {exc}")
    for image in images:
        assert image.shape == (HEIGHT, WIDTH, 3) and image.dtype == np.uint8
    background = images[2].astype(int)
    for image in images[:2]:  # the robot covers a visible part of the frame
        robot_pixels = np.any(np.abs(image.astype(int) - background) > 10, axis=2)
        assert 0.02 < robot_pixels.mean() < 0.9
    assert np.abs(images[0].astype(int) - images[1].astype(int)).max() > 10  # moved robot


def test_render_plan(talos):
    try:
        shots = render.render_plan(talos, tiny_plan(talos), n=2, height=HEIGHT, width=WIDTH,
                                   sim_cfg={"meshes": True})
    except render.RenderUnavailable as exc:
        pytest.skip(f"no GL context for offscreen rendering: {exc}")
    assert shots.knots == [0, 2] and np.allclose(shots.times, [0.0, 0.2])
    assert shots.images.shape == (2, HEIGHT, WIDTH, 3)
    assert np.array_equal(shots.images[0], shots.images[1])  # the same state twice


def test_figure_without_gl(talos, tmp_path, capfd):
    """RenderUnavailable -> a one-line text figure, rendered: false, the reason on stderr."""
    script = load_script()
    reason = "MuJoCo offscreen rendering unavailable (MUJOCO_GL=egl): test; install EGL"

    def no_gl(*args, render=True, **kwargs):
        if render:
            raise script.render.RenderUnavailable(reason)
        return script.render.render_plan(*args, render=False, **kwargs)

    plan = tiny_plan(talos, knots=4, impulse=2)  # frames: knots 0, 3 -> 0, 2 (touchdown)
    meta = {"robot": {"name": "talos", "reduction": "arms_free"}, "experiment": "tiny",
            "solver": "penalty", "status": "max_iterations"}
    plotting.use_style()
    fig, numbers = script.snapshot_figure(talos, plan, meta, {"meshes": True}, frames=2,
                                          height=HEIGHT, width=WIDTH, render_plan=no_gl)
    texts = [t.get_text() for t in fig.texts]
    assert any(reason in t.replace("\n", " ") for t in texts)
    assert "NOT CONVERGED" in fig._suptitle.get_text()
    assert f"wbto: {reason}" in capfd.readouterr().err
    assert numbers["rendered"] is False
    assert [f["knot"] for f in numbers["frames"]] == [0, 2]
    assert numbers["frames"][1]["phase"] == "touchdown"
    assert numbers["frames"][0]["base_xyz_m"] == pytest.approx(list(talos.q_nominal[:3]))
    plotting.save(fig, tmp_path / "snapshots.pdf")
    sidecar.write(tmp_path / "snapshots.json", numbers)
    assert (tmp_path / "snapshots.pdf").read_bytes().startswith(b"%PDF")
    assert json.loads((tmp_path / "snapshots.json").read_text())["rendered"] is False


def test_compose_strip():
    script = load_script()
    plotting.use_style()
    images = np.zeros((3, HEIGHT, WIDTH, 3), np.uint8)
    fig = script.compose(images, ["t = 0.00 s", "t = 0.10 s", "t = 0.20 s"], "title")
    assert len(fig.axes) == 3 and fig.axes[1].get_xlabel() == "t = 0.10 s"
