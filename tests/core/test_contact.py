"""Contact detection (coal) against closed forms, and closing fingers until contact."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.contact import ContactScene, close_until_contact, detect_contacts, shape_distances
from app.core.defaults import CONTACT_BAND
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
        assert at_limit or distances[link] <= CONTACT_BAND or (i == 0 and distances["l1"] <= CONTACT_BAND)
    assert len(detect_contacts(kinematics(finger, q), obj)) >= 1


def reference_contacts(kin, obj, T_world_hand, band):
    """Contacts the straightforward way: one coal.distance per hand shape (shape poses composed as
    Pinocchio does, in the hand base frame), one frame per contact, then moved to the world."""
    import coal
    import pinocchio as pin

    from app.core.grasp import Contact, frame_from_normal

    def tf(M):
        return coal.Transform3s(M.rotation.copy(), M.translation.copy())

    M_world_hand = pin.SE3(T_world_hand)
    M_hand_object = M_world_hand.actInv(pin.SE3(obj.T_world_object))
    R, t = T_world_hand[:3, :3], T_world_hand[:3, 3]
    out = []
    for shape, go in zip(kin.hand.collisions, kin.hand.geometry_model.geometryObjects, strict=True):
        M_hand_shape = kin.data.oMi[go.parentJoint] * go.placement
        result = coal.DistanceResult()
        d = coal.distance(
            shape.geometry, tf(M_hand_shape), obj.geometry, tf(M_hand_object), coal.DistanceRequest(), result
        )
        if d > band:
            continue
        p1, p2 = result.getNearestPoint1(), result.getNearestPoint2()
        apart = d > 0 and np.linalg.norm(p2 - p1) > 1e-12
        n = (p2 - p1) / np.linalg.norm(p2 - p1) if apart else result.normal
        n = R @ (n / np.linalg.norm(n))
        labels = dict(link=shape.link, finger=shape.finger, phalanx=shape.phalanx, gap=d)
        out.append(Contact(R @ p2 + t, frame_from_normal(n), **labels))
    return out


@pytest.mark.parametrize("kind", ["primitive", "mesh"])
def test_fast_path_equals_a_per_pair_coal_reference(kind):
    """The batched detector (all pairs in C++, frames in one batch) against one coal.distance per shape,
    on dhmn5 at several configurations, a hand pose that is not the identity and a band wide enough
    to include touching, penetrating and distant shapes.

    A fresh scene per call: Pinocchio warm-starts coal's support search from the previous call (the
    request's cached guess), which moves non-unique witness points (flat faces) between calls."""
    import trimesh

    from app.core.library import get_hand
    from app.core.objects import mesh_object

    hand = get_hand("dhmn5")
    pose = pose_from((0.04, 0.0, 0.12), (0.707106781187, 0.707106781187, 0.0, 0.0))
    obj = (
        primitive("cylinder", (0.032, 0.196), mass=0.03, pose=pose)
        if kind == "primitive"
        else mesh_object(trimesh.creation.uv_sphere(radius=0.035, count=[22, 24]), mass=0.05, pose=pose)
    )
    rng = np.random.default_rng(3)
    T_hand = pose_from((0.01, -0.02, 0.03), (0.9238795325, 0.0, 0.3826834324, 0.0))
    for k in range(4):
        q = hand.lower + rng.uniform(0.0, 1.0, hand.n_act) * (hand.upper - hand.lower)
        kin = kinematics(hand, q)
        for T in (np.eye(4), T_hand):
            band = 0.02
            fast = detect_contacts(kin, obj, T_world_hand=T, band=band, scene=ContactScene(hand, obj.geometry))
            ref = reference_contacts(kin, obj, T, band)
            assert [(c.link, c.finger, c.phalanx) for c in fast] == [(c.link, c.finger, c.phalanx) for c in ref]
            assert k > 0 or len(fast) > 0
            for a, b in zip(fast, ref, strict=True):
                assert a.gap == b.gap
                np.testing.assert_allclose(a.p_world, b.p_world, rtol=0, atol=1e-15)
                np.testing.assert_allclose(a.R_world_contact, b.R_world_contact, rtol=0, atol=1e-15)


def test_batched_frames_are_the_single_frames():
    from app.core.grasp import frame_from_normal, frames_from_normals

    rng = np.random.default_rng(0)
    Z = rng.normal(size=(50, 3))
    ties = [[0, 0, 1], [1, 1, 0], [-1, 1, 1], [0, -1, 0], [1, 1, 1], [0.6, -0.8, 0.0]]
    Z = np.vstack([Z, ties])
    Z /= np.linalg.norm(Z, axis=1, keepdims=True)
    R = frames_from_normals(Z)
    for z, batched in zip(Z, R, strict=True):
        assert np.array_equal(batched, frame_from_normal(z))
    assert frames_from_normals(np.zeros((0, 3))).shape == (0, 3, 3)


class FakeResult:
    """A coal DistanceResult stand-in that counts how often its witness point on the hand is read."""

    def __init__(self, p1, p2, normal):
        self.p1, self.p2, self._normal, self.reads = np.array(p1, float), np.array(p2, float), normal, 0

    def getNearestPoint1(self):  # noqa: N802 (coal's name)
        self.reads += 1
        return self.p1.copy()

    def getNearestPoint2(self):  # noqa: N802
        return self.p2.copy()

    @property
    def normal(self):
        return np.array(self._normal, float)


def test_witness_normals_in_every_case():
    from app.core.contact import witness_normals

    cases = [  # (distance, p_hand, p_object, coal normal) -> expected normal
        (0.01, [0, 0, 0], [0, 0, 0.01], [9, 9, 9], [0, 0, 1]),  # apart: along the witness points
        (1e-13, [1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0]),  # apart by < 1e-12 m: coal's normal
        (-0.001, [0, 0, 0.001], [0, 0, 0], [0, 0, -2], [0, 0, -1]),  # penetrating: coal's normal, unit
        (0.0, [0, 0, 0.5], [0, 0, 0.5], [0, 0, 0], [0, 0, -1]),  # touching, no normal: to the object's origin
    ]
    results = [FakeResult(p1, p2, n) for _, p1, p2, n, _ in cases]
    common = [results[0], results[2]]  # apart, penetrating: the hand's point is read only where apart
    d, P1, P2, N = witness_normals(common, [cases[0][0], cases[2][0]], np.zeros(3), hand_points=False)
    assert P1 is None and [r.reads for r in common] == [1, 0]
    d, P1, P2, N = witness_normals(results, [c[0] for c in cases], np.zeros(3), hand_points=False)
    np.testing.assert_allclose(N, [c[4] for c in cases], atol=1e-15)
    np.testing.assert_array_equal(P2, [c[2] for c in cases])
    d, P1, P2, N = witness_normals(results, [c[0] for c in cases], np.zeros(3))
    np.testing.assert_array_equal(P1, [c[1] for c in cases])
    empty = witness_normals([], [], np.zeros(3))
    assert empty[0].shape == (0,) and empty[1].shape == empty[2].shape == empty[3].shape == (0, 3)
