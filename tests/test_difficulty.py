"""The motion characteristics of the chapter-6 difficulty table (wbto.analysis.difficulty),
computed on hand-made plans whose answers are known."""
import numpy as np
import pytest

from wbto.analysis.difficulty import motion_difficulty, step_sequence


def plan(n_stance=4, n_flight=3):
    """Stance, flight, touchdown impulse, stance: (description, arrays)."""
    kinds = ["contact"] * (n_stance + n_flight) + ["impulse"] + ["contact"] * n_stance
    n = len(kinds)
    contact = np.array([True] * n_stance + [False] * n_flight + [True] * (n_stance + 1))
    com = np.zeros((n + 1, 3))
    com[:, 0] = np.linspace(0.0, 0.4, n + 1)
    com[:, 2] = 0.8
    com[n_stance + 1, 2] = 0.95  # apex
    feet = np.zeros((n + 1, 3))
    feet[n_stance + 1, 2] = 0.2  # the soles 0.2 m up in flight
    wrench = np.zeros((n, 6))
    wrench[contact, 2] = 400.0
    wrench[n_stance - 1, 2] = 1200.0  # push-off: 2 x 1200 N = 3 x 800 N
    wrench[n_stance + n_flight, 2] = 5000.0  # an impulse (N s) must not count as a force
    arrays = {"knot_kind": np.array(kinds), "in_contact_left": contact,
              "in_contact_right": contact, "com": com, "foot_left": feet, "foot_right": feet,
              "wrench_left": wrench, "wrench_right": wrench, "t": np.arange(n + 1) * 0.01}
    desc = {"dt": 0.01, "task": {"kind": "jump", "length": 0.4, "height": 0.2},
            "phases": [{"name": "ground", "knots": n_stance, "contacts": ["left", "right"]},
                       {"name": "flight", "knots": n_flight, "contacts": []},
                       {"name": "touchdown", "knots": 1, "contacts": ["left", "right"],
                        "impulse": True},
                       {"name": "recovery", "knots": n_stance, "contacts": ["left", "right"]}]}
    return desc, arrays


def test_jump_characteristics_from_the_data():
    desc, arrays = plan()
    d = motion_difficulty(desc, arrays, weight_n=800.0)
    assert (d["contacts_min"], d["contacts_max"]) == (0, 2)
    assert d["com_travel_m"] == pytest.approx(0.4)
    assert d["com_vertical_range_m"] == pytest.approx(0.15)
    assert d["swing_height_m"] == pytest.approx(0.2)
    assert d["impacts"] == 1 and (d["steps"], d["step_kind"]) == (1, "jumps")
    assert d["peak_force_bw"] == pytest.approx(3.0)  # the impulse knot is not a force
    assert d["flight_phases"] == 1 and d["flight_time_s"] == pytest.approx(0.03)


def test_standing_motion_has_no_swing_no_flight():
    desc, arrays = plan(n_flight=0)
    desc["phases"] = [p for p in desc["phases"] if p["contacts"]]
    desc["task"] = {"kind": "squat", "count": 3}
    d = motion_difficulty(desc, arrays, weight_n=800.0)
    assert d["swing_height_m"] == 0.0 and d["flight_phases"] == 0
    assert (d["contacts_min"], d["contacts_max"]) == (2, 2)
    assert step_sequence(desc) == (3, "squats")
    assert step_sequence({"task": {"kind": "walk", "footsteps": [{}, {}]}}) == (2, "footsteps")
