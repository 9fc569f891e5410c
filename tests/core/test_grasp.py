"""Grasp statics: contact frames, grasp matrix against direct sums, hand Jacobian by virtual work, cones."""

import math

import numpy as np
import pytest

from app.core.errors import InvalidInputError
from app.core.grasp import (
    Contact,
    cone_edges,
    cone_half_angle,
    cone_margin,
    contact_from_normal,
    grasp_matrix,
    hand_jacobian,
)


def _random_contacts(rng, m):
    return [contact_from_normal(rng.normal(size=3) * 0.03, rng.normal(size=3)) for _ in range(m)]


def test_contact_frame_is_right_handed_and_deterministic():
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = rng.normal(size=3)
        c = contact_from_normal([0.1, 0, 0], n, finger="index", phalanx=2, gap=-1e-3)
        R = c.R_world_contact
        assert np.allclose(R.T @ R, np.eye(3)) and math.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(c.normal, n / np.linalg.norm(n))
        assert np.array_equal(R, contact_from_normal([0.1, 0, 0], n).R_world_contact)
    assert c.finger == "index" and c.phalanx == 2 and c.gap == -1e-3
    hinted = contact_from_normal([0, 0, 0], [0, 0, 1], tangent_hint=[1, 1, 5])
    assert np.allclose(hinted.R_world_contact[:, 0], [math.sqrt(0.5), math.sqrt(0.5), 0])


def test_the_default_tangents_are_document_000s_frames_on_its_great_circle():
    """Document 000's contacts at 30, 150, 270 deg: x = the counter-clockwise in-plane tangent, y = -world z
    (the frames in which its printed forces hold), built here from the angle, not from the rule."""
    for deg in (30.0, 150.0, 270.0):
        a = math.radians(deg)
        p = 0.03 * np.array([math.cos(a), math.sin(a), 0.0])
        R = contact_from_normal(p, -p).R_world_contact
        assert np.allclose(R[:, 0], [-math.sin(a), math.cos(a), 0.0], atol=1e-15)
        assert np.allclose(R[:, 1], [0.0, 0.0, -1.0], atol=1e-15)


def test_the_default_tangents_are_horizontal_and_downward_for_normals_near_horizontal():
    """Whenever world z is the axis least aligned with the normal, x is horizontal and y = -z projected."""
    rng = np.random.default_rng(3)
    seen = 0
    for n in rng.normal(size=(200, 3)):
        n /= np.linalg.norm(n)
        if abs(n[2]) > min(abs(n[0]), abs(n[1])):
            continue
        seen += 1
        R = contact_from_normal([0, 0, 0], n).R_world_contact
        down = np.array([0.0, 0.0, -1.0]) - (-n[2]) * n  # -z projected on the tangent plane
        assert abs(R[2, 0]) < 1e-15 and np.allclose(R[:, 1], down / np.linalg.norm(down), atol=1e-12)
    assert seen > 30


def test_contact_rejects_bad_input():
    with pytest.raises(InvalidInputError, match="non-zero"):
        contact_from_normal([0, 0, 0], [0, 0, 0])
    with pytest.raises(InvalidInputError, match="parallel"):
        contact_from_normal([0, 0, 0], [0, 0, 1], tangent_hint=[0, 0, 2])
    with pytest.raises(InvalidInputError, match="right-handed"):
        Contact([0, 0, 0], np.diag([1.0, 1.0, -1.0]))


@pytest.mark.parametrize("model", ["point", "soft"])
def test_grasp_matrix_equals_direct_force_and_moment_sums(model):
    rng = np.random.default_rng(1)
    contacts, ref = _random_contacts(rng, 4), rng.normal(size=3)
    k = 3 if model == "point" else 4
    f = rng.normal(size=(4, k))
    force, moment = np.zeros(3), np.zeros(3)
    for c, fi in zip(contacts, f, strict=True):
        fw = c.R_world_contact @ fi[:3]
        force += fw
        moment += np.cross(c.p_world - ref, fw) + (fi[3] * c.normal if k == 4 else 0)
    G = grasp_matrix(contacts, ref, model)
    assert G.shape == (6, k * 4)
    assert np.allclose(G @ f.reshape(-1), np.concatenate([force, moment]), atol=1e-14)


def test_grasp_matrix_rejects_unknown_model():
    with pytest.raises(InvalidInputError, match="valid: point, soft"):
        grasp_matrix([], np.zeros(3), "rigid")


def test_hand_jacobian_satisfies_virtual_work():
    rng = np.random.default_rng(2)
    contacts = _random_contacts(rng, 3)
    J_points = [rng.normal(size=(3, 7)) for _ in contacts]
    J_ang = [rng.normal(size=(3, 7)) for _ in contacts]
    f = rng.normal(size=(3, 4))
    J_h = hand_jacobian(contacts, J_points)
    tau = sum(J.T @ (c.R_world_contact @ fi[:3]) for c, J, fi in zip(contacts, J_points, f, strict=True))
    assert J_h.shape == (9, 7) and np.allclose(J_h.T @ f[:, :3].reshape(-1), tau)
    J_soft = hand_jacobian(contacts, J_points, J_ang)
    tau += sum(Jw.T @ (fi[3] * c.normal) for c, Jw, fi in zip(contacts, J_ang, f, strict=True))
    assert J_soft.shape == (12, 7) and np.allclose(J_soft.T @ f.reshape(-1), tau)
    with pytest.raises(InvalidInputError, match="one \\(3, n\\) Jacobian per contact"):
        hand_jacobian(contacts, J_points[:2])


def test_cone_margin_half_angle_and_edges():
    mu, lam = 0.3, 1.2
    alpha = cone_half_angle(mu, lam)
    assert math.isclose(alpha, math.atan(0.25))
    on_boundary = [math.sin(alpha) * math.cos(1.0), math.sin(alpha) * math.sin(1.0), math.cos(alpha)]
    assert abs(cone_margin([on_boundary], mu, lam)[0]) < 1e-15
    assert math.isclose(cone_margin([[0.3, 0.4, 10.0]], mu, lam)[0], 0.25 * 10 - 0.5)
    edges = cone_edges(mu, 6, lam)
    assert edges.shape == (6, 3) and np.allclose(cone_margin(edges, mu, lam), 0, atol=1e-15)
    soft = cone_margin([[0.3, 0.4, 10.0, 0.01]], mu, lam, torsion_mu=0.005)
    assert math.isclose(soft[0], 2.5 - math.hypot(0.5, 0.3 * 0.01 / 0.005))
    with pytest.raises(InvalidInputError, match="λ must be >= 1"):
        cone_margin([[0, 0, 1]], mu, 0.5)
