"""Validation of the pipeline's YAML configs against JSON schemas, with friendly messages.

Every config kind has a schema ``<kind>.schema.json`` in this package. :func:`load_config` reads
one YAML file and checks it; :func:`validate_all` checks ``configs/config.yaml`` and every robot,
experiment, solver and controller config it references, plus a few cross-file rules that a schema
cannot express (ids match file names, the experiment's reduction exists for every robot, phase
durations are multiples of ``dt``). Any problem raises :class:`ConfigError` whose message names the
file, the key path (``jump.height``, ``phases[3].duration``), the bad value and what is allowed.
"""
from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources
from pathlib import Path

import jsonschema
import yaml

KINDS = ("project", "robot", "experiment", "solver", "controller", "simulation")
MAX_REPORTED = 10


class ConfigError(ValueError):
    """A config file is missing, unreadable or has a bad value.

    Attributes: ``file``, ``key`` (dotted key path of the first problem, ``""`` for the file
    itself), ``value`` (the offending value, or None), ``allowed`` (text) and ``problems`` (list
    of one-line messages, the first being the one above).
    """

    def __init__(self, file, problems, key="", value=None, allowed=""):
        self.file = str(file)
        self.problems = list(problems)
        self.key = key
        self.value = value
        self.allowed = allowed
        if len(self.problems) == 1:
            text = f"{self.file}: {self.problems[0]}"
        else:
            text = f"{self.file}: {len(self.problems)} problems:\n" + "\n".join(
                f"  - {p}" for p in self.problems)
        super().__init__(text)


@lru_cache(maxsize=None)
def schema(kind: str) -> dict:
    """The JSON schema of a config kind (one of :data:`KINDS`)."""
    if kind not in KINDS:
        raise ValueError(f"unknown config kind '{kind}' (known: {', '.join(KINDS)})")
    text = resources.files("wbto.config").joinpath(f"{kind}.schema.json").read_text()
    return json.loads(text)


