"""Objects: presets, poses, mass properties against trimesh, mesh loading errors, convex signed distance."""

import math

import coal
import numpy as np
import pytest
import trimesh

from app.core import objects
from app.core.errors import InvalidInputError, MeshError, ObjectNotFoundError

COAL_TYPES = {
    "sphere": coal.Sphere,
    "cylinder": coal.Cylinder,
    "box": coal.Box,
    "capsule": coal.Capsule,
    "mesh": coal.Convex,
}


@pytest.mark.parametrize("name", objects.presets())
def test_every_preset_builds_with_consistent_mass_properties(name):
    obj = objects.preset(name)
    assert obj.name == name and obj.provenance
    assert isinstance(obj.geometry, COAL_TYPES[obj.kind])
    assert obj.mass > 0 and obj.volume > 0
    assert math.isclose(obj.geometry.computeVolume(), obj.volume, rel_tol=1e-9)
    assert np.all(np.linalg.eigvalsh(obj.inertia_object) > 0)


def test_document_presets_match_their_numbers():
    cyl = objects.preset("cylinder3kg")
    r, length = cyl.size
    assert r == 0.035 and math.isclose(2700 * math.pi * r * r * length, 3.0, rel_tol=1e-12)
    assert "2700" in cyl.provenance
    bottle, pencil = objects.preset("bottle"), objects.preset("pencil")
    assert bottle.size == (0.032, 0.196) and bottle.mass == 0.0334
    assert pencil.size == (0.00325, 0.177) and pencil.mass == 0.00433
    assert objects.preset("sphere60").size == (0.030,) and objects.preset("sphere60").mu == 0.3
    assert objects.preset("cuboid_small").size == (0.050, 0.030, 0.015)
    prism = objects.preset("prism")
    assert math.isclose(prism.volume, math.sqrt(3) / 4 * 0.060**2 * 0.100, rel_tol=1e-9)


def test_unknown_preset_lists_valid_names():
    with pytest.raises(ObjectNotFoundError) as err:
        objects.preset("teapot")
    assert "teapot" in err.value.message and "sphere60" in err.value.message and "cuboid_large" in err.value.message


@pytest.mark.parametrize(
    ("kind", "size", "reference"),
    [
        ("box", (0.05, 0.03, 0.015), lambda: trimesh.creation.box(extents=(0.05, 0.03, 0.015))),
        ("cylinder", (0.04, 0.12), lambda: trimesh.creation.cylinder(radius=0.04, height=0.12, sections=512)),
        ("sphere", (0.03,), lambda: trimesh.creation.icosphere(subdivisions=6, radius=0.03)),
    ],
)
def test_primitive_inertia_matches_trimesh_mesh(kind, size, reference):
    mesh = reference()
    obj = objects.primitive(kind, size, density=1000.0)
    expected = mesh.moment_inertia * 1000.0  # trimesh: unit density
    assert np.allclose(obj.inertia_object, expected, rtol=2e-3, atol=1e-12)
    assert math.isclose(obj.volume, mesh.volume, rel_tol=2e-3)


def test_capsule_inertia_matches_coal():
    # trimesh's capsule mesh gives Ixx 3 % low (checked by Monte Carlo: 2.3154e-4); coal's closed form agrees
    obj = objects.primitive("capsule", (0.02, 0.1), density=1000.0)
    assert np.allclose(
        obj.inertia_object, 1000.0 * coal.Capsule(0.02, 0.1).computeMomentofInertiaRelatedToCOM(), rtol=1e-12
    )


def test_pose_from_quaternion_and_errors():
    s = math.sqrt(0.5)
    T = objects.pose_from([0.1, 0.2, 0.3], [s, 0, 0, s])  # 90 deg about z
    assert np.allclose(T[:3, :3] @ [1, 0, 0], [0, 1, 0]) and np.allclose(T[:3, 3], [0.1, 0.2, 0.3])
    with pytest.raises(InvalidInputError, match="unit norm"):
        objects.pose_from([0, 0, 0], [1, 1, 0, 0])
    with pytest.raises(InvalidInputError, match="finite"):
        objects.pose_from([0, math.nan, 0])
    with pytest.raises(InvalidInputError, match="rigid"):
        objects.primitive("sphere", (0.03,), mass=1.0, pose=np.diag([2.0, 1, 1, 1]))


def test_with_pose_moves_centre_of_mass_and_keeps_geometry():
    prism = objects.preset("prism")
    T = objects.pose_from([0.1, 0, 0.05], [math.cos(0.3), 0, math.sin(0.3), 0])
    moved = prism.with_pose(T)
    assert moved.geometry is prism.geometry and moved.mass == prism.mass
    assert np.allclose(moved.com_world, T[:3, :3] @ prism.com_object + T[:3, 3])


