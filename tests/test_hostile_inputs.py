"""Hostile inputs (issue 7): every malformed config stops with a ConfigError that names the file,
the key path, the bad value and what is allowed -- never a traceback, never a silent acceptance.

Each case writes a modified copy of ``configs/`` into tmp_path and validates it with
``validate_all(tmp/configs/config.yaml, root=tmp)`` (or, for the per-key numeric cases, the
lower-level :func:`load_config` of the one file). A few cases run ``snakemake -n`` on the copy.
"""
from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from wbto.config import ConfigError, load_config, validate_all
from wbto.robots import is_available

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
SNAKEMAKE = Path(sys.executable).parent / "snakemake"

KIND_OF = {"config.yaml": "project", "simulation.yaml": "simulation", "robots": "robot",
           "experiments": "experiment", "solvers": "solver", "controllers": "controller"}
FILES = ["config.yaml", "simulation.yaml", "robots/talos.yaml", "robots/rh5.yaml",
         "experiments/jump_vertical.yaml", "experiments/jump_forward.yaml",
         "solvers/penalty.yaml", "solvers/constrained.yaml", "controllers/pd.yaml",
         "controllers/feedback.yaml"]


def kind(rel: str) -> str:
    return KIND_OF[rel.split("/")[0]]


def rh5_available() -> bool:
    return is_available(yaml.safe_load((CONFIGS / "robots" / "rh5.yaml").read_text()))


def needs_rh5(rel):
    return "rh5" in rel


_ORIGINAL: dict = {}


def original(rel: str):
    if rel not in _ORIGINAL:
        _ORIGINAL[rel] = yaml.safe_load((CONFIGS / rel).read_text())
    return copy.deepcopy(_ORIGINAL[rel])


def copy_configs(tmp_path: Path) -> Path:
    """tmp_path/configs: a copy of configs/ whose config.yaml points paths.configs at it
    (relative to root = tmp_path)."""
    dst = tmp_path / "configs"
    shutil.copytree(CONFIGS, dst)
    return dst


def write(configs: Path, rel: str, content) -> Path:
    path = configs / rel
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif isinstance(content, str):
        path.write_text(content)
    else:
        path.write_text(yaml.safe_dump(content, sort_keys=False, allow_unicode=True))
    return path


def expect_error(configs: Path, rel: str, key, words, root=None, fn=None):
    """validate_all raises a ConfigError naming the file, the key and every word."""
    with pytest.raises(ConfigError) as info:
        if fn is not None:
            fn()
        else:
            validate_all(configs / "config.yaml", root=root or configs.parent)
    message = str(info.value)
    assert Path(rel).name in message, message
    assert info.value.file.endswith(Path(rel).name), (info.value.file, message)
    if key:
        assert key in message, (key, message)
    for word in words:
        assert word in message, (word, message)
    assert "Traceback" not in message
    return info.value


# ---------------------------------------------------------------- generated per-key cases


