"""Simulate a saved plan in MuJoCo with a tracking controller and measure the tracking."""
from __future__ import annotations

import math
import sys
import dataclasses
import time
from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np

from .controllers import controller_kind, make_controller
from .interpolation import first_double_support_after_step, interpolate_plan
from .mapping import StateMap
from .mjcf import build_model, obstacle_contacts


def _tilt(q: np.ndarray) -> float:
    """Angle (rad) between the base z axis and the world vertical (Pinocchio ``q``)."""
    return _tilt_of_quaternion(q[3:7])


def _tilt_of_quaternion(quat: np.ndarray) -> float:
    """:func:`_tilt` of the base quaternion (x, y, z, w)."""
    x, y, z, w = quat.tolist()
    zz = 1.0 - 2.0 * (x * x + y * y) / (x * x + y * y + z * z + w * w)  # R[2, 2]
    return math.acos(min(1.0, max(-1.0, zz)))


def flight_mask(force_left: np.ndarray, force_right: np.ndarray) -> np.ndarray:
    """(M,) True at the steps where neither sole touches the floor in MuJoCo."""
    return (np.abs(force_left).sum(axis=1) == 0.0) & (np.abs(force_right).sum(axis=1) == 0.0)


def torque_sign_flips(tau: np.ndarray, mask: np.ndarray, limits: np.ndarray,
                      threshold: float = 0.01) -> tuple:
    """Torque chatter: ((nu,) fraction of step pairs with a sign flip, number of pairs).

    A pair (k, k+1) counts when both steps are in ``mask`` and the applied torque changes sign
    with both magnitudes above ``threshold`` x the torque limit (a slow zero crossing through
    small torques is not chatter). The fraction is per joint over the pairs in ``mask``.
    """
    tau = np.asarray(tau, float)
    mask = np.asarray(mask, bool)
    pairs = mask[1:] & mask[:-1]
    big = np.abs(tau) > threshold * np.asarray(limits, float)[None, :]
    flips = (np.sign(tau[1:]) != np.sign(tau[:-1])) & big[1:] & big[:-1] & pairs[:, None]
    n = int(pairs.sum())
    return (flips.sum(axis=0) / n if n else np.zeros(tau.shape[1])), n


PUSH_AT = ("hold", "double_support")


def push_window(push: dict, reference, plan: dict) -> tuple:
    """(start, end) time (s) of ``push`` on the reference's time grid.

    ``at: hold``: ``delay_s`` after the end of the plan; ``at: double_support``: ``delay_s``
    after the first planned touchdown that ends a single support (the walks' double support),
    read from the plan's contact flags."""
    at = str(push.get("at", "hold"))
    delay, duration = float(push.get("delay_s", 0.0)), float(push["duration_s"])
    if at == "hold":
        start = float(reference.t[reference.in_plan][-1]) + delay
    elif at == "double_support":
        if "in_contact_left" not in plan:
            raise ValueError("push.at = 'double_support': the plan has no contact flags")
        first = first_double_support_after_step(plan, reference.t)
        if first is None:
            raise ValueError("push.at = 'double_support': the plan has no double support "
                             "after a single support (no step)")
        start = float(reference.t[first]) + delay
    else:
        raise ValueError(f"push.at = '{at}' is invalid: one of {list(PUSH_AT)}")
    return start, start + duration


def _obstacle_summary(mj, hits: list, t: np.ndarray, in_plan: np.ndarray) -> dict:
    """``obstacle_contacts`` of the summary from ``hits`` ((M,) lists of
    :func:`obstacle_contacts`, one per step; ``t`` (M,) s, ``in_plan`` (M,) bool)."""
    steps = np.array([bool(h) for h in hits], dtype=bool)
    first = int(np.argmax(steps)) if steps.any() else None
    bodies = {mujoco.mj_id2name(mj.model, mujoco.mjtObj.mjOBJ_BODY,
                                int(mj.model.geom_bodyid[c[1]])) for h in hits for c in h}
    return {
        "count_steps": int(steps.sum()),
        "in_plan_steps": int((steps & in_plan).sum()),
        "first_time_s": None if first is None else float(t[first]),
        "max_penetration_m": float(max((c[2] for h in hits for c in h), default=0.0)),
        "boxes": {name: int(sum(any(c[0] == name for c in h) for h in hits))
                  for name in mj.box_geoms},
        "robot_bodies": sorted(bodies),
    }


