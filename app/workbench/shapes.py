"""Unit meshes and batched transforms for the scene: what every batched node is made of.

Each batched node draws one unit mesh many times, one instance per (position, wxyz, per-axis scale):
- sphere: radius 1 about the origin;
- cylinder: radius 1, length 1 along z, centred (URDF's convention);
- box: edges 1, centred;
- cone: apex at the origin, axis +z, height 1, base radius 1 (a friction cone scaled to
  (h tan a, h tan a, h) has half-angle a and height h).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import trimesh


@dataclass(frozen=True)
class UnitMesh:
    vertices: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3) uint32


def _unit(mesh: trimesh.Trimesh) -> UnitMesh:
    return UnitMesh(np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.uint32))


@cache
def unit_mesh(kind: str) -> UnitMesh:
    """The unit mesh of `kind` (sphere, cylinder, box, cone), built once."""
    if kind == "sphere":
        return _unit(trimesh.creation.icosphere(subdivisions=2, radius=1.0))
    if kind == "cylinder":
        return _unit(trimesh.creation.cylinder(radius=1.0, height=1.0, sections=24))
    if kind == "box":
        return _unit(trimesh.creation.box(extents=(1.0, 1.0, 1.0)))
    if kind == "cone":
        cone = trimesh.creation.cone(radius=1.0, height=1.0, sections=24)  # base at z = 0, apex at z = 1
        flip = np.diag([1.0, 1.0, -1.0, 1.0])
        flip[2, 3] = 1.0  # z -> 1 - z: apex at z = 0, base at z = 1
        cone.apply_transform(flip)  # trimesh re-orients the faces of a mirroring transform itself
        return _unit(cone)
    raise ValueError(f"unknown unit mesh {kind!r}; valid: sphere, cylinder, box, cone")


def wxyz_from_matrices(R: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions (w, x, y, z) of (n, 3, 3) rotation matrices (Shepperd's method, vectorised)."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    trace = m00 + m11 + m22
    q = np.empty((len(R), 4))
    # Four candidate formulas; per matrix take the one with the largest (most stable) divisor.
    cand = np.stack([trace, m00, m11, m22], axis=1)
    pick = np.argmax(cand, axis=1)
    for k in range(4):
        sel = pick == k
        if not np.any(sel):
            continue
        r = R[sel]
        if k == 0:
            s = 2.0 * np.sqrt(np.maximum(1.0 + trace[sel], 1e-300))
            q[sel] = np.column_stack([0.25 * s, (r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                                      (r[:, 1, 0] - r[:, 0, 1]) / s])
        elif k == 1:
            s = 2.0 * np.sqrt(np.maximum(1.0 + m00[sel] - m11[sel] - m22[sel], 1e-300))
            q[sel] = np.column_stack([(r[:, 2, 1] - r[:, 1, 2]) / s, 0.25 * s, (r[:, 0, 1] + r[:, 1, 0]) / s,
                                      (r[:, 0, 2] + r[:, 2, 0]) / s])
        elif k == 2:
            s = 2.0 * np.sqrt(np.maximum(1.0 + m11[sel] - m00[sel] - m22[sel], 1e-300))
            q[sel] = np.column_stack([(r[:, 0, 2] - r[:, 2, 0]) / s, (r[:, 0, 1] + r[:, 1, 0]) / s, 0.25 * s,
                                      (r[:, 1, 2] + r[:, 2, 1]) / s])
        else:
            s = 2.0 * np.sqrt(np.maximum(1.0 + m22[sel] - m00[sel] - m11[sel], 1e-300))
            q[sel] = np.column_stack([(r[:, 1, 0] - r[:, 0, 1]) / s, (r[:, 0, 2] + r[:, 2, 0]) / s,
                                      (r[:, 1, 2] + r[:, 2, 1]) / s, 0.25 * s])
    q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)  # one sign convention: w >= 0
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def matrices_from_wxyz(wxyz: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotation matrices of (n, 4) quaternions (w, x, y, z); the inverse of `wxyz_from_matrices`."""
    q = np.asarray(wxyz, dtype=float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1),
        ],
        axis=1,
    )
