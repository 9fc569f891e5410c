"""The optional `joint_loads` block of `POST /api/v1/grasp-plans` (issue 16 part 4; document 001's pin check).

The block must equal the core's `plan_joint_loads` on the same request, and its own numbers must agree with each
other (the drive torques with the plan's motor torques when the hand's weight is in the plan)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.core.joint_loads import Pin, plan_joint_loads
from app.core.library import get_hand
from app.core.plan import plan_grasp
from app.core.presets import grasp_preset
from tests.api.conftest import API
from tests.plans import preset_request

PIN = {"pin_diameter": 0.003, "pin_length": 0.008}


def preset_body(client, hand_id: str, name: str) -> dict:
    r = client.get(f"{API}/hands/{hand_id}")
    assert r.status_code == 200
    return next(p for p in r.json()["grasp_presets"] if p["name"] == name)["plan"]


def test_block_equals_the_core_and_its_drive_torques_the_plans(client):
    body = {**preset_body(client, "quad4", "cylinder3kg"), "hand_gravity": True, "joint_loads": PIN}
    r = client.post(f"{API}/grasp-plans", json=body)
    assert r.status_code == 200
    answer = r.json()
    block = answer["joint_loads"]
    assert block["pin"]["shear_planes"] == 2 and block["pin"]["material"]["allowable"] == pytest.approx(260e6 / 1.5)
    assert "not a finite-element analysis" in block["method"] and block["warnings"] == []
    hand = get_hand("quad4")
    assert [j["joint"] for j in block["joints"]] == list(hand.joint_names)
    drive = np.array([j["drive_torque"] for j in block["joints"]])
    motors = np.array([answer["joint_torques"][n]["torque"] for n in hand.actuated_names])
    assert np.allclose(hand.S.T @ drive, motors, atol=1e-9)  # J_hᵀ f + g(q): the plan's torques
    request = preset_request(hand, grasp_preset(hand, "cylinder3kg"), hand_gravity=True)
    core = {x.joint: x for x in plan_joint_loads(plan_grasp(request), request, Pin(0.003, 0.008)).loads}
    for j in block["joints"]:
        x = core[j["joint"]]
        assert j["force_world"] == pytest.approx(x.force_world.tolist(), abs=1e-9)
        assert j["radial_force"] == pytest.approx(x.radial_force, abs=1e-9)
        shear = j["radial_force"] / (2 * math.pi * 0.0015**2)
        assert j["pin"]["shear"] == pytest.approx(shear, rel=1e-9, abs=1e-9)


def test_without_a_pin_own_material_and_bad_blocks(client):
    body = preset_body(client, "quad4", "cylinder3kg")
    r = client.post(f"{API}/grasp-plans", json={**body, "joint_loads": {}})
    assert r.status_code == 200
    block = r.json()["joint_loads"]
    assert block["pin"] is None and all(j["pin"] is None for j in block["joints"]) and len(block["joints"]) == 13
    assert client.post(f"{API}/grasp-plans", json=body).json()["joint_loads"] is None  # not asked: not computed

    steel = {"name": "steel 45", "yield_strength": 355e6, "safety_factor": 2.0}
    r = client.post(f"{API}/grasp-plans", json={**body, "joint_loads": {**PIN, "shear_planes": 1, "material": steel}})
    assert r.status_code == 200
    block = r.json()["joint_loads"]
    assert block["pin"]["material"]["allowable"] == pytest.approx(177.5e6)
    j = max(block["joints"], key=lambda x: x["radial_force"])
    assert j["pin"]["shear"] == pytest.approx(j["radial_force"] / (math.pi * 0.0015**2), rel=1e-9)  # single shear

    for joint_loads, field in (
        ({"pin_diameter": 0.003}, "joint_loads.pin_length"),
        ({**PIN, "shear_planes": 3}, "joint_loads.shear_planes"),
        ({**PIN, "pin_diameter": -1}, "joint_loads.pin_diameter"),
        ({**PIN, "material": "unobtainium"}, "joint_loads.material"),
    ):
        r = client.post(f"{API}/grasp-plans", json={**body, "joint_loads": joint_loads})
        assert r.status_code == 422, joint_loads
        assert r.json()["error"]["field"].startswith(field)
    contacts = [{"position": [0, 0, 0], "normal": [0, 0, 1]}, {"position": [0, 0, 0.1], "normal": [0, 0, -1]}]
    r = client.post(f"{API}/grasp-plans", json={"contacts": contacts, "joint_loads": {}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "joint_loads"  # needs a hand


def test_an_infeasible_plan_says_whose_forces_load_the_joints(client):
    body = {**preset_body(client, "quad4", "cylinder3kg_friction"), "joint_loads": PIN}
    r = client.post(f"{API}/grasp-plans", json=body)
    assert r.status_code == 200 and r.json()["status"] == "infeasible"
    block = r.json()["joint_loads"]
    assert any("least-relaxed forces" in w for w in block["warnings"]) and len(block["joints"]) == 13
