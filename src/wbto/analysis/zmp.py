"""Zero-moment point, support polygon and contact phases of a saved walk (thesis chapter 4).

Everything is computed from the saved solution only: the sole-frame contact wrenches
``wrench_{foot}`` (N, 6) = (f, tau) at the sole frame's origin, the contact flags
``in_contact_{foot}`` (N,), the knot kinds (N,) and the sole placements (positions from
``foot_{foot}`` (N+1, 3); rotations from ``xs`` with Pinocchio, :func:`sole_rotations`, or the
identity when the soles are taken as aligned with the world axes).

ZMP on flat ground at height ``h``: with the total contact wrench (F, M) about the world origin
(each sole's wrench rotated into the world, ``M = sum_i R_i tau_i + o_i x R_i f_i``),

    zmp_x = (h F_x - M_y) / F_z,   zmp_y = (h F_y + M_x) / F_z,

the point of the ground where the horizontal moment of the contact wrenches vanishes. For soles
flat on the ground (``o_iz = h``, sole z vertical) this is exactly the force-weighted mean
``sum_i p_i f_iz / sum_i f_iz`` of the feet's CoPs ``p_i`` in the world (the tangential sole
moments enter through the CoPs). NaN where ``F_z`` is (about) zero.
"""
from __future__ import annotations

import numpy as np

FEET = ("left", "right")
#: total normal force (N) below which the ZMP is undefined (NaN)
MIN_NORMAL_FORCE = 1e-6


# --- sole placements --------------------------------------------------------------------------

def sole_rotations(robot, xs) -> dict:
    """(N+1, 3, 3) world rotation of each sole frame of ``robot`` along the states ``xs``
    (forward kinematics with Pinocchio, :func:`wbto.analysis.admissibility.sole_poses`)."""
    from .admissibility import sole_poses

    return {f: np.array([M.rotation for M in poses]) for f, poses in sole_poses(robot, xs).items()}


def _rotations(rotations, n: int) -> np.ndarray:
    if rotations is None:
        return np.broadcast_to(np.eye(3), (n, 3, 3))
    R = np.asarray(rotations, float)
    return np.broadcast_to(R, (n, 3, 3)) if R.ndim == 2 else R[:n]


def yaw(rotations) -> np.ndarray:
    """Yaw (rad) of rotation matrices (..., 3, 3): the heading of the sole's x axis."""
    R = np.asarray(rotations, float)
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


# --- CoP and ZMP ------------------------------------------------------------------------------

def cop_world(wrench, position, rotation=None, min_force: float = MIN_NORMAL_FORCE) -> np.ndarray:
    """(N, 2) world (x, y) of the CoP of sole-frame wrenches ``wrench`` (N, 6) of a sole at
    ``position`` (N, 3) with world rotation ``rotation`` (N, 3, 3), or (3, 3), or None: aligned;
    the sole-frame CoP is ``(-tau_y, tau_x) / f_z`` (NaN where ``f_z <= min_force``)."""
    w = np.atleast_2d(np.asarray(wrench, float))
    n = len(w)
    p = np.asarray(position, float)[:n]
    R = _rotations(rotation, n)
    fz = w[:, 2]
    ok = fz > min_force
    local = np.full((n, 3), np.nan)
    local[ok, 0] = -w[ok, 4] / fz[ok]
    local[ok, 1] = w[ok, 3] / fz[ok]
    local[ok, 2] = 0.0
    return (p + np.einsum("kij,kj->ki", R, local))[:, :2]


def zmp(wrenches, positions, rotations=None, contact=None, ground_height=None,
        min_force: float = MIN_NORMAL_FORCE) -> np.ndarray:
    """(N, 2) ZMP on flat ground of the contact wrenches of several soles.

    ``wrenches``, ``positions`` (and optionally ``rotations``, ``contact``): dicts foot ->
    (N, 6) sole-frame wrenches, (N or N+1, 3) sole positions, (N, 3, 3) sole rotations (None or a
    missing foot: aligned with the world), (N,) contact flags (a foot not in contact contributes
    nothing). ``ground_height``: height of the ground (m); None: the mean height of the soles in
    contact at each knot. NaN where the total normal force is ``<= min_force``.
    """
    feet = list(wrenches)
    n = len(np.atleast_2d(wrenches[feet[0]]))
    F, M = np.zeros((n, 3)), np.zeros((n, 3))
    height_sum, count = np.zeros(n), np.zeros(n)
    for foot in feet:
        w = np.atleast_2d(np.asarray(wrenches[foot], float))[:n]
        on = np.ones(n, bool) if contact is None or foot not in contact \
            else np.asarray(contact[foot], bool)[:n]
        o = np.asarray(positions[foot], float)[:n]
        R = _rotations(None if rotations is None else rotations.get(foot), n)
        f = np.einsum("kij,kj->ki", R, w[:, :3]) * on[:, None]
        tau = np.einsum("kij,kj->ki", R, w[:, 3:]) * on[:, None]
        F += f
        M += tau + np.cross(o, f)
        height_sum += np.where(on, o[:, 2], 0.0)
        count += on
    if ground_height is None:
        h = np.divide(height_sum, count, out=np.zeros(n), where=count > 0)
    else:
        h = np.full(n, float(ground_height))
    out = np.full((n, 2), np.nan)
    ok = F[:, 2] > min_force
    out[ok, 0] = (h[ok] * F[ok, 0] - M[ok, 1]) / F[ok, 2]
    out[ok, 1] = (h[ok] * F[ok, 1] + M[ok, 0]) / F[ok, 2]
    return out


