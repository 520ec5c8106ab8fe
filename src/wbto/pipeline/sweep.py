"""Parameter sweeps (chapter 5 system-limit study): an experiment with one config value changed.

``configs/config.yaml``::

    sweeps:
      jump_vertical: {key: jump.height, values: [0.01, 0.05, 0.10, 0.20, 0.30],
                      limits: [joint_position, joint_velocity]}

makes one *sweep point* per value. A point is named ``{experiment}@{leaf}={value:g}``, e.g.
``jump_vertical@height=0.2`` (``leaf``: the last part of ``key``), and is an ordinary target of
the workflow: ``data/problems/{robot}/jump_vertical@height=0.2.json``,
``data/solutions/{robot}/jump_vertical@height=0.2/{solver}.npz/.json``. Its problem is the
experiment's config with ``key`` set to the value (validated like any experiment config); the
description carries ``sweep`` = ``{point, experiment, key, value, limits}``. ``limits``: limits
that the points add as rows with zero penalty weight (hard in mode constrained, see
:func:`point_config`); ``apex``: the jump's apex task check as rows.
"""
from __future__ import annotations

import copy
import re

from ..analysis.solution import APEX_RELATIVE_TOLERANCE

# the apex rows sit this fraction of the height inside the apex task check's band, so that a
# plan within the rows to the solver's violation tolerance (1e-6 m) also meets the check (a
# forward point measured: apex 0.12000000484 m, within its rows, outside the band's 0.12 m)
APEX_ROW_MARGIN = 1.0e-3

POINT = re.compile(r"^(?P<experiment>[a-z][a-z0-9_]*)@(?P<leaf>[a-z][a-z0-9_]*)="
                   r"(?P<value>-?[0-9][0-9.e+-]*)$")


def point_id(experiment: str, key: str, value: float) -> str:
    """``{experiment}@{leaf}={value:g}`` (``leaf`` = last component of the dotted ``key``)."""
    return f"{experiment}@{key.split('.')[-1]}={float(value):g}"


def parse_point(name: str) -> dict | None:
    """``{experiment, leaf, value}`` of a point name, or None for a plain experiment id."""
    m = POINT.match(name)
    if m is None:
        return None
    return {"experiment": m["experiment"], "leaf": m["leaf"], "value": float(m["value"])}


def get_key(cfg: dict, key: str):
    """The value at the dotted ``key`` of a config (KeyError when absent)."""
    node = cfg
    for part in key.split("."):
        node = node[part]
    return node


def point_config(exp_cfg: dict, key: str, value: float, limits=()) -> dict:
    """A copy of the experiment config with the dotted ``key`` set to ``value``.

    ``limits`` (the sweep's ``limits``, e.g. ``[joint_position, joint_velocity]``) are added to
    ``applied_limits`` with ``weights.joint_limit_penalty`` 0 unless the experiment sets it: mode
    penalty then solves the experiment's own formulation (a zero weight adds nothing; the
    thesis's jumps apply only the torque box), and mode constrained makes those limits hard
    rows, so that the same problem answers both questions of the limit study. ``apex`` in
    ``limits`` makes the jump's apex task check rows (``jump.apex_bounds`` = 1 -/+
    (:data:`~wbto.analysis.solution.APEX_RELATIVE_TOLERANCE` - :data:`APEX_ROW_MARGIN`) unless
    the experiment sets it,
    ``weights.apex_penalty`` 0): a plan within the rows of mode constrained is then a jump of the
    point's height, not only one within the joint limits."""
    cfg = copy.deepcopy(exp_cfg)
    joint = [k for k in limits if k != "apex"]
    if joint:
        applied = list(cfg.get("applied_limits", []))
        cfg["applied_limits"] = applied + [k for k in joint if k not in applied]
        cfg.setdefault("weights", {}).setdefault("joint_limit_penalty", 0.0)
    if "apex" in limits:
        if not isinstance(cfg.get("jump"), dict):
            raise ValueError("sweeps: the limit 'apex' needs a jump experiment (a `jump` block)")
        cfg["jump"].setdefault("apex_bounds", [1.0 - APEX_RELATIVE_TOLERANCE + APEX_ROW_MARGIN,
                                               1.0 + APEX_RELATIVE_TOLERANCE - APEX_ROW_MARGIN])
        cfg.setdefault("weights", {}).setdefault("apex_penalty", 0.0)
    parts = key.split(".")
    node = cfg
    for part in parts[:-1]:
        node = node[part]
    if parts[-1] not in node:
        raise KeyError(key)
    node[parts[-1]] = float(value)
    return cfg


def origin_point(sweeps: dict, experiment: str) -> str | None:
    """The point of another sweep that the sweep of ``experiment`` starts from (its
    ``origin: {sweep, value}``: that sweep's experiment at ``value`` is this experiment with its
    key at 0, e.g. the vertical jump of the forward jump's height is the forward jump of length
    0), or None. The point's plan is the continuation start of this sweep's points below which no
    point of their own sweep is within limits (:mod:`wbto.pipeline.continuation`)."""
    origin = (sweeps or {}).get(experiment, {}).get("origin")
    if not origin:
        return None
    other = sweeps[origin["sweep"]]
    return point_id(origin["sweep"], other["key"], origin["value"])


def sweep_points(sweeps: dict) -> list:
    """Every point of the ``sweeps`` block, in config order: ``[{point, experiment, key, value,
    limits}]``, ``origin`` (:func:`origin_point`) for the points of a sweep that has one, and
    ``experiment_start: True`` for those of a sweep that sets it (each point first starts from
    the constrained plan of its experiment itself: wbto.pipeline.solve.load_experiment_start)."""
    out = []
    for experiment, spec in (sweeps or {}).items():
        origin = origin_point(sweeps, experiment)
        for value in spec["values"]:
            out.append({"point": point_id(experiment, spec["key"], value),
                        "experiment": experiment, "key": spec["key"], "value": float(value),
                        "limits": list(spec.get("limits", []))})
            if origin:
                out[-1]["origin"] = origin
            if spec.get("experiment_start"):
                out[-1]["experiment_start"] = True
    return out


def find_point(sweeps: dict, name: str) -> dict:
    """The point called ``name`` (ValueError naming the sweeps when it is not one of them)."""
    for p in sweep_points(sweeps):
        if p["point"] == name:
            return p
    raise ValueError(f"sweep point '{name}' is not in config.yaml `sweeps` (points: "
                     f"{', '.join(p['point'] for p in sweep_points(sweeps)) or 'none'})")
