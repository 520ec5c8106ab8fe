"""Validation of the pipeline's YAML configs against JSON schemas, with friendly messages.

Every config kind has a schema ``<kind>.schema.json`` in this package. :func:`load_config` reads
one YAML file and checks it; :func:`validate_all` checks ``configs/config.yaml`` and every robot,
experiment, solver and controller config it references, plus a few cross-file rules that a schema
cannot express (ids match file names, the experiment's reduction exists for every robot, phase
durations are multiples of ``dt``). Any problem raises :class:`ConfigError` whose message names the
file, the key path (``jump.height``, ``phases[3].duration``), the bad value and what is allowed.
"""
from __future__ import annotations

import difflib
import json
import math
import re
from functools import lru_cache
from importlib import resources
from pathlib import Path

import jsonschema
import yaml

KINDS = ("project", "robot", "experiment", "solver", "controller", "simulation", "video")
MAX_REPORTED = 10


class ConfigError(ValueError):
    """A config file is missing, unreadable or has a bad value.

    Attributes: ``file``, ``key`` (dotted key path of the first problem, ``""`` for the file
    itself), ``value`` (the offending value, or None), ``allowed`` (text) and ``problems`` (list
    of one-line messages, the first being the one above).
    """

    def __init__(self, file, problems, key="", value=None, allowed="", line=None, column=None):
        self.file = str(file)
        self.line = line
        self.column = column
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
    if isinstance(value, float) and not math.isfinite(value):
        text = repr(value)  # nan, inf, -inf (YAML .nan, .inf, -.inf)
    elif isinstance(value, str):
        text = repr(value)
    else:
        try:
            text = json.dumps(value, default=str, allow_nan=True)
        except (TypeError, ValueError):
            text = repr(value)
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
    if v == "multipleOf":
        return f"must be a multiple of {s}"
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


def _did_you_mean(name, known) -> str:
    close = difflib.get_close_matches(str(name), [str(k) for k in known], n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'? " if close else ""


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
        declared = error.schema.get("properties") if isinstance(error.schema, dict) else None
        known = sorted(declared) if declared else sorted(_properties_at(schema(kind), path))
        extra = sorted((k for k in error.instance if k not in known), key=str)
        name = extra[0] if extra else "?"
        key = key_path(path + [str(name)])
        allowed = ("allowed keys: " + ", ".join(known)) if known else "no further keys allowed"
        hint = _did_you_mean(name, known)
        return (key, error.instance.get(name), allowed,
                f"{key}: unknown key ({hint}{allowed})")
    key = key_path(path) or "(top level)"
    allowed = _allowed(error)
    value = error.instance
    if isinstance(value, str) and error.validator == "type" and _FLOATISH.match(value.strip()):
        allowed += (f" (YAML reads {value} as text: write it with a decimal point and a signed "
                    f"exponent, e.g. 1.0e-3)")
    return key, value, allowed, f"{key} = {_show(value)} is invalid: {allowed}"


_FLOATISH = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def _resolve(root: dict, node):
    """Follow ``$ref`` (``#/$defs/<name>``) until a plain sub-schema."""
    seen = 0
    while isinstance(node, dict) and "$ref" in node and seen < 20:
        node = root.get("$defs", {}).get(node["$ref"].split("/")[-1], {})
        seen += 1
    return node if isinstance(node, dict) else {}


def _schema_at(root: dict, path) -> dict:
    """The sub-schema that applies at the instance ``path`` (follows ``properties``,
    ``additionalProperties`` sub-schemas, ``items``/``prefixItems`` and ``$ref``)."""
    node = _resolve(root, root)
    for part in path:
        if isinstance(part, int):
            prefix = node.get("prefixItems") or []
            node = prefix[part] if part < len(prefix) else node.get("items", {})
        else:
            props = node.get("properties", {})
            if part in props:
                node = props[part]
            elif isinstance(node.get("additionalProperties"), dict):
                node = node["additionalProperties"]
            else:
                node = {}
        node = _resolve(root, node)
    return node


def _properties_at(root: dict, path) -> set:
    """Property names that ``root`` declares at the instance ``path``."""
    return set(_schema_at(root, path).get("properties", {}))


# numbers beyond this magnitude are typos or overflow in every config of this project
MAX_MAGNITUDE = 1.0e12


def _walk(data, path=()):
    """(path, value, allowed) of every non-finite or absurdly large number and every non-text
    mapping key, recursively."""
    if isinstance(data, dict):
        for k, v in data.items():
            if not isinstance(k, str):
                yield (list(path) + [str(k)], k,
                       f"keys must be text, got {type(k).__name__} {k!r}: quote the key")
                continue
            yield from _walk(v, (*path, k))
    elif isinstance(data, (list, tuple)):
        for i, v in enumerate(data):
            yield from _walk(v, (*path, i))
    elif isinstance(data, bool):
        return
    elif isinstance(data, float) and not math.isfinite(data):
        yield list(path), data, "must be a finite number (NaN and infinity are not allowed)"
    elif isinstance(data, (int, float)) and abs(data) > MAX_MAGNITUDE:
        shown = data if isinstance(data, float) else float(min(abs(data), 1e308))
        yield list(path), shown, f"must be a finite number of magnitude <= {MAX_MAGNITUDE:g}"


def _finite_problems(data) -> list:
    out = []
    for path, value, allowed in _walk(data):
        key = key_path(path) or "(top level)"
        out.append((key, value, allowed, f"{key} = {_show(value)} is invalid: {allowed}"))
    return out


def check(data, kind: str, file="<config>") -> dict:
    """Validate an already-loaded config against its schema, for finite numbers and (what a
    schema cannot express) its semantic rules; return it or raise :class:`ConfigError`."""
    problems = _finite_problems(data)
    bad = {p[0] for p in problems}
    if not problems or isinstance(data, dict):
        validator = jsonschema.Draft202012Validator(schema(kind))
        try:
            errors = sorted(validator.iter_errors(data),
                            key=lambda e: (list(map(str, e.absolute_path)), e.validator))
        except Exception as exc:  # noqa: BLE001  (e.g. a pattern applied to a non-text key)
            raise ConfigError(file, [f"cannot be checked: {exc}"]) from exc
        for error in errors:
            problem = _problem(error, kind)
            if problem[0] not in bad:
                problems.append(problem)
    if not problems:
        _SEMANTIC.get(kind, lambda d, f: None)(data, file)
        return data
    unique = list(dict.fromkeys(p[3] for p in problems))
    key, value, allowed, _ = problems[0]
    raise ConfigError(file, unique[:MAX_REPORTED], key=key, value=value, allowed=allowed)


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """Safe YAML loader that rejects duplicate keys (naming both lines)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    hash(key)
                except TypeError:
                    continue  # reported by the base class as an unhashable key
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        f"while reading the mapping that starts at line "
                        f"{node.start_mark.line + 1}", node.start_mark,
                        f"duplicate key {key!r} (first given at line {seen[key] + 1}): each key "
                        f"may appear once", key_node.start_mark)
                seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


def _position(text: str, index: int) -> tuple:
    line = text.count("\n", 0, index) + 1
    return line, index - (text.rfind("\n", 0, index) + 1) + 1


def parse_yaml(path):
    """Read a YAML file (UTF-8, no duplicate keys) into Python data, or raise
    :class:`ConfigError` naming the file, line and column of the problem."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(path, ["file not found" if not path.exists() else
                                 "is not a file"])
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(path, [f"cannot be read: {exc.strerror or exc}"]) from exc
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        byte = raw[exc.start:exc.start + 1].hex()
        raise ConfigError(path, [f"line {line}, column {column}: not valid UTF-8 (byte 0x{byte}):"
                                 f" save the file as UTF-8"], value=f"0x{byte}",
                          allowed="UTF-8 text", line=line, column=column) from None
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506  (a SafeLoader subclass)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        context = exc.context or ""
        if context and exc.context_mark is not None and exc.context_mark is not mark \
                and "line" not in context:
            context += f" that starts at line {exc.context_mark.line + 1}"
        what = " ".join(x for x in (exc.problem, f"({context})" if context else "") if x)
        raise ConfigError(path, [f"{where}not valid YAML: {what}"],
                          allowed="valid YAML", line=mark.line + 1 if mark else None,
                          column=mark.column + 1 if mark else None) from None
    except yaml.reader.ReaderError as exc:
        line, column = _position(text, exc.position)
        raise ConfigError(path, [f"line {line}, column {column}: not valid YAML: character "
                                 f"{chr(exc.character) if isinstance(exc.character, int) else exc.character!r}"
                                 f" is not allowed ({exc.reason})"],
                          allowed="printable characters", line=line, column=column) from None
    except yaml.YAMLError as exc:
        raise ConfigError(path, [f"not valid YAML: {exc}"], allowed="valid YAML") from None
    except RecursionError:
        raise ConfigError(path, ["not valid YAML: nested too deeply"]) from None


