"""Document 004 (004_e576ee4f8283b00f.txt): D-H forward kinematics, coupled IK theta4 = 2/3 theta3,
the required total force F_q = G / f.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from app.core.errors import UnreachableError
from app.core.hand import load_hand
from app.core.kinematics import kinematics, solve_fingertip_ik
from app.core.statics import required_normal_force
from tests.core.urdf_builders import dh_finger

A = (0.058, 0.058, 0.058, 0.042)  # document 004: a1..a4 = 58, 58, 58, 42 mm
LOWER = (-math.radians(20), 0.0, 0.0, 0.0)
UPPER = (math.radians(20), math.pi / 2, math.pi / 2, math.pi / 2)


@pytest.fixture(scope="module")
def finger():
    return load_hand(dh_finger(A, (math.pi / 2, 0, 0, 0), LOWER, UPPER))


def fk_004(t1, t2, t3, t4):
    """Document 004's printed fingertip position."""
    a1, a2, a3, a4 = A
    reach = a4 * math.cos(t2 + t3 + t4) + a3 * math.cos(t2 + t3) + a2 * math.cos(t2) + a1
    return np.array(
        [
            reach * math.cos(t1),
            reach * math.sin(t1),
            a4 * math.sin(t2 + t3 + t4) + a3 * math.sin(t2 + t3) + a2 * math.sin(t2),
        ]
    )


def sample(rng):
    t1 = rng.uniform(LOWER[0], UPPER[0])
    t2, t3 = rng.uniform(0, math.pi / 2, 2)
    return np.array([t1, t2, t3, 2 * t3 / 3])


def test_004_forward_kinematics(finger, rng):
    for _ in range(200):
        q = rng.uniform(LOWER, UPPER)
        assert np.max(np.abs(kinematics(finger, q).position("f4") - fk_004(*q))) < 1e-9


def theta3_004(x, y, z):
    """Document 004: theta3 from r = a3 a4 cos(2/3 t3) + a2 a4 cos(5/3 t3) + a2 a3 cos(t3), solved numerically."""
    a1, a2, a3, a4 = A
    t1 = math.atan(y / x)  # as printed (not atan2: the reach x / C1 may be negative)
    Aq, B = x / math.cos(t1) - a1, z
    r = (Aq**2 + B**2 - a2**2 - a3**2 - a4**2) / 2
    f = lambda t3: a3 * a4 * math.cos(2 * t3 / 3) + a2 * a4 * math.cos(5 * t3 / 3) + a2 * a3 * math.cos(t3) - r  # noqa: E731
    return t1, brentq(f, 0.0, math.pi / 2, xtol=1e-15)


def theta2_004(t3, reach, z, printed: bool):
    """Document 004's theta2 from C sin t2 + D cos t2 = E (E = z), its "+-" branch picked by the in-plane reach.

    Printed: +-arctan(E / sqrt(C^2 + D^2 - E^2)) - arctan(D / E); the algebra gives arctan(D / C).
    """
    a1, a2, a3, a4 = A
    C = a2 + a3 * math.cos(t3) + a4 * math.cos(5 * t3 / 3)
    D = a3 * math.sin(t3) + a4 * math.sin(5 * t3 / 3)
    E = z
    base = math.atan(E / math.sqrt(C**2 + D**2 - E**2))
    phase = math.atan(D / E if printed else D / C)
    candidates = (base - phase, math.pi - base - phase)
    return min(candidates, key=lambda t2: abs(C * math.cos(t2) - D * math.sin(t2) - reach))


def test_004_coupled_ik_round_trips_and_matches_the_documents_procedure(finger, rng):
    worst_theta3 = worst_pos = 0.0
    for _ in range(60):
        q_true = sample(rng)
        target = fk_004(*q_true)
        q = solve_fingertip_ik(finger, "finger0", target, coupling={"j3": ("j2", 2 / 3)}, tol=1e-9)
        assert q[3] == pytest.approx(2 * q[2] / 3, abs=1e-12)
        worst_pos = max(worst_pos, np.linalg.norm(fk_004(*q) - target))
        t1, t3 = theta3_004(*target)
        worst_theta3 = max(worst_theta3, abs(q[2] - t3), abs(q[0] - t1))
        reach = target[0] / math.cos(t1) - A[0]
        assert theta2_004(t3, reach, target[2], printed=False) == pytest.approx(q[1], abs=1e-6)
    assert worst_pos < 1e-6
    assert worst_theta3 < 1e-6


def test_004_printed_theta2_formula_is_off(rng):
    """The printed arctan(D/E) term gives wrong angles; arctan(D/C) (from C s2 + D c2 = E) is right."""
    errors = []
    for _ in range(50):
        q = sample(rng)
        q[2] = max(q[2], 0.2)
        q[3] = 2 * q[2] / 3
        x, y, z = fk_004(*q)
        t1, t3 = theta3_004(x, y, z)
        errors.append(abs(theta2_004(t3, x / math.cos(t1) - A[0], z, printed=True) - q[1]))
    assert np.median(errors) > 0.05  # rad: the printed formula is wrong, not merely imprecise


def test_004_unreachable_target_is_refused(finger):
    with pytest.raises(UnreachableError, match="out of reach"):
        solve_fingertip_ik(finger, "finger0", [0.30, 0.0, 0.0], coupling={"j3": ("j2", 2 / 3)})
    with pytest.raises(UnreachableError, match="mm away"):
        solve_fingertip_ik(finger, "finger0", [0.0, 0.0, -0.05], coupling={"j3": ("j2", 2 / 3)})


def test_004_required_total_force():
    # document 004: bottle 33.4 g, pencil 4.33 g, f = 0.2, with the document's g = 9.8 m/s^2
    assert required_normal_force(0.0334, 0.2, g=9.8) == pytest.approx(1.6366, abs=5e-5)
    assert required_normal_force(0.00433, 0.2, g=9.8) == pytest.approx(0.21217, abs=5e-6)
    assert required_normal_force(0.0334, 0.2) == pytest.approx(0.0334 * 9.81 / 0.2)  # default g = 9.81
