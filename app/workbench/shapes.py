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
