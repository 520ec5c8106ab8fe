"""Gait builder of the walks (thesis chapter 4): footsteps + timings -> phases -> description.

A walk config (``configs/experiments/walk_*.yaml``, block ``walk``) lists its footsteps, each a
displacement of one foot relative to that foot's previous placement, in the frame of that
placement: ``{foot, forward, lateral, turn}`` (m, m, rad about the vertical), optionally with
``apex_offset: [forward, lateral]`` (m) moving the swing apex off the step's midpoint (one-leg
balancing: a step of zero length whose foot rises outwards and comes back). The timings
(``walk.timing``, seconds, multiples of ``dt``; ``double_support`` only with two steps or more)
give the knots of each phase:

    initial (double support) | per step: single support (the other foot swings) + touchdown
    impulse + double support (between steps) | ... | final (double support) | standing

The last step is followed by ``final`` instead of ``double_support``; ``standing`` (``wbto``)
brings the motion to rest (velocities and tangential sole wrenches to zero), as in the jumps.

Terms of every running knot: posture regularisation towards the nominal posture placed on the
current stance (the midpoint and mean heading of the soles' placements), torque regularisation
towards the quasi-static standing torques, the friction pyramid / CoP rectangle of the soles in
contact and the joint position / velocity bounds (role ``penalty``: quadratic outside in mode
penalty, hard in mode constrained). Single support: the swing sole tracks a reference from its
placement through the apex (half-way, ``step_height`` above the higher end) to the footstep,
reached at the touchdown knot (``swing_profile``: ``linear`` = the thesis's piecewise-linear
path; ``smooth`` = the same height profile with a horizontal progress that starts and ends at
zero speed, so that the sole lands vertically; see :func:`swing_reference`). With
``com_reference: stance`` (the static walk) the CoM (x, y) tracks a reference that moves, during
each double support, linearly to the point above the sole that carries the next single support
(the middle of the final stance during ``final``) and stays there during single support.
Touchdown (impulse knot, both soles in contact): the landing sole's placement (translation
weight 1e8 in mode penalty; the whole placement an equality in mode constrained), friction and
CoP of the impulses, state regularisation. Terminal: the nominal posture on the final stance and
the rest of the base and of every joint outside the legs (an equality in mode constrained).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..robots import Robot
from .terms import (contact_hold_terms, control_term, dynamics_settings, joint_limit_terms,
                    placement_term, quasi_static_torques, se3_dict, stability_terms, state_term,
                    refined_steps, state_weights, task_terms, term, terminal_knot,
                    touchdown_components)

#: timings of ``walk.timing`` (s), in the order of the phases they time
TIMINGS = ("initial", "single_support", "double_support", "final", "standing")
#: values of ``walk.com_reference``
COM_REFERENCES = ("none", "stance")
#: values of ``walk.swing_profile`` (see swing_reference)
SWING_PROFILES = ("smooth", "linear")
#: fraction of the leg's full extension that a stance may ask of a leg (see check_reach)
REACH_MARGIN = 0.98
#: lowest hip height (fraction of the nominal one) that a stance may ask for (see check_reach)
MIN_HIP_HEIGHT = 0.9


class GaitError(ValueError):
    """A walk config that cannot be built; ``key`` names the config key, ``value`` its value."""

    def __init__(self, key: str, value, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"walk.{key}: {value!r}: {allowed}")


@dataclass(frozen=True)
class GaitPhase:
    """One phase of a gait. ``knots`` = 1 for an impulse; ``swing``: the swinging foot (single
    support) with its start and target placements; ``com``: (start, end) (x, y) of the CoM
    reference over the phase, or None; ``step``: index of the footstep (swing / touchdown)."""

    name: str
    knots: int
    contacts: tuple
    impulse: bool = False
    swing: str | None = None
    swing_start: pin.SE3 | None = None
    swing_end: pin.SE3 | None = None
    com: tuple | None = None
    tasks: tuple = ()
    step: int | None = None
    apex_offset: np.ndarray | None = None  # (2,) world (x, y) offset of the swing apex


def yaw_rotation(angle: float) -> np.ndarray:
    """(3, 3) rotation about the vertical axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def heading(R: np.ndarray) -> float:
    """Yaw (rad) of a rotation's x axis projected on the ground."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def step_placement(M: pin.SE3, step: dict) -> pin.SE3:
    """Placement of a foot after ``step`` (forward, lateral in the frame of ``M``'s heading, turn
    about the vertical) from its placement ``M``."""
    Rz = yaw_rotation(heading(M.rotation))
    shift = Rz @ np.array([float(step.get("forward", 0.0)), float(step.get("lateral", 0.0)), 0.0])
    return pin.SE3(yaw_rotation(float(step.get("turn", 0.0))) @ M.rotation, M.translation + shift)


def apex_offset(start: pin.SE3, step: dict) -> np.ndarray:
    """(2,) world (x, y) offset of the swing apex from the step's midpoint: the footstep's
    ``apex_offset`` (forward, lateral) in the frame of the start placement's heading (0: none;
    one-leg balancing lifts the foot outwards, e.g. (0, -0.05) for the right foot)."""
    forward, lateral = (float(v) for v in step.get("apex_offset", (0.0, 0.0)))
    Rz = yaw_rotation(heading(start.rotation))
    return (Rz @ np.array([forward, lateral, 0.0]))[:2]


def stance_frame(placements: dict) -> pin.SE3:
    """Ground frame of a stance: midpoint of the soles (z = 0) and their mean heading."""
    p = np.mean([M.translation for M in placements.values()], axis=0)
    p[2] = 0.0
    yaws = [heading(M.rotation) for M in placements.values()]
    yaw = float(np.arctan2(np.mean(np.sin(yaws)), np.mean(np.cos(yaws))))
    return pin.SE3(yaw_rotation(yaw), p)


def knots_of(seconds: float, dt: float, key: str) -> int:
    n = int(round(float(seconds) / dt))
    if n < 1 or abs(n * dt - float(seconds)) > 1e-9:
        raise GaitError(key, seconds, f"must be a positive multiple of dt = {dt} (s)")
    return n


def nominal_placements(robot: Robot) -> dict:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_nominal)
    return {f: pin.SE3(data.oMf[robot.feet[f].frame_id]) for f in sorted(robot.feet)}


def leg_reach(robot: Robot, foot: str) -> tuple:
    """(hip joint id, reach) of a leg: the reach (m) bounds the distance from the first joint of
    the leg (below the base) to the sole frame: the sum of the joint-to-joint offsets along the
    chain and the sole's offset from its joint (the leg fully stretched)."""
    model = robot.model
    frame = model.frames[robot.feet[foot].frame_id]
    chain = [j for j in model.supports[frame.parentJoint] if j > 1]
    reach = sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in chain[1:])
    return chain[0], reach + float(np.linalg.norm(frame.placement.translation))


