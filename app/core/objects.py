"""Graspable objects: primitives, meshes and named presets, with pose, mass, friction and coal geometry.

Frames: `T_world_object` places the object frame in the world. Primitives are centred on the object
origin (cylinders and capsules along the object z axis); a mesh keeps the coordinates of its file
(after scaling), so its centre of mass need not be the origin. All lengths m, masses kg.

Collision geometry is what contact detection (`contact.py`) queries with coal: `coal.Sphere`,
`coal.Cylinder`, `coal.Box`, `coal.Capsule`, and for meshes a `coal.Convex` of the trimesh convex
hull. A per-triangle BVH is deliberately not used: its penetration depth is not a signed distance.
"""

from __future__ import annotations

import copy
import io
import json
import math
import re
import struct
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import cast

import coal
import numpy as np
import numpy.typing as npt
import trimesh

from app.core import defaults
from app.core.errors import InvalidInputError, MeshError, ObjectNotFoundError
from app.core.geometry import convex_hull
from app.core.geometry import primitive as primitive_geometry
from app.core.rotations import matrices_from_wxyz

KINDS = ("sphere", "cylinder", "box", "capsule", "mesh")
MESH_FORMATS = ("stl", "obj", "ply", "glb")
DEFAULT_MAX_FACES = 200_000

SIZE_DOC = {
    "sphere": "(radius,)",
    "cylinder": "(radius, length) along object z",
    "box": "(x, y, z) full edge lengths",
    "capsule": "(radius, length of the cylindrical part) along object z",
    "mesh": "axis-aligned bounding-box extents of the (scaled) mesh, derived",
}


