"""The object panel's fields -> `GraspObject`: presets of the hand, core presets, primitives, uploads."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from app.core.errors import InvalidInputError, MeshError
from app.core.objects import presets, primitive
from app.workbench import objects
from app.workbench.objects import ObjectCache, ObjectInputs, parse_sizes
from tests.workbench.tinyhands import BALL_RADIUS, BALL_Z, OPEN_PROX, TinyLibrary


@pytest.fixture(scope="module")
def hand(tmp_path_factory: pytest.TempPathFactory):
    return TinyLibrary(Path(tmp_path_factory.mktemp("hands"))).get_hand("tiny3")


def test_the_hands_own_preset_comes_first_with_its_pose_and_open_pose(hand) -> None:
    choices = objects.choices(hand)
    assert choices[0] == "ball (document)"
    assert set(presets()) <= set(choices) and {"sphere", "cylinder", "box", "capsule"} <= set(choices)
    assert not any(objects.is_upload(c) for c in choices)
    inputs = objects.default_inputs(hand)
    assert inputs.choice == "ball (document)" and inputs.size_mm == pytest.approx((BALL_RADIUS * 1e3,))
    assert inputs.mass_g == pytest.approx(20.0) and inputs.mu == pytest.approx(0.6)
    assert objects.preset_pose(hand, inputs.choice)[0] == pytest.approx((0.0, 0.0, BALL_Z))
    assert objects.open_pose(hand, inputs.choice)[hand.actuated_names.index("f1_prox")] == pytest.approx(OPEN_PROX)


def test_library_presets_take_the_documents_friction() -> None:
    library = pytest.importorskip("app.core.library")
    tri8 = library.get_hand("tri8")
    (sphere,) = objects.hand_presets(tri8)
    assert sphere.name == "sphere60" and sphere.kind == "sphere" and sphere.size == pytest.approx((0.03,))
    assert sphere.mu == pytest.approx(0.3), "document 000: mu = 0.3"
    assert objects.default_inputs(tri8).mu == pytest.approx(0.3)


def test_a_document_preset_carries_its_load_case_and_other_choices_none(hand) -> None:
    assert objects.load_case(hand, "ball (document)") == objects.LoadCase(1.2, (0.0, 0.0, -9.81)), "defaults"
    sideways = objects.load_case(hand, "ball sideways (document)")
    assert sideways == objects.LoadCase(1.5, (0.0, -9.81, 0.0))
    assert objects.default_inputs(hand, "ball sideways (document)").mu == pytest.approx(0.8)
    assert objects.load_case(hand, "sphere") is None and objects.load_case(hand, presets()[0]) is None


def test_presets_that_do_not_check_out_are_ignored_and_the_hand_still_works(hand) -> None:
    from app.core.hand import load_hand

    meta = {
        **hand.metadata,
        "grasp_presets": [{"name": "bad", "object": "torus", "size": [0.01], "mass": 1.0, "xyz": [0, 0, 0.1]}],
    }
    broken = load_hand(hand.urdf_path, metadata=meta, hand_id="broken")
    assert objects.hand_presets(broken) == () and objects.default_inputs(broken).choice == "sphere"


def test_fields_build_the_object_at_the_gizmo_pose_and_reuse_its_geometry(hand) -> None:
    cache = ObjectCache()
    inputs = ObjectInputs("cylinder", (20.0, 80.0), 150.0, 0.4)
    T1 = objects.T_from_pose((0.0, 0.0, 0.1), (1.0, 0.0, 0.0, 0.0))
    T2 = objects.T_from_pose((0.01, 0.0, 0.1), (0.0, 1.0, 0.0, 0.0))
    a, b = cache.build(hand, inputs, None, T1), cache.build(hand, inputs, None, T2)
    assert a.kind == "cylinder" and a.size == pytest.approx((0.02, 0.08)) and a.mass == pytest.approx(0.15)
    assert a.mu == pytest.approx(0.4)
    assert b.geometry is a.geometry, "a drag moves the object; nothing is rebuilt"
    assert np.allclose(b.T_world_object, T2)
    assert cache.build(hand, ObjectInputs("cylinder", (25.0, 80.0), 150.0, 0.4), None, T1).geometry is not a.geometry


@pytest.mark.parametrize(
    ("inputs", "message"),
    [
        (ObjectInputs("sphere", (30.0,), -5.0, 0.5), "mass must be a positive number of grams, got -5 g"),
        (ObjectInputs("sphere", (30.0,), 100.0, -1.0), "friction coefficient μ must be >= 0"),
        (ObjectInputs("box", (30.0, 20.0), 100.0, 0.5), "box size must be 3 positive number(s) in mm (x, y, z edges)"),
        (ObjectInputs("sphere", (0.0,), 100.0, 0.5), "sphere size must be 1 positive number(s)"),
        (ObjectInputs("teapot", (), 100.0, 0.5), "unknown object 'teapot'; valid: ball (document)"),
        (ObjectInputs("mug.stl" + objects.UPLOAD_SUFFIX, (), 100.0, 0.5), "no mesh uploaded yet"),
    ],
)
def test_impossible_fields_say_what_is_wrong(hand, inputs: ObjectInputs, message: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        ObjectCache().build(hand, inputs, None, np.eye(4))
    assert message in err.value.message


def test_size_text_parses_commas_spaces_and_x() -> None:
    assert parse_sizes("30, 100") == (30.0, 100.0)
    assert parse_sizes(" 60 x 40 x 30 ") == (60.0, 40.0, 30.0)
    assert parse_sizes("") == ()
    with pytest.raises(InvalidInputError, match="numbers in mm"):
        parse_sizes("thirty")


def test_uploads_are_read_in_the_chosen_unit_and_centred() -> None:
    mesh = trimesh.creation.box(extents=(40.0, 20.0, 10.0))
    mesh.apply_translation((100.0, 0.0, 0.0))
    data = mesh.export(file_type="stl")
    upload = objects.read_upload("block.stl", data, "mm")
    assert upload.data == data and upload.name == "block.stl"
    assert np.allclose(upload.mesh.extents, (0.04, 0.02, 0.01))
    assert np.allclose(upload.mesh.bounds.mean(axis=0), 0.0, atol=1e-12)


def test_a_non_mesh_upload_is_a_mesh_error() -> None:
    with pytest.raises(MeshError):
        objects.read_upload("notes.stl", b"hello, not a mesh", "mm")
    with pytest.raises(MeshError, match="unsupported mesh format"):
        objects.read_upload("notes.txt", b"hello", "mm")


def test_a_hand_without_presets_gets_a_sphere_above_its_fingertips_clear_of_the_hand(tmp_path: Path) -> None:
    """Amid the fingertips (their centroid at the neutral pose), moved up the hand's axis (the fingers close
    onto it) until the 30 mm sphere clears every link by the placement clearance: the old centroid was
    closer than that. Closing from the open (neutral) pose reaches it."""
    from app.core.contact import close_until_contact, detect_contacts, shape_distances
    from app.core.hand import load_hand
    from app.core.kinematics import kinematics
    from app.core.placement import CLEARANCE
    from tests.workbench.tinyhands import urdf_text

    path = tmp_path / "bare.urdf"
    path.write_text(urdf_text("bare", 3))
    bare = load_hand(path)  # no metadata: no presets, fingers inferred
    assert objects.hand_presets(bare) == () and objects.choices(bare)[0] == presets()[0]
    inputs = objects.default_inputs(bare)
    assert inputs.choice == "sphere"
    position, wxyz = objects.preset_pose(bare, inputs.choice)
    kin = kinematics(bare, bare.q_neutral)
    tips = np.mean([kin.tip(f.name) for f in bare.fingers], axis=0)
    assert np.allclose(position[:2], tips[:2]) and position[2] > tips[2]
    sphere = primitive("sphere", (inputs.size_mm[0] * 1e-3,), mass=0.1)
    gaps = [d.distance for d in shape_distances(kin, sphere.with_pose(objects.T_from_pose(position, wxyz)))]
    assert min(gaps) >= CLEARANCE - 1e-9
    assert min(d.distance for d in shape_distances(kin, sphere.with_pose(objects.T_from_pose(tips, wxyz)))) < CLEARANCE
    assert np.allclose(objects.open_pose(bare, None), bare.q_neutral)
    obj = sphere.with_pose(objects.T_from_pose(position, wxyz))
    assert len(detect_contacts(kinematics(bare, close_until_contact(bare, bare.q_neutral, obj)), obj)) >= 2


@pytest.mark.parametrize(
    ("choice", "size_mm"), [("sphere", (20.0,)), ("box", (60.0, 40.0, 30.0)), ("cylinder", (15.0, 80.0))]
)
def test_a_flat_hand_gets_the_chosen_object_in_front_of_its_palm(choice, size_mm) -> None:
    """The flat starfish hand: its fingertips' centroid is inside the palm; the object actually chosen
    (its own size) is placed clear of every link at the neutral pose, above the palm."""
    from app.core.contact import shape_distances
    from app.core.hand import load_hand
    from app.core.kinematics import kinematics
    from app.core.placement import CLEARANCE
    from tests.core.test_placement import flat_hand

    flat = load_hand(flat_hand())
    inputs = objects.ObjectInputs(choice, size_mm, 100.0, 0.5)
    position, wxyz = objects.preset_pose(flat, choice, inputs)
    obj = objects.ObjectCache().build(flat, inputs, None, objects.T_from_pose(position, wxyz))
    kin = kinematics(flat, flat.q_neutral)
    assert min(d.distance for d in shape_distances(kin, obj)) >= CLEARANCE - 1e-9
    assert min(d.distance for d in shape_distances(kin, obj.with_pose(objects.T_from_pose((0, 0, 0.01), wxyz)))) < 0
    assert position[2] > 0.02  # on the palm's front (+z), where the fingers flex to


def test_a_big_object_picked_in_a_hand_with_presets_starts_clear_of_the_open_hand() -> None:
    """tri8's first preset puts its 60 mm sphere between the open fingers; a 120 mm box picked instead would
    start inside them there: it is moved clear (its gaps measured by coal), a small ball stays put."""
    from app.core.library import get_hand
    from app.core.objects import pose_from
    from app.core.placement import min_gap

    tri8 = get_hand("tri8")
    (p,) = objects.own_presets(tri8).values()
    q_open = tri8.q_from_names(p.open_q)
    box = ObjectInputs("box", (120.0, 120.0, 60.0), 100.0, 0.5)
    at_preset = objects._build(tri8, box, None).with_pose(pose_from(p.position, p.wxyz))
    assert min_gap(tri8, at_preset, q_open) < -0.01, "the reason for the test: the box would start inside"
    position, wxyz = objects.preset_pose(tri8, "box", box)
    placed = objects._build(tri8, box, None).with_pose(pose_from(position, wxyz))
    assert min_gap(tri8, placed, q_open) >= 0.0
    ball = ObjectInputs("sphere", (10.0,), 10.0, 0.5)
    assert objects.preset_pose(tri8, "sphere", ball) == (p.position, p.wxyz), "a small ball keeps the preset place"


def test_one_object_with_two_load_cases_is_one_entry_with_a_load_case_choice() -> None:
    """quad4's 001 cylinder: two presets differing only in their load case (palm up / axis vertical) are one
    object entry; each load case brings its own preset's margin and gravity, read from hand.toml."""
    from app.core.library import get_hand
    from app.core.presets import grasp_presets

    hand = get_hand("quad4")
    palm_up, vertical = grasp_presets(hand)
    entries = [c for c in objects.choices(hand) if c.endswith(objects.DOCUMENT_SUFFIX)]
    assert entries == ["cylinder3kg (document)"]
    cases = objects.load_cases(hand, entries[0])
    assert cases == (palm_up.case_label, vertical.case_label) and len(set(cases)) == 2
    for p, case in zip((palm_up, vertical), cases, strict=True):
        load = objects.load_case(hand, entries[0], case)
        assert load is not None and load.gravity == p.gravity and load.margin == p.margin
        assert objects.document_preset(hand, entries[0], case) == p
    assert objects.load_case(hand, entries[0], "no such case").gravity == palm_up.gravity, "unknown: the first"
    assert objects.default_inputs(hand, entries[0]).case == cases[0]
    assert objects.load_cases(hand, "sphere") == () and objects.load_case(hand, "sphere", cases[0]) is None
    # dhmn5's bottle and pencil are two objects: two entries, one load case each
    dhmn5 = get_hand("dhmn5")
    two = [c for c in objects.choices(dhmn5) if c.endswith(objects.DOCUMENT_SUFFIX)]
    assert len(two) == 2 and all(len(objects.load_cases(dhmn5, c)) == 1 for c in two)