def read_yaml(path) -> dict:
    """:func:`parse_yaml`, requiring a non-empty mapping at the top level."""
    data = parse_yaml(path)
    if data is None:
        raise ConfigError(path, ["is empty: must be a mapping of keys to values"],
                          allowed="a mapping")
    if not isinstance(data, dict):
        raise ConfigError(path, [f"must be a mapping of keys to values, got {_show(data)}"],
                          value=data, allowed="a mapping")
    return data


def stop_message(error: ConfigError, merged_file=None) -> str:
    """The one message the workflow stops with (no traceback). ``merged_file``: the project
    config that --config/--configfile values were merged into, when that is the file."""
    note = ""
    if merged_file is not None and error.file == str(merged_file):
        note = f"\n(checked: {merged_file} merged with --config/--configfile)"
    return f"wbto: invalid configuration, nothing was run.\n{error}{note}"


def merged(base: dict, changes: dict) -> dict:
    """``base`` with ``changes`` applied: mappings merged key by key (recursively), any other
    value replaced, a key set to null removed."""
    out = dict(base)
    for key, value in changes.items():
        if value is None:
            out.pop(key, None)
        elif isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(out[key], value)
        else:
            out[key] = value
    return out


def read_experiment(path, chain=()) -> dict:
    """An experiment config as written, with ``extends: NAME`` resolved: the config NAME.yaml
    of the same folder with this file's keys applied (:func:`merged`; ``extends`` itself is
    kept, so the config says what it derives from). A variant of an experiment, e.g. the
    thesis's formulation of a jump (``jump_vertical_thesis.yaml``), then lists only what differs."""
    data = read_yaml(path)
    parent = data.get("extends")
    if parent is None:
        return data
    if not isinstance(parent, str) or not re.fullmatch(r"[a-z][a-z0-9_]*", parent):
        _fail(path, "extends", parent, "the id of another experiment config (lower case, "
              "digits, _)")
    base = Path(path).with_name(f"{parent}.yaml")
    if not base.is_file():
        _fail(path, "extends", parent, f"no experiment config {base}")
    if base.resolve() in chain or base.resolve() == Path(path).resolve():
        _fail(path, "extends", parent, "a chain of extends that comes back to this file")
    return merged(read_experiment(base, chain + (Path(path).resolve(),)), data)


def experiment_files(path) -> list:
    """The experiment config at ``path`` and the configs it extends (their paths, in order):
    the inputs of a rule that reads it."""
    files = [Path(path)]
    while True:
        parent = read_yaml(files[-1]).get("extends")
        if not isinstance(parent, str) or len(files) > 10:
            return [str(f) for f in files]
        files.append(files[-1].with_name(f"{parent}.yaml"))


