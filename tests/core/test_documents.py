"""The documents' own equations against our Pinocchio-based core (tolerances as the issue states).

000_680ecb70eb6877ec.txt: two-link Lagrange torques T1, T2 (uniform rods) and the closed-form (J^T)^-1.
002_fb4e7165a82b0a31.txt: the planar three-link Jacobian.
001 / 004 (D-H forward kinematics on the library hands) live in test_dh.py.
"""

from __future__ import annotations

import math

import numpy as np

from app.core.dynamics import inverse_dynamics
from app.core.hand import load_hand
from app.core.kinematics import kinematics
from app.core.statics import tip_force
from tests.core.urdf_builders import planar_finger

G = 9.81


def lagrange_torques_000(m1, m2, l1, l2, q, qd, qdd):
    """Document 000, the T1 and T2 equations, transcribed term by term (g along -y, heights = y)."""
    A, B = q
    Ad, Bd = qd
    Add, Bdd = qdd
    c1, c2, s2, c12 = math.cos(A), math.cos(B), math.sin(B), math.cos(A + B)
    T1 = (
        (m1 * l1**2 / 3 + m2 * l1**2 + m2 * l2**2 / 3 + m2 * l1 * l2 * c2) * Add
        - 0.5 * m2 * l1 * l2 * s2 * Bd**2
        + (m2 * l2**2 / 3 + 0.5 * m2 * l1 * l2 * c2) * Bdd
        - (m2 * l1 * l2 * s2) * Ad * Bd
        + (0.5 * m1 + m2) * G * l1 * c1
        + 0.5 * m2 * G * l2 * c12
    )
    T2 = (
        (m2 * l2**2 / 3 + 0.5 * m2 * l1 * l2 * c2) * Add
        + m2 * l2**2 / 3 * Bdd
        + 0.5 * m2 * l1 * l2 * s2 * Ad**2
        + 0.5 * m2 * G * l2 * c12
    )
    return np.array([T1, T2])


def test_000_lagrange_torques_equal_rnea(rng):
    l1, l2, m1, m2 = 0.055, 0.035, 0.030, 0.020  # document 000: 55 mm, 35 mm; masses assumed
    hand = load_hand(planar_finger([l1, l2], [m1, m2]))
    Q = rng.uniform(-3.0, 3.0, (200, 2))
    V = rng.uniform(-5.0, 5.0, (200, 2))
    A = rng.uniform(-50.0, 50.0, (200, 2))
    ours = inverse_dynamics(hand, Q, V, A, gravity=(0.0, -G, 0.0))
    reference = np.array([lagrange_torques_000(m1, m2, l1, l2, q, v, a) for q, v, a in zip(Q, V, A, strict=True)])
    assert np.max(np.abs(ours - reference)) < 1e-9


def inverse_transpose_jacobian_000(l1, l2, A, B):
    """Document 000 eq. (5): (J^T)^-1 for the planar two-link finger."""
    c1, s1, c12, s12, s2 = math.cos(A), math.sin(A), math.cos(A + B), math.sin(A + B), math.sin(B)
    return np.array([[l2 * c12, -l1 * c1 - l2 * c12], [l2 * s12, -l1 * s1 - l2 * s12]]) / (l1 * l2 * s2)


def test_000_closed_form_statics(rng):
    l1, l2 = 0.055, 0.035
    hand = load_hand(planar_finger([l1, l2], [0.03, 0.02]))
    worst = 0.0
    for _ in range(200):
        A, B = rng.uniform(-math.radians(30), 0.0), rng.uniform(math.radians(30), math.radians(60))
        tau = rng.uniform(-0.05, 0.05, 2)
        J = kinematics(hand, [A, B]).point_jacobian("tip")
        ours = tip_force(J, tau)
        assert not ours.singular
        reference = inverse_transpose_jacobian_000(l1, l2, A, B) @ tau
        worst = max(worst, np.max(np.abs(ours.force[:2] - reference)), abs(ours.force[2]))
    assert worst < 1e-9


def test_000_straight_finger_is_reported_singular():
    hand = load_hand(planar_finger([0.055, 0.035], [0.03, 0.02]))
    J = kinematics(hand, [0.3, 0.0]).point_jacobian("tip")  # B = 0: s2 = 0, eq. (5) divides by zero
    assert tip_force(J, [0.01, 0.01]).singular


def planar_jacobian_002(l1, l2, l3, t1, t2, t3):
    """Document 002: the planar three-link Jacobian (rows x, y)."""
    s1, s12, s123 = math.sin(t1), math.sin(t1 + t2), math.sin(t1 + t2 + t3)
    c1, c12, c123 = math.cos(t1), math.cos(t1 + t2), math.cos(t1 + t2 + t3)
    return np.array(
        [
            [-l1 * s1 - l2 * s12 - l3 * s123, -l2 * s12 - l3 * s123, -l3 * s123],
            [l1 * c1 + l2 * c12 + l3 * c123, l2 * c12 + l3 * c123, l3 * c123],
        ]
    )


def test_002_planar_three_link_jacobian(rng):
    lengths = (0.060, 0.045, 0.035)  # document 002, Table 1
    hand = load_hand(planar_finger(lengths, [0.02, 0.015, 0.01]))
    for _ in range(100):
        q = rng.uniform(0.0, math.pi / 2, 3)
        J = kinematics(hand, q).point_jacobian("tip")
        assert np.max(np.abs(J[:2] - planar_jacobian_002(*lengths, *q))) < 1e-9
        assert np.max(np.abs(J[2])) < 1e-12


def test_000_fingertip_force_map_on_tri8():
    """Document 000's static analysis on the library hand: |F| over A in [-30, 0] deg, B in [30, 60] deg for
    fixed motor torques equals |(J^T)^-1 tau| of eq. (5) with l1 = 55 mm, l2 = 35 mm."""
    from app.core.library import get_hand
    from app.core.statics import fingertip_force_map

    hand = get_hand("tri8")
    planar = hand.metadata["extra"]["planar_model"]
    A = np.linspace(*planar["A_operational"], 7)
    B = np.linspace(*planar["B_operational"], 5)
    tau = np.array([0.05, 0.02])  # N·m at the middle finger's A and B joints
    grid = {"middle_" + planar["A_joint"]: A, "middle_" + planar["B_joint"]: B}
    ours = fingertip_force_map(hand, "middle", tau, grid)
    reference = np.array(
        [[np.linalg.norm(inverse_transpose_jacobian_000(0.055, 0.035, a, b) @ tau) for b in B] for a in A]
    )
    assert np.max(np.abs(ours - reference)) < 1e-9
