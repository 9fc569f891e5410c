"""The scene document (app/workbench/scene_file.py): round trips, every refusal named, checks against a hand,
and its `plan_request` is a body the REST schema accepts as it is (issue 13, "Keep and share work")."""

from __future__ import annotations

import json
import math

import pytest

from app.api.schemas import GraspPlanRequest
from app.core import library
from app.core.errors import InvalidInputError
from app.workbench import objects, scene_file
from app.workbench.contract import PlanSettings
from app.workbench.scene_file import Scene, SceneObject

C, S = math.cos(0.3), math.sin(0.3)
SPHERE = SceneObject("sphere60 (document)", "sphere", (0.03,), 0.1, 0.3, (0.0, 0.001, 0.1345), (C, 0.0, S, 0.0))
SETTINGS = PlanSettings(
    live=False, method="iterative", margin=1.5, gravity=(0.0, -9.81, 0.0), wrench=(1, 2, 3, 0.1, 0.2, 0.3)
)
TRI8 = Scene("tri8", {"middle_mcp": -0.4, "left_ip": 0.25}, SPHERE, SETTINGS)


def doc(**plan_changes) -> dict:
    d = scene_file.to_document(TRI8)
    d["plan_request"].update(plan_changes)
    return d


def refused(document, field: str, *words: str) -> str:
    data = document if isinstance(document, bytes | str) else json.dumps(document)
    with pytest.raises(InvalidInputError) as info:
        scene_file.loads(data)
    assert info.value.field == field, info.value.message
    for word in words:
        assert word in info.value.message
    return info.value.message


@pytest.mark.parametrize(
    "obj",
    [
        SPHERE,
        SceneObject("box", "box", (0.06, 0.04, 0.03), 0.2, 0.5, (0.01, 0.0, 0.1), (1.0, 0.0, 0.0, 0.0), "cm"),
        SceneObject("mug", "preset", (), 0.3, 0.6, (0.0, 0.0, 0.12), (0.0, 1.0, 0.0, 0.0)),
        SceneObject(
            "cylinder3kg (document)",
            "cylinder",
            (0.035, 0.2887),
            3.0,
            0.5,
            (0.0475, 0.0, 0.1),
            (1.0, 0.0, 0.0, 0.0),
            case="axis vertical (friction holds it)",
        ),
        None,
    ],
)
def test_a_scene_survives_its_file(obj: SceneObject | None) -> None:
    scene = Scene("tri8", {"middle_mcp": -0.4}, obj, SETTINGS)
    back = scene_file.loads(scene_file.dumps(scene))
    assert back == scene
    assert back.key() == scene.key()


def test_an_uploaded_mesh_is_kept_by_name_only_and_left_out_of_the_plan_request() -> None:
    upload = SceneObject("brick.stl" + objects.UPLOAD_SUFFIX, "upload", (), 0.1, 0.5, (0, 0, 0), (1, 0, 0, 0), "cm")
    d = scene_file.to_document(Scene("tri8", {}, upload, SETTINGS))
    assert "object" not in d["plan_request"] and d["workbench"]["note"] == scene_file.UPLOAD_NOTE
    back = scene_file.from_document(d)
    assert back.obj is not None and (back.obj.kind, back.obj.choice, back.obj.mesh_units) == (
        "upload",
        "brick.stl (uploaded mesh)",
        "cm",
    )


def test_the_document_states_its_format_version_and_si_units() -> None:
    d = scene_file.to_document(TRI8)
    assert (d["format"], d["version"]) == ("handbench-scene", 1)
    plan = d["plan_request"]
    assert plan["object"] == {
        "kind": "sphere",
        "size": [0.03],  # m
        "mass": 0.1,  # kg
        "mu": 0.3,
        "pose": {"position": [0.0, 0.001, 0.1345], "quaternion": [C, 0.0, S, 0.0]},
    }
    assert plan["friction"] == {"margin": 1.5, "mu": 0.3}
    assert d["workbench"] == {
        "live": False,
        "arrow_newtons_per_cm": 0.0,
        "object": "sphere60 (document)",
        "mesh_units": "mm",
    }


def test_the_plan_request_is_a_valid_rest_body_as_it_is() -> None:
    body = GraspPlanRequest.model_validate(scene_file.to_document(TRI8)["plan_request"])  # extra="forbid"
    assert body.hand_id == "tri8" and body.q == {"middle_mcp": -0.4, "left_ip": 0.25}
    assert body.friction.margin == 1.5 and body.method == "iterative" and body.gravity == [0.0, -9.81, 0.0]
    assert body.object is not None and body.object.pose.quaternion == [C, 0.0, S, 0.0]


