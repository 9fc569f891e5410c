"""Where on an object a hand may approach: points on its surface with their outward normals (object frame).

First the object's principal axes, both ways (the axes of its inertia, else of its hull's vertices): the
point at the object's support height along the axis, on the axis through the centre of mass (the middle of
a box's face, a cylinder's cap or side line, a sphere's pole), normal along the axis. Then points drawn on
the surface by area (trimesh's sampler, seeded), with their faces' normals. Primitives are meshed for this
only (contacts always use the exact coal shape); a mesh object is sampled on its convex hull, the surface
contact detection sees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import trimesh

from app.core.objects import GraspObject

SPHERE_SUBDIVISIONS = 3  # icosphere of 1,280 faces
SECTIONS = 48  # facets round a cylinder or capsule
UPSIDE = 0.25  # weight of a face turned away from gravity, beside 1 + ... for one facing straight down


@dataclass(frozen=True, eq=False)
class SurfacePoints:
    """Approach points on an object's surface, object frame."""

    points: np.ndarray  # (n, 3) m
    normals: np.ndarray  # (n, 3) unit, outward
    axis: np.ndarray  # (n,) bool: a principal-axis point (True) or a surface sample (False)


def surface_mesh(obj: GraspObject) -> trimesh.Trimesh:
    """The object's surface as a mesh, object frame (a mesh object: its convex hull)."""
    if obj.kind == "mesh":
        assert obj.mesh is not None  # GraspObject refuses a mesh object without its mesh
        hull = obj.mesh.convex_hull
    elif obj.kind == "sphere":
        hull = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=obj.size[0])
    elif obj.kind == "cylinder":
        hull = trimesh.creation.cylinder(radius=obj.size[0], height=obj.size[1], sections=SECTIONS)
    elif obj.kind == "capsule":
        hull = trimesh.creation.capsule(height=obj.size[1], radius=obj.size[0], count=[SECTIONS, SECTIONS])
    else:
        hull = trimesh.creation.box(extents=obj.size)
    return cast(trimesh.Trimesh, hull)


def principal_axes(obj: GraspObject, mesh: trimesh.Trimesh) -> np.ndarray:
    """(3, 3) columns: the object's principal axes, object frame (largest moment first)."""
    inertia = obj.inertia_object
    if inertia is None:
        v = mesh.vertices - obj.com_object
        inertia = np.trace(v.T @ v) * np.eye(3) - v.T @ v
    _, vectors = np.linalg.eigh(inertia)
    return np.asarray(vectors[:, ::-1])


def approach_points(
    obj: GraspObject, samples: int, rng: np.random.Generator, down: np.ndarray | None = None
) -> SurfacePoints:
    """The six principal-axis points, then `samples` surface points drawn with `rng`.

    `down` (unit, object frame: the direction of gravity) favours the underside, where a palm carries the
    weight: the axis points come in order of their normal's alignment with `down` (the underside first), and
    faces are drawn with weight area × (UPSIDE + max(0, n · down)). Without it: principal order, by area."""
    mesh = surface_mesh(obj)
    com = obj.com_object
    axes = principal_axes(obj, mesh)
    dirs = np.concatenate([axes.T, -axes.T])  # (6, 3)
    if down is not None:
        dirs = dirs[np.argsort(-(dirs @ down), kind="stable")]
    heights = ((mesh.vertices - com) @ dirs.T).max(axis=0)
    pts = [com + heights[:, None] * dirs]
    nrm = [dirs]
    if samples > 0:
        weight = mesh.area_faces
        if down is not None:
            weight = weight * (UPSIDE + np.maximum(0.0, mesh.face_normals @ down))
        p, faces = trimesh.sample.sample_surface(mesh, samples, face_weight=weight, seed=rng)
        pts.append(np.asarray(p))
        nrm.append(np.asarray(mesh.face_normals[faces]))
    flags = np.zeros(len(dirs) + max(samples, 0), dtype=bool)
    flags[: len(dirs)] = True
    return SurfacePoints(np.concatenate(pts), np.concatenate(nrm), flags)
