"""`POST /grasp-plans`: document 000's example checked by equilibrium, closing a hand, infeasible plans, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.api.conftest import API, document_000_body

TRI8_OPEN = {
    "middle_mcp": -0.5236,
    "middle_ip": 0.5236,
    "left_spread": 1.0472,
    "left_mcp": -0.5236,
    "left_ip": 0.5236,
    "right_spread": 1.0472,
    "right_mcp": -0.5236,
    "right_ip": 0.5236,
}
SPHERE60 = {"kind": "sphere", "size": [0.03], "mass": 0.0385, "pose": {"position": [0.0, 0.0, 0.134508606348]}}


def grasp_matrix_from(contacts: list[dict], ref) -> np.ndarray:
    """(6, 3m) grasp matrix in world coordinates, rebuilt from the response (force_world per contact)."""
    blocks = []
    for c in contacts:
        r = np.asarray(c["position"]) - np.asarray(ref)
        skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        blocks.append(np.vstack([np.eye(3), skew]))
    return np.hstack(blocks)


@pytest.mark.parametrize(("method", "tol"), [("iterative", 1e-9), ("socp", 1e-6)])  # socp: interior point
def test_document_000_example_is_in_equilibrium_from_the_response_numbers(client, method, tol):
    body = document_000_body(method)
    r = client.post(f"{API}/grasp-plans", json=body)
    assert r.status_code == 200
    plan = r.json()
    assert plan["status"] == "feasible" and plan["reason"] == "" and plan["method"] == method
    contacts = plan["contacts"]
    assert len(contacts) == 3
    f_world = np.concatenate([c["force_world"] for c in contacts])
    G = grasp_matrix_from(contacts, plan["reference_point"])
    F0 = np.asarray(body["external_wrench"])
    assert np.linalg.norm(G @ f_world + F0) < tol  # sum f_i = -F0, sum r_i x f_i = 0
    for c in contacts:  # every force inside the tightened cone mu / lambda = 0.25, as reported
        fx, fy, fn = c["force_local"]
        assert fn == pytest.approx(c["normal_force"]) and fn > 0
        assert math.hypot(fx, fy) <= 0.3 / 1.2 * fn + tol / 10
        assert c["cone_margin"] == pytest.approx(0.25 * fn - math.hypot(fx, fy), abs=1e-9)
        assert np.allclose(c["normal"], -np.asarray(c["position"]) / 0.03)
    assert plan["total_normal_force"] == pytest.approx(sum(c["normal_force"] for c in contacts))
    assert plan["quality"]["force_closure"] is True and plan["quality"]["epsilon"] > 0
    assert plan["max_payload"] is None  # no gravity: no weight to carry
    assert plan["joint_torques"] == {} and plan["hand_id"] is None
    assert plan["timings"]["total"] > 0 and plan["timings"]["request"] >= plan["timings"]["total"]


def test_iterative_defaults_are_document_000s(client):
    body = document_000_body("iterative")
    explicit = client.post(f"{API}/grasp-plans", json={**body, "iterative": {"alpha0": 0.3, "beta": 1.2}}).json()
    default = client.post(f"{API}/grasp-plans", json=body).json()
    assert [c["force_local"] for c in explicit["contacts"]] == [c["force_local"] for c in default["contacts"]]


def test_closing_tri8_on_the_sphere_gives_torques_with_limits(client):
    body = {"hand_id": "tri8", "q": TRI8_OPEN, "close": True, "object": SPHERE60, "friction": {"mu": 0.5}}
    r = client.post(f"{API}/grasp-plans", json=body)
    assert r.status_code == 200, r.text
    plan = r.json()
    assert len(plan["contacts"]) >= 3 and plan["hand_id"] == "tri8"
    assert all(c["link"] and c["finger"] for c in plan["contacts"])
    assert set(plan["joint_torques"]) == set(plan["q"])
    for t in plan["joint_torques"].values():
        if t["limit"] is not None:
            assert t["utilisation"] == pytest.approx(abs(t["torque"]) / t["limit"])
    if plan["status"] == "feasible":
        assert plan["max_payload"]["status"] in ("bounded", "unbounded")


def test_an_infeasible_plan_is_a_200_with_the_reason(client):
    body = {
        "hand_id": "tri8",
        "q": TRI8_OPEN,
        "close": True,
        "object": SPHERE60,
        "torque_limits": dict.fromkeys(TRI8_OPEN, 1e-5),
    }
    r = client.post(f"{API}/grasp-plans", json=body)
    assert r.status_code == 200
    assert r.json()["status"] == "infeasible" and "torque" in r.json()["causes"] and r.json()["reason"]


def test_no_contact_is_an_infeasible_200(client):
    far = {**SPHERE60, "pose": {"position": [0.0, 0.0, 1.0]}}
    r = client.post(f"{API}/grasp-plans", json={"hand_id": "tri8", "object": far})
    assert r.status_code == 200
    assert r.json()["status"] == "infeasible" and "no contacts" in r.json()["reason"] and r.json()["contacts"] == []


def test_presets_and_explicit_contacts_on_links(client):
    r = client.post(
        f"{API}/grasp-plans",
        json={
            "hand_id": "tri8",
            "q": TRI8_OPEN,
            "close": True,
            "object": {"kind": "preset", "name": "sphere60", "pose": SPHERE60["pose"]},
        },
    )
    assert r.status_code == 200
    closed = r.json()
    contacts = [{"position": c["position"], "normal": c["normal"], "link": c["link"]} for c in closed["contacts"]]
    r = client.post(
        f"{API}/grasp-plans",
        json={
            "hand_id": "tri8",
            "q": closed["q"],
            "contacts": contacts,
            "mass": 0.1,
            "object_center": SPHERE60["pose"]["position"],
        },
    )
    assert r.status_code == 200 and set(r.json()["joint_torques"]) == set(closed["q"])


def bad(client, body, status=422):
    r = (
        client.post(f"{API}/grasp-plans", json=body)
        if not isinstance(body, str)
        else client.post(f"{API}/grasp-plans", content=body, headers={"content-type": "application/json"})
    )
    assert r.status_code == status, r.text
    assert set(r.json()) == {"error"} and set(r.json()["error"]) == {"code", "message", "field"}
    return r.json()["error"]


def test_bad_input_is_422_naming_the_field(client):
    good = document_000_body()
    assert bad(client, {**good, "friction": {"mu": -0.1}})["field"] == "friction.mu"
    assert bad(client, {**good, "friction": {"mu": 0.3, "margin": 0.9}})["field"] == "friction.margin"
    assert bad(client, {**good, "external_wrench": [1.0, 2.0]})["field"] == "external_wrench"
    assert bad(client, {**good, "method": "newton"})["field"] == "method"
    assert bad(client, {**good, "frictoin": {}})["field"] == "frictoin"  # typos are not silently ignored
    quat = {"position": [0, 0, 0], "quaternion": [1.0, 0.0, 0.0, 1e-3]}  # norm 1 + 5e-7: within tolerance
    assert client.post(f"{API}/grasp-plans", json={**good, "hand_pose": quat}).status_code == 200
    quat["quaternion"] = [1.0, 0.0, 0.0, 2e-3]  # norm 1 + 2e-6
    error = bad(client, {**good, "hand_pose": quat})
    assert error["field"] == "hand_pose.quaternion" and "unit norm" in error["message"]
    assert bad(client, {**good, "contacts": [{"position": [0, 0, 0], "normal": [0, 0, 0]}]})["field"].startswith(
        "contacts.0"
    )
    assert bad(client, {"hand_id": "tri8", "q": {"wrist": 0.1}, "object": SPHERE60})["field"] == "wrist"
    assert bad(client, {**good, "hand_id": "tri8", "torque_limits": {"nope": 1.0}})["field"] == "torque_limits.nope"
    assert (
        bad(client, {**good, "contacts": [{**good["contacts"][0], "link": "left_distal"}]})["field"] == "contacts.link"
    )  # a link needs a hand
    assert bad(client, {})["field"] == "object"


def test_nan_and_infinity_from_python_clients_are_422_not_500(client):
    body = document_000_body()
    text = json.dumps({**body, "mass": float("nan")})
    assert "NaN" in text
    assert bad(client, text)["field"] == "mass"
    body["contacts"][0]["position"][0] = float("inf")
    assert bad(client, json.dumps(body))["field"] == "contacts.0.position.0"
    assert bad(client, json.dumps({**document_000_body(), "q": {"a": float("-inf")}}))["field"] == "q.a"
    assert bad(client, "{not json")["code"] == "invalid_json"


def test_unknown_ids_are_404(client):
    assert bad(client, {"hand_id": "nope", "object": SPHERE60}, 404)["code"] == "hand_not_found"
    assert bad(client, {"object": {"kind": "preset", "name": "nope"}}, 404)["code"] == "object_not_found"
    assert bad(client, {"object": {"kind": "mesh", "mesh_id": "nope", "mass": 1}}, 404)["code"] == "object_not_found"


def test_request_caps(tmp_path):
    client = TestClient(create_app(Settings(data_dir=tmp_path, max_contacts=4, max_body_bytes=20_000)))
    body = document_000_body()
    many = {**body, "contacts": body["contacts"] * 2}
    error = bad(client, many)
    assert error["field"] == "contacts" and "cap of 4" in error["message"]
    huge = {**body, "q": {f"j{i}": 0.0 for i in range(2000)}}
    assert bad(client, huge, 413)["code"] == "payload_too_large"
    chunks = (json.dumps(huge).encode()[k : k + 4096] for k in range(0, 40_000, 4096))  # chunked: no length
    r = client.post(f"{API}/grasp-plans", content=chunks, headers={"content-type": "application/json"})
    assert r.status_code == 413 and r.json()["error"]["code"] == "payload_too_large"


def test_solver_time_limit_is_a_503(tmp_path):
    client = TestClient(create_app(Settings(data_dir=tmp_path, compute_timeout=1e-4)))
    r = client.post(f"{API}/grasp-plans", json=document_000_body())
    assert r.status_code == 503
    assert r.json()["error"]["code"] == "timeout" and r.headers["retry-after"] == "1"


def test_linkage3_plan_reports_motors_and_passive_joints(client):
    """An underactuated hand (hand.toml [[linkages]]): torques by motor, the passive joints' stop reactions
    (0 off the stops: spring + linkage balance them), and the motors within their 1 N·m (document 003)."""
    preset = client.get(f"{API}/hands/linkage3").json()["grasp_presets"][0]
    assert preset["name"] == "sphere35_on_palm"
    r = client.post(f"{API}/grasp-plans", json=preset["plan"])
    assert r.status_code == 200, r.text
    plan = r.json()
    assert plan["status"] == "feasible", plan["reason"]
    assert set(plan["joint_torques"]) == {"palm_left", "thumb_motor", "left_motor", "right_motor"}
    passive = {f"{f}_theta{k}" for f in ("thumb", "left", "right") for k in (2, 3)}
    assert set(plan["passive_joints"]) == passive and set(plan["q"]) > passive
    assert all(abs(v) < 1e-9 for v in plan["passive_joints"].values())
    for name in ("thumb_motor", "left_motor", "right_motor"):
        t = plan["joint_torques"][name]
        assert t["limit"] == 1.0 and 0.0 < t["torque"] <= 1.0
    iterative = client.post(f"{API}/grasp-plans", json=preset["plan"] | {"method": "iterative"})
    assert iterative.status_code == 422 and iterative.json()["error"]["field"] == "method"