def test_other_files_are_refused_naming_why() -> None:
    refused(b"{not json", "scene", "not JSON")
    refused({"format": "something-else"}, "format", "handbench-scene", "something-else")
    refused([1, 2], "format", "list")
    refused({**doc(), "version": 7}, "version", "7", "reads 1")
    refused(b" " * (scene_file.MAX_BYTES + scene_file.MAX_MESH_BYTES * 4 // 3 + 1), None, "at most")


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"close": True}, "plan_request.close", ("not a scene field", "hand_id, q, object")),
        ({"hand_id": ""}, "plan_request.hand_id", ("name a hand",)),
        ({"q": {"middle_mcp": "a lot"}}, "plan_request.q.middle_mcp", ("number",)),
        ({"method": "guess"}, "plan_request.method", ("guess", "socp, iterative")),
        ({"friction": {"margin": 0.9}}, "plan_request.friction.margin", (">= 1",)),
        ({"gravity": [0, -9.81]}, "plan_request.gravity", ("3 numbers",)),
        ({"external_wrench": [0, 0, 0, 0, 0, float("nan")]}, "plan_request.external_wrench[5]", ("number",)),
    ],
)
def test_bad_plan_fields_are_named(change: dict, field: str, words: tuple[str, ...]) -> None:
    refused(json.dumps(doc(**change)), field, *words)


@pytest.mark.parametrize(
    ("change", "field", "words"),
    [
        ({"kind": "cone"}, "plan_request.object.kind", ("cone", "sphere, cylinder, box, capsule, preset")),
        ({"kind": "mesh", "mesh_id": "x"}, "plan_request.object.kind", ("uploaded mesh",)),
        ({"size": [0.03, 0.1]}, "plan_request.object.size", ("1 numbers",)),
        ({"size": [-0.03]}, "plan_request.object.size", ("positive", "-0.03")),
        ({"mass": 0}, "plan_request.object.mass", ("> 0",)),
        ({"pose": {"quaternion": [1, 1, 0, 0]}}, "plan_request.object.pose.quaternion", ("unit norm", "1.414")),
        ({"colour": "red"}, "plan_request.object.colour", ("not a scene field",)),
    ],
)
def test_bad_object_fields_are_named(change: dict, field: str, words: tuple[str, ...]) -> None:
    d = doc()
    d["plan_request"]["object"].update(change)
    refused(d, field, *words)


def test_bad_workbench_fields_are_named() -> None:
    for key, value, field in (
        ("live", "yes", "workbench.live"),
        ("mesh_units", "inch", "workbench.mesh_units"),
        ("arrow_newtons_per_cm", -1, "workbench.arrow_newtons_per_cm"),
        ("zoom", 2, "workbench.zoom"),
    ):
        d = doc()
        d["workbench"][key] = value
        refused(d, field)


def test_against_the_hand_joint_names_and_offered_objects_are_checked() -> None:
    hand = library.get_hand("tri8")
    assert scene_file.resolve(hand, TRI8, None) == TRI8  # the hand offers "sphere60 (document)" as a sphere
    with pytest.raises(InvalidInputError) as info:
        scene_file.resolve(hand, Scene("tri8", {"thumb_cmc": 0.1}, SPHERE), None)
    assert info.value.field == "plan_request.q.thumb_cmc" and "middle_mcp" in info.value.message  # lists the valid
    other = Scene(
        "tri8", {}, SceneObject("bottle (document)", "cylinder", (0.03, 0.1), 0.3, 0.5, (0, 0, 0.1), (1, 0, 0, 0))
    )
    shown = scene_file.resolve(hand, other, None)
    assert shown.obj is not None and shown.obj.choice == "cylinder", "an entry tri8 does not offer: the plain primitive"
    upload = Scene("tri8", {}, SceneObject("uploaded mesh", "upload", (), 0.1, 0.5, (0, 0, 0), (1, 0, 0, 0)))
    with pytest.raises(InvalidInputError, match="upload it here first"):
        scene_file.resolve(hand, upload, None)
    with pytest.raises(InvalidInputError, match="valid: "):
        scene_file.resolve(
            hand, Scene("tri8", {}, SceneObject("teapot", "preset", (), 1, 1, (0, 0, 0), (1, 0, 0, 0))), None
        )


def test_a_carried_mesh_comes_back_with_its_bytes_mass_and_pose_and_bad_entries_are_named() -> None:
    upload = SceneObject(
        "brick.stl" + objects.UPLOAD_SUFFIX, "upload", (), 0.25, 0.5, (0.01, 0.02, 0.1), (0.0, 1.0, 0.0, 0.0), "cm"
    )
    scene = Scene("tri8", {}, upload, SETTINGS)
    mesh = scene_file.MeshFile("brick.stl", "cm", bytes(range(256)) * 3)
    text = scene_file.dumps(scene, mesh)
    back, carried = scene_file.loads_with_mesh(text)
    assert carried == mesh and back == scene, "bytes, mass and pose as saved"
    name_only, none = scene_file.loads_with_mesh(scene_file.dumps(scene))
    assert none is None and name_only.obj is not None and name_only.obj.choice == upload.choice, "the name only"
    d = json.loads(text)
    d["workbench"]["mesh"]["base64"] = "not base64!"
    with pytest.raises(InvalidInputError) as info:
        scene_file.loads_with_mesh(json.dumps(d))
    assert info.value.field == "workbench.mesh.base64"
    d = json.loads(scene_file.dumps(TRI8))
    d["workbench"]["mesh"] = json.loads(text)["workbench"]["mesh"]
    with pytest.raises(InvalidInputError, match="not an uploaded mesh"):
        scene_file.loads_with_mesh(json.dumps(d))