def load_config(path, kind: str) -> dict:
    """Read the YAML config at ``path`` and validate it against the schema of ``kind``. A robot
    config's ``sole: {from: collision}`` is resolved to its length and width here (from the
    URDF; left as it is when the robot's description is absent from this machine). An
    experiment config's ``extends`` is resolved first (:func:`read_experiment`)."""
    data = read_experiment(path) if kind == "experiment" else read_yaml(path)
    cfg = check(data, kind, path)
    if kind == "robot" and (cfg.get("sole") or {}).get("from"):
        from wbto.robots.loader import RobotUnavailable, SoleError, resolve_sole

        try:
            cfg = resolve_sole(cfg)
        except RobotUnavailable:
            pass
        except SoleError as exc:
            _fail(path, exc.key, exc.value, exc.allowed)
    return cfg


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


GRAVITY = 9.81
MAX_KNOTS = 100000


def _contacts_text(contacts) -> str:
    return "[" + ", ".join(sorted(contacts)) + "]"


def _check_phases(exp: dict, file) -> None:
    """The phase sequence must be physically meaningful: it starts and ends in contact, a new
    contact is made only by an impulse phase (touchdown) that keeps the previous contacts, and
    durations are positive multiples of ``dt``."""
    dt = exp["dt"]
    phases = exp["phases"]
    names = [p["name"] for p in phases]
    knots = 0
    for i, phase in enumerate(phases):
        here = f"phases[{i}]"
        contacts = set(phase["contacts"])
        prev = phases[i - 1] if i else None
        prev_contacts = set(prev["contacts"]) if prev else set()
        if names.index(phase["name"]) != i:
            _fail(file, f"{here}.name", phase["name"], "phase names must be unique")
        if phase.get("impulse"):
            if "duration" in phase:
                _fail(file, f"{here}.duration", phase["duration"],
                      "an impulse phase has no duration (it is one knot)")
            if i == 0:
                _fail(file, f"{here}.impulse", True,
                      "the motion cannot start with an impulse: an impulse must follow a "
                      "phase with a duration")
            if prev.get("impulse"):
                _fail(file, f"{here}.impulse", True,
                      f"two impulses in a row ({prev['name']}, {phase['name']}): an impulse "
                      f"must follow a phase with a duration")
            if not prev_contacts <= contacts:
                _fail(file, f"{here}.contacts", sorted(contacts),
                      f"an impulse keeps the contacts of the previous phase "
                      f"'{prev['name']}' {_contacts_text(prev_contacts)} and adds the feet that "
                      f"touch down: must include {_contacts_text(prev_contacts)}")
            if contacts == prev_contacts:
                _fail(file, f"{here}.contacts", sorted(contacts),
                      f"an impulse must make a new contact: the previous phase "
                      f"'{prev['name']}' is already in contact with {_contacts_text(contacts)}")
            knots += 1
            continue
        duration = phase["duration"]
        if isinstance(duration, str) and duration != "ballistic":
            _fail(file, f"{here}.duration", duration,
                  "must be a number > 0 (s) or 'ballistic' (the flight time of jump.height)")
        if not isinstance(duration, str) and not duration > 0:
            _fail(file, f"{here}.duration", duration, "must be > 0")
        if duration == "ballistic":
            if exp.get("motion") != "jump" or phase["contacts"]:
                _fail(file, f"{here}.duration", "ballistic",
                      "only a flight phase (no contacts) of a jump has a ballistic duration")
            flight = 2.0 * math.sqrt(2.0 * exp["jump"]["height"] / GRAVITY)
            steps = round(flight / dt)
            if steps < 1:
                _fail(file, f"{here}.duration", "ballistic",
                      f"the flight time of jump.height = {exp['jump']['height']} "
                      f"({flight:.4g} s) is shorter than dt = {dt}")
        else:
            steps = duration / dt
            if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
                _fail(file, f"{here}.duration", duration,
                      f"must be a positive multiple of dt = {dt} (and >= dt)")
            steps = round(steps)
        knots += steps
        if knots > MAX_KNOTS:
            _fail(file, f"{here}.duration", duration,
                  f"the phases have more than {MAX_KNOTS} knots of dt = {dt}")
        if i == 0 and not contacts:
            _fail(file, f"{here}.contacts", [],
                  "the motion must start in contact (the first phase is a flight phase)")
        new = contacts - prev_contacts
        if i and new:
            if prev.get("impulse"):
                _fail(file, f"{here}.contacts", sorted(contacts),
                      f"after the impulse '{prev['name']}' the contacts must be among its "
                      f"contacts {_contacts_text(prev_contacts)}")
            _fail(file, f"{here}.contacts", sorted(contacts),
                  f"a phase that makes a new contact ({_contacts_text(new)} after phase "
                  f"'{prev['name']}' with {_contacts_text(prev_contacts)}) must follow an "
                  f"impulse phase (touchdown), e.g. {{name: touchdown, impulse: true, "
                  f"contacts: {_contacts_text(contacts)}}}")
    last = len(phases) - 1
    if phases[-1].get("impulse"):
        _fail(file, f"phases[{last}].impulse", True,
              "the last phase must have a duration (an impulse cannot end the motion)")
    if not phases[-1]["contacts"]:
        _fail(file, f"phases[{last}].contacts", [],
              "the motion must end in contact (the last phase is a flight phase: add a "
              "touchdown impulse and a phase in contact)")
    if exp.get("motion") == "jump" and all(p["contacts"] for p in phases):
        _fail(file, "phases", names, "a jump needs a flight phase (contacts: [])")