def check_reach(robot: Robot, placements: dict, where: str, value) -> None:
    """Reject a stance (both soles' placements) that the legs cannot reach: with the base above
    the stance frame in its nominal attitude and the hips lowered to ``MIN_HIP_HEIGHT`` of their
    nominal height, each sole must lie within ``REACH_MARGIN`` of its leg's reach from its hip;
    and the soles must stand side by side without overlapping (the left sole to the left of the
    right one by at least one sole width)."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.q_nominal)
    home = stance_frame(nominal_placements(robot))
    here = stance_frame(placements)
    for foot, M in placements.items():
        hip_id, reach = leg_reach(robot, foot)
        hip = here.act(home.actInv(data.oMi[hip_id].translation))
        hip[2] *= MIN_HIP_HEIGHT
        dist = float(np.linalg.norm(M.translation - hip))
        if dist > REACH_MARGIN * reach:
            raise GaitError(where, value,
                            f"the {foot} sole would be {dist:.3f} m from its hip, beyond the leg's "
                            f"reach ({REACH_MARGIN:g} x {reach:.3f} m, the leg stretched, base "
                            f"above the midpoint of the soles, hips at {MIN_HIP_HEIGHT:g} x their "
                            f"nominal height): make the step shorter")
    if {"left", "right"} <= set(placements):
        rel = placements["left"].actInv(placements["right"].translation)
        width = robot.feet["left"].width
        if rel[1] > -width:
            raise GaitError(where, value,
                            f"the right sole would be {-rel[1]:.3f} m to the right of the left "
                            f"sole (at least the sole width {width:g} m is needed: the feet would "
                            f"overlap or cross)")


def footstep_placements(robot: Robot, walk: dict) -> list:
    """Placements of every foot after each footstep: ``[{foot: SE3}]``, entry 0 = nominal.
    Raises :class:`GaitError` for a step the legs cannot reach (see :func:`check_reach`)."""
    current = nominal_placements(robot)
    out = [dict(current)]
    steps = walk.get("footsteps") or []
    if not steps:
        raise GaitError("footsteps", steps, "at least one footstep is needed")
    for i, step in enumerate(steps):
        foot = step["foot"]
        if foot not in current:
            raise GaitError(f"footsteps[{i}].foot", foot, f"must be one of {sorted(current)}")
        if i and steps[i - 1]["foot"] == foot:
            raise GaitError(f"footsteps[{i}].foot", foot,
                            "the same foot steps twice in a row: alternate the feet (the other "
                            "foot carries the robot during a step)")
        current = dict(current)
        current[foot] = step_placement(current[foot], step)
        check_reach(robot, current, f"footsteps[{i}]", dict(step))
        out.append(current)
    return out


def gait_phases(robot: Robot, exp: dict) -> tuple:
    """(phases, placements): the :class:`GaitPhase` sequence of a walk config and the foot
    placements after each footstep (:func:`footstep_placements`)."""
    walk, dt = exp["walk"], float(exp["dt"])
    timing = walk["timing"]
    placements = footstep_placements(robot, walk)
    steps = walk["footsteps"]
    needed = [k for k in TIMINGS if k != "double_support" or len(steps) > 1]
    for k in needed:
        if k not in timing:
            raise GaitError(f"timing.{k}", None, "is needed" + (
                " (the double support between two steps)" if k == "double_support" else ""))
    n = {k: knots_of(timing[k], dt, f"timing.{k}") for k in needed}
    both = tuple(sorted(robot.feet))
    stance_com = walk.get("com_reference", "none") == "stance"

    def above(M: pin.SE3) -> np.ndarray:
        return M.translation[:2].copy()

    def com_target(i: int) -> np.ndarray:
        """CoM (x, y) target before step i: above the sole that carries it (after the last step:
        the middle of the final stance)."""
        if i < len(steps):
            stance = [f for f in both if f != steps[i]["foot"]][0]
            return above(placements[i][stance])
        return stance_frame(placements[-1]).translation[:2].copy()

    com0 = stance_frame(placements[0]).translation[:2].copy()
    phases = [GaitPhase("initial", n["initial"], both,
                        com=(com0, com_target(0)) if stance_com else None)]
    for i, step in enumerate(steps):
        foot = step["foot"]
        stance = tuple(f for f in both if f != foot)
        held = com_target(i)
        phases.append(GaitPhase(f"step{i + 1}_{foot}", n["single_support"], stance, swing=foot,
                                swing_start=placements[i][foot], swing_end=placements[i + 1][foot],
                                com=(held, held) if stance_com else None, step=i,
                                apex_offset=apex_offset(placements[i][foot], step)))
        phases.append(GaitPhase(f"touchdown{i + 1}_{foot}", 1, both, impulse=True, step=i))
        last = i == len(steps) - 1
        phases.append(GaitPhase("final" if last else f"double_support{i + 1}",
                                n["final" if last else "double_support"], both,
                                com=(held, com_target(i + 1)) if stance_com else None))
    end = com_target(len(steps))
    phases.append(GaitPhase("standing", n["standing"], both,
                            com=(end, end) if stance_com else None, tasks=("rest",)))
    return phases, placements


def placed_state(robot: Robot, frame: pin.SE3) -> np.ndarray:
    """(nx,) the nominal state with the base moved from the nominal stance frame onto
    ``frame`` (joint angles nominal, velocities zero)."""
    x = robot.x_nominal.copy()
    home = stance_frame(nominal_placements(robot))
    base = pin.XYZQUATToSE3(robot.q_nominal[:7])
    moved = frame * home.inverse() * base
    x[:7] = pin.SE3ToXYZQUAT(moved)
    return x


def swing_reference(start: pin.SE3, end: pin.SE3, height: float, s: float,
                    profile: str = "linear", offset=None) -> pin.SE3:
    """Swing-sole placement at fraction ``s`` in [0, 1] of the step.

    ``linear`` (the thesis): the translation is piecewise linear from ``start`` through the apex
    (half-way, ``height`` above the higher end) to ``end``, so the sole lands with the
    horizontal speed of the step. ``smooth`` (wbto's default): the height is the same piecewise
    linear profile, but the horizontal progress follows ``3 s^2 - 2 s^3`` (zero speed at
    lift-off and touchdown), so the sole comes down vertically and the touchdown impulse is
    normal to the ground. The rotation follows the geodesic on SO(3) with the horizontal
    progress. ``offset`` ((2,) world x, y, or None) moves the apex horizontally: added with the
    height's tent profile ``1 - |2 s - 1|`` (``linear``) or with ``16 s^2 (1 - s)^2`` (``smooth``,
    zero speed at both ends)."""
    if profile not in SWING_PROFILES:
        raise GaitError("swing_profile", profile, f"must be one of {list(SWING_PROFILES)}")
    a, b = start.translation, end.translation
    apex = 0.5 * (a + b)
    apex[2] = max(a[2], b[2]) + height
    linear = a + (apex - a) * (s / 0.5) if s <= 0.5 else apex + (b - apex) * ((s - 0.5) / 0.5)
    if profile == "linear":
        progress, p = s, linear
    else:  # the same height, horizontal progress with zero speed at both ends
        progress = s * s * (3.0 - 2.0 * s)
        p = a + (b - a) * progress
        p[2] = linear[2]
    if offset is not None:
        bump = 1.0 - abs(2.0 * s - 1.0) if profile == "linear" else 16.0 * s * s * (1.0 - s) ** 2
        p = p.copy()
        p[:2] += bump * np.asarray(offset, float)
    R = start.rotation @ pin.exp3(progress * pin.log3(start.rotation.T @ end.rotation))
    return pin.SE3(R, p)


def build_walk(robot: Robot, exp: dict) -> dict:
    """Description (phases, knots, terms) of a walk experiment on ``robot``."""
    model, dt = robot.model, float(exp["dt"])
    weights, walk = exp["weights"], exp["walk"]
    height = float(walk["step_height"])
    profile = walk.get("swing_profile", "smooth")
    phases, placements = gait_phases(robot, exp)
    w_posture = state_weights(robot, exp["posture_weights"])
    w_touchdown = state_weights(robot, exp["touchdown_weights"])
    both = tuple(sorted(robot.feet))
    u_stand = quasi_static_torques(robot, robot.q_nominal, list(both))
    u_guess = {c: quasi_static_torques(robot, robot.q_nominal, list(c))
               for c in [both] + [(f,) for f in both]}
    com_xy = np.array([1.0, 1.0, 0.0])  # the thesis: CoM tracking in x and y only

    knots, out_phases, footsteps, guess = [], [], [], []
    current = dict(placements[0])
    data = model.createData()
    pin.centerOfMass(model, data, robot.q_nominal)
    com_z = float(data.com[0][2])
    for index, ph in enumerate(phases):
        first = len(knots)
        stance = {f: current[f] for f in ph.contacts if f != ph.swing}
        if ph.impulse:
            landed = placements[ph.step + 1]
            foot = walk["footsteps"][ph.step]["foot"]
            current = dict(landed)
            x_ref = placed_state(robot, stance_frame(current))
            terms = [state_term("posture", x_ref, w_touchdown, weights["touchdown_posture"])]
            terms.append(placement_term(f"touchdown_{foot}", foot, robot.feet[foot].frame,
                                        current[foot], weights["touchdown_placement"],
                                        weights=touchdown_components(exp), role="penalty",
                                        kind="touchdown", equality=True))
            terms += stability_terms(robot, exp, list(ph.contacts), weights, impulse=True)
            # the soles where they are at the impact, the first state of the contact
            terms += contact_hold_terms(robot, exp, {f: current[f] for f in ph.contacts},
                                        weights)
            knots.append({"kind": "impulse", "phase": ph.name, "dt": 0.0,
                          "contacts": list(ph.contacts),
                          "placements": {f: se3_dict(current[f]) for f in ph.contacts},
                          "terms": terms})
            footsteps.append({"step": ph.step, "foot": foot, "knot": first,
                              "placement": se3_dict(current[foot])})
        else:
            contacts = sorted(stance)
            x_ref = placed_state(robot, stance_frame(current))
            after_touchdown = index > 0 and phases[index - 1].impulse
            nxt = phases[index + 1] if index + 1 < len(phases) else None
            # before a foot leaves the ground or lands (the stance sole measured: 0.5 mm in the
            # last 30 ms knot before a dynamic walk's touchdown)
            change = nxt is not None and (nxt.impulse or len(
                [f for f in nxt.contacts if f != nxt.swing]) < len(contacts))
            for _i, _sub, s, parts in refined_steps(exp, ph.knots, after_touchdown, change):
                # s: the footstep is reached at the touchdown knot (s = 1)
                terms = [state_term("posture", x_ref, w_posture, weights["posture"]),
                         control_term(u_stand, weights["torque"])]
                if ph.swing is not None:
                    M = swing_reference(ph.swing_start, ph.swing_end, height, s, profile,
                                        ph.apex_offset)
                    terms.append(placement_term(f"foot_{ph.swing}", ph.swing,
                                                robot.feet[ph.swing].frame, M,
                                                weights["foot_tracking"]))
                if ph.com is not None:
                    c = ph.com[0] + (ph.com[1] - ph.com[0]) * (s + 1.0 / (ph.knots * parts))
                    terms.append(term("com", {"type": "com_position",
                                              "reference": [float(c[0]), float(c[1]), com_z]},
                                      com_xy, weights["com"]))
                terms += task_terms(robot, ph.tasks, contacts, {}, weights, robot.nu)
                terms += stability_terms(robot, exp, contacts, weights)
                terms += contact_hold_terms(robot, exp, {f: current[f] for f in contacts},
                                            weights)
                terms += joint_limit_terms(robot, exp, weights)
                knots.append({"kind": "contact", "phase": ph.name, "dt": dt / parts,
                              "contacts": contacts,
                              "placements": {f: se3_dict(current[f]) for f in contacts},
                              "terms": terms})
                guess.append(u_guess[tuple(contacts)])
        out_phases.append({"name": ph.name, "first_knot": first, "knots": len(knots) - first,
                           "contacts": sorted(stance) if not ph.impulse else list(ph.contacts),
                           "impulse": ph.impulse, "tasks": list(ph.tasks),
                           "swing": ph.swing})
    final = stance_frame(current)
    x_target = placed_state(robot, final)
    terminal = terminal_knot(robot, exp, x_target)
    start = stance_frame(placements[0])
    travel = final.translation - start.translation
    return {"x0": robot.x_nominal.tolist(), "dt": dt, "phases": out_phases, "knots": knots,
            "terminal": terminal,
            "initial_guess": {"us": [u.tolist() for u in guess]},
            **dynamics_settings(robot, exp),
            "task": {"kind": "walk", "step_height": height, "swing_profile": profile,
                     "com_reference": walk.get("com_reference", "none"),
                     "footsteps": footsteps,
                     "travel_m": [float(travel[0]), float(travel[1])],
                     "turn_rad": float(heading(final.rotation) - heading(start.rotation)),
                     "duration_s": float(sum(k["dt"] for k in knots)),
                     "final_stance": se3_dict(final)}}
