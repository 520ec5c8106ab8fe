"""Link inertias a simulator refuses, found before any solve and mended by the robot config.

A URDF can carry link inertias that no rigid body has: principal moments that break the
triangle inequality A + B >= C, a tensor that is not positive definite, a negative mass, or a
link that a free joint moves while neither it nor the links fixed to it carry a mass and a
rotational inertia. Pinocchio loads such a model without a word; MuJoCo's compiler refuses it
(one link at a time). :func:`inertia_defects` finds every such link at once from the URDF text
(the numbers both parse), mirroring MuJoCo's rules (``mjCBody::Compile`` with
``balanceinertia="false" boundmass="0" boundinertia="0"``, ``mjuu_fullInertia``, the moving-body
check of ``mjCModel``):

* a link with a non-zero tensor must have principal moments >= :data:`MJ_EPS` (MuJoCo's
  ``mjEPS``: its eigen-decomposition of a full tensor refuses smaller ones) and A + B >= C for
  its sorted principal moments A <= B <= C, and a mass > 0 (MuJoCo does not check the last,
  but a rotational inertia without a mass is no body's);
* a negative mass is refused;
* a link moved by a joint that a reduction keeps free (or by the free flyer: the root link)
  must itself, or one of the links fixed to it (recursively, through fixed or locked joints),
  carry a mass >= :data:`MJ_MINVAL` and principal moments >= :data:`MJ_MINVAL` (MuJoCo's
  ``mjMINVAL``).

A link with mass 0 and a zero tensor is a frame (a sole, a sensor): it is neither refused nor
mended, unless it is a moving link of the last rule.

:func:`mend_urdf_text` applies the config's ``model_fixes`` to the URDF text; the loader builds
the Pinocchio model from the mended text and the MuJoCo builder parses the same text, so both
have the same inertias. In this order:

1. ``min_mass: m`` (kg): the mass of every link that is not a frame (and of every moving link of
   the last rule) below ``m`` is raised to ``m``;
2. ``min_inertia: i`` (kg m^2): the principal moments of those links below ``i`` are raised to
   ``i`` (a zero tensor becomes ``i`` times the identity);
3. ``inertia: balance``: when the sorted principal moments A <= B <= C break A + B >= C, the
   smallest is raised to C - B (the thinnest body with the two larger moments: a plate; B and C
   are kept, so no moment decreases). MuJoCo's own ``balanceinertia`` instead sets all three to
   their mean.

A link whose tensor changes is written in its principal axes: the inertial origin keeps its
position, its ``rpy`` becomes the orientation of the principal axes (the old ``rpy`` times the
eigenvectors), and ``<inertia>`` is diagonal, so that neither parser's eigen-decomposition can
move a moment back across the boundary. Numbers are written with 17 significant digits (read
back exactly). Every change is recorded: ``{"link", "fix", "before", "after"}`` with ``fix``
one of ``min_mass`` (before/after: [mass] in kg), ``min_inertia`` and ``balance`` (the
principal moments in kg m^2, ``before`` sorted ascending, ``after`` in the same axes).
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

#: MuJoCo's mjMINVAL: the smallest mass and principal moment of a moving body (kg, kg m^2).
MJ_MINVAL = 1e-15
#: MuJoCo's mjEPS: the smallest principal moment of a full inertia tensor (kg m^2).
MJ_EPS = 1e-14

#: the config key of each fix
FIX_KEYS = {"balance": "model_fixes.inertia", "min_inertia": "model_fixes.min_inertia",
            "min_mass": "model_fixes.min_mass"}
#: what to write for each fix
FIX_VALUES = {"balance": "model_fixes: {inertia: balance}",
              "min_inertia": "model_fixes: {min_inertia: 1.0e-6} (kg m^2; choose)",
              "min_mass": "model_fixes: {min_mass: 1.0e-3} (kg; choose)"}


@dataclass
class Link:
    """The inertial of a URDF link: ``tensor`` (3, 3) about the centre of mass in the inertial
    frame, whose placement in the link frame is ``xyz`` and ``rpy``."""

    name: str
    mass: float = 0.0
    xyz: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tensor: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    has_inertial: bool = False
    parent_joint: str | None = None  # None for the root link
    joint_type: str | None = None  # the URDF type of the parent joint
    children: list = field(default_factory=list)  # [(joint name, joint type, child link)]

    @property
    def zero_tensor(self) -> bool:
        return not np.any(self.tensor)

    @property
    def frame_only(self) -> bool:
        """Mass 0 and a zero tensor: a frame (sole, sensor), not a body."""
        return self.mass == 0.0 and self.zero_tensor

    def principal(self) -> np.ndarray:
        """(3,) principal moments, ascending (kg m^2)."""
        return np.linalg.eigvalsh(self.tensor)

    def full_inertia(self) -> bool:
        """Mass and every principal moment at least mjMINVAL (MuJoCo's moving-body test)."""
        return self.mass >= MJ_MINVAL and bool(np.all(self.principal() >= MJ_MINVAL))


def _floats(text, n, default=0.0) -> np.ndarray:
    if text is None:
        return np.full(n, default, float)
    values = [float(x) for x in text.split()]
    if len(values) != n:
        raise ValueError(f"expected {n} numbers, got '{text}'")
    return np.array(values)


def parse_links(text: str) -> dict:
    """{link name: :class:`Link`} of a URDF text, in file order, with the joint tree."""
    root = ET.fromstring(text.encode())  # bytes: an encoding declaration is allowed
    links = {}
    for node in root.findall("link"):
        link = Link(node.get("name"))
        inertial = node.find("inertial")
        if inertial is not None:
            link.has_inertial = True
            origin = inertial.find("origin")
            if origin is not None:
                link.xyz = _floats(origin.get("xyz"), 3)
                link.rpy = _floats(origin.get("rpy"), 3)
            mass = inertial.find("mass")
            link.mass = float(mass.get("value", 0.0)) if mass is not None else 0.0
            inertia = inertial.find("inertia")
            if inertia is not None:
                get = {k: float(inertia.get(k, 0.0))
                       for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
                link.tensor = np.array([[get["ixx"], get["ixy"], get["ixz"]],
                                        [get["ixy"], get["iyy"], get["iyz"]],
                                        [get["ixz"], get["iyz"], get["izz"]]])
        links[link.name] = link
    for node in root.findall("joint"):
        parent, child = node.find("parent"), node.find("child")
        if parent is None or child is None:
            continue
        parent, child = parent.get("link"), child.get("link")
        if parent in links and child in links:
            kind = node.get("type", "fixed")
            links[child].parent_joint, links[child].joint_type = node.get("name"), kind
            links[parent].children.append((node.get("name"), kind, child))
    return links


def _weld_group(links: dict, name: str, moving: set) -> list:
    """``name`` and the links fixed to it (recursively, through joints not in ``moving``)."""
    out = [name]
    for joint, _, child in links[name].children:
        if joint not in moving:
            out += _weld_group(links, child, moving)
    return out


def moving_links(links: dict, free: set) -> dict:
    """{link: joint} of the links that move with the joints ``free`` (names of the URDF's
    non-fixed joints that a reduction keeps free) and the root link (joint ``free flyer``)."""
    moving = {n: link.parent_joint for n, link in links.items()
              if link.parent_joint in free and link.joint_type != "fixed"}
    for n, link in links.items():
        if link.parent_joint is None:
            moving[n] = "free flyer"
    return moving


def massless_moving_links(links: dict, free: set) -> dict:
    """{link: (joint, group)} of the moving links (:func:`moving_links`) whose weld group (the
    link and the links fixed or locked to it) has no link with a mass and principal moments of
    at least mjMINVAL: MuJoCo refuses them."""
    moving = moving_links(links, free)
    joints = {moving[n] for n in moving}
    out = {}
    for n, joint in moving.items():
        group = _weld_group(links, n, joints)
        if not any(links[m].full_inertia() for m in group):
            out[n] = (joint, group)
    return out


def _rewrite(link: Link, principal: np.ndarray, axes: np.ndarray) -> None:
    """Write ``link``'s tensor as ``principal`` moments in the principal ``axes`` (columns, in
    the inertial frame)."""
    if np.linalg.det(axes) < 0:
        axes = axes.copy()
        axes[:, 2] *= -1.0
    rotation = pin.rpy.rpyToMatrix(*link.rpy) @ axes
    link.rpy = np.array(pin.rpy.matrixToRpy(rotation))
    link.tensor = np.diag(principal)


def _balanced(principal: np.ndarray) -> np.ndarray:
    """The sorted moments with the smallest raised to C - B (then, if rounding leaves
    A + B < C, to the next float up until A + B >= C holds in floating point)."""
    a, b, c = (float(x) for x in principal)
    a = c - b
    while a + b < c:
        a = float(np.nextafter(a, np.inf))
    return np.array([a, b, c])


def _breaks_triangle(principal: np.ndarray) -> bool:
    a, b, c = np.sort(principal)
    return bool(a + b < c)


def mend_links(links: dict, spec: dict, reductions: dict) -> list:
    """Apply ``model_fixes`` ``spec`` to ``links`` in place (see the module docstring);
    ``reductions``: {reduction: set of the joints it keeps free}. Returns the records of what
    changed."""
    min_mass, min_inertia = spec.get("min_mass"), spec.get("min_inertia")
    balance = spec.get("inertia", "none") == "balance"
    records = []
    needy = {n for free in reductions.values()
             for n in massless_moving_links(links, set(free))}
    for name, link in links.items():
        if link.frame_only and name not in needy:
            continue
        if min_mass is not None and link.mass < float(min_mass):
            records.append({"link": name, "fix": "min_mass", "before": [link.mass],
                            "after": [float(min_mass)]})
            link.mass = float(min_mass)
        moments, axes = np.linalg.eigh(link.tensor)
        if min_inertia is not None and np.any(moments < float(min_inertia)):
            raised = np.maximum(moments, float(min_inertia))
            records.append({"link": name, "fix": "min_inertia", "before": moments.tolist(),
                            "after": raised.tolist()})
            _rewrite(link, raised, axes)
            moments, axes = raised, np.eye(3)
        if balance and not link.zero_tensor and _breaks_triangle(moments):
            order = np.argsort(moments)
            moments, axes = moments[order], axes[:, order]
            fixed = _balanced(moments)
            records.append({"link": name, "fix": "balance", "before": moments.tolist(),
                            "after": fixed.tolist()})
            _rewrite(link, fixed, axes)
    return records


def _num(x: float) -> str:
    return repr(float(x))


def _inertial_xml(link: Link) -> str:
    t = link.tensor
    return (f'<inertial><origin xyz="{" ".join(map(_num, link.xyz))}" '
            f'rpy="{" ".join(map(_num, link.rpy))}"/><mass value="{_num(link.mass)}"/>'
            f'<inertia ixx="{_num(t[0, 0])}" iyy="{_num(t[1, 1])}" izz="{_num(t[2, 2])}" '
            f'ixy="{_num(t[0, 1])}" ixz="{_num(t[0, 2])}" iyz="{_num(t[1, 2])}"/></inertial>')


_LINK = re.compile(r"<link\b(?P<attrs>[^>]*?)(?:/>|>(?P<body>.*?)</link\s*>)", re.S)
_INERTIAL = re.compile(r"<inertial\b(?:[^>]*?/>|[^>]*>.*?</inertial\s*>)", re.S)
_COMMENT = re.compile(r"<!--.*?-->", re.S)


def _replace_inertials(text: str, links: dict) -> str:
    """``text`` with the ``<inertial>`` of each link in ``links`` replaced (or added); comments
    are left as they are (the elements are looked for in the text with comments blanked)."""
    masked = _COMMENT.sub(lambda m: " " * len(m.group(0)), text)
    pieces, last = [], 0
    for match in _LINK.finditer(masked):
        name = re.search(r'\bname\s*=\s*"([^"]*)"', match.group("attrs"))
        if name is None or name.group(1) not in links:
            continue
        new = _inertial_xml(links[name.group(1)])
        if match.group("body") is None:  # <link name="x"/>
            attrs = text[match.start("attrs"):match.end("attrs")]
            pieces += [text[last:match.start()], f"<link{attrs}>{new}</link>"]
            last = match.end()
            continue
        found = _INERTIAL.search(masked, match.start("body"), match.end("body"))
        if found is None:  # no <inertial>: add one first in the body
            pieces += [text[last:match.start("body")], new]
            last = match.start("body")
        else:
            pieces += [text[last:found.start()], new]
            last = found.end()
    return "".join(pieces) + text[last:]


def mend_urdf_text(text: str, spec: dict, reductions: dict) -> tuple:
    """(mended URDF text, records) of ``model_fixes`` ``spec`` (see the module docstring);
    ``reductions``: {reduction: set of the joints it keeps free}. The text is returned as it is
    when nothing is mended."""
    links = parse_links(text)
    records = mend_links(links, spec or {}, reductions)
    if not records:
        return text, []
    changed = {r["link"] for r in records}
    return _replace_inertials(text, {n: links[n] for n in changed}), records


# ------------------------------------------------------------------------------------------------
# defects

def _moments(values) -> str:
    return "[" + ", ".join(f"{float(v):.3g}" for v in values) + "]"


def inertia_defects(text: str, reductions: dict) -> list:
    """Every link of the URDF ``text`` that MuJoCo refuses (the module docstring's rules):
    ``[{"link", "fix", "reason"}]``, ``fix`` the ``model_fixes`` entry that mends it
    (``balance``, ``min_inertia`` or ``min_mass``; a link may appear under two).
    ``reductions``: {reduction: set of the joints it keeps free}."""
    links = parse_links(text)
    out = []
    for name, link in links.items():
        if link.mass < 0:
            out.append({"link": name, "fix": "min_mass", "reason": f"mass {link.mass:g} kg"})
        if link.zero_tensor:
            continue
        if link.mass == 0:
            out.append({"link": name, "fix": "min_mass",
                        "reason": "mass 0 kg with a rotational inertia"})
        moments = link.principal()
        if moments[0] < MJ_EPS:  # (the triangle inequality is checked once this is mended)
            out.append({"link": name, "fix": "min_inertia", "reason": f"principal moments "
                        f"{_moments(moments)} kg m^2, not positive definite (the smallest "
                        f"below {MJ_EPS:g})"})
        elif _breaks_triangle(moments):
            out.append({"link": name, "fix": "balance", "reason": f"principal moments "
                        f"{_moments(moments)} kg m^2, A + B < C"})
    moving = {}
    for reduction, free in reductions.items():
        for name, (joint, group) in massless_moving_links(links, set(free)).items():
            moving.setdefault(name, (joint, group, []))[2].append(reduction)
    for name, (joint, group, where) in moving.items():
        massive = any(links[m].mass >= MJ_MINVAL for m in group)
        rotational = any(np.all(links[m].principal() >= MJ_MINVAL) for m in group)
        what = (f"moved by {'the free flyer' if joint == 'free flyer' else f'joint {joint}'}"
                f"{'' if joint == 'free flyer' else ' (free in ' + ', '.join(where) + ')'}, "
                f"and neither it nor the links fixed to it carry")
        # a mass and a rotational inertia on different links: min_mass mends the second
        if not massive or rotational:
            out.append({"link": name, "fix": "min_mass", "reason": f"{what} a mass with a "
                        f"rotational inertia" if massive else f"{what} a mass"})
        if not rotational:
            out.append({"link": name, "fix": "min_inertia",
                        "reason": f"{what} a rotational inertia"})
    merged = {}  # one entry per link and fix
    for defect in out:
        key = (defect["link"], defect["fix"])
        if key in merged:
            merged[key]["reason"] += "; " + defect["reason"]
        else:
            merged[key] = dict(defect)
    return list(merged.values())


def defect_problems(defects: list, robot: str) -> list:
    """[(config key, message)]: one per ``model_fixes`` key, naming every link it mends."""
    out = []
    for fix in ("balance", "min_inertia", "min_mass"):
        hits = [d for d in defects if d["fix"] == fix]
        if not hits:
            continue
        what = {"balance": "break the triangle inequality A + B >= C of a rigid body's "
                           "principal moments (MuJoCo refuses the model)",
                "min_inertia": "lack a positive definite rotational inertia (MuJoCo refuses "
                               "the model)",
                "min_mass": "lack the mass a rigid body needs (a negative one, or none with a "
                            "rotational inertia or where a free joint moves them)"}[fix]
        names = ", ".join(f"{d['link']} ({d['reason']})" for d in hits)
        out.append((FIX_KEYS[fix], f"{robot}: {len(hits)} link{'s' if len(hits) > 1 else ''} "
                    f"{what}: {names}; set {FIX_VALUES[fix]}"))
    return out


#: MuJoCo compiler messages -> the fix that mends them
_MUJOCO_ERRORS = (("inertia must satisfy A + B >= C", ("balance",)),
                  ("inertia must have positive eigenvalues", ("min_inertia",)),
                  ("mass and inertia cannot be negative", ("min_mass", "min_inertia")),
                  ("mass and inertia of moving bodies", ("min_mass", "min_inertia")))


def mujoco_refusal(message: str) -> tuple:
    """(link or None, fixes) of a MuJoCo compiler error: the element it names (``Element name
    'X'``) and the ``model_fixes`` entries that mend it (empty when none does)."""
    found = re.search(r"Element name '([^']*)'", message)
    fixes = next((f for text, f in _MUJOCO_ERRORS if text in message), ())
    return (found.group(1) if found else None), fixes
