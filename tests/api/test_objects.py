"""`/objects`: presets, mesh uploads (STL / OBJ / PLY / GLB), caps, and planning on an uploaded mesh."""

from __future__ import annotations

import trimesh
from fastapi.testclient import TestClient

from app.core.objects import presets
from app.main import create_app
from app.settings import Settings
from tests.api.conftest import API, box_stl

SPHERE_TOP = [0.0, 0.0, 0.134508606348]


def upload(client, data: bytes, filename: str, **form):
    return client.post(f"{API}/objects", files={"file": (filename, data)}, data=form)


def test_presets_are_listed(client):
    r = client.get(f"{API}/objects")
    assert r.status_code == 200
    objects = {o["id"]: o for o in r.json()["objects"]}
    assert list(objects)[: len(presets())] == list(presets())
    assert objects["sphere60"]["size"] == [0.03] and objects["sphere60"]["origin"] == "preset"
    assert objects["prism"]["kind"] == "mesh" and objects["prism"]["faces"] > 0


def test_upload_each_format_then_get_it(client):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=30.0)  # mm
    for ext in ("stl", "obj", "ply", "glb"):
        r = upload(client, sphere.export(file_type=ext), f"ball.{ext}", id=f"ball-{ext}", scale="0.001")
        assert r.status_code == 201, (ext, r.text)
        info = r.json()
        assert info["id"] == f"ball-{ext}" and info["faces"] == len(sphere.faces) and info["watertight"]
        assert abs(max(info["size"]) - 0.06) < 1e-3  # scaled to m
        assert client.get(f"{API}/objects/ball-{ext}").status_code == 200
    r = upload(client, box_stl(), "palm.stl")
    assert r.status_code == 201 and r.json()["id"].startswith("palm-") and len(r.json()["id"]) == len("palm-") + 8


def test_duplicates_wrong_types_and_garbage(client):
    assert upload(client, box_stl(), "a.stl", id="a").status_code == 201
    assert upload(client, box_stl(), "a.stl", id="a").status_code == 409
    assert upload(client, box_stl(), "a.stl", id="sphere60").status_code == 409  # a preset's name
    r = upload(client, b"solid x\nendsolid x\n", "a.step")
    assert r.status_code == 415 and "stl" in r.json()["error"]["message"]
    r = upload(client, b"not a mesh at all", "b.stl")
    assert r.status_code == 422 and r.json()["error"]["code"] == "invalid_mesh"
    r = upload(client, box_stl(), "c.stl", scale="-1")
    assert r.status_code == 422


def test_face_cap(tmp_path):
    client = TestClient(create_app(Settings(data_dir=tmp_path, max_mesh_faces=100)))
    r = upload(client, trimesh.creation.icosphere(subdivisions=3).export(file_type="stl"), "big.stl")
    assert r.status_code == 422 and "cap" in r.json()["error"]["message"]


def test_plan_on_an_uploaded_mesh_then_delete_it(client):
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    assert upload(client, ball.export(file_type="stl"), "ball.stl", id="ball").status_code == 201
    q_open = {
        "middle_mcp": -0.5236,
        "middle_ip": 0.5236,
        "left_spread": 1.0472,
        "left_mcp": -0.5236,
        "left_ip": 0.5236,
        "right_spread": 1.0472,
        "right_mcp": -0.5236,
        "right_ip": 0.5236,
    }
    body = {
        "hand_id": "tri8",
        "q": q_open,
        "close": True,
        "object": {"kind": "mesh", "mesh_id": "ball", "mass": 0.04, "pose": {"position": SPHERE_TOP}},
    }
    r = client.post(f"{API}/grasp-plans", json=body)
    assert r.status_code == 200, r.text
    assert len(r.json()["contacts"]) >= 3
    no_mass = {**body, "object": {"kind": "mesh", "mesh_id": "ball"}}
    r = client.post(f"{API}/grasp-plans", json=no_mass)
    assert r.status_code == 422 and r.json()["error"]["field"] == "object.mass"
    assert client.delete(f"{API}/objects/ball").status_code == 204
    assert client.post(f"{API}/grasp-plans", json=body).status_code == 404
    assert client.delete(f"{API}/objects/sphere60").status_code == 403
    assert client.delete(f"{API}/objects/ball").status_code == 404