@dataclass(frozen=True, eq=False)
class GraspObject:
    """An object to grasp, immutable; `with_pose` returns a moved copy."""

    kind: str
    """One of KINDS."""
    size: tuple[float, ...]
    """Dimensions in m, per kind: see SIZE_DOC."""
    T_world_object: np.ndarray
    """(4, 4) homogeneous pose of the object frame in the world."""
    mass: float
    """kg."""
    mu: float
    """Coulomb friction coefficient between hand and object (dimensionless, >= 0)."""
    name: str = ""
    """Preset name or file name; informative only."""
    provenance: str = ""
    """Where the numbers come from (document, assumption)."""
    mesh: trimesh.Trimesh | None = field(default=None, repr=False)
    """The mesh in object coordinates (m) for kind 'mesh', else None."""
    geometry: coal.CollisionGeometry = field(init=False, repr=False)
    """coal collision geometry in the object frame (built once)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "T_world_object", _checked_pose(self.T_world_object))
        _check_positive(self.mass, "mass")
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise InvalidInputError(f"friction coefficient μ must be finite and >= 0, got {self.mu}", field="mu")
        object.__setattr__(self, "geometry", _coal_geometry(self.kind, self.size, self.mesh))

    @property
    def volume(self) -> float | None:
        """m^3; None for a mesh that is not watertight."""
        return _volume(self.kind, self.size, self.mesh)

    @property
    def com_object(self) -> np.ndarray:
        """(3,) m, centre of mass in the object frame (uniform density; hull centroid for open meshes)."""
        if self.kind != "mesh":
            return np.zeros(3)
        assert self.mesh is not None  # _coal_geometry refuses a 'mesh' object without its mesh
        source = self.mesh if self.mesh.is_watertight else self.mesh.convex_hull
        return np.asarray(source.center_mass, dtype=float)

    @property
    def com_world(self) -> np.ndarray:
        """(3,) m, centre of mass in the world frame."""
        return cast(np.ndarray, self.T_world_object[:3, :3] @ self.com_object + self.T_world_object[:3, 3])

    @property
    def inertia_object(self) -> np.ndarray | None:
        """(3, 3) kg m^2 about the centre of mass, object axes, uniform density; None if not computable."""
        return _inertia(self.kind, self.size, self.mass, self.mesh)

    @property
    def characteristic_length(self) -> float:
        """m, the largest distance from the centre of mass to the surface (torque scale for quality)."""
        r, *rest = self.size
        if self.kind == "sphere":
            return r
        if self.kind == "cylinder":
            return math.hypot(r, rest[0] / 2)
        if self.kind == "capsule":
            return r + rest[0] / 2
        if self.kind == "box":
            return 0.5 * math.sqrt(sum(s * s for s in self.size))
        assert self.mesh is not None  # _coal_geometry refuses a 'mesh' object without its mesh
        return float(np.max(np.linalg.norm(self.mesh.vertices - self.com_object, axis=1)))

    def with_pose(self, T_world_object: np.ndarray) -> GraspObject:
        """A copy placed at another pose (shares the collision geometry: nothing is rebuilt)."""
        moved = copy.copy(self)
        object.__setattr__(moved, "T_world_object", _checked_pose(T_world_object))
        return moved

    def coal_transform(self) -> coal.Transform3s:
        """The pose as a coal transform, for coal.distance / coal.collide."""
        return coal.Transform3s(self.T_world_object[:3, :3].copy(), self.T_world_object[:3, 3].copy())


# --- poses -----------------------------------------------------------------------------------------


def pose_from(position: npt.ArrayLike = (0.0, 0.0, 0.0), quat_wxyz: npt.ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """(4, 4) pose from a position (3,) m and a unit quaternion (w, x, y, z)."""
    p = _finite_vector(position, 3, "position")
    q = _finite_vector(quat_wxyz, 4, "quat_wxyz")
    norm = np.linalg.norm(q)
    if abs(norm - 1.0) > 1e-6:
        raise InvalidInputError(f"quaternion (w, x, y, z) must have unit norm, got norm {norm:.6g}", field="quat_wxyz")
    R = matrices_from_wxyz(q)[0]
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _checked_pose(T: npt.ArrayLike) -> np.ndarray:
    T = np.array(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidInputError(f"T_world_object must be a finite 4x4 matrix, got shape {T.shape}", field="pose")
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0 or np.any(T[3] != (0, 0, 0, 1)):
        raise InvalidInputError("T_world_object must be a rigid transform (rotation, last row 0 0 0 1)", field="pose")
    T.setflags(write=False)
    return T


def _finite_vector(v: npt.ArrayLike, n: int, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} must be {n} finite numbers, got {v!r}", field=name)
    return a


def _check_positive(x: float, name: str) -> None:
    if not (isinstance(x, int | float) and math.isfinite(x) and x > 0):
        raise InvalidInputError(f"{name} must be a finite number > 0, got {x!r}", field=name)


# --- constructors --------------------------------------------------------------------------------


def primitive(
    kind: str,
    size: npt.ArrayLike,
    *,
    mass: float | None = None,
    density: float | None = None,
    mu: float = defaults.MU,
    pose: np.ndarray | None = None,
    name: str = "",
    provenance: str = "",
) -> GraspObject:
    """A sphere, cylinder, box or capsule; give exactly one of mass (kg) or density (kg/m^3)."""
    if kind not in KINDS[:-1]:
        raise InvalidInputError(f"unknown primitive kind {kind!r}; valid: {', '.join(KINDS[:-1])}", field="kind")
    n = {"sphere": 1, "cylinder": 2, "box": 3, "capsule": 2}[kind]
    dims = tuple(float(s) for s in np.asarray(size, dtype=float).reshape(-1))
    if len(dims) != n:
        raise InvalidInputError(f"{kind} size must be {SIZE_DOC[kind]}, got {size!r}", field="size")
    for s in dims:
        _check_positive(s, f"{kind} size")
    mass = _mass_from(mass, density, _volume(kind, dims, None))
    T = np.eye(4) if pose is None else pose
    return GraspObject(kind, dims, T, mass, mu, name=name or kind, provenance=provenance)


def mesh_object(
    mesh: trimesh.Trimesh,
    *,
    mass: float | None = None,
    density: float | None = None,
    mu: float = defaults.MU,
    pose: np.ndarray | None = None,
    name: str = "mesh",
    provenance: str = "",
) -> GraspObject:
    """An object from a mesh (m, object coordinates). Density needs a watertight mesh."""
    if density is not None and not mesh.is_watertight:
        raise MeshError(
            f"mesh {name!r} is not watertight, so it has no volume to turn a density into a mass; "
            "give the mass instead or repair the mesh",
            field="density",
        )
    volume = float(mesh.volume) if mesh.is_watertight else None
    mass = _mass_from(mass, density, volume)
    size = tuple(float(e) for e in mesh.extents)
    T = np.eye(4) if pose is None else pose
    return GraspObject("mesh", size, T, mass, mu, name=name, provenance=provenance, mesh=mesh)


def _mass_from(mass: float | None, density: float | None, volume: float | None) -> float:
    if (mass is None) == (density is None):
        raise InvalidInputError("give exactly one of mass (kg) or density (kg/m^3)", field="mass")
    if mass is not None:
        _check_positive(mass, "mass")
        return float(mass)
    assert density is not None  # exactly one of the two, checked above
    _check_positive(density, "density")
    if volume is None:
        raise InvalidInputError("no volume to turn a density into a mass; give the mass instead", field="density")
    return float(density) * volume


# --- mesh loading --------------------------------------------------------------------------------


def load_mesh(
    data: bytes | str | Path,
    filename: str | None = None,
    *,
    scale: float = 1.0,
    max_faces: int = DEFAULT_MAX_FACES,
) -> trimesh.Trimesh:
    """Read an STL, OBJ, PLY or GLB (a scene is merged into one mesh), multiplied by `scale` (to m)."""
    _check_positive(scale, "scale")
    if isinstance(data, str | Path):
        path = Path(data)
        filename = filename or path.name
        try:
            data = path.read_bytes()
        except OSError as e:
            raise MeshError(f"cannot read mesh file {str(path)!r}: {e.strerror}", field="file") from e
    filename = filename or ""
    ext = Path(filename).suffix.lower().lstrip(".")
    if ext not in MESH_FORMATS:
        raise MeshError(f"unsupported mesh format {ext or '(none)'!r}; valid: {', '.join(MESH_FORMATS)}", field="file")
    counted = header_counts(data, ext)
    if counted is not None and counted[0] > max_faces:
        raise MeshError(
            f"{filename!r} declares {counted[0]} faces, more than the cap of {max_faces} (read before parsing)",
            field="file",
        )
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=ext, force=None)
    except Exception as e:  # trimesh raises many types on garbage input
        raise MeshError(f"{filename!r} is not a readable {ext.upper()} mesh: {e}", field="file") from e
    mesh = _as_single_mesh(loaded, filename)
    if len(mesh.faces) > max_faces:
        raise MeshError(f"{filename!r} has {len(mesh.faces)} faces, more than the cap of {max_faces}", field="file")
    mesh = mesh.copy()
    mesh.apply_scale(scale)
    _check_mesh_geometry(mesh, filename)
    return mesh


def header_counts(data: bytes, ext: str) -> tuple[int, int] | None:
    """(faces, vertices) a mesh file declares, read cheaply before any parser sees it; None when the format
    (or a malformed file) does not say. Binary STL: the uint32 at byte 80; ASCII STL: its `facet normal`s;
    PLY: the header's `element face N` / `element vertex N`; OBJ: its `f` / `v` lines (a polygon counted
    as one face); GLB: the accessor counts of every mesh a node places (instances counted each time)."""
    ext = ext.lower().lstrip(".")
    try:
        if ext == "stl":
            return _stl_counts(data)
        if ext == "ply":
            return _ply_counts(data)
        if ext == "obj":
            return _line_count(data, b"f"), _line_count(data, b"v")
        if ext == "glb":
            return _glb_counts(data)
    except (ValueError, KeyError, TypeError, IndexError, struct.error, AttributeError):
        return None
    return None


def _line_count(data: bytes, keyword: bytes) -> int:
    """Lines of `data` that start with `keyword` and a blank (bytes.count: ~1 ms a MB; an indented line is
    not counted, which only lets the sandbox's limits, not this cap, stop a file that lies that way)."""
    return sum(data.count(b"\n" + keyword + blank) + data.startswith(keyword + blank) for blank in (b" ", b"\t"))


def _stl_counts(data: bytes) -> tuple[int, int] | None:
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * n or not data[:5].lower().startswith(b"solid"):
            return n, 3 * n
    n = data.count(b"facet normal")  # ASCII STL: one per triangle (indented, so not a line count)
    return (n, 3 * n) if n else None


def _ply_counts(data: bytes) -> tuple[int, int] | None:
    end = data.find(b"end_header", 0, 1 << 16)
    if not data.startswith(b"ply") or end < 0:
        return None
    header = data[:end].decode("ascii", "replace")
    counts = dict(re.findall(r"(?m)^element\s+(\w+)\s+(\d+)", header))
    return int(counts.get("face", 0)), int(counts.get("vertex", 0))


def _glb_counts(data: bytes) -> tuple[int, int] | None:
    if data[:4] != b"glTF" or len(data) < 20:
        return None
    length, kind = struct.unpack_from("<II", data, 12)
    if kind != 0x4E4F534A:  # 'JSON'
        return None
    doc = json.loads(data[20 : 20 + length])
    accessors = doc.get("accessors", [])
    per_mesh = []
    for mesh in doc.get("meshes", []):
        faces = vertices = 0
        for prim in mesh.get("primitives", []):
            n_vertices = int(accessors[prim["attributes"]["POSITION"]]["count"])
            n_indices = int(accessors[prim["indices"]]["count"]) if "indices" in prim else n_vertices
            faces += n_indices // 3
            vertices += n_vertices
        per_mesh.append((faces, vertices))
    placed = [node["mesh"] for node in doc.get("nodes", []) if "mesh" in node]
    used = placed if placed else range(len(per_mesh))
    return sum(per_mesh[m][0] for m in used), sum(per_mesh[m][1] for m in used)


def _as_single_mesh(loaded: object, filename: str) -> trimesh.Trimesh:
    if isinstance(loaded, trimesh.Scene):
        loaded = loaded.to_geometry() if hasattr(loaded, "to_geometry") else loaded.dump(concatenate=True)
    if not isinstance(loaded, trimesh.Trimesh):
        raise MeshError(f"{filename!r} is not a mesh: it holds a {type(loaded).__name__}", field="file")
    if len(loaded.faces) == 0:
        raise MeshError(f"{filename!r} is not a mesh: no triangles found", field="file")
    return loaded


def _check_mesh_geometry(mesh: trimesh.Trimesh, filename: str) -> None:
    if not np.all(np.isfinite(mesh.vertices)):
        raise MeshError(f"{filename!r} has non-finite vertex coordinates", field="file")
    extents = mesh.extents
    if extents.max() <= 0 or extents.min() <= 1e-9 * extents.max():
        raise MeshError(f"{filename!r} is degenerate: bounding box {extents.tolist()} m has a zero side", field="file")
    try:
        hull_volume = mesh.convex_hull.volume
    except Exception as e:
        raise MeshError(f"{filename!r} is degenerate: no 3-D convex hull ({e})", field="file") from e
    if not hull_volume > 1e-12 * extents.max() ** 3:
        raise MeshError(f"{filename!r} is degenerate: its convex hull has no volume", field="file")


# --- geometry, volume, inertia per kind ------------------------------------------------------------


def _coal_geometry(kind: str, size: tuple[float, ...], mesh: trimesh.Trimesh | None) -> coal.CollisionGeometry:
    if kind == "mesh":
        if mesh is None:
            raise InvalidInputError("an object of kind 'mesh' needs its mesh", field="mesh")
        return convex_hull(mesh.vertices)
    if kind not in KINDS:
        raise InvalidInputError(f"unknown object kind {kind!r}; valid: {', '.join(KINDS)}", field="kind")
    return primitive_geometry(kind, size)


def _volume(kind: str, size: tuple[float, ...], mesh: trimesh.Trimesh | None) -> float | None:
    if kind == "sphere":
        return 4 / 3 * math.pi * size[0] ** 3
    if kind == "cylinder":
        return math.pi * size[0] ** 2 * size[1]
    if kind == "box":
        return size[0] * size[1] * size[2]
    if kind == "capsule":
        r, length = size
        return math.pi * r * r * length + 4 / 3 * math.pi * r**3
    assert mesh is not None  # kind 'mesh': _coal_geometry refuses one without its mesh
    return float(mesh.volume) if mesh.is_watertight else None


def _inertia(kind: str, size: tuple[float, ...], m: float, mesh: trimesh.Trimesh | None) -> np.ndarray | None:
    if kind == "sphere":
        return np.eye(3) * 0.4 * m * size[0] ** 2
    if kind == "cylinder":
        r, h = size
        ixx = m * (3 * r * r + h * h) / 12
        return np.diag([ixx, ixx, 0.5 * m * r * r])
    if kind == "box":
        x, y, z = size
        return np.diag([y * y + z * z, x * x + z * z, x * x + y * y]) * m / 12
    if kind == "capsule":
        return _capsule_inertia(size[0], size[1], m)
    assert mesh is not None  # kind 'mesh': _coal_geometry refuses one without its mesh
    if not mesh.is_watertight:
        return None
    inertia: np.ndarray = np.asarray(mesh.moment_inertia, dtype=float) * (m / float(mesh.volume))
    return inertia


def _capsule_inertia(r: float, h: float, m: float) -> np.ndarray:
    """Solid capsule: cylinder of length h plus two hemispheres, mass split by volume."""
    v_cyl, v_sph = math.pi * r * r * h, 4 / 3 * math.pi * r**3
    mc, ms = m * v_cyl / (v_cyl + v_sph), m * v_sph / (v_cyl + v_sph)
    izz = mc * r * r / 2 + ms * 2 * r * r / 5
    ixx = mc * (h * h / 12 + r * r / 4) + ms * (2 * r * r / 5 + h * h / 4 + 3 * h * r / 8)
    return np.diag([ixx, ixx, izz])


# --- presets -------------------------------------------------------------------------------------

_RHO_ASSUMED = 1000.0  # kg/m^3, assumed for document 003's objects (no masses given there)
_RHO_AL = 2700.0  # kg/m^3, aluminium


def _triangular_prism(side: float, length: float) -> trimesh.Trimesh:
    """Equilateral triangle of side `side` (m) in x-y, centred on its centroid, extruded along z."""
    r = side / math.sqrt(3)  # circumradius
    angles = np.deg2rad([90.0, 210.0, 330.0])
    triangle = np.column_stack([r * np.cos(angles), r * np.sin(angles)])
    prism = trimesh.creation.extrude_triangulation(triangle, np.array([[0, 1, 2]]), length)
    prism.apply_translation([0, 0, -length / 2])
    return prism


_CYL3KG_LENGTH = 3.0 / (_RHO_AL * math.pi * 0.035**2)  # m, = 0.2887 m: 3 kg of aluminium at radius 35 mm

_PRESETS: dict[str, tuple[Callable[[], GraspObject], str]] = {
    "sphere60": (
        lambda: primitive("sphere", (0.030,), mass=0.1, mu=0.3),
        "document 000: sphere of diameter 60 mm, mu = 0.3; mass 0.1 kg assumed (not given)",
    ),
    "cylinder3kg": (
        lambda: primitive("cylinder", (0.035, _CYL3KG_LENGTH), mass=3.0),
        "document 001: 3 kg aluminium cylinder; radius 35 mm assumed; length "
        f"{_CYL3KG_LENGTH * 1000:.1f} mm derived from rho = 2700 kg/m^3; mu = 0.5 assumed",
    ),
    "bottle": (
        lambda: primitive("cylinder", (0.032, 0.196), mass=0.0334, mu=0.2),
        "document 004: empty plastic bottle, 33.4 g, diameter 64 mm, height 196 mm, f = 0.2; "
        "modelled as a solid cylinder (the inertia of the real, hollow bottle is larger)",
    ),
    "pencil": (
        lambda: primitive("cylinder", (0.00325, 0.177), mass=0.00433, mu=0.2),
        "document 004: pencil, 4.33 g, diameter 6.5 mm, length 177 mm, f = 0.2",
    ),
    "sphere_small": (
        lambda: primitive("sphere", (0.025,), density=_RHO_ASSUMED),
        "document 003 names a small sphere; radius 25 mm, rho = 1000 kg/m^3 and mu = 0.5 assumed",
    ),
    "sphere_medium": (
        lambda: primitive("sphere", (0.035,), density=_RHO_ASSUMED),
        "document 003: sphere of radius 35 mm; rho = 1000 kg/m^3 and mu = 0.5 assumed",
    ),
    "sphere_large": (
        lambda: primitive("sphere", (0.045,), density=_RHO_ASSUMED),
        "document 003 names a large sphere; radius 45 mm, rho = 1000 kg/m^3 and mu = 0.5 assumed",
    ),
    "prism": (
        lambda: mesh_object(_triangular_prism(0.060, 0.100), density=_RHO_ASSUMED, name="prism"),
        "document 003 names a triangular prism; equilateral side 60 mm, length 100 mm (z), "
        "rho = 1000 kg/m^3 and mu = 0.5 assumed",
    ),
    "cylinder_long": (
        lambda: primitive("cylinder", (0.040, 0.120), density=_RHO_ASSUMED),
        "document 003: cylinder of length 120 mm, radius 40 mm; rho = 1000 kg/m^3 and mu = 0.5 assumed",
    ),
    "cylinder_short": (
        lambda: primitive("cylinder", (0.040, 0.060), density=_RHO_ASSUMED),
        "document 003 names a short cylinder; length 60 mm, radius 40 mm, rho = 1000 kg/m^3, mu = 0.5 assumed",
    ),
    "cuboid_small": (
        lambda: primitive("box", (0.050, 0.030, 0.015), density=_RHO_ASSUMED),
        "document 003: small cuboid 50 x 30 x 15 mm; rho = 1000 kg/m^3 and mu = 0.5 assumed",
    ),
    "cuboid_large": (
        lambda: primitive("box", (0.100, 0.060, 0.030), density=_RHO_ASSUMED),
        "document 003 names a large cuboid; 100 x 60 x 30 mm, rho = 1000 kg/m^3 and mu = 0.5 assumed",
    ),
}


def presets() -> tuple[str, ...]:
    """Names of the preset objects, in registry order."""
    return tuple(_PRESETS)


def preset(name: str, pose: np.ndarray | None = None) -> GraspObject:
    """Build the named preset, optionally at a pose (4, 4)."""
    if name not in _PRESETS:
        raise ObjectNotFoundError(f"unknown preset object {name!r}; valid: {', '.join(_PRESETS)}", field="object")
    build, provenance = _PRESETS[name]
    obj = replace(build(), name=name, provenance=provenance)
    return obj if pose is None else obj.with_pose(pose)
