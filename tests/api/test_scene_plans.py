"""A scene saved from a workbench session plans the same over REST, loads back into a fresh session with the
same plan, undoes joint changes, and exports what the REST answer says (the session's own pipeline with the
real library; a fake view stands in for the browser; the REST API through its test client)."""

from __future__ import annotations

import csv
import io
import json
import math
import time

import numpy as np
import pytest

from app.api.schemas import GraspPlanResponse
from app.core import library
from app.workbench import export, scene_file
from app.workbench.session import Session
from tests.api.conftest import API
from tests.workbench.fakeview import FakeView

HAND = "tri8"  # document 000's hand; its first preset is the 60 mm sphere


def settle(session: Session) -> None:
    for _ in range(3):
        assert session.worker.wait_idle(60.0)
        time.sleep(0.05)


@pytest.fixture
def closed() -> tuple[Session, FakeView]:
    """A tri8 tab closed on its sphere, its quality shown, with a non-default load case and wrench."""
    view = FakeView(HAND)
    session = Session(1, library, view)
    session.request_update()
    view.set_settings(margin=1.3, wrench=(0.05, 0.0, 0.1, 0.0, 0.001, 0.0))
    session.request_update()
    session.request_action("close")
    settle(session)
    yield session, view
    session.close()


def shown(session: Session):
    with session.state.lock:
        return session.state.shown


def test_rest_plans_a_saved_scene_as_the_workbench_did(client, closed) -> None:
    session, view = closed
    plan = shown(session)
    assert plan is not None and plan.epsilon is not None and len(plan.contacts) >= 3
    doc = json.loads(scene_file.dumps(session.history.current))
    response = client.post(f"{API}/grasp-plans", json=doc["plan_request"])  # the sub-document, unchanged
    assert response.status_code == 200, response.text
    rest = response.json()
    assert rest["status"] == plan.status
    assert len(rest["contacts"]) == len(plan.contacts)
    np.testing.assert_allclose([c["position"] for c in rest["contacts"]], [c.p_world for c in plan.contacts], atol=1e-9)
    np.testing.assert_allclose([c["force_world"] for c in rest["contacts"]], plan.forces.f_world, atol=1e-6)
    np.testing.assert_allclose(rest["total_normal_force"], plan.forces.total_normal_force, rtol=1e-6)
    torques = [rest["joint_torques"][n]["torque"] for n in plan.forces.joint_names]
    np.testing.assert_allclose(torques, plan.forces.joint_torque, atol=1e-9)
    assert rest["quality"]["epsilon"] == pytest.approx(plan.epsilon.value, rel=1e-6)
    assert rest["q"] == pytest.approx(dict(session.snapshot().q), abs=1e-12), "the exact closed angles"


def test_a_scene_file_loaded_into_a_fresh_tab_gives_the_same_plan(closed) -> None:
    session, view = closed
    data = scene_file.dumps(session.history.current)
    before = shown(session)

    other_view = FakeView("quad4")  # a new tab on another hand
    other = Session(2, library, other_view)
    try:
        other.request_update()
        settle(other)
        other.request_action("load_scene", ("tri8-scene.json", data))
        settle(other)
        after = shown(other)
        assert other.snapshot().hand_id == HAND
        assert other_view.settings.margin == 1.3 and other_view.settings.wrench[4] == 0.001
        assert after is not None and len(after.contacts) == len(before.contacts)
        np.testing.assert_allclose(after.forces.f_world, before.forces.f_world, atol=1e-9)
        np.testing.assert_allclose(
            [c.p_world for c in after.contacts], [c.p_world for c in before.contacts], atol=1e-12
        )
        assert other.snapshot().q == pytest.approx(session.snapshot().q, abs=1e-12)

        other.request_action("load_scene", ("bad.json", b'{"format": "handbench-scene", "version": 1}'))
        settle(other)
        assert "bad.json: plan_request must be a JSON object" in other_view.messages["scene"]
        assert other.snapshot().hand_id == HAND and other.snapshot().contacts == len(before.contacts), "tab unchanged"
    finally:
        other.close()


def test_undo_restores_the_joint_value_and_redo_takes_it_again(closed) -> None:
    session, view = closed
    closed_q = session.snapshot().q["middle_mcp"]
    # one slider right after closing (which moved every joint): another control, so a step of its own
    view.set_inputs(middle_mcp=-40.0)
    session.request_update()
    assert session.snapshot().q["middle_mcp"] == pytest.approx(math.radians(-40.0))
    undo_steps = view.history[0]
    session.request_action("undo")
    settle(session)
    assert session.snapshot().q["middle_mcp"] == pytest.approx(closed_q, abs=1e-12), "the exact closed angle"
    assert view.history == (undo_steps - 1, 1)
    session.request_action("redo")
    settle(session)
    assert session.snapshot().q["middle_mcp"] == pytest.approx(math.radians(-40.0))
    assert view.history == (undo_steps, 0)


def test_exports_are_the_rest_answer_and_its_tables(client, closed) -> None:
    session, view = closed
    session.request_action("export_json")
    session.request_action("export_contacts")
    session.request_action("export_torques")
    exported = json.loads(view.files[f"{HAND}-plan.json"])
    GraspPlanResponse.model_validate(exported["plan"])  # the REST answer's shape
    assert exported["scene"]["format"] == "handbench-scene"
    rest = client.post(f"{API}/grasp-plans", json=exported["scene"]["plan_request"]).json()
    assert set(exported["plan"]) == set(rest)
    np.testing.assert_allclose(
        [c["force_local"] for c in exported["plan"]["contacts"]],
        [c["force_local"] for c in rest["contacts"]],
        atol=1e-6,
    )

    table = list(csv.reader(io.StringIO(view.files[f"{HAND}-contacts.csv"].decode())))
    assert tuple(table[0]) == export.CONTACT_COLUMNS
    assert "f_n [N]" in table[0] and "x [m]" in table[0] and "friction_use [1]" in table[0]
    rows = table[1:]
    assert len(rows) == len(rest["contacts"])
    col = {name: i for i, name in enumerate(table[0])}
    for row, c in zip(rows, rest["contacts"], strict=True):
        assert row[col["link"]] == c["link"]
        assert float(row[col["f_n [N]"]]) == pytest.approx(c["force_local"][2], abs=1e-6)
        assert float(row[col["x [m]"]]) == pytest.approx(c["position"][0], abs=1e-12)
        assert float(row[col["f_world_z [N]"]]) == pytest.approx(c["force_world"][2], abs=1e-6)
        normal = [float(row[col[f"normal_{a} [1]"]]) for a in "xyz"]
        assert normal == pytest.approx(c["normal"], abs=1e-12) and math.hypot(*normal) == pytest.approx(1.0)

    torques = list(csv.reader(io.StringIO(view.files[f"{HAND}-torques.csv"].decode())))
    assert tuple(torques[0]) == ("joint", "torque [N·m]", "limit [N·m]", "utilisation [1]")
    assert [r[0] for r in torques[1:]] == list(rest["joint_torques"])
    for r in torques[1:]:
        t = rest["joint_torques"][r[0]]
        assert float(r[1]) == pytest.approx(t["torque"], abs=1e-9)
        assert (r[2] == "") == (t["limit"] is None)