def key_path(path) -> str:
    """``['phases', 3, 'duration']`` -> ``phases[3].duration``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


_TYPE_NAMES = {"number": "a number", "integer": "an integer", "string": "a string",
               "boolean": "true or false", "array": "a list", "object": "a mapping",
               "null": "null"}


def _show(value) -> str:
    text = repr(value) if isinstance(value, str) else json.dumps(value, default=str)
    return text if len(text) <= 80 else text[:77] + "..."


_BOUND_TEXT = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}
_COUNT_TEXT = {"minItems": ("at least", "item"), "maxItems": ("at most", "item"),
               "minProperties": ("at least", "key")}


def _allowed(error: jsonschema.ValidationError) -> str:
    """Plain-language text of what the failing schema keyword allows."""
    v, s = error.validator, error.validator_value
    if v == "type":
        types = [s] if isinstance(s, str) else list(s)
        return "must be " + " or ".join(_TYPE_NAMES.get(t, t) for t in types)
    if v == "enum":
        return "must be one of " + ", ".join(str(x) for x in s)
    if v == "const":
        return f"must be {_show(s)}"
    if v in _BOUND_TEXT:
        return f"must be {_BOUND_TEXT[v]} {s}"
    if v in _COUNT_TEXT:
        noun = _COUNT_TEXT[v]
        return f"must have {noun[0]} {s} {noun[1]}{'s' if s != 1 else ''}"
    if v == "uniqueItems":
        return "must not repeat an item"
    if v == "pattern":
        return "must be lower-case letters, digits and '_', starting with a letter" \
            if s == "^[a-z][a-z0-9_]*$" else f"must match the pattern {s}"
    if v == "minLength":
        return "must not be empty"
    if v in ("anyOf", "oneOf"):
        return "must be " + " or ".join(
            _TYPE_NAMES.get(sub.get("type"), str(sub)) + (
                f" >= {sub['minimum']}" if "minimum" in sub else "") for sub in s)
    return error.message


def _problem(error: jsonschema.ValidationError, kind: str) -> tuple:
    """(key, value, allowed, message) of one schema error."""
    path = list(error.absolute_path)
    if error.validator == "required":
        missing = [k for k in error.validator_value
                   if isinstance(error.instance, dict) and k not in error.instance]
        name = missing[0] if missing else error.message
        key = key_path(path + [name])
        return key, None, "required", f"{key}: missing required key"
    if error.validator == "additionalProperties" and isinstance(error.instance, dict):
        known = sorted(_properties_at(schema(kind), path))
        extra = sorted(k for k in error.instance if k not in known)
        name = extra[0] if extra else "?"
        key = key_path(path + [name])
        allowed = ("allowed keys: " + ", ".join(known)) if known else "no further keys allowed"
        return key, error.instance.get(name), allowed, f"{key}: unknown key ({allowed})"
    key = key_path(path) or "(top level)"
    allowed = _allowed(error)
    return key, error.instance, allowed, f"{key} = {_show(error.instance)} is invalid: {allowed}"


def _properties_at(root: dict, path) -> set:
    """Property names that ``root`` declares at the instance ``path`` (best effort)."""
    node = root
    for part in path:
        if isinstance(part, int):
            node = node.get("items", {})
        else:
            node = node.get("properties", {}).get(part, {})
        if "$ref" in node:
            node = root["$defs"][node["$ref"].split("/")[-1]]
    return set(node.get("properties", {}))


def check(data, kind: str, file="<config>") -> dict:
    """Validate an already-loaded config against its schema (and, for an experiment, its phase
    sequence and required weights); return it or raise :class:`ConfigError`."""
    validator = jsonschema.Draft202012Validator(schema(kind))
    errors = sorted(validator.iter_errors(data),
                    key=lambda e: (list(map(str, e.absolute_path)), e.validator))
    if not errors:
        if kind == "experiment":  # what a schema cannot express
            _check_phases(data, file)
            _check_weights(data, file)
        return data
    problems = [_problem(e, kind) for e in errors]
    unique = list(dict.fromkeys(p[3] for p in problems))
    key, value, allowed, _ = problems[0]
    raise ConfigError(file, unique[:MAX_REPORTED], key=key, value=value, allowed=allowed)


def read_yaml(path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(path, ["file not found"])
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(path, [f"not valid YAML: {exc}"]) from exc
    if not isinstance(data, dict):
        raise ConfigError(path, [f"must be a mapping of keys to values, got {_show(data)}"],
                          value=data, allowed="a mapping")
    return data


def load_config(path, kind: str) -> dict:
    """Read the YAML config at ``path`` and validate it against the schema of ``kind``."""
    return check(read_yaml(path), kind, path)


def _fail(file, key, value, allowed):
    message = (f"{key} = {_show(value)} is invalid: {allowed}" if value is not None
               else f"{key}: {allowed}")
    raise ConfigError(file, [message], key=key, value=value, allowed=allowed)


def config_dir(project_cfg: dict, project_cfg_path=None, root=None) -> Path:
    """Folder of the robot/experiment/solver/controller configs.

    ``paths.configs`` of config.yaml (relative to ``root``, default: the current directory), else
    the folder that contains config.yaml.
    """
    rel = (project_cfg.get("paths") or {}).get("configs")
    if rel is not None:
        return (Path(root or Path.cwd()) / rel).resolve()
    if project_cfg_path is not None:
        return Path(project_cfg_path).resolve().parent
    return (Path(root or Path.cwd()) / "configs").resolve()


def _check_phases(exp: dict, file) -> None:
    dt = exp["dt"]
    names = [p["name"] for p in exp["phases"]]
    for i, phase in enumerate(exp["phases"]):
        if names.index(phase["name"]) != i:
            _fail(file, f"phases[{i}].name", phase["name"], "phase names must be unique")
        if phase.get("impulse"):
            if "duration" in phase:
                _fail(file, f"phases[{i}].duration", phase["duration"],
                      "an impulse phase has no duration (it is one knot)")
            if i == 0 or exp["phases"][i - 1].get("impulse"):
                _fail(file, f"phases[{i}].impulse", True,
                      "an impulse must follow a phase with a duration")
            continue
        if isinstance(phase["duration"], str) and phase["duration"] != "ballistic":
            _fail(file, f"phases[{i}].duration", phase["duration"],
                  "must be a number > 0 (s) or 'ballistic' (the flight time of jump.height)")
        if not isinstance(phase["duration"], str) and not phase["duration"] > 0:
            _fail(file, f"phases[{i}].duration", phase["duration"], "must be > 0")
        if phase["duration"] == "ballistic":
            if exp.get("motion") != "jump" or phase["contacts"]:
                _fail(file, f"phases[{i}].duration", "ballistic",
                      "only a flight phase (no contacts) of a jump has a ballistic duration")
            continue
        steps = phase["duration"] / dt
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            _fail(file, f"phases[{i}].duration", phase["duration"],
                  f"must be a positive multiple of dt = {dt}")
    if exp["phases"][-1].get("impulse"):
        _fail(file, f"phases[{len(names) - 1}].impulse", True,
              "the last phase must have a duration (an impulse cannot end the motion)")


# weights each part of an experiment needs: (condition on the experiment, weight key)
REQUIRED_WEIGHTS = (
    (lambda e: e.get("motion") == "jump", ("foot_tracking", "posture", "torque", "terminal",
                                           "terminal_velocity", "touchdown_posture",
                                           "touchdown_placement")),
    (lambda e: any("com" in p.get("tasks", []) for p in e.get("phases", [])), ("com",)),
    (lambda e: any("feet" in p.get("tasks", []) for p in e.get("phases", [])),
     ("feet_placement",)),
    (lambda e: any("joint_posture" in p.get("tasks", []) for p in e.get("phases", [])),
     ("joint_posture",)),
    (lambda e: any("rest" in p.get("tasks", []) for p in e.get("phases", [])),
     ("rest_velocity", "rest_wrench")),
    (lambda e: "friction" in e.get("stability", []), ("friction_penalty",)),
    (lambda e: "cop" in e.get("stability", []), ("cop_penalty",)),
    (lambda e: {"joint_position", "joint_velocity"} & set(e.get("applied_limits", [])),
     ("joint_limit_penalty",)),
)


def _check_weights(exp: dict, file) -> None:
    for applies, keys in REQUIRED_WEIGHTS:
        if applies(exp):
            for key in keys:
                if key not in exp.get("weights", {}):
                    _fail(file, f"weights.{key}", None,
                          "missing: a number >= 0 is required by the experiment's terms")


def validate_all(project_cfg_path="configs/config.yaml", config: dict | None = None,
                 root=None) -> dict:
    """Validate config.yaml (or the already-merged ``config`` dict) and every config it names.

    Returns ``{"project": ..., "robots": {name: cfg}, "experiments": {...}, "solvers": {...},
    "controllers": {...}, "simulation": cfg or None, "config_dir": Path}``. Raises
    :class:`ConfigError` on the first file with problems.
    """
    file = str(project_cfg_path)
    project = check(read_yaml(project_cfg_path) if config is None else dict(config), "project", file)
    cdir = config_dir(project, project_cfg_path, root)
    out = {"project": project, "config_dir": cdir, "robots": {}, "experiments": {},
           "solvers": {}, "controllers": {}, "simulation": None}

    def sub(folder, name, kind, key):
        path = cdir / folder / f"{name}.yaml"
        if not path.is_file():
            _fail(file, key, name, f"no {kind} config {path}")
        cfg = load_config(path, kind)
        if cfg.get("name", cfg.get("id")) != name:
            field = "id" if kind == "experiment" else "name"
            _fail(path, field, cfg.get(field), f"must equal the file name '{name}'")
        return cfg

    for i, name in enumerate(project["robots"]):
        out["robots"][name] = sub("robots", name, "robot", f"robots[{i}]")
    for i, name in enumerate(project["experiments"]):
        exp = sub("experiments", name, "experiment", f"experiments[{i}]")
        path = cdir / "experiments" / f"{name}.yaml"
        for robot, rcfg in out["robots"].items():
            if exp["reduction"] not in rcfg["reductions"]:
                _fail(path, "reduction", exp["reduction"],
                      f"robot '{robot}' has reductions {', '.join(sorted(rcfg['reductions']))}")
        out["experiments"][name] = exp
    for i, name in enumerate(project["solvers"]):
        out["solvers"][name] = sub("solvers", name, "solver", f"solvers[{i}]")
    for i, name in enumerate(project["controllers"]):
        out["controllers"][name] = sub("controllers", name, "controller", f"controllers[{i}]")
    if project["controllers"]:
        sim = cdir / "simulation.yaml"
        if not sim.is_file():
            _fail(file, "controllers", project["controllers"],
                  f"simulating needs {sim}, which does not exist")
        out["simulation"] = load_config(sim, "simulation")
    vs = project.get("validation_solver")
    if vs is not None and vs not in project["solvers"]:
        _fail(file, "validation_solver", vs, "must be one of solvers: " + ", ".join(project["solvers"]))
    return out