# weights each part of an experiment needs: (condition on the experiment, weight key)
REQUIRED_WEIGHTS = (
    (lambda e: e.get("motion") in ("jump", "walk"),
     ("foot_tracking", "posture", "torque", "terminal", "terminal_velocity", "touchdown_posture",
      "touchdown_placement")),
    (lambda e: e.get("motion") == "walk", ("rest_velocity", "rest_wrench")),
    (lambda e: e.get("motion") == "squat", ("posture", "torque", "com", "terminal",
                                             "terminal_velocity")),
    (lambda e: (e.get("walk") or {}).get("com_reference") == "stance", ("com",)),
    (lambda e: any("com" in p.get("tasks", []) for p in e.get("phases", [])), ("com",)),
    (lambda e: any("feet" in p.get("tasks", []) for p in e.get("phases", [])),
     ("feet_placement",)),
    (lambda e: any("joint_posture" in p.get("tasks", []) for p in e.get("phases", [])),
     ("joint_posture",)),
    (lambda e: any("rest" in p.get("tasks", []) for p in e.get("phases", [])),
     ("rest_velocity", "rest_wrench")),
    (lambda e: "friction" in e.get("stability", []), ("friction_penalty",)),
    (lambda e: "cop" in e.get("stability", []), ("cop_penalty",)),
    (lambda e: "yaw" in e.get("stability", []), ("yaw_penalty",)),
    (lambda e: bool(e.get("contact_hold")), ("contact_hold_penalty",)),
    (lambda e: "joint_velocity" in e.get("applied_limits", [])
     or ("joint_position" in e.get("applied_limits", [])
         and "joint_position_penalty" not in (e.get("weights") or {})),
     ("joint_limit_penalty",)),
    (lambda e: isinstance(e.get("jump"), dict) and e["jump"].get("apex_bounds") is not None,
     ("apex_penalty",)),
)


# weights that no config needs but any may set: the joint position range's own weight (else
# joint_limit_penalty, wbto.problems.terms.joint_limit_terms) and the touchdown impulses' CoP
# weight (else cop_penalty, wbto.problems.terms.stability_terms)
OPTIONAL_WEIGHTS = ("impulse_cop_penalty", "joint_position_penalty")

KNOWN_WEIGHTS = tuple(sorted({k for _, keys in REQUIRED_WEIGHTS for k in keys}
                             | set(OPTIONAL_WEIGHTS)))


def _check_walk(exp: dict, file) -> None:
    """Timings of a walk are positive multiples of ``dt``; the feet alternate. (Whether the legs
    reach the footsteps depends on the robot: :func:`check_walk_reach`.)"""
    dt, walk = exp["dt"], exp["walk"]
    if len(walk["footsteps"]) > 1 and "double_support" not in walk["timing"]:
        _fail(file, "walk.timing.double_support", None,
              "is needed with two footsteps or more (the double support between two steps)")
    knots = 0
    for key, seconds in walk["timing"].items():
        steps = seconds / dt
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            _fail(file, f"walk.timing.{key}", seconds, f"must be a positive multiple of dt = {dt} "
                  "(s, and >= dt)")
        knots += round(steps) * (len(walk["footsteps"]) if key == "single_support" else 1)
    if knots > MAX_KNOTS:
        _fail(file, "walk.timing", walk["timing"], f"the walk has more than {MAX_KNOTS} knots")
    for i, step in enumerate(walk["footsteps"][1:], start=1):
        if step["foot"] == walk["footsteps"][i - 1]["foot"]:
            _fail(file, f"walk.footsteps[{i}].foot", step["foot"],
                  "the same foot steps twice in a row: alternate the feet (the other foot "
                  "carries the robot during a step)")


def check_walk_reach(exp: dict, robot_cfg: dict, file) -> None:
    """Reject footsteps that the robot's legs cannot reach (wbto.problems.walk.check_reach),
    naming the footstep's key."""
    from wbto.problems.walk import GaitError, footstep_placements
    from wbto.robots import load_robot

    try:
        robot = load_robot(robot_cfg, exp["reduction"])
        footstep_placements(robot, exp["walk"])
    except GaitError as exc:
        _fail(file, f"walk.{exc.key}", exc.value, f"{exc.allowed} (robot {robot_cfg['name']})")


def _check_weights(exp: dict, file) -> None:
    for key in exp.get("weights", {}):
        if key not in KNOWN_WEIGHTS:
            _fail(file, f"weights.{key}", exp["weights"][key],
                  f"unknown weight ({_did_you_mean(key, KNOWN_WEIGHTS)}"
                  f"allowed keys: {', '.join(KNOWN_WEIGHTS)})")
    for applies, keys in REQUIRED_WEIGHTS:
        if applies(exp):
            for key in keys:
                if key not in exp.get("weights", {}):
                    _fail(file, f"weights.{key}", None,
                          "missing: a number >= 0 is required by the experiment's terms")


def _check_regex(file, key, pattern) -> None:
    try:
        re.compile(pattern)
    except re.error as exc:
        _fail(file, key, pattern, f"must be a valid regular expression ({exc})")


def _check_experiment(exp: dict, file) -> None:
    try:
        from wbto.problems import BUILDERS
    except ImportError:  # pragma: no cover  (the solver stack is not installed)
        BUILDERS = None
    if BUILDERS is not None and exp["motion"] not in BUILDERS:
        _fail(file, "motion", exp["motion"],
              f"no problem builder for this motion (implemented: {', '.join(sorted(BUILDERS))})")
    if exp["motion"] == "walk" and "phases" in exp:
        _fail(file, "phases", [p.get("name") for p in exp["phases"]],
              "a walk's phases are built from walk.footsteps and walk.timing (docs/walks.md): "
              "remove `phases`")
    for motion in ("jump", "walk", "squat"):
        if exp["motion"] == motion and motion not in exp:
            _fail(file, motion, None, f"motion '{motion}' needs its `{motion}` block")
    if exp["motion"] == "squat" and "phases" in exp:
        _fail(file, "phases", [p.get("name") for p in exp["phases"]],
              "a squat's phases are built from squat.timing: remove `phases`")
    if "phases" in exp:
        _check_phases(exp, file)
    if "walk" in exp:
        _check_walk(exp, file)
    if "squat" in exp:
        for key, seconds in exp["squat"]["timing"].items():
            steps = seconds / exp["dt"]
            if abs(steps - round(steps)) > 1e-6 or round(steps) < (2 if key == "squat" else 1):
                _fail(file, f"squat.timing.{key}", seconds, f"must be a positive multiple of "
                      f"dt = {exp['dt']} (s; the squat phase at least 2 knots)")
    steps = exp["baumgarte"].get("continuation")
    if steps is not None and (any(b <= a for a, b in zip(steps, steps[1:]))
                              or steps[-1] >= exp["baumgarte"]["alpha"]):
        _fail(file, "baumgarte.continuation", steps, f"position gains in increasing order, "
              f"each below baumgarte.alpha = {exp['baumgarte']['alpha']:g}")
    _check_weights(exp, file)
    for block in ("posture_weights", "touchdown_weights", "terminal_weights"):
        for pattern in (exp.get(block) or {}).get("joint_overrides", {}):
            _check_regex(file, f"{block}.joint_overrides.{pattern}", pattern)


