"""`/hands/{id}/kinematics`, `/statics`, `/inverse-dynamics`, `/ik`: answers checked against the core."""

from __future__ import annotations

import json

import numpy as np

from app.api.convert import quat_wxyz
from app.core.dynamics import inverse_dynamics
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.objects import pose_from
from tests.api.conftest import API


def test_kinematics_poses_match_the_core_and_use_wxyz(client):
    q = {"index_mcp": 0.4, "index_pip": 0.3}
    pose = {"position": [0.1, 0.0, 0.0], "quaternion": [np.cos(0.25), 0.0, 0.0, np.sin(0.25)]}
    r = client.post(f"{API}/hands/tri9/kinematics", json={"q": q, "hand_pose": pose})
    assert r.status_code == 200
    hand = get_hand("tri9")
    kin = kinematics(hand, hand.q_from_names(q))
    T = pose_from(pose["position"], pose["quaternion"])
    expected = T @ kin.pose("index/tip")
    tip = r.json()["fingertips"]["index"]
    assert np.allclose(tip["position"], expected[:3, 3], atol=1e-12)
    assert np.allclose(pose_from(tip["position"], tip["quaternion"]), expected, atol=1e-9)
    assert set(r.json()["links"]) == set(hand.doc.links)
    assert r.json()["q"]["index_mcp"] == 0.4


def test_quaternion_helper_round_trips():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q *= np.sign(q[0])
        assert np.allclose(quat_wxyz(pose_from((0, 0, 0), q)[:3, :3]), q, atol=1e-12)


def test_kinematics_rejects_unknown_joints_and_coupled_ones(client):
    r = client.post(f"{API}/hands/tri9/kinematics", json={"q": {"nope": 0.1}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "nope"
    r = client.post(f"{API}/hands/quad4/kinematics", json={"q": {"index_dip": 0.1}})
    assert r.status_code == 422 and "coupled" in r.json()["error"]["message"]


def test_statics_force_to_torques_is_J_transpose_F(client):
    q = {"index_mcp": 0.5, "index_pip": 0.4}
    body = {"q": q, "load": {"link": "index/tip", "force": [0.0, 0.0, -1.0]}}
    r = client.post(f"{API}/hands/tri9/statics", json=body)
    assert r.status_code == 200
    hand = get_hand("tri9")
    kin = kinematics(hand, hand.q_from_names(q))
    tau = kin.point_jacobian("index/tip").T @ np.array([0.0, 0.0, -1.0])
    got = r.json()["joint_torques"]
    assert np.allclose([got[n] for n in hand.actuated_names], tau, atol=1e-12)
    assert r.json()["tip_force"] is None


def test_statics_torques_to_tip_force_and_singularity(client):
    q = {"index_mcp": 0.5, "index_pip": 0.4, "index_dip": 0.3}
    body = {"q": q, "finger_torques": {"finger": "index", "torques": {"index_pip": 0.1}}}
    r = client.post(f"{API}/hands/tri9/statics", json=body)
    assert r.status_code == 200
    tip = r.json()["tip_force"]
    assert tip["magnitude"] > 0 and isinstance(tip["singular"], bool)
    stretched = client.post(f"{API}/hands/tri9/statics", json={**body, "q": {}})  # straight finger
    assert stretched.status_code == 200 and stretched.json()["tip_force"]["singular"] in (True, False)
    wrong = {"q": q, "finger_torques": {"finger": "index", "torques": {"thumb_mcp": 0.1}}}
    r = client.post(f"{API}/hands/tri9/statics", json=wrong)
    assert r.status_code == 422 and r.json()["error"]["field"] == "finger_torques.torques"
    r = client.post(f"{API}/hands/tri9/statics", json={"q": q})
    assert r.status_code == 422  # neither question asked


def test_inverse_dynamics_matches_the_core_and_checks_shapes(client):
    hand = get_hand("tri8")
    n, T = hand.n_act, 5
    rng = np.random.default_rng(0)
    Q, V, A = (rng.uniform(-0.3, 0.3, (T, n)) for _ in range(3))
    order = list(reversed(hand.actuated_names))
    body = {"joint_names": order, "q": Q[:, ::-1].tolist(), "v": V[:, ::-1].tolist(), "a": A[:, ::-1].tolist()}
    r = client.post(f"{API}/hands/tri8/inverse-dynamics", json=body)
    assert r.status_code == 200
    assert r.json()["joint_names"] == order
    expected = inverse_dynamics(hand, Q, V, A)
    assert np.allclose(np.array(r.json()["torques"])[:, ::-1], expected, atol=1e-12)
    short = {"q": Q.tolist(), "v": V[:3].tolist(), "a": A.tolist()}
    r = client.post(f"{API}/hands/tri8/inverse-dynamics", json=short)
    assert r.status_code == 422 and r.json()["error"]["field"] == "v"
    narrow = {"q": Q[:, :3].tolist(), "v": V.tolist(), "a": A.tolist()}
    assert client.post(f"{API}/hands/tri8/inverse-dynamics", json=narrow).status_code == 422
    nan = json.dumps({"q": [[float("nan")] * n], "v": [[0.0] * n], "a": [[0.0] * n]})
    r = client.post(f"{API}/hands/tri8/inverse-dynamics", content=nan, headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "q.0.0"
    r = client.post(f"{API}/hands/nope/inverse-dynamics", json=short)
    assert r.status_code == 404


def test_trajectory_length_is_capped(tmp_path):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    client = TestClient(create_app(Settings(data_dir=tmp_path, max_samples=10)))
    rows = [[0.0] * 8] * 11
    r = client.post(f"{API}/hands/tri8/inverse-dynamics", json={"q": rows, "v": rows, "a": rows})
    assert r.status_code == 422 and "cap" in r.json()["error"]["message"]


def test_ik_with_document_004_coupling_reaches_the_target(client):
    hand = get_hand("dhmn5")
    q_true = hand.q_from_names({"index_mp": 0.5, "index_pip": 0.6, "index_dip": 0.4})
    target = kinematics(hand, q_true).tip("index").tolist()
    coupling = [{"joint": "index_dip", "source": "index_pip", "ratio": 2 / 3}]
    r = client.post(f"{API}/hands/dhmn5/ik", json={"finger": "index", "target": target, "coupling": coupling})
    assert r.status_code == 200, r.text
    q = r.json()["q"]
    assert abs(q["index_dip"] - 2 / 3 * q["index_pip"]) < 1e-9
    assert r.json()["error"] < 1e-6
    assert np.allclose(r.json()["tip"], target, atol=1e-6)


def test_ik_unreachable_is_422_with_a_clear_message(client):
    r = client.post(f"{API}/hands/dhmn5/ik", json={"finger": "index", "target": [1.0, 1.0, 1.0]})
    assert r.status_code == 422
    assert r.json()["error"]["code"] == "unreachable" and "out of reach" in r.json()["error"]["message"]
    r = client.post(f"{API}/hands/dhmn5/ik", json={"finger": "nose", "target": [0, 0, 0.1]})
    assert r.status_code == 422 and "index" in r.json()["error"]["message"]
