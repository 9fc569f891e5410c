"""Uploads that tell the truth about the file: flags in the 201 answer and the description, ROS package zips,
422 messages that name the mesh as written and never a server folder."""

from __future__ import annotations

import io
import zipfile

from tests.api.conftest import API, gripper_urdf, upload_hand
from tests.core.hand_file_builders import mimic_hand, placeholder_hand
from tests.core.test_model_file import ros_package


def test_placeholder_efforts_are_flagged_on_upload_and_in_the_description(client):
    r = upload_hand(client, gripper_urdf("Template", effort=1000.0).encode(), "template.urdf")
    assert r.status_code == 201
    # 1000 N·m over a finger of two 40 mm phalanges: kilonewtons at any lever a 10 cm finger has
    flagged = {f["joint"] for f in r.json()["flags"] if f["kind"] == "effort"}
    assert flagged == {"index_j0", "index_j1", "thumb_j0", "thumb_j1"}
    assert all(f["value"] > f["limit"] and f["unit"] == "N" for f in r.json()["flags"])
    detail = client.get(f"{API}/hands/template")
    assert detail.status_code == 200
    assert detail.json()["flags"] == r.json()["flags"]
    plain = upload_hand(client, gripper_urdf("Plain", effort=2.0).encode(), "plain.urdf")
    assert plain.status_code == 201 and plain.json()["flags"] == []


def test_a_contradicting_mimic_range_is_reported_on_upload(client):
    r = upload_hand(client, mimic_hand(2.0, lower=0.0, upper=1.5).encode(), "mimic.urdf")
    assert r.status_code == 201
    [flag] = r.json()["flags"]
    assert flag["kind"] == "mimic_range" and flag["joint"] == "jb" and abs(flag["value"] - 0.5) < 1e-12
    assert client.get(f"{API}/hands/mimic").json()["flags"] == [flag]


def test_the_description_names_the_thumb(client):
    assert client.get(f"{API}/hands/tri9").json()["thumb"] == "thumb"
    r = upload_hand(client, placeholder_hand(effort=1.0).encode(), "p.urdf")
    assert r.status_code == 201 and client.get(f"{API}/hands/placeholder").json()["thumb"] is None


def _zip_folder(folder) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(folder.parent).as_posix())
    return buffer.getvalue()


def test_a_ros_package_zip_uploads(client, tmp_path):
    urdf = ros_package(tmp_path / "src")
    r = upload_hand(client, _zip_folder(urdf.parents[1]), "mypkg.zip", id="rospkg")
    assert r.status_code == 201, r.text
    links = client.get(f"{API}/hands/rospkg").json()["links"]
    assert "palm" in links


def test_a_package_path_leaving_the_upload_is_refused(client, tmp_path):
    urdf = ros_package(tmp_path / "src", "package://mypkg/../../../outside.stl")
    r = upload_hand(client, _zip_folder(urdf.parents[1]), "mypkg.zip", id="escape")
    assert r.status_code == 422 and "leaves the hand's folder" in r.json()["error"]["message"]


def test_a_missing_mesh_is_named_as_written_without_server_paths(client, tmp_path):
    r = upload_hand(client, gripper_urdf("nomesh", mesh="meshes/palm.stl").encode(), "g.urdf")
    assert r.status_code == 422
    message = r.json()["error"]["message"]
    assert "'meshes/palm.stl'" in message
    assert "staging" not in message and str(tmp_path) not in message and "/files" not in message
    assert not any(part.startswith("/") for part in message.split())  # no absolute path at all


def test_the_description_gives_each_actuated_joint_s_closing_direction(client):
    """A tri8 whose flexion axes are negated (limits mirrored) closes toward negative angles: the description
    says −1 from the geometry for those joints, +1 for tri8's own, 0 (held) for the spreads, no entry for none."""
    from app.core.library import get_hand
    from tests.core.test_closing import FLEXION, SPREADS, mirror_urdf

    text = mirror_urdf(get_hand("tri8").urdf_path.read_text(), FLEXION)
    r = upload_hand(client, text.encode(), "mirror.urdf", id="mirror")
    assert r.status_code == 201, r.text
    for hand_id, sign in (("mirror", -1), ("tri8", 1)):
        joints = {j["name"]: j for j in client.get(f"{API}/hands/{hand_id}").json()["joints"]}
        for name in FLEXION:
            assert joints[name]["closing"] == {"direction": sign, "evidence": "geometry"}, (hand_id, name)
        for name in SPREADS:
            assert joints[name]["closing"] == {"direction": 0, "evidence": "held"}
