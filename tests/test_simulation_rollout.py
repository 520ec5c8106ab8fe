"""The rollout loop (mujoco.rollout, for controllers whose ctrl does not depend on the state)
against the step loop, its readable reference: identical arrays and summaries."""
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

import wbto.simulation.run as run
from wbto.robots import load_robot
from wbto.simulation.controllers import make_controller
from wbto.simulation.interpolation import interpolate_plan
from wbto.simulation.mjcf import build_model
from wbto.simulation.run import simulate_plan

from test_simulation import standing_plan

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TIMING_KEYS = {"real_time_factor", "wall_time_s", "controller_us_per_step"}


def load(path):
    return yaml.safe_load(Path(path).read_text())


@pytest.fixture(scope="module")
def talos():
    return load_robot(load(CONFIGS / "robots" / "talos.yaml"), "fixed_arms")


def both_loops(robot, plan, controller_cfg, sim_cfg, monkeypatch):
    """{rollout setting: (arrays, summary, loop that ran)}."""
    ran = []
    for name in ("_step_loop", "_rollout_loop"):
        real = getattr(run, name)
        monkeypatch.setattr(run, name, lambda *a, _real=real, _n=name: ran.append(_n) or _real(*a))
    out = {}
    for rollout in (False, True):
        arrays, summary = simulate_plan(robot, plan, controller_cfg, dict(sim_cfg, rollout=rollout))
        out[rollout] = (arrays, summary, ran[-1])
    return out


def assert_identical(out):
    (a0, s0, _), (a1, s1, _) = out[False], out[True]
    assert a0.keys() == a1.keys()
    for key in a0:
        np.testing.assert_array_equal(a1[key], a0[key], err_msg=key)  # bit for bit
    assert {k for k in s0 if s0[k] != s1[k]} <= TIMING_KEYS | {"loop"}


@pytest.mark.parametrize("push", [None, {"weight_fraction": 0.4, "duration_s": 0.1,
                                         "direction": [0, 1, 0], "at": "hold", "delay_s": 0.1}])
def test_rollout_loop_gives_the_step_loops_arrays(talos, push, monkeypatch):
    """PD with implicit damping: the same mj_step inputs, so the same states; progress chunks
    of 0.15 s (the push falls inside one, across a chunk border at 0.45 s)."""
    sim = dict(load(CONFIGS / "simulation.yaml"), meshes=False, hold_s=0.3,
               progress_interval=0.15, push=push)
    out = both_loops(talos, standing_plan(talos, 0.3), load(CONFIGS / "controllers" / "pd.yaml"),
                     sim, monkeypatch)
    assert out[False][2] == "_step_loop" and out[True][2] == "_rollout_loop"
    assert out[False][1]["loop"] == "steps" and out[True][1]["loop"] == "rollout"
    assert_identical(out)
    arrays, summary, _ = out[True]
    # the push moved the base (standing still: below 1 cm)
    print(f"largest base deviation {summary['max_base_deviation']:.4f} m")
    assert (summary["max_base_deviation"] > 0.03) is (push is not None)
    assert np.abs(arrays["tau"]).max() > 1.0 and np.abs(arrays["contact_force_left"]).max() > 1.0


def test_state_dependent_controllers_keep_the_step_loop(talos, monkeypatch):
    """Explicit damping (the PD reads q, v): no open-loop controls, the step loop runs."""
    sim = dict(load(CONFIGS / "simulation.yaml"), meshes=False, hold_s=0.0, progress_interval=0)
    pd = dict(load(CONFIGS / "controllers" / "pd.yaml"), damping="explicit")
    out = both_loops(talos, standing_plan(talos, 0.1), pd, sim, monkeypatch)
    assert out[True][2] == "_step_loop"
    assert_identical(out)


def test_open_loop_controls_are_the_per_step_controls(talos):
    plan = standing_plan(talos, 0.2)
    reference = interpolate_plan(plan, dt=0.001, hold_s=0.1, controls="cubic")
    ctrl = make_controller(talos, load(CONFIGS / "controllers" / "pd.yaml"), reference)
    ahead = ctrl.open_loop_controls()
    q, v = talos.q_nominal, np.zeros(talos.model.nv)
    assert ahead.shape == (len(reference), talos.nu)
    for k in (0, 7, len(reference) - 1):
        np.testing.assert_array_equal(ahead[k], ctrl(k, q, v))


def test_actuator_force_sensors_are_the_actuator_forces(talos):
    sim = dict(load(CONFIGS / "simulation.yaml"), meshes=False)
    mj = build_model(talos, sim)
    data = mujoco.MjData(mj.model)
    mujoco.mj_resetDataKeyframe(mj.model, data, 0) if mj.model.nkey else None
    data.ctrl[:] = np.linspace(-5.0, 5.0, mj.model.nu)
    mujoco.mj_step(mj.model, data)
    adr = mj.actuator_force_sensor
    np.testing.assert_array_equal(data.sensordata[adr:adr + mj.model.nu], data.actuator_force)
    assert np.abs(data.actuator_force).max() > 1.0


@pytest.mark.parametrize("damping", ["implicit", "explicit"])  # rollout loop, step loop
def test_stop_at_fall_gives_the_whole_runs_verdict_and_prefix(talos, damping):
    """A push that topples Talos: stopped at the fall, the same fall time and the whole run's
    arrays up to it; without a fall the run is not cut."""
    pd = dict(load(CONFIGS / "controllers" / "pd.yaml"), damping=damping)
    plan = standing_plan(talos, 0.1)
    for fraction, falls in ((1.0, True), (0.05, False)):
        push = {"weight_fraction": fraction, "duration_s": 0.1, "direction": [0, 1, 0],
                "at": "hold", "delay_s": 0.1}
        sim = dict(load(CONFIGS / "simulation.yaml"), meshes=False, hold_s=1.2,
                   progress_interval=0, push=push)
        a_full, s_full = simulate_plan(talos, plan, pd, sim)
        a_cut, s_cut = simulate_plan(talos, plan, pd, sim, stop_at_fall=True)
        assert s_cut["loop"] == ("rollout" if damping == "implicit" else "steps")
        assert s_full["upright"] is s_cut["upright"] is (not falls)
        assert s_cut["fallen_at_s"] == s_full["fallen_at_s"]
        assert s_cut["stopped_at_fall"] is falls and "stopped_at_fall" not in s_full
        m = len(a_cut["t"])
        if falls:
            assert a_cut["t"][-1] == s_full["fallen_at_s"] and m < len(a_full["t"]) - 300
        else:
            assert m == len(a_full["t"])
        for key in a_cut:
            np.testing.assert_array_equal(a_cut[key], a_full[key][:m], err_msg=key)
