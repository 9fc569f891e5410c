"""`POST /grasp-plans` with the hand inside the object: `penetrating`, never feasible (issue 10, defect 3);
`warnings`, `max_penetration` and `penetrating_links` in every answer.

The reference depth is a closed form: tri8's middle fingertip is a sphere, and so is the object, so the
fingertip is r + R - |c_tip - c_object| inside it.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.api.schemas import GraspPlanResponse
from app.core.kinematics import kinematics
from app.core.library import get_hand
from tests.api.conftest import API, document_000_body
from tests.api.test_grasp_plans import SPHERE60, TRI8_OPEN

FLEX_JOINT, FINGER_LINK = "middle_ip", "middle_distal"


def fingertip_depth(q: dict[str, float]) -> float:
    """How deep tri8's middle fingertip sphere is inside SPHERE60 at joint values `q` (m)."""
    hand = get_hand("tri8")
    kin = kinematics(hand, hand.q_from_names(q))
    tip = next(s for s in hand.collisions if s.link == FINGER_LINK and s.kind == "sphere")
    c_tip = (kin.pose(FINGER_LINK) @ tip.T_link_shape)[:3, 3]
    centre = np.asarray(SPHERE60["pose"]["position"])
    return tip.geometry.radius + SPHERE60["size"][0] - float(np.linalg.norm(c_tip - centre))


@pytest.fixture
def flexed(client) -> dict[str, float]:
    """tri8 closed on the sphere by the API, then its middle fingertip flexed 0.2 rad into it."""
    r = client.post(f"{API}/grasp-plans", json={"hand_id": "tri8", "q": TRI8_OPEN, "close": True, "object": SPHERE60})
    assert r.status_code == 200 and r.json()["status"] == "feasible" and r.json()["max_penetration"] == 0.0
    q = dict(r.json()["q"])
    q[FLEX_JOINT] += 0.2
    return q


def test_a_finger_through_the_object_is_penetrating_with_its_depth(client, flexed) -> None:
    r = client.post(f"{API}/grasp-plans", json={"hand_id": "tri8", "q": flexed, "object": SPHERE60})
    assert r.status_code == 200
    plan = r.json()
    GraspPlanResponse.model_validate(plan)
    depth = fingertip_depth(flexed)
    assert plan["status"] == "penetrating"
    assert plan["max_penetration"] == pytest.approx(depth, abs=1e-4) and depth > 4e-3
    assert f"link '{FINGER_LINK}' is {depth * 1e3:.1f} mm inside the object (tolerance 1.0 mm)" in plan["reason"]
    (link,) = plan["penetrating_links"]
    assert link["link"] == FINGER_LINK and link["finger"] == "middle" and link["depth"] == plan["max_penetration"]
    assert plan["causes"][0] == "penetration" and plan["quality"] is None and plan["max_payload"] is None
    assert plan["contacts"] and plan["total_normal_force"] is not None, "forces are still reported"


def test_a_looser_tolerance_makes_the_same_grasp_feasible_and_warns(client, flexed) -> None:
    depth = fingertip_depth(flexed)
    body = {"hand_id": "tri8", "q": flexed, "object": SPHERE60, "penetration_tolerance": depth + 1e-4}
    r = client.post(f"{API}/grasp-plans", json=body)
    assert r.status_code == 200
    plan = r.json()
    assert plan["status"] == "feasible" and plan["penetrating_links"] == [] and plan["quality"] is not None
    assert plan["max_penetration"] == pytest.approx(depth, abs=1e-4)
    assert any(f"'{FINGER_LINK}'" in w and "within the" in w for w in plan["warnings"])


@pytest.mark.parametrize("tolerance", [-0.001, "1 mm", None])
def test_a_bad_tolerance_is_a_422_naming_the_field(client, tolerance) -> None:
    r = client.post(f"{API}/grasp-plans", json={**document_000_body(), "penetration_tolerance": tolerance})
    assert r.status_code == 422
    assert "penetration_tolerance" in r.json()["error"]["field"]


def test_explicit_contacts_are_never_penetrating(client) -> None:
    r = client.post(f"{API}/grasp-plans", json=document_000_body())
    assert r.status_code == 200
    plan = r.json()
    assert plan["status"] == "feasible" and plan["max_penetration"] == 0.0 and plan["penetrating_links"] == []
    assert plan["warnings"] == [] and plan["quality"]["force_closure"] is True


def test_the_openapi_text_documents_the_penetrating_status(client) -> None:
    schemas = client.get("/openapi.json").json()["components"]["schemas"]
    status = schemas["GraspPlanResponse"]["properties"]["status"]
    assert (
        status["enum"] == ["feasible", "infeasible", "penetrating"] and "penetration_tolerance" in status["description"]
    )
    field = schemas["GraspPlanRequest"]["properties"]["penetration_tolerance"]
    assert field["minimum"] == 0 and field["default"] == 1e-3
