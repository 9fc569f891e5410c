"""Closing a coupled gripper: one actuator drives both jaws and their linkages, so it must stop when ANY
shape it moves touches (GraspIt!'s rule), never drive the pads through the object.

The reference is the gripper's closed form (tests/core/gripper.py): the pads stay parallel and move
symmetrically, so a sphere centred between them is touched by both at sin θ = (X − reach − r) / L, and a
sphere off-centre by dx is touched by the nearer pad while the other stays 2|dx| further away.
"""

from __future__ import annotations

import itertools

import pytest

from app.core.closing import closing_directions
from app.core.contact import close_until_contact, detect_contacts, moved_shapes, shape_distances
from app.core.defaults import CONTACT_BAND
from app.core.hand import load_hand
from app.core.kinematics import kinematics
from app.core.objects import pose_from, primitive
from tests.core.gripper import gripper_urdf, pad_z_range, touch_angle

RADIUS = 0.02  # m: a 40 mm sphere
CENTRED = [(0.0, y, z) for y, z in itertools.product((-0.01, -0.005, 0.0, 0.005, 0.01), (0.11, 0.12, 0.13))]
OFF_CENTRE = [(x, 0.0, z) for x, z in itertools.product((-0.006, -0.003, 0.003, 0.006), (0.115, 0.125))]
OFF_CENTRE += [(-0.0045, 0.005, 0.12), (0.0045, 0.005, 0.12)]
PADS = ("left_inner_finger_pad", "right_inner_finger_pad")


@pytest.fixture(scope="module")
def gripper():
    return load_hand(gripper_urdf())


def close_on(gripper, centre):
    obj = primitive("sphere", (RADIUS,), mass=0.05, pose=pose_from(centre))
    q = close_until_contact(gripper, gripper.q_neutral, obj)
    gaps = {d.shape.link: d.distance for d in shape_distances(kinematics(gripper, q), obj)}
    return obj, q, gaps


def test_the_model_is_one_motor_and_five_mimic_joints(gripper) -> None:
    assert gripper.actuated_names == ("finger_joint",) and gripper.n_joints == 6
    # four branches, two jaws: each inner knuckle (one joint, the same motor) joins the jaw beside it
    assert len(gripper.fingers) == 2 and all(len(f.linkage_links) == 1 for f in gripper.fingers)
    moving = [k for k, c in enumerate(gripper.collisions) if c.link != "base"]
    assert moved_shapes(gripper, 0) == moving  # the one motor moves every shape but the base's
    ((direction, evidence),) = [(d.direction, d.evidence) for d in closing_directions(gripper)]
    assert (direction, evidence) == (1, "geometry")


def test_the_sphere_centred_between_the_jaws_is_touched_by_both_pads_unpenetrated(gripper) -> None:
    for centre in CENTRED:
        obj, q, gaps = close_on(gripper, centre)
        assert min(gaps.values()) >= 0.0, (centre, gaps)
        assert touch_angle(RADIUS + CONTACT_BAND) - 1e-9 <= q[0] <= touch_angle(RADIUS) + 1e-9, centre
        lo, hi = pad_z_range(q[0])
        assert lo < centre[2] < hi, "the placement is reachable: its equator is on the pads"
        for pad in PADS:
            assert 0.0 <= gaps[pad] <= CONTACT_BAND, (centre, pad, gaps[pad])
        assert gaps[PADS[0]] == pytest.approx(gaps[PADS[1]], abs=1e-9)  # mirror symmetry
        touching = {c.link for c in detect_contacts(kinematics(gripper, q), obj)}
        assert touching == set(PADS)


def test_off_centre_the_nearer_pad_stops_the_motor(gripper) -> None:
    for centre in OFF_CENTRE:
        _, q, gaps = close_on(gripper, centre)
        assert min(gaps.values()) >= 0.0, (centre, gaps)
        dx = centre[0]
        near, far = (PADS[1], PADS[0]) if dx > 0 else PADS
        assert 0.0 <= gaps[near] <= CONTACT_BAND, (centre, gaps)
        assert gaps[far] == pytest.approx(gaps[near] + 2 * abs(dx), abs=1e-6)
        assert touch_angle(RADIUS + CONTACT_BAND, dx) - 1e-9 <= q[0] <= touch_angle(RADIUS, dx) + 1e-9


def test_25_placements_none_penetrates(gripper) -> None:
    """The tracker's count: 25 placements between the jaws, the smallest signed distance of every hand shape
    to the sphere after closing is >= -band in every one (before the fix: pads 15-21 mm inside)."""
    placements = CENTRED + OFF_CENTRE
    assert len(placements) == 25
    worst = min(min(close_on(gripper, c)[2].values()) for c in placements)
    assert worst >= -CONTACT_BAND
