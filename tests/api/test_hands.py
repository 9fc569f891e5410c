"""`/hands`: the library, uploads (URDF, zip), hostile archives, caps, duplicates, deletion."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from tests.api.conftest import API, box_stl, gripper_urdf, upload_hand, zip_bytes


def test_list_has_the_library_with_counts(client):
    r = client.get(f"{API}/hands")
    assert r.status_code == 200
    hands = {h["id"]: h for h in r.json()["hands"]}
    assert {"tri8", "tri9", "quad4", "linkage3", "dhmn5"} <= set(hands)
    assert hands["dhmn5"]["fingers"] == ["thumb", "index", "middle", "ring", "little"]
    assert hands["dhmn5"]["joint_count"] == 20 and hands["dhmn5"]["actuated_count"] == 20
    assert hands["quad4"]["joint_count"] == 13 and hands["quad4"]["actuated_count"] == 9
    assert all(h["origin"] == "library" for h in hands.values())


def test_detail_states_joints_couplings_fingers_and_limits(client):
    r = client.get(f"{API}/hands/quad4")
    assert r.status_code == 200
    hand = r.json()
    joints = {j["name"]: j for j in hand["joints"]}
    dip = joints["index_dip"]
    assert dip["actuated"] is False
    assert dip["coupling"] == {"source": "index_pip", "multiplier": 1.0, "offset": 0.0}
    assert joints["index_pip"]["coupling"] is None
    assert len(hand["actuated_joints"]) == 9 and "index_dip" not in hand["actuated_joints"]
    assert set(hand["torque_limits"]) == set(hand["actuated_joints"])
    index = next(f for f in hand["fingers"] if f["name"] == "index")
    assert index["tip_frame"] == "index/tip" and index["links"]


def test_grasp_presets_are_plan_requests_that_reproduce_the_document_load_cases(client):
    """Each preset of GET /hands/{id} is a POST /grasp-plans body; posted as is, it closes the hand on the
    document's object under the document's load case. quad4's two cases: palm up holds 3 kg, 001's
    friction-only case does not (tests/core/test_presets.py checks the same plans in the core)."""
    presets = {p["name"]: p for p in client.get(f"{API}/hands/quad4").json()["grasp_presets"]}
    assert set(presets) == {"cylinder3kg", "cylinder3kg_friction"}
    palm_up, axial = presets["cylinder3kg"], presets["cylinder3kg_friction"]
    assert palm_up["plan"]["gravity"] == [-9.81, 0.0, 0.0] and axial["plan"]["gravity"] == [0.0, -9.81, 0.0]
    held = client.post(f"{API}/grasp-plans", json=palm_up["plan"] | {"quality": False})
    assert held.status_code == 200, held.text
    assert held.json()["status"] == "feasible" and held.json()["contacts"]
    slips = client.post(f"{API}/grasp-plans", json=axial["plan"] | {"quality": False})
    assert slips.status_code == 200 and slips.json()["status"] == "infeasible"
    assert "index_mcp" in slips.json()["reason"]
    pencil = next(p for p in client.get(f"{API}/hands/dhmn5").json()["grasp_presets"] if p["name"] == "pencil")
    assert pencil["plan"]["close_fingers"] == ["thumb", "index"] == pencil["fingers"]
    pinch = client.post(f"{API}/grasp-plans", json=pencil["plan"] | {"quality": False}).json()
    assert pinch["status"] == "feasible" and {c["finger"] for c in pinch["contacts"]} == {"thumb", "index"}
    bad = client.post(f"{API}/grasp-plans", json=pencil["plan"] | {"close_fingers": ["pinky"]})
    assert bad.status_code == 422 and "finger 'pinky' not found" in bad.json()["error"]["message"]
    uploaded = upload_hand(client, gripper_urdf("No Presets").encode(), "g.urdf").json()["id"]
    assert client.get(f"{API}/hands/{uploaded}").json()["grasp_presets"] == []


def test_unknown_hand_is_404_with_the_uniform_body(client):
    r = client.get(f"{API}/hands/nope")
    assert r.status_code == 404
    assert r.json()["error"]["code"] == "hand_not_found"
    assert "tri8" in r.json()["error"]["message"]  # lists the valid choices


def test_upload_urdf_then_list_get_and_use_it(client, settings):
    r = upload_hand(client, gripper_urdf("My Gripper").encode(), "gripper.urdf")
    assert r.status_code == 201, r.text
    assert r.json()["id"] == "my-gripper" and r.json()["origin"] == "upload"
    assert r.headers["location"] == f"{API}/hands/my-gripper"
    assert r.json()["actuated_count"] == 4 and sorted(r.json()["fingers"]) == ["index", "thumb"]
    ids = [h["id"] for h in client.get(f"{API}/hands").json()["hands"]]
    assert "my-gripper" in ids
    detail = client.get(f"{API}/hands/my-gripper")
    assert detail.status_code == 200 and detail.json()["origin"] == "upload"
    kin = client.post(f"{API}/hands/my-gripper/kinematics", json={"q": {"index_j0": 0.3}})
    assert kin.status_code == 200 and set(kin.json()["fingertips"]) == {"index", "thumb"}
    # the workbench's hand picker lists the API's own catalogue, so it sees the upload too
    assert client.app.state.workbench_library is client.app.state.api.hands
    assert "my-gripper" in [e.id for e in client.app.state.workbench_library.list_hands()]
    assert client.app.state.workbench_library.get_hand("my-gripper").n_act == 4


def test_upload_zip_with_meshes_and_an_explicit_id(client):
    data = zip_bytes(
        {
            "gripper/urdf/g.urdf": gripper_urdf(mesh="package://gripper/meshes/palm.stl"),
            "gripper/meshes/palm.stl": box_stl(),
        }
    )
    r = upload_hand(client, data, "gripper.zip", id="zipped")
    assert r.status_code == 201, r.text
    assert r.json()["id"] == "zipped"
    assert client.get(f"{API}/hands/zipped").status_code == 200


GRIPPER_TOML = """
title = "Gripper with metadata"

