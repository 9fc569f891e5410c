"""Default object placement: clear of every link, on the side the fingers close toward.

References: the signed distances of coal (every gap > 0 at the neutral pose), and closing itself (from
neutral, closing reaches the placed object: >= 2 contacts). A flat open hand, whose fingertips' centroid
lies inside its palm, is the case that motivated it; its mirror (fingers flexing toward negative angles)
must be placed on the same physical side.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.core.contact import close_until_contact, detect_contacts, shape_distances
from app.core.hand import load_hand
from app.core.kinematics import kinematics
from app.core.objects import pose_from, primitive
from app.core.placement import CLEARANCE, clear_placement, grasp_centre
from tests.conftest import public_hand
from tests.workbench.tinyhands import urdf_text

RADIUS = 0.02  # m: a 40 mm sphere
PALM_TOP = 0.02  # m


def _box(name: str, size, xyz) -> str:
    g = f'<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry>'
    o = f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/>'
    return (
        f'<link name="{name}"><inertial>{o}<mass value="0.02"/><inertia ixx="2e-6" ixy="0" ixz="0" iyy="2e-6" '
        f'iyz="0" izz="2e-6"/></inertial><visual>{o}{g}</visual><collision>{o}{g}</collision></link>'
    )


def flat_hand(sign: float = 1.0) -> str:
    """A starfish-flat hand: a box palm and three fingers lying in its plane, pointing out at 120°, flexing
    up (+z) for positive angles (sign = −1: for negative angles, limits mirrored)."""
    lo, hi = (-0.2, 1.6) if sign > 0 else (-1.6, 0.2)
    parts = [_box("palm", (0.07, 0.07, PALM_TOP), (0, 0, PALM_TOP / 2))]
    for i in range(3):
        a = 2 * math.pi * i / 3
        axis = f"0 {-sign:g} 0"
        parts += [
            _box(f"f{i}_proximal", (0.045, 0.016, 0.016), (0.0225, 0, 0)),
            _box(f"f{i}_distal", (0.035, 0.016, 0.016), (0.0175, 0, 0)),
            f'<link name="f{i}_tip"/>',
            f'<joint name="f{i}_mcp" type="revolute"><parent link="palm"/><child link="f{i}_proximal"/>'
            f'<origin xyz="{0.035 * math.cos(a):.6f} {0.035 * math.sin(a):.6f} 0.01" rpy="0 0 {a:.6f}"/>'
            f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/></joint>',
            f'<joint name="f{i}_pip" type="revolute"><parent link="f{i}_proximal"/><child link="f{i}_distal"/>'
            f'<origin xyz="0.045 0 0"/><axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>'
            "</joint>",
            f'<joint name="f{i}_tip_joint" type="fixed"><parent link="f{i}_distal"/><child link="f{i}_tip"/>'
            '<origin xyz="0.035 0 0"/></joint>',
        ]
    return '<robot name="flat">' + "".join(parts) + "</robot>"


def sphere():
    return primitive("sphere", (RADIUS,), mass=0.05)


def check_placement(hand) -> np.ndarray:
    """Place a 40 mm sphere; assert it is clear at neutral and that closing from neutral reaches it."""
    p = clear_placement(hand, sphere())
    obj = sphere().with_pose(pose_from(p))
    gaps = [d.distance for d in shape_distances(kinematics(hand, hand.q_neutral), obj)]
    assert min(gaps) >= CLEARANCE - 1e-9 > 0.0
    q = close_until_contact(hand, hand.q_neutral, obj)
    assert len(detect_contacts(kinematics(hand, q), obj)) >= 2, "closing from neutral reaches the object"
    return p


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_flat_hand_gets_its_object_in_front_of_the_palm(sign) -> None:
    hand = load_hand(flat_hand(sign))
    kin = kinematics(hand, hand.q_neutral)
    centre = grasp_centre(kin)
    old = sphere().with_pose(pose_from(centre))  # the old default: the fingertips' centroid
    assert np.allclose(centre, (0, 0, 0.01), atol=1e-6)
    assert min(d.distance for d in shape_distances(kin, old)) < -0.02, "the centroid is inside the palm"
    p = check_placement(hand)
    assert np.allclose(p[:2], 0.0, atol=1e-6)  # moved straight along the palm normal
    assert p[2] == pytest.approx(PALM_TOP + RADIUS + CLEARANCE, abs=6e-4)  # just clear of the palm's top
    obj = sphere().with_pose(pose_from(p))
    q = close_until_contact(hand, hand.q_neutral, obj)
    touching = {c.finger for c in detect_contacts(kinematics(hand, q), obj)}
    assert len(touching) == 3, "every finger curls onto it"


def test_tinyhands_get_a_clear_reachable_object() -> None:
    for fingers in (2, 3):
        check_placement(load_hand(urdf_text(f"tiny{fingers}", fingers)))


@pytest.mark.parametrize(
    ("folder", "urdf"), [("allegro_right", "allegro_hand_right.urdf"), ("leap_right", "leap_hand_right.urdf")]
)
def test_public_hands_get_a_clear_reachable_object(folder, urdf) -> None:
    hand = load_hand(public_hand(folder, urdf))
    kin = kinematics(hand, hand.q_neutral)
    old = sphere().with_pose(pose_from(grasp_centre(kin)))
    assert min(d.distance for d in shape_distances(kin, old)) < 0.0, "the centroid penetrates the fingers"
    check_placement(hand)


def _fingers_touching(hand, obj, p) -> set[str]:
    placed = obj.with_pose(pose_from(p))
    q = close_until_contact(hand, hand.q_neutral, placed)
    return {c.finger for c in detect_contacts(kinematics(hand, q), placed) if c.finger is not None}


def test_the_place_kept_is_one_several_fingers_close_on() -> None:
    """Of the clear places tried, the one kept is grasped by many fingers: tri8's URDF alone (three fingers on a
    circle) closes all three on a 30 mm ball, dhmn5's all five (thumb included)."""
    from app.core.library import get_hand

    ball = primitive("sphere", (0.03,), mass=0.1)
    for hand_id, fingers in (("tri8", 3), ("dhmn5", 5)):
        hand = load_hand(get_hand(hand_id).urdf_path.read_text())  # no hand.toml: no presets, names inferred
        p = clear_placement(hand, ball)
        gaps = shape_distances(kinematics(hand, hand.q_neutral), ball.with_pose(pose_from(p)))
        assert min(d.distance for d in gaps) >= CLEARANCE - 1e-9
        assert len(_fingers_touching(hand, ball, p)) == fingers, hand_id


def test_leap_closes_index_middle_and_thumb_on_its_placed_ball() -> None:
    leap = load_hand(public_hand("leap_right", "leap_hand_right.urdf"))
    ball = primitive("sphere", (0.03,), mass=0.1)
    assert {"index", "middle", "thumb"} <= _fingers_touching(leap, ball, clear_placement(leap, ball))