# --- support polygon --------------------------------------------------------------------------

def sole_corners(center, length: float, width: float, yaw_rad: float = 0.0) -> np.ndarray:
    """(4, 2) corners of a sole rectangle (length along the sole's x axis) centred on
    ``center`` (x, y), counter-clockwise."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    local = 0.5 * np.array([[-length, -width], [length, -width], [length, width],
                            [-length, width]])
    return np.asarray(center, float)[:2] + local @ np.array([[c, s], [-s, c]])


def convex_hull(points) -> np.ndarray:
    """(M, 2) convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points, float).reshape(-1, 2)})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def polygon_distance(point, hull) -> float:
    """Signed distance (m) of ``point`` (x, y) from the convex polygon ``hull`` (M, 2, counter-
    clockwise): > 0 outside (distance to the polygon), < 0 inside (minus the distance to the
    nearest edge); NaN for a NaN point or an empty polygon."""
    p = np.asarray(point, float)[:2]
    hull = np.asarray(hull, float)
    if not np.all(np.isfinite(p)) or len(hull) == 0:
        return float("nan")
    if len(hull) == 1:
        return float(np.linalg.norm(p - hull[0]))
    edges = np.roll(hull, -1, axis=0) - hull
    rel = p - hull
    seg = np.clip(np.einsum("ij,ij->i", rel, edges) / np.einsum("ij,ij->i", edges, edges), 0, 1)
    nearest = float(np.min(np.linalg.norm(rel - seg[:, None] * edges, axis=1)))
    if len(hull) == 2:
        return nearest
    inside = np.all(edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0] >= 0)
    return -nearest if inside else nearest


def support_polygons(positions, contact, length: float, width: float, yaws=None) -> list:
    """Per knot the convex hull (M, 2) of the rectangles of the soles in contact (an empty array
    when no sole is): ``positions``/``contact``/``yaws``: dicts foot -> (N(+1), 3) / (N,) /
    (N(+1),) (None: soles aligned with the world axes)."""
    feet = list(contact)
    n = len(contact[feet[0]])
    out = []
    for k in range(n):
        corners = [sole_corners(positions[f][k], length, width,
                                0.0 if yaws is None else float(yaws[f][k]))
                   for f in feet if contact[f][k]]
        out.append(convex_hull(np.concatenate(corners)) if corners else np.zeros((0, 2)))
    return out


# --- phases of a walk -------------------------------------------------------------------------

def knot_phases(knot_kind, in_contact_left, in_contact_right) -> list:
    """Per knot (N,): 'impulse' (touchdown), 'double' (both soles in contact), 'left' / 'right'
    (single support on that sole) or 'flight'."""
    kinds = ["contact"] * len(in_contact_left) if knot_kind is None else [str(k) for k in
                                                                           knot_kind]
    out = []
    for kind, left, right in zip(kinds, in_contact_left, in_contact_right):
        if kind == "impulse":
            out.append("impulse")
        elif left and right:
            out.append("double")
        elif left or right:
            out.append("left" if left else "right")
        else:
            out.append("flight")
    return out


def phase_segments(t, phases) -> list:
    """Maximal runs of one phase (impulse knots excluded) as (phase, t_start, t_end) over the
    knot intervals [t_k, t_k+1]."""
    t = np.asarray(t, float)
    out = []
    for k, phase in enumerate(phases[:len(t) - 1]):
        if phase == "impulse":
            continue
        if out and out[-1][0] == phase and np.isclose(out[-1][2], t[k]):
            out[-1] = (phase, out[-1][1], float(t[k + 1]))
        else:
            out.append((phase, float(t[k]), float(t[k + 1])))
    return out


def touchdown_times(t, knot_kind) -> list:
    """Times (s) of the impulse knots."""
    if knot_kind is None:
        return []
    return [float(t[k]) for k, kind in enumerate(knot_kind) if str(kind) == "impulse"]


def running_differences(t, values, knot_kind=None) -> tuple:
    """(t_k, rates) of the forward differences ``(v_{k+1} - v_k) / (t_{k+1} - t_k)`` over the
    running knots k (impulse knots and zero-duration intervals skipped), each at the start t_k
    of its interval (the integrator's rate over the knot): ``values`` (N+1, ...)."""
    t = np.asarray(t, float)
    values = np.asarray(values, float)
    dt = np.diff(t)
    keep = dt > 1e-12
    if knot_kind is not None:
        kinds = [str(k) for k in knot_kind][:len(dt)]
        keep &= np.array([k != "impulse" for k in kinds] + [True] * (len(dt) - len(kinds)), bool)
    idx = np.flatnonzero(keep)
    rates = (values[idx + 1] - values[idx]) / dt[idx].reshape((-1,) + (1,) * (values.ndim - 1))
    return t[idx], rates