def _check_robot(cfg: dict, file) -> None:
    for label, pattern in (cfg.get("joint_groups") or {}).items():
        _check_regex(file, f"joint_groups.{label}", pattern)
    sole = cfg.get("sole") or {}
    if "from" not in sole:
        for key in ("length", "width"):
            if key not in sole:
                _fail(file, f"sole.{key}", None, "missing required key: give it (m, > 0), or "
                      "sole.from: collision (the rectangle of the feet's collision boxes and "
                      "spheres)")
    standing = (cfg.get("nominal") or {}).get("standing")
    if standing is not None and ("base_height" in standing) == ("knee_bend" in standing):
        _fail(file, "nominal.standing", sorted(k for k in ("base_height", "knee_bend")
                                               if k in standing),
              "exactly one of base_height (m, the base height kept) or knee_bend ({joints, "
              "angle}: those joints kept, the base height solved)")
    for joint, spec in (cfg.get("joint_limits") or {}).items():
        pos = spec.get("position")
        if pos is not None and pos[0] > pos[1]:
            _fail(file, f"joint_limits.{joint}.position", pos, "must be [lower, upper] with "
                  "lower <= upper (rad)")


def _check_solver(cfg: dict, file) -> None:
    reg = cfg.get("regularization") or {}
    lo, hi = reg.get("min"), reg.get("max")
    if lo is not None and hi is not None and lo > hi:
        _fail(file, "regularization.min", lo, f"must be <= regularization.max = {hi}")
    init = reg.get("initial")
    if init is not None and hi is not None and init > hi:
        _fail(file, "regularization.initial", init, f"must be <= regularization.max = {hi}")
    armijo = (cfg.get("line_search") or {}).get("armijo")
    if armijo is not None and armijo[0] >= armijo[1]:
        _fail(file, "line_search.armijo", armijo, "must be [lower, upper] with lower < upper")
    glob = cfg.get("globalisation") or {}
    r0, rmax = glob.get("penalty_initial"), glob.get("penalty_max")
    if r0 is not None and rmax is not None and r0 > rmax:
        _fail(file, "globalisation.penalty_initial", r0,
              f"must be <= globalisation.penalty_max = {rmax}")


#: controller config keys that only one kind reads (a key of another kind is a mistake)
_CONTROLLER_KEYS = {
    "pd": {"gains"},
    "feedback": {"gain_scale"},
    "wbc": {"friction_margin", "cop_margin", "min_normal_force", "contact_damping",
            "touchdown_height", "anchor_to_feet", "accelerations", "qp_tolerance",
            "qp_max_iterations", "qp_warm_start", "tasks", "backend"},
}


def _check_controller(cfg: dict, file) -> None:
    kind = cfg.get("kind", "pd")
    foreign = sorted(key for other, keys in _CONTROLLER_KEYS.items() if other != kind
                     for key in keys & set(cfg) if key not in _CONTROLLER_KEYS[kind])
    if foreign:
        _fail(file, foreign[0], cfg[foreign[0]], f"not a setting of controller kind '{kind}'")
    if kind == "pd" and "gains" not in cfg:
        _fail(file, "gains", None, "controller kind 'pd' needs gains.default {kp, kd}")
    if kind == "wbc":
        if "tasks" not in cfg:
            _fail(file, "tasks", None, "controller kind 'wbc' needs its tasks "
                  "(com, base_orientation, posture, swing_foot, flight_foot, force, "
                  "regularization)")
        if cfg.get("damping", "explicit") != "explicit":
            _fail(file, "damping", cfg["damping"],
                  "controller kind 'wbc' computes the whole torque: must be 'explicit'")
    for robot, spec in ((cfg.get("gains") or {}).get("robots") or {}).items():
        for pattern in spec.get("joints", {}):
            _check_regex(file, f"gains.robots.{robot}.joints.{pattern}", pattern)


_SEMANTIC = {"experiment": _check_experiment, "robot": _check_robot, "solver": _check_solver,
             "controller": _check_controller}


# ---------------------------------------------------------------- robot models

_MODELS: dict = {}


def _file_stamp(path: Path) -> tuple:
    st = path.stat()
    return (str(path), st.st_mtime_ns, st.st_size)


def _urdf_model(urdf: Path, cfg_file, key: str):
    """The full free-flyer Pinocchio model of ``urdf`` (loaded once per file version)."""
    import pinocchio as pin

    from wbto.robots.loader import _rename_clashing_fixed_joint_frames

    stamp = _file_stamp(urdf)
    if stamp not in _MODELS:
        try:
            model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
            _rename_clashing_fixed_joint_frames(model)
        except Exception as exc:  # noqa: BLE001  (Pinocchio raises several kinds)
            _MODELS[stamp] = exc
        else:
            _MODELS[stamp] = model
    model = _MODELS[stamp]
    if isinstance(model, Exception):
        _fail(cfg_file, key, str(urdf), f"Pinocchio cannot load this URDF: "
              f"{str(model).strip().splitlines()[0] if str(model).strip() else type(model).__name__}")
    return model


