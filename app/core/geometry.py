"""Collision geometry: coal shapes for primitives and convex hulls of meshes.

Meshes become `coal.Convex` hulls, never per-triangle BVHs: a BVH gives no usable penetration
depth (and OBB BVHs no distance at all), while a convex hull gives a true signed distance.
"""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import trimesh

from app.core.errors import MeshError

MAX_HULL_POINTS = 20_000


def primitive(kind: str, size: tuple[float, ...]) -> coal.CollisionGeometry:
    """A coal primitive; cylinders and capsules along their local z axis (as in URDF)."""
    makers = {"box": coal.Box, "cylinder": coal.Cylinder, "capsule": coal.Capsule, "sphere": coal.Sphere}
    if kind not in makers:
        raise MeshError(f"unknown primitive '{kind}'; valid: {', '.join(makers)}")
    return with_bounds(makers[kind](*size))


def with_bounds(geometry: coal.CollisionGeometry) -> coal.CollisionGeometry:
    """The geometry with its local bounding box computed (contact culling reads aabb_radius)."""
    geometry.computeLocalAABB()
    return geometry


def bounding_radius(geometry: coal.CollisionGeometry) -> float:
    """Radius (m) of a sphere about the geometry's own origin that contains it."""
    if geometry.aabb_radius < 0:
        geometry.computeLocalAABB()
    return float(geometry.aabb_radius + np.linalg.norm(geometry.aabb_center))


def convex_hull(vertices: np.ndarray) -> coal.ConvexBase:
    """The convex hull of a point set as a coal convex shape (signed distance works on it)."""
    points = np.asarray(vertices, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise MeshError(f"a convex hull needs at least 4 points in 3-D, got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise MeshError("mesh vertices contain NaN or inf")
    try:
        hull = trimesh.convex.convex_hull(points)
    except Exception as exc:  # qhull: flat or degenerate point sets
        raise MeshError(f"mesh has no 3-D convex hull (flat or degenerate): {exc}") from None
    if not hull.volume > 0.0 or len(hull.vertices) > MAX_HULL_POINTS:
        raise MeshError(f"mesh convex hull is degenerate (volume {hull.volume:.3g} m^3, {len(hull.vertices)} points)")
    vec = coal.StdVec_Vec3s()
    vec.extend(list(np.asarray(hull.vertices, dtype=float)))
    triangles = coal.StdVec_Triangle()
    triangles.extend([coal.Triangle(int(a), int(b), int(c)) for a, b, c in hull.faces])
    return with_bounds(coal.Convex(vec, triangles))


def load_mesh_file(path: Path, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> trimesh.Trimesh:
    """Read a mesh file (STL, OBJ, PLY, GLB, DAE ...) into one triangle mesh, scaled."""
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:
        reason = str(exc).replace(str(path.parent), "")  # the message names the file, never a server folder
        raise MeshError(f"cannot read mesh '{path.name}': {reason}", field=str(path.name)) from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(f"'{path.name}' contains no triangles", field=str(path.name))
    loaded.apply_scale(np.asarray(scale, dtype=float))
    return loaded