def _first_samples(reference, m: int):
    """``reference`` cut to its first ``m`` samples."""
    cut = {name: getattr(reference, name)[:m] for name in ("t", "q", "v", "u", "in_plan")}
    for name in ("K", "a"):
        value = getattr(reference, name)
        cut[name] = None if value is None else value[:m]
    return dataclasses.replace(reference, **cut)


@dataclass
class _LoopSetup:
    """What a simulation loop reads: the models, the controller, the reference (M samples),
    the push (``pushing`` (M,) bool: the samples inside its window, ``push_force`` (3,) N on
    ``base_body``), the fall thresholds and the progress interval (s of simulated time)."""

    robot: object
    mj: object
    data: mujoco.MjData
    smap: StateMap
    controller: object
    reference: object
    dt: float
    pushing: np.ndarray
    push_force: np.ndarray
    base_body: int
    min_height: float
    max_tilt: float
    progress: float
    stop_at_fall: bool = False

    def fallen(self, base_height: float, tilt: float) -> bool:
        """The fall test of one step: base below ``min_height`` or tilted beyond ``max_tilt``."""
        return base_height < self.min_height or tilt > self.max_tilt


@dataclass
class _Records:
    """Per step k of the M steps: ``out`` q_sim / v_sim (joints) and tau (applied torques), the
    base position and quaternion (Pinocchio order), the tilt (rad), the floor force on each
    sole, all of the state of step k; obstacle ``hits``; the fall time; wall times (s)."""

    out: dict
    base: np.ndarray
    quat: np.ndarray
    tilt: np.ndarray
    forces: dict
    hits: list
    fallen_at: float | None
    wall: float
    controller_wall: float
    steps: int = 0  # steps simulated: M, or up to the fall with stop_at_fall


def _empty_records(setup: _LoopSetup) -> _Records:
    m, nu = len(setup.reference), setup.robot.nu
    return _Records(out={key: np.zeros((m, nu)) for key in ("q_sim", "v_sim", "tau")},
                    base=np.zeros((m, 3)), quat=np.zeros((m, 4)), tilt=np.zeros(m),
                    forces={side: np.zeros((m, 3)) for side in setup.mj.sole_geoms}, hits=[],
                    fallen_at=None, wall=0.0, controller_wall=0.0, steps=m)


def _report(setup: _LoopSetup, sim_t: float, next_report: float) -> float:
    """Print a progress line when ``sim_t`` reached ``next_report``; the next report time."""
    if setup.progress > 0 and sim_t >= next_report - 1e-9:
        print(f"[simulate] {setup.robot.name}: t = {sim_t:.2f} / "
              f"{len(setup.reference) * setup.dt:.2f} s", file=sys.stderr, flush=True)
        next_report += setup.progress
    return next_report


def _step_loop(setup: _LoopSetup) -> _Records:
    """The simulation loop one ``mj_step`` at a time, the controller called at every step with
    the measured state: the reference of :func:`_rollout_loop`, and the loop of every
    controller whose torques depend on the state."""
    rec = _empty_records(setup)
    mj, data, smap, controller, reference = (setup.mj, setup.data, setup.smap,
                                             setup.controller, setup.reference)
    model, out, pushing = mj.model, rec.out, setup.pushing
    sole_sensors = list(mj.sole_sensors.items())  # sole_contact_forces, without its copies
    next_report = setup.progress
    wall0 = time.perf_counter()
    for k in range(len(reference)):
        q, v = smap.to_pinocchio(data.qpos, data.qvel)
        c0 = time.perf_counter()
        data.ctrl[:] = controller(k, q, v)
        rec.controller_wall += time.perf_counter() - c0
        data.xfrc_applied[setup.base_body, :3] = setup.push_force if pushing[k] else 0.0
        mujoco.mj_step(model, data)
        # mj_step evaluated the actuators at the state of step k: the torques applied over it
        out["q_sim"][k], out["v_sim"][k], out["tau"][k] = q[7:], v[6:], data.actuator_force
        rec.base[k], rec.quat[k] = q[:3], q[3:7]
        rec.tilt[k] = _tilt(q)
        # contacts of the state of step k (mj_step ran mj_forward on it)
        for side, adr in sole_sensors:
            rec.forces[side][k] = data.sensordata[adr:adr + 3]
        if mj.box_geoms:
            rec.hits.append(obstacle_contacts(mj, data))
        if rec.fallen_at is None and setup.fallen(q[2], rec.tilt[k]):
            rec.fallen_at = float(reference.t[k])
            if setup.stop_at_fall:
                rec.steps = k + 1
                break
        next_report = _report(setup, (k + 1) * setup.dt, next_report)
        if not np.isfinite(data.qpos).all():
            raise FloatingPointError(f"MuJoCo state diverged at t = {reference.t[k]:.3f} s")
    rec.wall = time.perf_counter() - wall0
    return rec


