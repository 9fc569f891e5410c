"""Contact detection (coal) against closed forms, and closing fingers until contact."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.contact import DEFAULT_BAND, close_until_contact, detect_contacts, shape_distances
from app.core.hand import load_hand
from app.core.kinematics import kinematics
from app.core.objects import pose_from, primitive
from tests.core.urdf_builders import planar_finger

R_LINK = 0.005  # m, collision cylinder radius of the test finger


@pytest.fixture(scope="module")
def finger():
    return load_hand(planar_finger([0.055, 0.035], [0.03, 0.02]))


def sphere(center, radius=0.02):
    return primitive("sphere", (radius,), mass=0.05, pose=pose_from(center))


@pytest.mark.parametrize("height", [0.0255, 0.0260, 0.0248])
def test_contact_against_the_closed_form(finger, height):
    """Sphere above the straight proximal link: gap = height - r_link - r_sphere, normal +y, point below centre."""
    obj = sphere((0.03, height, 0.0))
    contacts = detect_contacts(kinematics(finger, [0.0, 0.0]), obj)
    expected_gap = height - R_LINK - 0.02
    (c,) = [c for c in contacts if c.link == "l0"]
    assert c.gap == pytest.approx(expected_gap, abs=1e-7)
    assert np.allclose(c.normal, [0, 1, 0], atol=1e-5)
    assert np.allclose(c.p_world, [0.03, height - 0.02, 0.0], atol=1e-5)
    assert c.finger == "finger0" and c.phalanx == 0


def test_far_object_has_no_contact(finger):
    assert detect_contacts(kinematics(finger, [0.0, 0.0]), sphere((0.03, 0.2, 0.0))) == []


def test_band_is_settable(finger):
    obj = sphere((0.03, 0.0280, 0.0))  # gap 3 mm
    kin = kinematics(finger, [0.0, 0.0])
    assert detect_contacts(kin, obj) == []
    assert len(detect_contacts(kin, obj, band=0.004)) == 1


def test_hand_pose_moves_the_contacts(finger):
    T = pose_from((0.1, 0.0, 0.0))
    obj = sphere((0.13, 0.0255, 0.0))
    (c,) = [c for c in detect_contacts(kinematics(finger, [0.0, 0.0]), obj, T_world_hand=T) if c.link == "l0"]
    assert c.gap == pytest.approx(0.0005, abs=1e-7)


def test_close_until_contact_touches_without_penetration(finger):
    obj = sphere((0.045, 0.035, 0.0), radius=0.015)
    q = close_until_contact(finger, [0.0, 0.0], obj)
    assert q[0] > 0.1  # the proximal joint moved
    distances = {d.shape.link: d.distance for d in shape_distances(kinematics(finger, q), obj, np.eye(4))}
    assert min(distances.values()) >= 0.0
    for i, link in enumerate(("l0", "l1")):
        at_limit = q[i] >= finger.upper[i] - 1e-12
        assert at_limit or distances[link] <= DEFAULT_BAND or (i == 0 and distances["l1"] <= DEFAULT_BAND)
    assert len(detect_contacts(kinematics(finger, q), obj)) >= 1