def _srdf_info(model, srdf: Path, cfg_file, need_rotor: bool):
    """(reference configuration names) of the SRDF, after checking it loads."""
    import pinocchio as pin

    stamp = _file_stamp(srdf) + (id(model), need_rotor)
    if stamp not in _MODELS:
        try:
            copy = pin.Model(model)
            pin.loadReferenceConfigurations(copy, str(srdf), False)
            names = [entry.key() for entry in copy.referenceConfigurations]
            if need_rotor:
                pin.loadRotorParameters(copy, str(srdf), False)
        except Exception as exc:  # noqa: BLE001
            _MODELS[stamp] = exc
        else:
            _MODELS[stamp] = names
    info = _MODELS[stamp]
    if isinstance(info, Exception):
        _fail(cfg_file, "srdf", str(srdf), f"Pinocchio cannot load this SRDF: "
              f"{str(info).strip().splitlines()[0] if str(info).strip() else type(info).__name__}")
    return info


def _one_dof_joints(model) -> list:
    return [model.names[j] for j in range(2, model.njoints)
            if model.joints[j].nq == 1 and model.joints[j].nv == 1]


def _check_joint(file, key, name, joints) -> None:
    if name not in joints:
        hint = _did_you_mean(name, joints)
        _fail(file, key, name, f"not a one-dof joint of the URDF ({hint}joints: "
              f"{', '.join(joints[:8])}{', ...' if len(joints) > 8 else ''})")


def _check_selection(file, key, selection, model, joints) -> None:
    """A joint selection (list of names, or names / regex / glob) names only joints of the
    URDF and every pattern selects at least one."""
    from wbto.robots.loader import match_joints

    as_list = isinstance(selection, list)
    for i, name in enumerate(selection if as_list else selection.get("names") or []):
        _check_joint(file, f"{key}[{i}]" if as_list else f"{key}.names[{i}]", name, joints)
    if as_list:
        return
    for kind in ("regex", "glob"):
        for i, pattern in enumerate(selection.get(kind) or []):
            if kind == "regex":
                _check_regex(file, f"{key}.regex[{i}]", pattern)
            try:
                match_joints(model, {kind: [pattern]}, key)
            except ValueError:
                how = "re.fullmatch" if kind == "regex" else "fnmatch"
                _fail(file, f"{key}.{kind}[{i}]", pattern, f"a pattern that matches a joint "
                      f"({how}; joints: {', '.join(joints[:6])}, ...)")


def check_robot_model(cfg: dict, file):
    """Check the robot config against its URDF/SRDF: files exist and load, sole frames and
    joint names exist, the SRDF configuration exists. Returns the full Pinocchio model, or None
    when the robot's description is absent from this machine (it is then skipped)."""
    from wbto.robots.loader import RobotUnavailable, robot_root

    try:
        root = robot_root(cfg)
    except RobotUnavailable:
        return None
    except OSError as exc:
        key = "dir_env" if cfg.get("source") == "directory" else "urdf"
        raise ConfigError(file, [f"{key}: {exc}"], key=key, value=None,
                          allowed="the folder of the robot description") from None
    urdf = root / cfg["urdf"]
    if not urdf.is_file():
        _fail(file, "urdf", cfg["urdf"], f"no such file {urdf}")
    import pinocchio as pin

    model = _urdf_model(urdf, file, "urdf")
    joints = _one_dof_joints(model)
    frames = [f.name for f in model.frames]
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    for side, spec in cfg["feet"].items():
        if "link" in spec:
            if spec["link"] not in links:
                hint = _did_you_mean(spec["link"], links)
                _fail(file, f"feet.{side}.link", spec["link"],
                      f"not a link of {urdf.name} ({hint}links: {', '.join(links[:6])}, ...)")
            if spec["frame"] in frames:
                _fail(file, f"feet.{side}.frame", spec["frame"],
                      f"a new frame name (a sole frame defined by feet.{side}.link); "
                      f"{urdf.name} already has a frame of this name")
        elif not model.existFrame(spec["frame"]):
            hint = _did_you_mean(spec["frame"], frames)
            _fail(file, f"feet.{side}.frame", spec["frame"],
                  f"not a frame of {urdf.name} ({hint}e.g. the link names, or define it by "
                  f"feet.{side}.link, translation and rpy)")
    for name in (cfg["nominal"].get("joints") or {}):
        _check_joint(file, f"nominal.joints.{name}", name, joints)
    for name in (cfg.get("joint_limits") or {}):
        _check_joint(file, f"joint_limits.{name}", name, joints)
    selections = [(f"reductions.{r}", sel) for r, sel in cfg["reductions"].items()]
    standing = cfg["nominal"].get("standing")
    if standing is not None:
        selections.append(("nominal.standing.joints", standing["joints"]))
        if "knee_bend" in standing:
            selections.append(("nominal.standing.knee_bend.joints",
                               standing["knee_bend"]["joints"]))
    rotor = cfg.get("rotor_inertia") or {}
    if rotor.get("source") == "config" and "armature" not in rotor:
        _fail(file, "rotor_inertia.armature", None, "required with source: config (a list of "
              "{joints, value}: armature kg m^2 per joint selection)")
    for i, entry in enumerate(rotor.get("armature") or []):
        selections.append((f"rotor_inertia.armature[{i}].joints", entry["joints"]))
    for key, selection in selections:
        _check_selection(file, key, selection, model, joints)
    need_rotor = (cfg.get("rotor_inertia") or {}).get("source") == "srdf"
    if "srdf" in cfg:
        srdf = root / cfg["srdf"]
        if not srdf.is_file():
            _fail(file, "srdf", cfg["srdf"], f"no such file {srdf}")
        configurations = _srdf_info(model, srdf, file, need_rotor)
        wanted = cfg["nominal"].get("srdf_configuration")
        if wanted is not None and wanted not in configurations:
            _fail(file, "nominal.srdf_configuration", wanted,
                  f"not a configuration of {srdf.name} (it has: "
                  f"{', '.join(configurations) or 'none'})")
    _check_inertias(cfg, file, urdf, model)
    return model


