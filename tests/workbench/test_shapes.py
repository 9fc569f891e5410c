"""Unit meshes and quaternions of the batched nodes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from app.core.rotations import matrices_from_wxyz, wxyz_from_matrices
from app.workbench.shapes import unit_mesh


def test_quaternions_round_trip_and_match_pinocchio(rng) -> None:
    R = np.array([pin.exp3(rng.normal(size=3) * 2.0) for _ in range(500)])
    R = np.concatenate(
        [R, [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]]
    )
    q = wxyz_from_matrices(R)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert np.all(q[:, 0] >= 0.0)
    assert np.allclose(matrices_from_wxyz(q), R, atol=1e-12)
    for Ri, qi in zip(R[:20], q[:20], strict=True):
        x, y, z, w = pin.Quaternion(Ri).coeffs()  # Pinocchio stores x, y, z, w
        assert np.allclose(qi, np.sign(w or 1.0) * np.array([w, x, y, z]), atol=1e-12)


@pytest.mark.parametrize(
    ("kind", "lo", "hi"),
    [
        ("sphere", (-1, -1, -1), (1, 1, 1)),
        ("cylinder", (-1, -1, -0.5), (1, 1, 0.5)),
        ("box", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5)),
        ("cone", (-1, -1, 0), (1, 1, 1)),
    ],
)
def test_unit_meshes_have_their_documented_extent(kind: str, lo, hi) -> None:
    mesh = unit_mesh(kind)
    assert mesh.vertices.dtype == np.float32 and mesh.faces.dtype == np.uint32
    assert np.allclose(mesh.vertices.min(0), lo, atol=1e-6) and np.allclose(mesh.vertices.max(0), hi, atol=1e-6)


def test_unknown_unit_mesh_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match="valid: sphere, cylinder, box, cone"):
        unit_mesh("torus")
