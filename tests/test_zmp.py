"""ZMP, support polygon and walk phases from saved contact wrenches (wbto.analysis.zmp)."""
import numpy as np
import pytest

from wbto.analysis import zmp


def wrench(fx=0.0, fy=0.0, fz=0.0, tx=0.0, ty=0.0, tz=0.0):
    return np.array([[fx, fy, fz, tx, ty, tz]])


def rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_one_foot_zmp_is_its_cop():
    w = wrench(fx=12.0, fy=-5.0, fz=400.0, tx=8.0, ty=-12.0, tz=3.0)  # CoP (0.03, 0.02)
    p = np.array([[0.4, -0.1, 0.0]])
    cop = zmp.cop_world(w, p)
    assert cop == pytest.approx(np.array([[0.43, -0.08]]))
    assert zmp.zmp({"left": w}, {"left": p}) == pytest.approx(cop)
    # a foot not in contact contributes nothing
    other = wrench(fz=300.0, tx=30.0)
    out = zmp.zmp({"left": w, "right": other}, {"left": p, "right": p + [0, 0.2, 0]},
                  contact={"left": [True], "right": [False]})
    assert out == pytest.approx(cop)


def test_two_feet_force_weighted_cops():
    wl = wrench(fz=300.0, tx=3.0, ty=-6.0)  # CoP (0.02, 0.01) in the left sole
    wr = wrench(fz=100.0, tx=-2.0, ty=1.0)  # CoP (-0.01, -0.02) in the right sole
    pl, pr = np.array([[0.0, 0.1, 0.0]]), np.array([[0.2, -0.1, 0.0]])
    expected = (300.0 * np.array([0.02, 0.11]) + 100.0 * np.array([0.19, -0.12])) / 400.0
    out = zmp.zmp({"left": wl, "right": wr}, {"left": pl, "right": pr})
    assert out[0] == pytest.approx(expected)
    assert out[0] == pytest.approx([0.0625, 0.0525])


def test_hand_computed_sole_moments_and_rotation():
    """A sole at (1, 2, 0) turned by 90 deg: f_z = 200 N, tau = (4, 10, 0) N m in the sole frame
    -> sole-frame CoP (-10/200, 4/200) = (-0.05, 0.02) -> world (1 - 0.02, 2 - 0.05)."""
    w = wrench(fz=200.0, tx=4.0, ty=10.0)
    p = np.array([[1.0, 2.0, 0.0]])
    R = rot_z(np.pi / 2)[None]
    assert zmp.cop_world(w, p, R)[0] == pytest.approx([0.98, 1.95])
    assert zmp.zmp({"f": w}, {"f": p}, {"f": R})[0] == pytest.approx([0.98, 1.95])
    # tangential forces on a sole above the ground plane shift the ZMP: h f_x / f_z
    w2 = wrench(fx=20.0, fz=200.0)
    p2 = np.array([[0.0, 0.0, 0.1]])
    assert zmp.zmp({"f": w2}, {"f": p2}, ground_height=0.0)[0] == pytest.approx([-0.01, 0.0])
    assert zmp.zmp({"f": w2}, {"f": p2})[0] == pytest.approx([0.0, 0.0])  # ground at the sole


def test_zero_normal_force_is_nan():
    w = np.vstack([wrench(fz=1e-9, tx=1.0)[0], wrench(fz=-5.0)[0], wrench(fz=100.0)[0]])
    p = np.zeros((3, 3))
    out = zmp.zmp({"left": w, "right": np.zeros((3, 6))}, {"left": p, "right": p})
    assert np.isnan(out[:2]).all() and out[2] == pytest.approx([0.0, 0.0])
    assert np.isnan(zmp.cop_world(w, p)[:2]).all()


def test_support_polygon_distance():
    hull = zmp.convex_hull(np.concatenate([zmp.sole_corners([0, 0.1], 0.2, 0.1),
                                           zmp.sole_corners([0.4, -0.1], 0.2, 0.1)]))
    assert len(hull) == 6
    assert zmp.polygon_distance([0.2, 0.0], hull) < 0  # between the soles: inside the hull
    assert zmp.polygon_distance([0.0, 0.1], hull) == pytest.approx(-0.05)
    assert zmp.polygon_distance([-0.2, 0.1], hull) == pytest.approx(0.1)
    assert np.isnan(zmp.polygon_distance([np.nan, 0.0], hull))
    turned = zmp.sole_corners([0, 0], 0.2, 0.1, np.pi / 2)
    assert np.ptp(turned[:, 0]) == pytest.approx(0.1) and np.ptp(turned[:, 1]) == pytest.approx(0.2)
    polys = zmp.support_polygons({"left": [[0, 0.1, 0]] * 2, "right": [[0, -0.1, 0]] * 2},
                                 {"left": [True, True], "right": [True, False]}, 0.2, 0.1)
    assert len(polys[0]) == 4 and np.ptp(polys[0][:, 1]) == pytest.approx(0.3)
    assert np.ptp(polys[1][:, 1]) == pytest.approx(0.1)


def test_phases_and_differences():
    kinds = np.array(["contact", "contact", "impulse", "contact"])
    left, right = [True, True, True, True], [True, False, True, True]
    phases = zmp.knot_phases(kinds, left, right)
    assert phases == ["double", "left", "impulse", "double"]
    t = np.array([0.0, 0.1, 0.2, 0.2, 0.3])
    assert zmp.phase_segments(t, phases) == [("double", 0.0, 0.1), ("left", 0.1, 0.2),
                                             ("double", 0.2, 0.3)]
    assert zmp.touchdown_times(t, kinds) == [0.2]
    x = np.array([0.0, 0.1, 0.3, 0.5, 0.5])
    tk, rate = zmp.running_differences(t, x, kinds)
    assert tk == pytest.approx([0.0, 0.1, 0.2]) and rate == pytest.approx([1.0, 2.0, 0.0])