def _rollout_loop(setup: _LoopSetup, controls: np.ndarray) -> _Records:
    """:func:`_step_loop` for a controller whose ``ctrl`` does not depend on the measured state
    (``controls`` (M, nu), :meth:`.Controller.open_loop_controls`): the steps run in
    ``mujoco.rollout`` (MuJoCo's own C loop, one thread), in chunks of ``progress_interval``;
    the records are computed from the states it returns. The same ``mj_step`` calls on the same
    inputs as the step loop: identical arrays (tests/test_simulation_rollout.py)."""
    rec = _empty_records(setup)
    mj, data, smap, reference = setup.mj, setup.data, setup.smap, setup.reference
    model, m, nu = mj.model, len(reference), setup.robot.nu
    c0 = time.perf_counter()
    spec_in = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED)
    ncontrol = mujoco.mj_stateSize(model, spec_in)
    inputs = np.zeros((m, ncontrol))
    inputs[:, :nu] = controls
    column = mujoco.mj_stateSize(model, int(mujoco.mjtState.mjSTATE_CTRL)) + 6 * setup.base_body
    inputs[setup.pushing, column:column + 3] = setup.push_force
    rec.controller_wall = time.perf_counter() - c0
    spec_state = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    nstate = mujoco.mj_stateSize(model, spec_state)
    state0 = np.zeros(nstate)
    mujoco.mj_getState(model, data, state0, spec_state)
    states = np.zeros((m + 1, nstate))  # states[k]: the state of step k
    states[0] = state0
    sensors = np.zeros((m, model.nsensordata))
    chunk = max(1, round(setup.progress / setup.dt)) if setup.progress > 0 else m
    # FULLPHYSICS: time, then qpos, qvel, ... (in the order of the mjtState bits)
    start = mujoco.mj_stateSize(model, int(mujoco.mjtState.mjSTATE_TIME))
    warmstart = data.qacc_warmstart.copy()
    next_report = setup.progress
    wall0 = time.perf_counter()
    for k0 in range(0, m, chunk):
        k1 = min(m, k0 + chunk)
        state, sensordata = mujoco.rollout.rollout(
            model, data, states[k0], inputs[None, k0:k1], control_spec=spec_in,
            initial_warmstart=warmstart[None])
        states[k0 + 1:k1 + 1], sensors[k0:k1] = state[0], sensordata[0]
        warmstart = data.qacc_warmstart.copy()
        next_report = _report(setup, k1 * setup.dt, next_report)
        bad = ~np.all(np.isfinite(state[0][:, start:start + model.nq]), axis=1)
        if bad.any():
            k = k0 + int(np.argmax(bad))
            raise FloatingPointError(f"MuJoCo state diverged at t = {reference.t[k]:.3f} s")
    rec.wall = time.perf_counter() - wall0
    qpos = states[:m, start:start + model.nq]
    qvel = states[:m, start + model.nq:start + model.nq + model.nv]
    out = rec.out
    out["q_sim"][:] = qpos[:, smap.qpos_adr]
    out["v_sim"][:] = qvel[:, smap.qvel_adr]
    out["tau"][:] = sensors[:, mj.actuator_force_sensor:mj.actuator_force_sensor + nu]
    rec.base[:] = qpos[:, :3]
    rec.quat[:] = qpos[:, [4, 5, 6, 3]]
    for k in range(m):
        rec.tilt[k] = _tilt_of_quaternion(rec.quat[k])
        if rec.fallen_at is None and setup.fallen(rec.base[k, 2], rec.tilt[k]):
            rec.fallen_at = float(reference.t[k])
            if setup.stop_at_fall:
                rec.steps = k + 1
    for side, adr in mj.sole_sensors.items():
        rec.forces[side][:] = sensors[:, adr:adr + 3]
    return rec