def test_constructor_errors_name_the_problem():
    with pytest.raises(InvalidInputError, match="valid: sphere, cylinder, box, capsule"):
        objects.primitive("cone", (1.0,), mass=1.0)
    with pytest.raises(InvalidInputError, match="exactly one of mass"):
        objects.primitive("sphere", (0.03,))
    with pytest.raises(InvalidInputError, match="> 0"):
        objects.primitive("box", (0.1, 0.0, 0.1), mass=1.0)


def test_mesh_object_without_its_mesh_is_refused():
    with pytest.raises(InvalidInputError, match="kind 'mesh' needs its mesh"):
        objects.GraspObject("mesh", (0.1, 0.1, 0.1), np.eye(4), 1.0, 0.5)


def _export(mesh, ext) -> bytes:
    data = mesh.export(file_type=ext)
    return data.encode() if isinstance(data, str) else data


@pytest.mark.parametrize("ext", objects.MESH_FORMATS)
def test_load_mesh_round_trip_with_scale(ext):
    source = trimesh.creation.icosphere(subdivisions=2, radius=30.0)  # mm
    mesh = objects.load_mesh(_export(source, ext), f"ball.{ext}", scale=1e-3)
    assert mesh.is_watertight and np.allclose(mesh.extents, source.extents * 1e-3)
    obj = objects.mesh_object(mesh, density=1000.0)
    assert math.isclose(obj.mass, 1000.0 * source.volume * 1e-9, rel_tol=1e-6)  # float32 files


def test_load_mesh_scene_is_merged():
    shifted = trimesh.transformations.translation_matrix([3, 0, 0])
    scene = trimesh.Scene(
        [trimesh.creation.box(extents=(1, 1, 1)), trimesh.creation.box(extents=(1, 1, 1), transform=shifted)]
    )
    mesh = objects.load_mesh(scene.export(file_type="glb"), "two.glb")
    assert len(mesh.faces) == 24 and math.isclose(mesh.extents[0], 4.0)


def test_load_mesh_rejects_bad_input(tmp_path):
    with pytest.raises(MeshError, match="not a mesh"):
        objects.load_mesh(b"solid nothing\nendsolid\n", "x.stl")
    with pytest.raises(MeshError, match="unsupported mesh format 'step'"):
        objects.load_mesh(b"...", "part.step")
    with pytest.raises(MeshError, match="cannot read"):
        objects.load_mesh(tmp_path / "missing.stl")
    flat = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], faces=[[0, 1, 2], [1, 3, 2]])
    with pytest.raises(MeshError, match="degenerate"):
        objects.load_mesh(_export(flat, "ply"), "flat.ply")
    ball = _export(trimesh.creation.icosphere(subdivisions=2), "stl")
    with pytest.raises(MeshError, match="more than the cap of 100"):
        objects.load_mesh(ball, "ball.stl", max_faces=100)


def test_open_mesh_needs_mass_not_density():
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])
    with pytest.raises(MeshError, match="not watertight"):
        objects.mesh_object(open_box, density=1000.0)
    obj = objects.mesh_object(open_box, mass=0.2)
    assert obj.volume is None and obj.inertia_object is None and np.allclose(obj.com_object, 0, atol=1e-12)


def test_convex_mesh_signed_distance_matches_analytic_sphere():
    R, r_probe = 0.03, 0.002
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=R)
    obj = objects.mesh_object(mesh, mass=0.1, pose=objects.pose_from([0.01, -0.02, 0.03]))
    hull = mesh.convex_hull  # faces lie between the inscribed radius and R
    inscribed = float(np.min(np.abs(np.einsum("ij,ij->i", hull.face_normals, hull.triangles[:, 0]))))
    probe, request = coal.Sphere(r_probe), coal.DistanceRequest()
    rng = np.random.default_rng(3)
    for rho in (0.05, 0.033, 0.031, 0.025, 0.01):  # outside, near, touching-ish, penetrating, deep
        v = rng.normal(size=3)
        centre = obj.com_world + rho * v / np.linalg.norm(v)
        d = coal.distance(
            obj.geometry,
            obj.coal_transform(),
            probe,
            coal.Transform3s(np.eye(3), centre),
            request,
            coal.DistanceResult(),
        )
        analytic = rho - R - r_probe
        assert analytic - 1e-9 <= d <= analytic + (R - inscribed) + 1e-9, (rho, d, analytic)
