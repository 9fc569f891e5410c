"""`/hands/{id}/step-torques`, `/force-map` and the grasp plan's `friction_use`: status first, then the fields,
then the numbers equal to the core's (and to a hand computation for the friction use)."""

from __future__ import annotations

import numpy as np

from app.core import analyses
from app.core.library import get_hand
from tests.api.conftest import API, document_000_body

STEP = {
    "finger": "middle",
    "q_open": {"middle_mcp": -0.5, "middle_ip": 0.5},
    "q_closed": {"middle_mcp": -0.2, "middle_ip": 0.8},
    "gravity": [0.0, 1.0, -9.0],
}


def test_step_torques_answer_the_cores_numbers(client):
    r = client.post(f"{API}/hands/tri8/step-torques", json=STEP)
    assert r.status_code == 200
    body = r.json()
    assert set(body) == {"finger", "joint_names", "t", "q", "torques", "limits", "passive"}
    assert body["finger"] == "middle" and body["joint_names"] == ["middle_mcp", "middle_ip"]
    assert body["passive"] == {}  # a linear hand: every actuated joint is a motor
    hand = get_hand("tri8")
    core = analyses.step_torques(
        hand, "middle", hand.q_from_names(STEP["q_open"]), hand.q_from_names(STEP["q_closed"]), STEP["gravity"]
    )
    assert np.array_equal(body["t"], core.t) and np.array_equal(body["q"], core.q)
    assert np.array_equal(body["torques"], core.tau)
    assert body["limits"] == {"middle_mcp": 0.1, "middle_ip": 0.05}
    assert body["q"][0] == [-0.5, 0.5] and np.allclose(body["q"][-1], [-0.2, 0.8], atol=1e-15)


def test_step_torques_of_a_linkage_finger_are_its_motors(client):
    """linkage3's thumb: one motor drives θ1, θ2, θ3; the passive joints' outside torques come back by name."""
    hand = get_hand("linkage3")
    q_open = hand.q_neutral
    q_closed = q_open.copy()
    q_closed[hand.actuated_names.index("thumb_theta2")] = 0.4
    body = {
        "finger": "thumb",
        "q_open": dict(zip(hand.actuated_names, q_open.tolist(), strict=True)),
        "q_closed": dict(zip(hand.actuated_names, q_closed.tolist(), strict=True)),
        "samples": 11,
    }
    r = client.post(f"{API}/hands/linkage3/step-torques", json=body)
    assert r.status_code == 200
    out = r.json()
    core = analyses.step_torques(hand, "thumb", q_open, q_closed, samples=11)
    assert out["joint_names"] == ["thumb_motor"] and np.array_equal(out["torques"], core.tau)
    assert set(out["passive"]) == {"thumb_theta2", "thumb_theta3"}
    assert np.array_equal(out["passive"]["thumb_theta2"], core.passive_tau[:, 0])


def test_step_torques_take_a_duration_and_a_sample_count(client):
    r = client.post(f"{API}/hands/tri8/step-torques", json={**STEP, "duration": 1.5, "samples": 11})
    assert r.status_code == 200
    t = r.json()["t"]
    assert len(t) == 11 and t[-1] == 1.5 and np.allclose(np.diff(t), 0.15)


def test_step_torques_refuse_bad_ids_and_fields(client):
    assert client.post(f"{API}/hands/no-such-hand/step-torques", json=STEP).status_code == 404
    r = client.post(f"{API}/hands/tri8/step-torques", json={**STEP, "finger": "pinky"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "finger"
    assert "available: middle, left, right" in r.json()["error"]["message"]
    r = client.post(f"{API}/hands/tri8/step-torques", json={**STEP, "q_open": {"nope": 0.1}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "nope"
    assert client.post(f"{API}/hands/tri8/step-torques", json={**STEP, "samples": 1}).status_code == 422
    assert client.post(f"{API}/hands/tri8/step-torques", json={**STEP, "extra": 1}).status_code == 422


def test_force_map_answers_the_cores_numbers_with_null_where_singular(client):
    body = {"finger": "index", "torques": {"index_mcp": 0.03}, "grid": 5}  # index_pip unnamed: 0 N·m
    r = client.post(f"{API}/hands/quad4/force-map", json=body)
    assert r.status_code == 200
    got = r.json()
    assert set(got) == {"finger", "joint_a", "joint_b", "a", "b", "force", "torques", "ranges_from"}
    assert (got["joint_a"], got["joint_b"], got["ranges_from"]) == ("index_mcp", "index_pip", "the joint limits")
    assert got["torques"] == {"index_mcp": 0.03, "index_pip": 0.0}
    hand = get_hand("quad4")
    core = analyses.force_map(hand, "index", (0.03, 0.0), np.asarray(hand.q_neutral, dtype=float), grid=5)
    assert np.array_equal(got["a"], core.a) and np.array_equal(got["b"], core.b)
    force = np.array([[np.nan if x is None else x for x in row] for row in got["force"]])
    assert np.isnan(core.force).any(), "the straight finger is singular: null in the answer"
    assert np.array_equal(force, core.force, equal_nan=True)


def test_force_map_defaults_to_the_motor_limits_over_the_documents_ranges(client):
    r = client.post(f"{API}/hands/tri8/force-map", json={"finger": "middle"})
    assert r.status_code == 200
    got = r.json()
    assert got["ranges_from"] == "the document's operating ranges"
    assert got["torques"] == {"middle_mcp": 0.1, "middle_ip": 0.05}
    assert len(got["force"]) == len(got["a"]) == analyses.FORCE_MAP_GRID


def test_force_map_refuses_bad_ids_and_fields(client):
    assert client.post(f"{API}/hands/no-such-hand/force-map", json={"finger": "middle"}).status_code == 404
    r = client.post(f"{API}/hands/tri8/force-map", json={"finger": "middle", "torques": {"left_mcp": 0.1}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "torques"
    assert "valid: middle_mcp, middle_ip" in r.json()["error"]["message"]
    r = client.post(f"{API}/hands/tri8/force-map", json={"finger": "thumb"})
    assert r.status_code == 422 and r.json()["error"]["field"] == "finger"
    assert client.post(f"{API}/hands/tri8/force-map", json={"finger": "middle", "grid": 1000}).status_code == 422


def test_grasp_plan_reports_each_contacts_friction_use(client):
    """friction_use = |f_t| / (mu f_n) from the answer's own contact-frame forces, mu = 0.3 of the request."""
    r = client.post(f"{API}/grasp-plans", json=document_000_body("socp"))
    assert r.status_code == 200
    contacts = r.json()["contacts"]
    assert len(contacts) == 3
    for c in contacts:
        fx, fy, fn = c["force_local"]
        assert abs(c["friction_use"] - np.hypot(fx, fy) / (0.3 * fn)) < 1e-12
        assert c["friction_use"] <= 1.0 / 1.2 + 1e-6  # the plan keeps inside the tightened cone mu / lambda