[[fingers]]
name = "upper"
links = ["index_proximal", "index_distal"]
tip_link = "index_tip"

[[fingers]]
name = "lower"
links = ["thumb_proximal", "thumb_distal"]
tip_link = "thumb_tip"

[[joints]]
name = "index_j0"
torque_limit = 0.7
torque_provenance = "datasheet"

[[grasp_presets]]
name = "ball"
object = "sphere"
size = [0.012]
mass = 0.02
xyz = [0.0, 0.0, 0.05]
fingers = ["upper", "lower"]
mu = 0.6
gravity = [0.0, 0.0, -9.81]
"""


def test_a_zip_with_a_hand_toml_sets_fingers_limits_and_presets(client, settings):
    data = zip_bytes({"g/g.urdf": gripper_urdf("meta"), "g/hand.toml": GRIPPER_TOML})
    r = upload_hand(client, data, "g.zip")
    assert r.status_code == 201, r.text
    assert r.json()["title"] == "Gripper with metadata"
    assert sorted(r.json()["fingers"]) == ["lower", "upper"], "the hand.toml's finger names, not inferred ones"
    for app_client in (client, TestClient(create_app(settings))):  # and after a restart on the same data folder
        hand = app_client.get(f"{API}/hands/meta").json()
        j0 = next(j for j in hand["joints"] if j["name"] == "index_j0")
        assert (j0["effort_limit"], j0["effort_provenance"]) == (0.7, "datasheet")
        (ball,) = hand["grasp_presets"]
        assert ball["plan"]["object"]["size"] == [0.012] and ball["plan"]["friction"] == {"mu": 0.6, "margin": 1.2}
    planned = client.post(f"{API}/grasp-plans", json=ball["plan"] | {"quality": False})
    assert planned.status_code == 200, planned.text


@pytest.mark.parametrize(
    ("toml", "words"),
    [
        ("[[fingers]\nname = 1", "hand.toml is not valid TOML"),
        ('[[fingers]]\nname = "x"\nlinks = ["nope"]\ntip_link = "index_tip"', "link 'nope' is not in the URDF"),
        ('[[fingers]]\nname = "x"', "hand.toml does not describe this URDF: missing key 'links'"),
        (
            '[[grasp_presets]]\nname = "p"\nobject = "sphere"\nsize = [0.01, 0.02]\nmass = 1\nxyz = [0, 0, 0.05]',
            "grasp preset 'p': sphere size must be",
        ),
    ],
)
def test_a_bad_hand_toml_is_422_naming_the_problem_and_nothing_is_stored(client, toml, words):
    r = upload_hand(client, zip_bytes({"g.urdf": gripper_urdf("bad-meta"), "hand.toml": toml}), "g.zip")
    assert r.status_code == 422, r.text
    assert words in r.json()["error"]["message"]
    assert client.get(f"{API}/hands/bad-meta").status_code == 404


def test_duplicate_ids_are_409(client):
    assert upload_hand(client, gripper_urdf().encode(), "g.urdf").status_code == 201
    r = upload_hand(client, gripper_urdf().encode(), "g.urdf")
    assert r.status_code == 409 and r.json()["error"]["code"] == "conflict"
    r = upload_hand(client, gripper_urdf().encode(), "g.urdf", id="tri8")
    assert r.status_code == 409 and "library" in r.json()["error"]["message"]


def test_delete_upload_204_library_403_unknown_404(client):
    assert upload_hand(client, gripper_urdf().encode(), "g.urdf").status_code == 201
    assert client.delete(f"{API}/hands/gripper").status_code == 204
    assert client.get(f"{API}/hands/gripper").status_code == 404
    r = client.delete(f"{API}/hands/tri8")
    assert r.status_code == 403 and r.json()["error"]["code"] == "forbidden"
    assert client.delete(f"{API}/hands/gripper").status_code == 404
    assert upload_hand(client, gripper_urdf().encode(), "g.urdf").status_code == 201  # the id is free again


def test_wrong_file_type_is_415(client):
    r = upload_hand(client, b"\x89PNG\r\n\x1a\n....", "photo.png")
    assert r.status_code == 415 and r.json()["error"]["field"] == "file"


def test_invalid_urdf_is_422(client):
    r = upload_hand(client, b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e "x">]><robot name="&e;"/>', "evil.urdf")
    assert r.status_code == 422 and r.json()["error"]["code"] == "invalid_urdf"
    r = upload_hand(client, gripper_urdf(mesh="../../etc/passwd.stl").encode(), "g.urdf")
    assert r.status_code == 422


def test_hostile_zips_are_refused(client):
    urdf = gripper_urdf()
    cases = {
        "dotdot": zip_bytes({"g.urdf": urdf, "../evil.stl": box_stl()}),
        "absolute": zip_bytes({"g.urdf": urdf, "/tmp/evil.stl": box_stl()}),
        "symlink": zip_bytes({"g.urdf": urdf}, symlinks={"meshes/link.stl": "/etc/passwd"}),
        "two urdfs": zip_bytes({"a.urdf": urdf, "b.urdf": urdf}),
        "no urdf": zip_bytes({"readme.txt": "hello"}),
        "not a zip": b"PK\x03\x04garbage",
    }
    for name, data in cases.items():
        r = upload_hand(client, data, "hand.zip")
        assert r.status_code == 422, (name, r.text)
        assert set(r.json()["error"]) == {"code", "message", "field"}
    assert client.get(f"{API}/hands").json()["hands"][-1]["origin"] == "library"  # nothing was added


def test_caps_on_size_unpacked_size_and_file_count_are_413(tmp_path):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    client = TestClient(
        create_app(
            Settings(data_dir=tmp_path, max_upload_bytes=64 * 1024, max_unzipped_bytes=256 * 1024, max_zip_files=5)
        )
    )
    r = upload_hand(client, b"<robot>" + b" " * (100 * 1024) + b"</robot>", "big.urdf")
    assert r.status_code == 413 and r.json()["error"]["code"] == "payload_too_large"
    r = upload_hand(client, b"x" * (2 * 1024 * 1024), "huge.urdf")  # over the body cap: refused before parsing
    assert r.status_code == 413 and r.json()["error"]["code"] == "payload_too_large"
    bomb = zip_bytes({"g.urdf": gripper_urdf(), "zeros.bin": b"\0" * (1024 * 1024)})  # ~1 KB packed, 1 MB unpacked
    assert len(bomb) < 64 * 1024
    r = upload_hand(client, bomb, "bomb.zip")
    assert r.status_code == 413 and "unpacks" in r.json()["error"]["message"]
    many = zip_bytes({"g.urdf": gripper_urdf(), **{f"f{i}.txt": "x" for i in range(10)}})
    r = upload_hand(client, many, "many.zip")
    assert r.status_code == 413 and "files" in r.json()["error"]["message"]


def linkage3_zip(toml_text: str) -> bytes:
    folder = Path(__file__).resolve().parents[2] / "hands" / "linkage3"
    return zip_bytes({"l/linkage3.urdf": (folder / "linkage3.urdf").read_text(), "l/hand.toml": toml_text})


def test_an_uploaded_hand_toml_may_carry_linkages(client):
    """An upload's [[linkages]] (document 003's four-bar fingers) become its transmission: its plans are by motor."""
    toml_text = (Path(__file__).resolve().parents[2] / "hands" / "linkage3" / "hand.toml").read_text()
    r = upload_hand(client, linkage3_zip(toml_text), "l.zip", id="my-linkage")
    assert r.status_code == 201, r.text
    preset = client.get(f"{API}/hands/my-linkage").json()["grasp_presets"][0]
    plan = client.post(f"{API}/grasp-plans", json=preset["plan"] | {"quality": False}).json()
    assert set(plan["joint_torques"]) == {"palm_left", "thumb_motor", "left_motor", "right_motor"}
    assert len(plan["passive_joints"]) == 6
    bad = toml_text.replace('mode = "enveloping"', 'mode = "grip"', 1)
    r = upload_hand(client, linkage3_zip(bad), "l.zip", id="bad-linkage")
    assert r.status_code == 422, r.text
    error = r.json()["error"]
    assert error["field"] == "linkages[0].mode" and "valid: enveloping, pinch" in error["message"]
    assert client.get(f"{API}/hands/bad-linkage").status_code == 404
