"""Approach points (app/synthesis/surface.py): on the surface, outward normals, the underside first under gravity."""

from __future__ import annotations

import numpy as np

from app.core.objects import mesh_object, primitive
from app.synthesis.surface import approach_points
from tests.benchmarks.bench_synthesis import convex_mesh

BOX = (0.06, 0.04, 0.12)


def test_box_axis_points_are_its_face_centres_and_samples_lie_on_its_faces() -> None:
    box = primitive("box", BOX, mass=0.1)
    pts = approach_points(box, 200, np.random.default_rng(0))
    half = np.array(BOX) / 2
    axis = pts.points[pts.axis]
    assert len(axis) == 6
    for p, n in zip(axis, pts.normals[pts.axis], strict=True):  # the middle of the face the normal leaves
        k = int(np.argmax(np.abs(n)))
        assert np.allclose(p, np.sign(n[k]) * half[k] * np.eye(3)[k], atol=1e-12)
    s, n = pts.points[~pts.axis], pts.normals[~pts.axis]
    k = np.argmax(np.abs(n), axis=1)  # each sample on the face its normal leaves
    assert np.allclose(np.abs(s[np.arange(len(s)), k]), half[k], atol=1e-9)
    assert np.all(np.abs(s) <= half + 1e-9)


def test_mesh_samples_lie_on_the_hull_with_outward_normals() -> None:
    obj = mesh_object(convex_mesh(), mass=0.1)
    pts = approach_points(obj, 300, np.random.default_rng(1))
    hull = obj.mesh.convex_hull
    _, dist, _ = hull.nearest.on_surface(pts.points[~pts.axis])
    assert dist.max() < 1e-9
    outward = pts.points[~pts.axis] - obj.com_object
    assert np.all(np.einsum("ij,ij->i", outward, pts.normals[~pts.axis]) > 0)


def test_under_gravity_the_underside_comes_first_and_more_often() -> None:
    box = primitive("box", BOX, mass=0.1)
    down = np.array([0.0, 0.0, -1.0])
    plain = approach_points(box, 2000, np.random.default_rng(2))
    under = approach_points(box, 2000, np.random.default_rng(2), down)
    assert np.allclose(under.normals[0], down)  # the bottom face first
    assert under.normals[5] @ down == -1.0  # the top face last of the six
    share = [np.mean(p.normals[~p.axis] @ down > 0.5) for p in (plain, under)]
    # bottom face area share: 0.06*0.04 / total; weighted 1.25 against 0.25 for the others
    areas = np.array([BOX[1] * BOX[2], BOX[0] * BOX[2], BOX[0] * BOX[1]])
    bottom = areas[2] / (2 * areas.sum())
    expected = 1.25 * bottom / (1.25 * bottom + 0.25 * (1 - bottom))
    assert abs(share[0] - bottom) < 0.03 and abs(share[1] - expected) < 0.04
