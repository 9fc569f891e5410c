"""The hand as batched primitives placed from Pinocchio's link poses."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.core.kinematics import kinematics
from app.core.rotations import matrices_from_wxyz
from app.workbench.drawing import instance_poses, object_mesh, visual_batches, visual_links
from app.workbench.objects import ObjectCache, ObjectInputs
from app.workbench.session import link_poses
from tests.workbench.tinyhands import TinyLibrary


@pytest.fixture(scope="module")
def hand(tmp_path_factory: pytest.TempPathFactory):
    return TinyLibrary(Path(tmp_path_factory.mktemp("hands"))).get_hand("tiny3")


def test_every_visual_is_one_instance_with_its_urdf_colour(hand) -> None:
    batches = visual_batches(hand)
    assert [b.kind for b in batches] == ["box"]
    (boxes,) = batches
    assert len(boxes.links) == len(hand.doc.visuals) == 10  # palm + 3 fingers x 3 phalanges
    assert tuple(boxes.colors[0]) == (191, 191, 199), "the palm's rgba 0.75 0.75 0.78"
    assert tuple(boxes.colors[1]) == (217, 89, 51), "finger 0's rgba 0.85 0.35 0.2"
    assert np.allclose(boxes.scales[0], (0.09, 0.09, 0.02))


def test_instances_sit_where_pinocchio_puts_their_links(hand, rng) -> None:
    q = rng.uniform(hand.lower, hand.upper)
    poses = link_poses(hand, q)
    kin = kinematics(hand, q)
    (boxes,) = visual_batches(hand)
    positions, wxyzs = instance_poses(poses, boxes)
    names = visual_links(hand)
    for k, shape in enumerate(hand.doc.visuals):
        T = kin.pose(shape.link) @ shape.T_link_shape
        assert names[boxes.links[k]] == shape.link
        assert np.allclose(positions[k], T[:3, 3], atol=1e-12)
        assert np.allclose(matrices_from_wxyz(wxyzs[k : k + 1])[0], T[:3, :3], atol=1e-12)


def test_every_library_hand_is_drawable() -> None:
    """Walk the real library: each hand's visuals become instances (capsules as a cylinder and two spheres)."""
    library = pytest.importorskip("app.core.library")
    for entry in library.list_hands():
        hand = library.get_hand(entry.id)
        batches = visual_batches(hand)
        extra = sum(2 for v in hand.doc.visuals if v.kind == "capsule")
        assert sum(len(b.links) for b in batches) == len(hand.doc.visuals) + extra, entry.id
        assert len(batches) <= 3, "one batched node per primitive kind (the library hands have no meshes)"
        poses = link_poses(hand, hand.q_neutral)
        assert poses.shape == (len(visual_links(hand)), 4, 4)


def test_a_mesh_hand_draws_each_mesh_file_once_with_one_instance_per_use(tmp_path: Path) -> None:
    """Four fingers sharing one mesh file: one batched node of four instances, posed like the links."""
    import trimesh

    from app.core.hand import load_hand

    trimesh.creation.box(extents=(0.01, 0.01, 0.04)).export(tmp_path / "phalanx.stl")
    fingers = "".join(
        f"""<link name="p{i}"><visual><origin xyz="0 0 0.02"/><geometry><mesh filename="phalanx.stl"/></geometry>
          </visual></link>
        <joint name="j{i}" type="revolute"><parent link="palm"/><child link="p{i}"/><origin xyz="{0.02 * i} 0 0.01"/>
          <axis xyz="0 1 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>"""
        for i in range(4)
    )
    path = tmp_path / "meshhand.urdf"
    path.write_text(f"""<robot name="meshhand"><link name="palm"><visual><geometry><box size="0.1 0.04 0.02"/>
        </geometry></visual></link>{fingers}</robot>""")
    hand = load_hand(path)
    batches = visual_batches(hand)
    assert sorted((b.kind, len(b.links)) for b in batches) == [("box", 1), ("mesh", 4)]
    mesh = next(b for b in batches if b.kind == "mesh")
    assert mesh.geometry.vertices.shape[1] == 3 and np.allclose(mesh.scales, 1.0)
    q = np.full(hand.n_act, 0.4)
    positions, _ = instance_poses(link_poses(hand, q), mesh)
    kin = kinematics(hand, q)
    for k, link in enumerate(f"p{i}" for i in range(4)):
        assert np.allclose(positions[k], (kin.pose(link) @ np.array([0, 0, 0.02, 1.0]))[:3])


@pytest.mark.parametrize(
    ("kind", "size"),
    [("sphere", (30.0,)), ("cylinder", (20.0, 80.0)), ("box", (30.0, 20.0, 10.0)), ("capsule", (15.0, 40.0))],
)
def test_object_surfaces_match_their_sizes(hand, kind: str, size) -> None:
    obj = ObjectCache().build(hand, ObjectInputs(kind, size, 100.0, 0.5), None, np.eye(4))
    extents = object_mesh(obj).extents
    expected = {
        "sphere": (0.06,) * 3,
        "cylinder": (0.04, 0.04, 0.08),
        "box": (0.03, 0.02, 0.01),
        "capsule": (0.03, 0.03, 0.07),
    }[kind]
    assert np.allclose(extents, expected, rtol=0.02)