def numeric_leaves(data, path=()):
    """Paths of every number (bools excluded) in a config; one joint of each free-key block."""
    if isinstance(data, dict):
        for i, (k, v) in enumerate(data.items()):
            if path and path[-1] in ("joint_limits", "joints") and i > 0:
                continue  # one joint is enough: the same schema applies to every joint
            yield from numeric_leaves(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from numeric_leaves(v, (*path, i))
    elif isinstance(data, (int, float)) and not isinstance(data, bool):
        yield path


def key_text(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else ("." if out else "") + str(p)
    return out


def set_at(data, path, value):
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


BAD_NUMBERS = [(float("nan"), "nan"), (float("inf"), "inf"), (float("-inf"), "-inf"),
               (1.0e300, "1e+300")]
NUMERIC_CASES = [(rel, path, value, shown)
                 for rel in FILES for path in numeric_leaves(original(rel))
                 for value, shown in BAD_NUMBERS]


@pytest.mark.parametrize("rel, path, value, shown", NUMERIC_CASES,
                         ids=[f"{r}:{key_text(p)}={s}" for r, p, _, s in NUMERIC_CASES])
def test_non_finite_and_huge_numbers(tmp_path, rel, path, value, shown):
    data = original(rel)
    set_at(data, path, value)
    path_file = tmp_path / Path(rel).name
    path_file.write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(ConfigError) as info:
        load_config(path_file, kind(rel))
    message = str(info.value)
    assert path_file.name in message
    assert key_text(path) in message, message
    assert f"= {shown} is invalid" in message, message
    assert "must be a finite number" in message, message


def wrong_type(value):
    if isinstance(value, bool):
        return "maybe"
    if isinstance(value, (int, float)):
        return "abc"
    if isinstance(value, str):
        return 12
    if isinstance(value, list):
        return "x"
    return [1]


TYPE_CASES = [(rel, k) for rel in FILES for k in original(rel)
              if k not in ("name", "id")]  # name/id: checked against the file name


@pytest.mark.parametrize("rel, key", TYPE_CASES, ids=[f"{r}:{k}" for r, k in TYPE_CASES])
def test_wrong_types(tmp_path, rel, key):
    configs = copy_configs(tmp_path)
    data = original(rel)
    data[key] = wrong_type(data[key])
    write(configs, rel, data)
    if rel == "config.yaml" and key == "paths":
        words = ["must be a mapping"]
    else:
        words = ["is invalid: must be"]
    expect_error(configs, rel, key, words)


def mapping_paths(data, path=()):
    """Paths of every mapping in a config (the typo is added there); skips free-form regex
    blocks whose keys are patterns (any text is a valid key)."""
    if isinstance(data, dict):
        if not path or path[-1] not in ("joint_overrides",):
            yield path
        for i, (k, v) in enumerate(data.items()):
            if path and path[-1] in ("joint_limits", "joints", "reductions") and i > 0:
                continue
            yield from mapping_paths(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from mapping_paths(v, (*path, i))


UNKNOWN_CASES = [(rel, p) for rel in FILES for p in mapping_paths(original(rel))]


@pytest.mark.parametrize("rel, path", UNKNOWN_CASES,
                         ids=[f"{r}:{key_text(p) or 'top'}" for r, p in UNKNOWN_CASES])
def test_unknown_keys_at_every_level(tmp_path, rel, path):
    if needs_rh5(rel) and path and path[0] == "nominal" and not rh5_available():
        pytest.skip("RH5 description not on this machine (joint names need its URDF)")
    configs = copy_configs(tmp_path)
    data = original(rel)
    node = data
    for p in path:
        node = node[p]
    node["zz_typo"] = {"zz": 1}
    write(configs, rel, data)
    expect_error(configs, rel, key_text((*path, "zz_typo")), [])


# ---------------------------------------------------------------- hand-written cases

def edit(rel, fn):
    """A case that edits the parsed YAML of ``rel`` with ``fn(data)``."""
    def apply(configs):
        data = original(rel)
        fn(data)
        write(configs, rel, data)
    return apply


def text(rel, fn):
    """A case that edits the text of ``rel`` (comments kept) with ``fn(text)``."""
    def apply(configs):
        path = configs / rel
        new = fn(path.read_text())
        assert new != path.read_text(), f"case did not change {rel}"
        path.write_text(new)
    return apply


def raw(rel, content: bytes):
    def apply(configs):
        (configs / rel).write_bytes(content)
    return apply


def phases(rel, new):
    return edit(rel, lambda d: d.__setitem__("phases", new))


G = {"name": "ground", "duration": 0.45, "contacts": ["left", "right"]}
F = {"name": "flight", "duration": "ballistic", "contacts": []}
T = {"name": "touchdown", "impulse": True, "contacts": ["left", "right"]}
R = {"name": "recovery", "duration": 0.25, "contacts": ["left", "right"],
     "tasks": ["com", "feet", "joint_posture"]}
S = {"name": "standing", "duration": 0.3, "contacts": ["left", "right"],
     "tasks": ["com", "feet", "joint_posture", "rest"]}
JV = "experiments/jump_vertical.yaml"
JF = "experiments/jump_forward.yaml"
RH = "robots/rh5.yaml"
TA = "robots/talos.yaml"
SIM = "simulation.yaml"
PEN = "solvers/penalty.yaml"
CON = "solvers/constrained.yaml"
PD = "controllers/pd.yaml"
FB = "controllers/feedback.yaml"
CFG = "config.yaml"


def rename(d, i, name):
    d["phases"][i]["name"] = name


CASES = [
    # id, file the message names, change, key path, words (value and what is allowed)
    # -- named typos
    ("hold_tme", SIM, text(SIM, lambda t: t.replace("hold_s:", "hold_tme:")), "hold_tme",
     ["unknown key", "did you mean 'hold_s'", "allowed keys"]),
    ("line_serch", PEN, text(PEN, lambda t: t.replace("line_search:", "line_serch:")),
     "line_serch", ["unknown key", "line_search"]),
    ("step_factr", PEN, text(PEN, lambda t: t.replace("step_factor:", "step_factr:")),
     "line_search.step_factr", ["unknown key", "step_factor"]),
    ("armijo_typo", CON, text(CON, lambda t: t.replace("armijo:", "armjio:")),
     "line_search.armjio", ["unknown key", "armijo"]),
    ("qp_typo", CON, text(CON, lambda t: t.replace("elastic_weight:", "elastic_wieght:")),
     "qp.elastic_wieght", ["unknown key", "elastic_weight"]),
    ("reg_typo", PEN, text(PEN, lambda t: t.replace("increase:", "incrase:")),
     "regularization.incrase", ["unknown key", "increase"]),
    ("fall_typo", SIM, text(SIM, lambda t: t.replace("max_tilt_deg:", "max_tilt:")),
     "fall.max_tilt", ["unknown key", "max_tilt_deg"]),
    ("contact_typo", SIM, text(SIM, lambda t: t.replace("condim:", "con_dim:")),
     "contact.con_dim", ["unknown key", "condim"]),
    ("weight_typo", JV, text(JV, lambda t: t.replace("  torque: 1.0e-1", "  torqe: 1.0e-1")),
     "weights.torqe", ["unknown weight", "did you mean 'torque'"]),
    ("posture_weight_typo", JV, text(JV, lambda t: t.replace("  base_velocity: 10.0\n",
                                                             "  base_velocty: 10.0\n", 1)),
     "posture_weights.base_velocty", ["unknown key", "base_velocity"]),
    ("joint_limit_key_typo", RH, text(RH, lambda t: t.replace(
        "LLKnee:       {position: [-0.026, 1.43],          velocity: 4.642,  torque: 325}",
        "LLKnee:       {position: [-0.026, 1.43],          velocity: 4.642,  torqe: 325}")),
     "joint_limits.LLKnee.torqe", ["unknown key", "allowed keys: position, torque, velocity"]),
    ("gains_robot_key_typo", PD, text(PD, lambda t: t.replace("    talos:\n      joints:",
                                                              "    talos:\n      jonts:")),
     "gains.robots.talos.jonts", ["unknown key", "allowed keys: default, joints"]),
    ("pd_gain_typo", PD, text(PD, lambda t: t.replace("default: {kp: 200.0, kd: 5.0}",
                                                      "default: {kp: 200.0, kdd: 5.0}")),
     "gains.default.kdd", ["unknown key", "kd"]),
    ("project_typo", CFG, text(CFG, lambda t: t.replace("validation_solver:", "validaton_solver:")),
     "validaton_solver", ["unknown key", "validation_solver"]),
    ("figures_typo", CFG, text(CFG, lambda t: t.replace("dpi:", "dip:")), "figures.dip",
     ["unknown key", "dpi"]),
    ("jump_typo", JV, text(JV, lambda t: t.replace("  height: 0.10", "  hieght: 0.10")),
     "jump.hieght", ["unknown key"]),
    ("phase_key_typo", JV, edit(JV, lambda d: d["phases"][2].__setitem__("impluse", True)),
     "phases[2].impluse", ["unknown key", "impulse"]),
    # -- empty files, non-UTF-8, syntax errors, duplicate keys: every config kind
    *[(f"empty:{rel}", rel, raw(rel, b""), "", ["is empty", "mapping"]) for rel in FILES],
    *[(f"comments_only:{rel}", rel, raw(rel, b"# nothing\n"), "", ["is empty"])
      for rel in (SIM, PD)],
    *[(f"non_utf8:{rel}", rel, raw(rel, (CONFIGS / rel).read_bytes().replace(
        b"\n", "\n# caf\u00e9\n".encode("latin-1"), 1)), "",
       ["line 2, column 6", "not valid UTF-8", "0xe9"]) for rel in FILES],
    *[(f"syntax:{rel}", rel, raw(rel, (CONFIGS / rel).read_bytes() + b"\nbroken: [1, 2\n"),
       "", ["not valid YAML", "line", "column"]) for rel in FILES],
    *[(f"tab_indent:{rel}", rel, raw(rel, b"a:\n\tb: 1\n"), "", ["line 2", "not valid YAML"])
      for rel in (CFG, TA)],
    *[(f"duplicate:{rel}", rel, raw(rel, (CONFIGS / rel).read_bytes() + b"\n" +
                                    next(line for line in (CONFIGS / rel).read_bytes()
                                         .splitlines() if line[:1].isalpha()) + b"\n"),
       "", ["duplicate key", "first given at line"]) for rel in FILES],
    ("duplicate_nested", SIM, text(SIM, lambda t: t.replace("  cone: elliptic\n",
                                                            "  cone: elliptic\n  cone: pyramidal\n")),
     "", ["duplicate key 'cone'"]),
    ("control_char", SIM, raw(SIM, b"dt: 0.001\x07\n"), "", ["line 1", "not allowed"]),
    ("top_level_list", SIM, raw(SIM, b"- 1\n- 2\n"), "", ["must be a mapping"]),
    ("top_level_scalar", PD, raw(PD, b"just text\n"), "", ["must be a mapping"]),
    ("nontext_key", SIM, raw(SIM, b"dt: 0.001\n1: 2\n"), "1", ["keys must be text"]),
    ("yaml11_exponent", JV, text(JV, lambda t: t.replace("dt: 0.01", "dt: 1e-2")), "dt",
     ["'1e-2'", "must be a number", "1.0e-3"]),
    # -- missing required keys
    *[(f"missing:{rel}:{key}", rel, edit(rel, lambda d, key=key: d.pop(key)), key,
       ["missing required key"])
      for rel, key in [(CFG, "robots"), (CFG, "solvers"), (TA, "urdf"), (TA, "feet"),
                       (TA, "sole"), (RH, "friction_coefficient"), (JV, "dt"), (JV, "phases"),
                       (JV, "weights"), (JV, "jump"), (PEN, "max_iterations"), (PD, "name")]],
    ("missing_pd_kd", PD, edit(PD, lambda d: d["gains"]["default"].pop("kd")),
     "gains.default.kd", ["missing required key"]),
    ("missing_sole_width", TA, edit(TA, lambda d: d["sole"].pop("width")), "sole.width",
     ["missing required key"]),
    ("missing_weight", JV, edit(JV, lambda d: d["weights"].pop("com")), "weights.com",
     ["missing"]),
    ("missing_srdf", TA, edit(TA, lambda d: d.pop("srdf")), "srdf", ["missing required key"]),
    # -- bad enums
    *[(f"enum:{rel}:{key}", rel, edit(rel, lambda d, key=key: set_at(d, key, "bogus")),
       key_text(key), ["'bogus'", "must be one of"])
      for rel, key in [(SIM, ("integrator",)), (SIM, ("controls",)), (SIM, ("contact", "cone")),
                       (PD, ("kind",)), (PD, ("damping",)), (TA, ("source",)),
                       (TA, ("rotor_inertia", "source")), (JV, ("motion",)),
                       (JV, ("stability", 0)), (JV, ("applied_limits", 0)),
                       (JV, ("phases", 0, "contacts", 0)), (PEN, ("initial_guess",)),
                       (CON, ("warm_start",)), (CFG, ("solvers", 0)),
                       (CFG, ("validation_solver",))]],
    ("condim_enum", SIM, edit(SIM, lambda d: d["contact"].__setitem__("condim", 2)),
     "contact.condim", ["2", "must be one of 1, 3, 4, 6"]),
    # -- physical sanity bounds
    ("friction_zero", TA, edit(TA, lambda d: d.__setitem__("friction_coefficient", 0)),
     "friction_coefficient", ["= 0", "must be > 0"]),
    ("friction_negative", RH, edit(RH, lambda d: d.__setitem__("friction_coefficient", -0.5)),
     "friction_coefficient", ["-0.5", "must be > 0"]),
    ("sole_negative", TA, edit(TA, lambda d: d["sole"].__setitem__("length", -0.2)),
     "sole.length", ["-0.2", "must be > 0"]),
    ("hold_negative", SIM, edit(SIM, lambda d: d.__setitem__("hold_s", -1)), "hold_s",
     ["-1", "must be >= 0"]),
    ("sim_dt_zero", SIM, edit(SIM, lambda d: d.__setitem__("dt", 0)), "dt", ["must be > 0"]),
    ("sim_dt_longer_than_knot", SIM, edit(SIM, lambda d: d.__setitem__("dt", 0.05)), "dt",
     ["0.05", "must be <= the knot step dt"]),
    ("stop_tolerance_zero", PEN, edit(PEN, lambda d: d.__setitem__("stop_tolerance", 0)),
     "stop_tolerance", ["must be > 0"]),
    ("gap_tolerance_negative", CON, edit(CON, lambda d: d.__setitem__("gap_tolerance", -1e-9)),
     "gap_tolerance", ["must be > 0"]),
    ("qp_tolerance_zero", CON, edit(CON, lambda d: d["qp"].__setitem__("tolerance", 0)),
     "qp.tolerance", ["must be > 0"]),
    ("max_iterations_zero", PEN, edit(PEN, lambda d: d.__setitem__("max_iterations", 0)),
     "max_iterations", ["must be >= 1"]),
    ("max_iterations_float", PEN, edit(PEN, lambda d: d.__setitem__("max_iterations", 2.5)),
     "max_iterations", ["2.5", "must be an integer"]),
    ("reg_min_above_max", PEN, edit(PEN, lambda d: d["regularization"].update(min=1e10, max=1e9)),
     "regularization.min", ["must be <= regularization.max"]),
    ("step_factor_one", PEN, edit(PEN, lambda d: d["line_search"].__setitem__("step_factor", 1.0)),
     "line_search.step_factor", ["must be < 1"]),
    ("armijo_order", PEN, edit(PEN, lambda d: d["line_search"].__setitem__("armijo", [2.0, 0.01])),
     "line_search.armijo", ["lower < upper"]),
    ("solimp_out_of_range", SIM, edit(SIM, lambda d: d["contact"]["solimp"].__setitem__(0, 1.5)),
     "contact.solimp[0]", ["1.5", "must be < 1"]),
    ("solref_negative", SIM, edit(SIM, lambda d: d["contact"]["solref"].__setitem__(0, -0.005)),
     "contact.solref[0]", ["must be > 0"]),
    ("kp_negative", PD, edit(PD, lambda d: d["gains"]["default"].__setitem__("kp", -1)),
     "gains.default.kp", ["must be >= 0"]),
    ("joint_limit_reversed", RH, edit(RH, lambda d: d["joint_limits"]["LLKnee"].__setitem__(
        "position", [1.43, -0.026])), "joint_limits.LLKnee.position", ["lower <= upper"]),
    ("joint_limit_velocity_zero", RH, edit(RH, lambda d: d["joint_limits"]["LLKnee"].__setitem__(
        "velocity", 0)), "joint_limits.LLKnee.velocity", ["must be > 0"]),
    ("dt_negative", JV, edit(JV, lambda d: d.__setitem__("dt", -0.01)), "dt", ["must be > 0"]),
    ("dt_longer_than_phase", JV, edit(JV, lambda d: d.__setitem__("dt", 0.5)),
     "phases[0].duration", ["0.45", "multiple of dt = 0.5"]),
    ("duration_not_multiple", JV, edit(JV, lambda d: d["phases"][3].__setitem__("duration", 0.295)),
     "phases[3].duration", ["0.295", "multiple of dt"]),
    ("duration_text", JV, edit(JV, lambda d: d["phases"][0].__setitem__("duration", "long")),
     "phases[0].duration", ["'long'", "'ballistic'"]),
    ("height_negative", JV, edit(JV, lambda d: d["jump"].__setitem__("height", -1)),
     "jump.height", ["-1", "must be > 0"]),
    ("cop_fraction_above_one", JF, edit(JF, lambda d: d.__setitem__("cop_fraction", 1.5)),
     "cop_fraction", ["1.5", "must be <= 1"]),
    ("weight_negative", JF, edit(JF, lambda d: d["weights"].__setitem__("com", -1.0)),
     "weights.com", ["must be >= 0"]),
    ("chapter_bool", JV, edit(JV, lambda d: d.__setitem__("chapter", True)), "chapter",
     ["must be an integer"]),
    ("dpi_small", CFG, edit(CFG, lambda d: d["figures"].__setitem__("dpi", 10)), "figures.dpi",
     ["must be >= 50"]),
    ("robots_empty", CFG, edit(CFG, lambda d: d.__setitem__("robots", [])), "robots",
     ["at least 1"]),
    ("robots_repeated", CFG, edit(CFG, lambda d: d.__setitem__("robots", ["talos", "talos"])),
     "robots", ["must not repeat"]),
    ("bad_regex_override", JV, edit(JV, lambda d: d["posture_weights"].__setitem__(
        "joint_overrides", {"torso_(": 1.0})), "posture_weights.joint_overrides.torso_(",
     ["valid regular expression"]),
    # -- phase sequences
    ("flight_to_contact_without_impulse", JV, phases(JV, [G, F, R, S]), "phases[2].contacts",
     ["new contact", "impulse phase"]),
    ("start_in_flight", JV, phases(JV, [F, T, R, S]), "phases[0].contacts",
     ["start in contact"]),
    ("end_in_flight", JV, phases(JV, [G, F]), "phases[1].contacts", ["end in contact"]),
    ("end_with_impulse", JV, phases(JV, [G, F, T]), "phases[2].impulse",
     ["impulse cannot end"]),
    ("impulse_first", JV, phases(JV, [T, R, S]), "phases[0].impulse",
     ["cannot start with an impulse"]),
    ("two_impulses", JV, phases(JV, [G, F, T, dict(T, name="touchdown2"), R]), "phases[3].impulse",
     ["two impulses in a row"]),
    ("impulse_drops_contact", JV, phases(JV, [G, F, dict(T, contacts=["left"]),
                                              dict(R, contacts=["left"]), S]),
     "phases[4].contacts", ["new contact"]),
    ("impulse_without_new_contact", JV, phases(JV, [G, dict(T, name="bump"), R, F,
                                                    dict(T), S]),
     "phases[1].contacts", ["must make a new contact"]),
    ("impulse_not_superset", JV, phases(JV, [dict(G, contacts=["left"]),
                                             dict(T, contacts=["right"]), R, F, T, S]),
     "phases[1].contacts", ["must include [left]"]),
    ("contact_after_impulse_not_in_it", JV, phases(JV, [G, F, dict(T, contacts=["left"]), R, S]),
     "phases[3].contacts", ["among its contacts [left]"]),
    ("ballistic_in_contact", JV, phases(JV, [dict(G, duration="ballistic"), F, T, R, S]),
     "phases[0].duration", ["'ballistic'", "only a flight phase"]),
    ("motion_unknown", JV, edit(JV, lambda d: (d.__setitem__("motion", "balance"))),
     "motion", ["'balance'", "jump", "walk", "squat"]),
    ("squat_without_squat_block", JV, edit(JV, lambda d: (d.__setitem__("motion", "squat"))),
     "squat", ["missing"]),
    ("walk_without_walk_block", JV, edit(JV, lambda d: (d.__setitem__("motion", "walk"))),
     "walk", ["missing"]),
    ("walk_with_phases", JV, edit(JV, lambda d: (d.__setitem__("motion", "walk"),
                                                 d.__setitem__("walk", {
                                                     "step_height": 0.05,
                                                     "footsteps": [{"foot": "right"}],
                                                     "timing": {k: 0.3 for k in (
                                                         "initial", "single_support",
                                                         "double_support", "final",
                                                         "standing")}}))),
     "phases", ["built from walk.footsteps"]),
    ("jump_without_flight", JV, phases(JV, [G, R, S]), "phases", ["needs a flight phase"]),
    ("impulse_with_duration", JV, phases(JV, [G, F, dict(T, duration=0.01), R, S]),
     "phases[2].duration", ["no duration"]),
    ("impulse_without_contacts", JV, phases(JV, [G, F, dict(T, contacts=[]), R, S]),
     "phases[2].contacts", ["at least 1"]),
    ("phase_names_repeated", JV, edit(JV, lambda d: rename(d, 4, "recovery")), "phases[4].name",
     ["unique"]),
    ("phases_empty", JV, phases(JV, []), "phases", ["at least 1"]),
    ("too_many_knots", JV, edit(JV, lambda d: d["phases"][4].__setitem__("duration", 5000.0)),
     "phases[4].duration", ["knots"]),
    # -- names and files across configs
    ("experiment_id_mismatch", JV, edit(JV, lambda d: d.__setitem__("id", "other")), "id",
     ["'other'", "file name 'jump_vertical'"]),
    ("reduction_unknown", JV, edit(JV, lambda d: d.__setitem__("reduction", "no_arms")),
     "reduction", ["'no_arms'", "reductions"]),
    ("experiment_missing_file", CFG, edit(CFG, lambda d: d.__setitem__("experiments",
                                                                       ["jump_sideways"])),
     "experiments[0]", ["'jump_sideways'", "no experiment config"]),
    ("robot_missing_file", CFG, edit(CFG, lambda d: d.__setitem__("robots", ["atlas"])),
     "robots[0]", ["'atlas'", "no robot config"]),
    ("validation_solver_not_built", CFG, edit(CFG, lambda d: d.__setitem__("solvers",
                                                                          ["constrained"])),
     "validation_solver", ["'penalty'", "must be one of solvers"]),
    ("configs_folder_missing", CFG, edit(CFG, lambda d: d["paths"].__setitem__("configs", "nope")),
     "paths.configs", ["'nope'", "does not exist"]),
    ("simulation_missing", CFG, lambda c: (c / SIM).unlink(), "controllers",
     ["simulation.yaml", "does not exist"]),
    # -- robot model: frames, joints, URDF/SRDF
    ("sole_frame_unknown", TA, edit(TA, lambda d: d["feet"]["left"].__setitem__(
        "frame", "left_sole_lnk")), "feet.left.frame", ["'left_sole_lnk'",
                                                        "did you mean 'left_sole_link'"]),
    ("sole_frame_unknown_rh5", RH, edit(RH, lambda d: d["feet"]["right"].__setitem__(
        "frame", "FR_Support")), "feet.right.frame", ["'FR_Support'", "not a frame"]),
    ("reduction_joint_unknown", TA, edit(TA, lambda d: d["reductions"]["arms_free"].__setitem__(
        0, "leg_left_7_joint")), "reductions.arms_free[0]", ["'leg_left_7_joint'",
                                                             "not a one-dof joint"]),
    ("reduction_root_joint", TA, edit(TA, lambda d: d["reductions"]["fixed_arms"].append(
        "root_joint")), "reductions.fixed_arms[14]", ["'root_joint'", "not a one-dof joint"]),
    ("nominal_joint_unknown", RH, edit(RH, lambda d: d["nominal"]["joints"].__setitem__(
        "LLKnees", 0.6)), "nominal.joints.LLKnees", ["'LLKnees'", "did you mean 'LLKnee'"]),
    ("joint_limits_joint_unknown", RH, edit(RH, lambda d: d["joint_limits"].__setitem__(
        "LLKnee2", {"torque": 10})), "joint_limits.LLKnee2", ["'LLKnee2'", "not a one-dof"]),
    ("srdf_configuration_unknown", TA, edit(TA, lambda d: d["nominal"].__setitem__(
        "srdf_configuration", "standing")), "nominal.srdf_configuration",
     ["'standing'", "half_sitting"]),
    ("srdf_file_missing", TA, edit(TA, lambda d: d.__setitem__("srdf", "talos_data/srdf/no.srdf")),
     "srdf", ["no.srdf", "no such file"]),
    ("urdf_file_missing", TA, edit(TA, lambda d: d.__setitem__("urdf", "talos_data/robots/no.urdf")),
     "urdf", ["no.urdf", "does not exist"]),
    ("gain_regex_matches_nothing", PD, text(PD, lambda t: t.replace('"leg_.*"', '"legs_.*"')),
     "gains.robots.talos.joints.legs_.*", ["matches no joint of talos"]),
    ("gain_regex_invalid", PD, text(PD, lambda t: t.replace('"leg_.*"', '"leg_(.*"')),
     "gains.robots.talos.joints.leg_(.*", ["valid regular expression"]),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_hostile_case(tmp_path, case):
    name, rel, change, key, words = case
    if (needs_rh5(rel) or name.endswith("rh5")) and not rh5_available() and (
            "frame" in key or "joints" in key or "joint_limits." in key):
        pytest.skip("RH5 description not on this machine")
    configs = copy_configs(tmp_path)
    change(configs)
    expect_error(configs, rel, key, words)


def test_case_count():
    total = len(NUMERIC_CASES) + len(TYPE_CASES) + len(UNKNOWN_CASES) + len(CASES) + 2
    assert total >= 120, total


def test_unmodified_copy_is_valid(tmp_path):
    configs = copy_configs(tmp_path)
    validate_all(configs / "config.yaml", root=tmp_path)


# ---------------------------------------------------------------- robot folders


def test_rh5_folder_without_urdf_is_an_error(tmp_path, monkeypatch):
    empty = tmp_path / "empty_rh5"
    empty.mkdir()
    monkeypatch.setenv("WBTO_RH5_DIR", str(empty))
    configs = copy_configs(tmp_path)
    error = expect_error(configs, RH, "dir_env", ["WBTO_RH5_DIR", str(empty), "urdf/rh5.urdf"])
    assert "available" not in str(error)
    assert not is_available(original(RH))


def test_rh5_variable_naming_a_file_is_an_error(tmp_path, monkeypatch):
    file = tmp_path / "rh5.urdf"
    file.write_text("<robot/>")
    monkeypatch.setenv("WBTO_RH5_DIR", str(file))
    configs = copy_configs(tmp_path)
    expect_error(configs, RH, "dir_env", ["WBTO_RH5_DIR", "is not a folder"])


def test_rh5_broken_urdf_is_an_error(tmp_path, monkeypatch):
    folder = tmp_path / "rh5"
    (folder / "urdf").mkdir(parents=True)
    (folder / "urdf" / "rh5.urdf").write_text("<robot name='rh5'><link name='a'>")
    monkeypatch.setenv("WBTO_RH5_DIR", str(folder))
    configs = copy_configs(tmp_path)
    expect_error(configs, RH, "urdf", ["Pinocchio cannot load this URDF"])


def test_rh5_absent_is_skipped(tmp_path, monkeypatch):
    monkeypatch.setenv("WBTO_RH5_DIR", str(tmp_path / "nonexistent"))
    configs = copy_configs(tmp_path)
    result = validate_all(configs / "config.yaml", root=tmp_path)
    assert result["available"] == {"talos": True, "rh5": False}


# ---------------------------------------------------------------- Snakemake level


def snakemake(cwd, *args, env=None):
    cmd = [str(SNAKEMAKE) if SNAKEMAKE.exists() else "snakemake", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={**os.environ, **(env or {})})


def project_copy(tmp_path) -> Path:
    """Snakefile, workflow/ and configs/ in tmp_path/project (for configs/config.yaml itself)."""
    project = tmp_path / "project"
    project.mkdir()
    shutil.copy(ROOT / "Snakefile", project / "Snakefile")
    shutil.copytree(ROOT / "workflow", project / "workflow")
    shutil.copytree(CONFIGS, project / "configs")
    return project


def assert_clean_stop(result, *words):
    out = result.stdout + result.stderr
    assert result.returncode != 0, out
    assert "Traceback" not in result.stderr, result.stderr
    assert "invalid configuration, nothing was run" in out, out
    for word in words:
        assert word in out, (word, out)
    assert "rule generate" not in out


def test_snakemake_config_yaml_syntax_error(tmp_path):
    project = project_copy(tmp_path)
    path = project / "configs" / "config.yaml"
    path.write_text(path.read_text().replace("solvers: [penalty, constrained]",
                                             "solvers: [penalty, constrained"))
    result = snakemake(project, "-n", "--cores", "1", "--nolock")
    assert_clean_stop(result, "configs/config.yaml", "line", "column", "not valid YAML")
    assert "not valid JSON or YAML" not in result.stdout + result.stderr


def test_snakemake_nan_dt(tmp_path):
    configs = copy_configs(tmp_path)
    project = yaml.safe_load((configs / "config.yaml").read_text())
    project["paths"]["configs"] = str(configs)
    (configs / "config.yaml").write_text(yaml.safe_dump(project))
    path = configs / JV
    path.write_text(path.read_text().replace("dt: 0.01", "dt: .nan"))
    result = snakemake(ROOT, "-n", "--cores", "1", "--nolock",
                       "--configfile", str(configs / "config.yaml"))
    assert_clean_stop(result, "jump_vertical.yaml", "dt = nan", "must be a finite number")


def test_snakemake_rh5_folder_without_urdf(tmp_path):
    empty = tmp_path / "rh5"
    empty.mkdir()
    result = snakemake(ROOT, "-n", "--cores", "1", "--nolock",
                       env={"WBTO_RH5_DIR": str(empty)})
    assert_clean_stop(result, "rh5.yaml", "WBTO_RH5_DIR", str(empty))
    assert "skipping every rh5 target" not in result.stdout + result.stderr


def test_snakemake_bad_command_line_override():
    result = snakemake(ROOT, "-n", "--cores", "1", "--nolock",
                       "--config", "robots=[talos]", "solvers=[ipopt]")
    assert_clean_stop(result, "solvers[0] = 'ipopt'", "one of penalty, constrained",
                      "--config")