def _check_inertias(cfg: dict, file, urdf: Path, model) -> None:
    """The link inertias that MuJoCo refuses, after the config's ``model_fixes``
    (:func:`wbto.robots.fixes.inertia_defects`; the messages of ``wbto robot check``, which
    also builds the MuJoCo models). Pinocchio and the URDF text only: fast. Once per file
    version and config."""
    from wbto.robots import fixes
    from wbto.robots.loader import free_joint_sets, mended_urdf

    stamp = _file_stamp(urdf) + ("inertias", json.dumps(cfg.get("model_fixes"), sort_keys=True),
                                 json.dumps(cfg["reductions"], sort_keys=True))
    if stamp not in _MODELS:
        text, _ = mended_urdf(cfg, urdf, model)
        try:
            defects = fixes.inertia_defects(urdf.read_text() if text is None else text,
                                            free_joint_sets(model, cfg))
        except (ValueError, SyntaxError) as exc:  # ElementTree's ParseError is a SyntaxError
            _MODELS[stamp] = [("urdf", f"the link inertias of {urdf.name} cannot be read: "
                                       f"{exc}")]
        else:
            _MODELS[stamp] = fixes.defect_problems(defects, cfg.get("name", "robot"))
    problems = _MODELS[stamp]
    if problems:
        key, message = problems[0]
        raise ConfigError(file, [f"{k}: {m}" for k, m in problems], key=key, value=None,
                          allowed=message)


def _check_origin(name: str, spec: dict, sweeps: dict, experiments: dict, file) -> None:
    """A sweep's ``origin: {sweep, value}`` (wbto.pipeline.sweep.origin_point): another sweep,
    one of its values, and the same problem as this sweep's experiment with its key at 0 (the
    two configs with their limits equal but for ``id``), so that its plan starts this sweep."""
    from wbto.pipeline.sweep import point_config

    origin, where = spec["origin"], f"sweeps.{name}.origin"
    other = sweeps.get(origin["sweep"])
    if other is None or origin["sweep"] == name:
        _fail(file, f"{where}.sweep", origin["sweep"], "must be another sweep: "
              + (", ".join(s for s in sweeps if s != name) or "none"))
    if other.get("origin"):
        _fail(file, f"{where}.sweep", origin["sweep"], "has an origin itself (one level only)")
    if not any(abs(float(v) - float(origin["value"])) < 1e-12 for v in other["values"]):
        _fail(file, f"{where}.value", origin["value"], f"must be a value of sweeps."
              f"{origin['sweep']}.values: {other['values']}")
    mine = point_config(experiments[name], spec["key"], 0.0, spec.get("limits", ()))
    theirs = point_config(experiments[origin["sweep"]], other["key"], origin["value"],
                          other.get("limits", ()))
    differ = sorted(k for k in set(mine) | set(theirs)
                    if k != "id" and mine.get(k) != theirs.get(k))
    if differ:
        _fail(file, where, origin, f"{origin['sweep']} at {other['key']} = "
              f"{float(origin['value']):g} is not {name} at {spec['key']} = 0 (with each "
              f"sweep's limits): they differ in {', '.join(differ)}")


def _check_sweeps(project: dict, experiments: dict, cdir: Path, file) -> list:
    """Every sweep point of config.yaml ``sweeps`` (wbto.pipeline.sweep): its experiment is
    built, its key is a number of the experiment config, and the changed config is valid (the
    error names the point's value). Returns the points."""
    from wbto.pipeline.sweep import get_key, point_config, sweep_points

    for name, spec in (project.get("sweeps") or {}).items():
        if name not in experiments:
            _fail(file, f"sweeps.{name}", name, "must be one of experiments: "
                  + ", ".join(experiments))
        try:
            current = get_key(experiments[name], spec["key"])
        except (KeyError, TypeError):
            current = None
        if isinstance(current, bool) or not isinstance(current, (int, float)):
            _fail(file, f"sweeps.{name}.key", spec["key"], f"must name a number of "
                  f"configs/experiments/{name}.yaml (e.g. jump.height)")
        for i, value in enumerate(spec["values"]):
            try:
                check(point_config(experiments[name], spec["key"], value,
                                   spec.get("limits", ())), "experiment",
                      cdir / "experiments" / f"{name}.yaml")
            except ValueError as err:  # (point_config: a limit the experiment cannot take)
                if not isinstance(err, ConfigError):
                    _fail(file, f"sweeps.{name}.limits", spec.get("limits"), str(err))
                _fail(file, f"sweeps.{name}.values[{i}]", value,
                      f"{spec['key']} = {value:g} makes an invalid experiment: "
                      f"{err.problems[0] if getattr(err, 'problems', None) else err}")
        if spec.get("experiment_start"):
            # the experiment's own plan starts each point: the point must be the experiment
            # with only the sweep's limits added (its key at the config's own value)
            for i, value in enumerate(spec["values"]):
                if float(value) != float(current):
                    _fail(file, f"sweeps.{name}.values[{i}]", value,
                          f"with experiment_start every value must be {spec['key']} of "
                          f"configs/experiments/{name}.yaml ({current:g}): the experiment's "
                          f"own plan starts the point")
    sweeps = project.get("sweeps") or {}
    for name, spec in sweeps.items():
        if spec.get("origin"):
            _check_origin(name, spec, sweeps, experiments, file)
    for i, name in enumerate((project.get("sweep_boundary") or {}).get("experiments") or []):
        if name not in sweeps:
            _fail(file, f"sweep_boundary.experiments[{i}]", name, "must be one of sweeps: "
                  + (", ".join(sweeps) or "none"))
        if len(sweeps[name]["values"]) < 2:
            _fail(file, f"sweep_boundary.experiments[{i}]", name, "needs a sweep of at least "
                  "two values (the bisection starts between grid points)")
    points = sweep_points(project.get("sweeps"))
    names = [p["point"] for p in points]
    for p in points:
        if names.count(p["point"]) > 1:
            _fail(file, f"sweeps.{p['experiment']}.values", p["value"],
                  f"two values give the same point name {p['point']}")
    # a tolerance may name any experiment (a profile without that sweep keeps the main
    # config's tolerances), but not a typo
    known = sorted(set(sweeps) | {p.stem for p in (cdir / "experiments").glob("*.yaml")})
    for name in (project.get("sweep_boundary") or {}).get("tolerances") or {}:
        if name not in known:
            _fail(file, f"sweep_boundary.tolerances.{name}", name, "must be a sweep or an "
                  "experiment: " + ", ".join(known))
    return points