def simulate_plan(robot, plan: dict, controller_cfg: dict, sim_cfg: dict, boxes=(),
                  stop_at_fall: bool = False) -> tuple:
    """Track ``plan`` in MuJoCo, then hold its last reference for ``hold_s``; (arrays, summary).

    ``plan`` holds the solution arrays (``t``, ``xs``, ``us``, optional ``K``, ``knot_kind``) of
    docs/data-format.md; ``controller_cfg`` a ``configs/controllers/*.yaml`` mapping;
    ``sim_cfg`` the ``configs/simulation.yaml`` mapping. ``arrays`` has the Validation npz keys
    (plus ``contact_force_left``/``_right`` (M, 3), world-frame floor forces on the soles, and
    ``in_plan`` (M,) bool); ``summary`` the Validation JSON keys except provenance.

    The robot has fallen at the first step where the base is lower than
    ``fall.min_base_height_fraction`` x the nominal base height or tilted more than
    ``fall.max_tilt_deg``; ``upright`` is decided at the end of the hold: True only if it never
    fell during plan + hold.

    ``boxes``: obstacles of the scene (``scene.boxes``, see :func:`.mjcf.scene_boxes`), in the
    model with collisions on; the summary then has ``obstacle_contacts``: ``count_steps`` (steps
    with a robot-box contact, plan + hold), ``in_plan_steps``, ``first_time_s`` (None: none),
    ``max_penetration_m``, steps per box (``boxes``) and the robot bodies that touched one.
    Without boxes the summary has no such key.

    ``stop_at_fall``: the simulation ends at the step where the robot falls (a fall is final:
    ``upright`` and ``fallen_at_s`` are those of the whole run); arrays and summary then cover
    the steps up to it, and the summary has ``stopped_at_fall`` (the push bisection uses it).

    ``sim_cfg["push"]`` (optional, None: no push): a force of ``weight_fraction`` x the robot's
    weight along ``direction`` (world frame, normalised) on the base body's centre of mass for
    ``duration_s`` from :func:`push_window`; the summary then has ``push`` (``force_n``,
    ``start_s``, ``end_s``, ``direction``, ``at``).
    """
    dt = float(sim_cfg.get("dt", 0.001))
    mj = build_model(robot, sim_cfg, boxes=boxes)
    model = mj.model
    if abs(model.opt.timestep - dt) > 1e-15:
        raise ValueError("model timestep differs from sim_cfg.dt")
    data = mujoco.MjData(model)
    smap = StateMap(robot, model)
    hold = float(sim_cfg.get("hold_s", 3.0))
    controls = str(sim_cfg.get("controls", "cubic"))
    reference = interpolate_plan(plan, dt=dt, hold_s=hold, controls=controls,
                                 gains=controller_kind(controller_cfg) == "feedback",
                                 accelerations=str(controller_cfg.get("accelerations", "spline")))
    controller = make_controller(robot, controller_cfg, reference, plan)
    controller.configure(model)

    xs0 = np.asarray(plan["xs"], float)[0]
    nq, nu = robot.model.nq, robot.nu
    data.qpos[:], data.qvel[:] = smap.to_mujoco(xs0[:nq], xs0[nq:])
    mujoco.mj_forward(model, data)

    push = sim_cfg.get("push")
    push_force, window = np.zeros(3), (np.inf, np.inf)
    if push:
        direction = np.asarray(push.get("direction", [0.0, 1.0, 0.0]), float)
        if direction.shape != (3,) or not np.linalg.norm(direction) > 0:
            raise ValueError(f"push.direction = {push.get('direction')}: a nonzero 3-vector")
        direction = direction / np.linalg.norm(direction)
        weight = robot.mass * float(np.linalg.norm(robot.model.gravity.linear))
        push_force = float(push["weight_fraction"]) * weight * direction
        window = push_window(push, reference, plan)
    base_body = smap.root_body

    fall_cfg = sim_cfg.get("fall") or {}
    min_height = float(fall_cfg.get("min_base_height_fraction", 0.5)) * float(robot.q_nominal[2])
    max_tilt = np.deg2rad(float(fall_cfg.get("max_tilt_deg", 45.0)))

    m = len(reference)
    # the samples inside the push window (the same comparisons for both loops)
    pushing = (window[0] - 1e-9 <= reference.t) & (reference.t < window[1] - 1e-9)
    loop = _LoopSetup(robot, mj, data, smap, controller, reference, dt, pushing, push_force,
                      base_body, min_height, max_tilt,
                      float(sim_cfg.get("progress_interval", 0.25)), stop_at_fall)
    controls_ahead = controller.open_loop_controls() if sim_cfg.get("rollout", True) else None
    # obstacle contacts are read from each step's contact list: the step loop
    loop_kind = "rollout" if controls_ahead is not None and not mj.box_geoms else "steps"
    rec = _rollout_loop(loop, controls_ahead) if loop_kind == "rollout" else _step_loop(loop)
    out, base_sim, quat_sim, tilt, forces = rec.out, rec.base, rec.quat, rec.tilt, rec.forces
    hits, fallen_at, wall, controller_wall = rec.hits, rec.fallen_at, rec.wall, rec.controller_wall
    if rec.steps < m:  # stopped at the fall: what was simulated
        m = rec.steps
        reference = _first_samples(reference, m)
        out = {key: value[:m] for key, value in out.items()}
        base_sim, quat_sim, tilt = base_sim[:m], quat_sim[:m], tilt[:m]
        forces = {side: f[:m] for side, f in forces.items()}
        hits = hits[:m]

    q_ref, v_ref = reference.q[:, 7:], reference.v[:, 6:]
    base_ref = reference.q[:, :3]
    deviation = base_sim - base_ref
    left = forces.get("left", np.zeros((m, 3)))
    right = forces.get("right", np.zeros((m, 3)))
    arrays = {"t": reference.t, "q_ref": q_ref, "q_sim": out["q_sim"], "v_ref": v_ref,
              "v_sim": out["v_sim"], "tau": out["tau"], "base_ref": base_ref,
              "base_sim": base_sim, "base_quat_ref": reference.q[:, 3:7],
              "base_quat_sim": quat_sim, "base_deviation": deviation, "tilt_deg": np.rad2deg(tilt),
              "contact_force_left": left, "contact_force_right": right,
              "in_plan": reference.in_plan}
    err = out["q_sim"] - q_ref
    per_joint = np.sqrt(np.mean(err ** 2, axis=0))
    in_plan = reference.in_plan
    plan_rmse = float(np.sqrt(np.mean(err[in_plan] ** 2))) if in_plan.any() else None
    dev_norm = np.linalg.norm(deviation, axis=1)
    saturated = np.isclose(np.abs(out["tau"]), robot.torque_limits[None, :], rtol=0, atol=1e-6)
    # chatter: the planned motion's flight phase as seen in MuJoCo, before any fall (a fallen
    # robot sinks through the floor, only the soles collide)
    flight = flight_mask(left, right) & in_plan
    if fallen_at is not None:
        flight &= reference.t < fallen_at
    flip_fraction, flight_pairs = torque_sign_flips(out["tau"], flight, robot.torque_limits)
    worst = int(np.argmax(flip_fraction)) if nu else 0
    summary = {
        "controller": controller.name,
        "gains": controller.gains_summary(),
        "damping": controller.damping,
        "joint_rmse": {"overall": float(np.sqrt(np.mean(err ** 2))),
                       "plan": plan_rmse,
                       "per_joint": dict(zip(robot.actuated_joints, per_joint.tolist()))},
        "max_base_deviation": float(dev_norm.max()),
        "upright": fallen_at is None,
        "fallen_at_s": fallen_at,
        "final_base_drift_m": float(dev_norm[-1]),
        "final_base_drift_xyz_m": deviation[-1].tolist(),
        "final_tilt_deg": float(np.rad2deg(tilt[-1])),
        "fall_thresholds": {"min_base_height_m": min_height,
                            "min_base_height_fraction": float(
                                fall_cfg.get("min_base_height_fraction", 0.5)),
                            "max_tilt_deg": float(np.rad2deg(max_tilt))},
        "real_time_factor": float(m * dt / wall) if wall > 0 else None,  # -> timing file
        "wall_time_s": float(wall),
        "controller_us_per_step": 1e6 * controller_wall / m,  # -> timing file
        "sim_dt": dt,
        "loop": loop_kind,  # rollout (mujoco.rollout) or steps (the Python step loop)
        "integrator": str(sim_cfg.get("integrator", "implicitfast")),
        "duration_s": float(m * dt),
        "plan_duration_s": float(np.ptp(np.asarray(plan["t"], float))),
        "hold_s": hold,
        "controls_interpolation": controls,
        "torque_saturation_fraction": float(saturated.mean()),
        "flight_torque_sign_flips": {
            "flight_steps": flight_pairs,
            "max_fraction": float(flip_fraction[worst]) if nu else 0.0,
            "worst_joint": robot.actuated_joints[worst] if nu else None,
            "per_joint": dict(zip(robot.actuated_joints, flip_fraction.tolist()))},
        "dropped_meshes": list(mj.dropped_meshes),
    }
    if stop_at_fall:
        summary["stopped_at_fall"] = fallen_at is not None
    if mj.box_geoms:
        summary["obstacle_contacts"] = _obstacle_summary(mj, hits, reference.t, in_plan)
    if push:
        summary["push"] = {"force_n": float(np.linalg.norm(push_force)),
                           "weight_fraction": float(push["weight_fraction"]),
                           "start_s": float(window[0]), "end_s": float(window[1]),
                           "direction": direction.tolist(),
                           "at": str(push.get("at", "hold"))}
    return arrays, summary