def validate_all(project_cfg_path="configs/config.yaml", config: dict | None = None,
                 root=None) -> dict:
    """Validate config.yaml (or the already-merged ``config`` dict) and every config it names.

    Besides each file's schema: ids match file names, the experiment's reduction exists for every
    robot, the URDF/SRDF files load (Pinocchio, once per file) and name the configured frames and
    joints, controller joint patterns are valid, the MuJoCo step is not longer than a knot.

    Returns ``{"project": ..., "robots": {name: cfg}, "experiments": {...}, "solvers": {...},
    "controllers": {...}, "simulation": cfg or None, "config_dir": Path, "available": {robot:
    bool}}``. Raises :class:`ConfigError` on the first file with problems.
    """
    file = str(project_cfg_path)
    project = check(read_yaml(project_cfg_path) if config is None else dict(config), "project", file)
    cdir = config_dir(project, project_cfg_path, root)
    out = {"project": project, "config_dir": cdir, "robots": {}, "experiments": {},
           "solvers": {}, "controllers": {}, "simulation": None, "available": {}}
    if not cdir.is_dir():
        _fail(file, "paths.configs", str((project.get("paths") or {}).get("configs", cdir)),
              f"the configs folder {cdir} does not exist")

    def sub(folder, name, kind, key):
        path = cdir / folder / f"{name}.yaml"
        if not path.is_file():
            _fail(file, key, name, f"no {kind} config {path}")
        cfg = load_config(path, kind)
        if cfg.get("name", cfg.get("id")) != name:
            field = "id" if kind == "experiment" else "name"
            _fail(path, field, cfg.get(field), f"must equal the file name '{name}'")
        return cfg

    models = {}
    for i, name in enumerate(project["robots"]):
        cfg = out["robots"][name] = sub("robots", name, "robot", f"robots[{i}]")
        models[name] = check_robot_model(cfg, cdir / "robots" / f"{name}.yaml")
        out["available"][name] = models[name] is not None
    for i, name in enumerate(project["experiments"]):
        exp = sub("experiments", name, "experiment", f"experiments[{i}]")
        path = cdir / "experiments" / f"{name}.yaml"
        for robot, rcfg in out["robots"].items():
            if exp["reduction"] not in rcfg["reductions"]:
                _fail(path, "reduction", exp["reduction"],
                      f"robot '{robot}' has reductions {', '.join(sorted(rcfg['reductions']))}")
            for block in ("posture_weights", "touchdown_weights", "terminal_weights"):
                groups = rcfg.get("joint_groups") or {}
                for group in (exp.get(block) or {}).get("group_overrides") or {}:
                    if group not in groups:
                        _fail(path, f"{block}.group_overrides.{group}", group,
                              f"a joint group of every robot; robot '{robot}' has "
                              f"joint_groups {sorted(groups) or 'none'} (configs/robots/"
                              f"{robot}.yaml)")
            if "walk" in exp and out["available"][robot]:
                check_walk_reach(exp, rcfg, path)
        out["experiments"][name] = exp
    for i, name in enumerate(project["solvers"]):
        out["solvers"][name] = sub("solvers", name, "solver", f"solvers[{i}]")
    for i, name in enumerate(project["controllers"]):
        ctrl = out["controllers"][name] = sub("controllers", name, "controller",
                                              f"controllers[{i}]")
        path = cdir / "controllers" / f"{name}.yaml"
        for robot, spec in ((ctrl.get("gains") or {}).get("robots") or {}).items():
            model = models.get(robot)
            if model is None:
                continue
            joints = _one_dof_joints(model)
            for pattern in spec.get("joints", {}):
                if not any(re.fullmatch(pattern, j) for j in joints):
                    _fail(path, f"gains.robots.{robot}.joints.{pattern}", pattern,
                          f"matches no joint of {robot} (re.fullmatch; joints: "
                          f"{', '.join(joints[:6])}, ...)")
    if project["controllers"]:
        sim = cdir / "simulation.yaml"
        if not sim.is_file():
            _fail(file, "controllers", project["controllers"],
                  f"simulating needs {sim}, which does not exist")
        out["simulation"] = load_config(sim, "simulation")
        sim_dt = out["simulation"].get("dt")
        for name, exp in out["experiments"].items():
            if sim_dt is not None and sim_dt > exp["dt"]:
                _fail(sim, "dt", sim_dt, f"must be <= the knot step dt = {exp['dt']} of "
                      f"experiment {name}")
    out["sweeps"] = _check_sweeps(project, out["experiments"], cdir, file)
    for i, name in enumerate((project.get("push_study") or {}).get("controllers") or []):
        if name not in project["controllers"]:
            _fail(file, f"push_study.controllers[{i}]", name, "must be one of controllers: "
                  + (", ".join(project["controllers"]) or "none"))
    vs = project.get("validation_solver")
    if vs is not None and vs not in project["solvers"]:
        _fail(file, "validation_solver", vs, "must be one of solvers: " + ", ".join(project["solvers"]))
    return out
