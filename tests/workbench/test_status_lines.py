"""The workbench's status and quality lines never contradict the plan (issue 10, defects 3 and 5):
status and reason first, then the warnings, then the quality line; a green tick only for a feasible
plan without warnings; no "force closure ✓" beside a plan no forces can hold; no quality for a hand
inside the object. Then the same through a session (the live fast path) and a real viser tab (markers).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from app.core import library
from app.core.contact import shape_distances
from app.core.grasp import contact_from_normal
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.plan import GraspRequest, plan_grasp
from app.core.presets import grasp_preset
from app.workbench.drawing import PENETRATING_RGB, visual_links
from app.workbench.overlay import PENETRATION_COLOR
from app.workbench.panels import plan_line, quality_line
from app.workbench.session import Session
from app.workbench.view import ClientView
from tests.plans import preset_request
from tests.workbench.fakeview import FakeView
from tests.workbench.headless import headless_client
from tests.workbench.tinyhands import TinyLibrary

FLEX_JOINT, FINGER_LINK = "middle_ip", "middle_distal"  # tri8: flexing past contact pushes the fingertip in


def lines(plan) -> list[str]:
    return plan_line(plan, live=True).split("  \n")


def test_an_infeasible_plan_with_closed_geometry_does_not_claim_force_closure() -> None:
    """quad4's friction-only cylinder: the contacts' cones close, but the index motor cannot push hard enough."""
    hand = get_hand("quad4")
    p = grasp_preset(hand, "cylinder3kg_friction")
    plan = plan_grasp(preset_request(hand, p))
    assert plan.status == "infeasible" and plan.closure.closed, "the case the line must word carefully"
    quality = quality_line(plan)
    assert quality.startswith("the contacts' geometry has force closure (ε = ")
    assert "but no forces within the limits hold this load" in quality and "✓" not in quality
    head = lines(plan)[0]
    assert head == f"✗ **infeasible** — {plan.reason}" and "torque" in head


def test_a_feasible_plan_without_closure_is_a_warning_not_a_green_tick() -> None:
    contacts = (contact_from_normal([0.03, 0, 0], [-1, 0, 0]), contact_from_normal([-0.03, 0, 0], [1, 0, 0]))
    plan = plan_grasp(GraspRequest(contacts=contacts, object_center=np.zeros(3), gravity=np.zeros(3)))
    assert plan.status == "feasible" and not plan.closure.closed
    shown = lines(plan)
    assert shown[:2] == ["⚠ **feasible**, with warnings:", "⚠ holds this load only: no force closure (ε = 0)"]
    assert abs(plan.forces.total_normal_force) < 1e-9  # no load, no squeeze: round-off only
    assert shown[2].startswith("2 contacts · ΣFn = 0 N · ")  # not "-2.24e-17 N"
    assert "✓" not in plan_line(plan, live=True) + quality_line(plan)
    assert quality_line(plan).startswith("ε = 0 · no force closure")


def test_a_penetrating_plan_says_so_first_and_claims_no_quality() -> None:
    hand = get_hand("tri8")
    p = grasp_preset(hand, "sphere60")
    obj = p.grasp_object()
    closed = plan_grasp(GraspRequest(hand=hand, q=p.q_open(hand), close=True, obj=obj, close_fingers=p.fingers))
    q = closed.q.copy()
    q[hand.actuated_names.index(FLEX_JOINT)] += 0.2
    plan = plan_grasp(GraspRequest(hand=hand, q=q, obj=obj))
    assert lines(plan)[0] == f"✗ **penetrating** — {plan.reason}"
    assert plan.reason.startswith(f"link '{FINGER_LINK}' is {plan.max_penetration * 1e3:.1f} mm inside the object")
    assert quality_line(plan) == "quality not assessed: the hand is inside the object"


# ---- a session on the real tri8: the live fast path ----------------------------------------------------


def settle(session: Session) -> None:
    for _ in range(2):
        assert session.worker.wait_idle(60.0)
        time.sleep(0.05)


def link_depth(hand, q, obj, link: str) -> float:
    """How deep `link` is inside the object (m), from coal's shape-by-shape signed distances."""
    return -min(d.distance for d in shape_distances(kinematics(hand, q), obj) if d.shape.link == link)


def test_a_slider_dragged_through_the_object_turns_the_live_status_penetrating_and_back() -> None:
    view = FakeView("tri8")
    session = Session(1, library, view)
    try:
        session.request_update()
        session.request_action("close")
        settle(session)
        hand = library.get_hand("tri8")
        closed = session.snapshot()
        assert closed.status == "feasible" and closed.max_penetration == 0.0
        qualities = len(view.qualities)

        view.set_inputs(**{FLEX_JOINT: math.degrees(closed.q[FLEX_JOINT] + 0.2)})  # the slider past contact
        session.request_update()
        live = view.last
        assert live.request.diagnose is False and live.request.quality is False, "the fast path"
        snap = session.snapshot()
        depth = link_depth(hand, live.q, live.obj, FINGER_LINK)
        assert depth > 4e-3
        assert snap.status == "penetrating" and snap.penetrating_links == (FINGER_LINK,)
        assert snap.max_penetration == pytest.approx(depth, abs=1e-4)
        assert f"link '{FINGER_LINK}' is {depth * 1e3:.1f} mm inside the object" in snap.reason
        assert plan_line(live.plan, live=True).startswith("✗ **penetrating** — ")
        settle(session)
        assert len(view.qualities) == qualities, "no quality job for a penetrating plan"
        assert session.snapshot().epsilon is None

        view.set_inputs(**{FLEX_JOINT: math.degrees(closed.q[FLEX_JOINT] + 0.03)})  # back, < 1 mm deep
        session.request_update()
        settle(session)
        snap = session.snapshot()
        depth = link_depth(hand, view.last.q, view.last.obj, FINGER_LINK)
        assert 0.0 < depth < 1e-3
        assert snap.status == "feasible" and snap.max_penetration == pytest.approx(depth, abs=1e-4)
        assert snap.warnings and f"'{FINGER_LINK}'" in snap.warnings[0] and snap.epsilon is not None
    finally:
        session.close()


def test_the_object_moved_into_a_finger_in_a_session_is_penetrating() -> None:
    view = FakeView("tri8")
    session = Session(1, library, view)
    try:
        session.request_update()
        session.request_action("close")
        settle(session)
        plan = view.last.plan
        c = next(c for c in plan.contacts if c.link == FINGER_LINK)
        position, wxyz = view.pose
        view.set_object(pose=(tuple(np.asarray(position) - 0.005 * c.normal), wxyz))  # the gizmo, 5 mm in
        session.request_update()
        snap = session.snapshot()
        depth = link_depth(library.get_hand("tri8"), view.last.q, view.last.obj, FINGER_LINK)
        assert snap.status == "penetrating" and snap.penetrating_links[0] == FINGER_LINK
        assert snap.max_penetration == pytest.approx(depth, abs=1e-4) and depth > 4e-3
    finally:
        session.close()


# ---- a real viser tab (headless websocket client): the red markers -----------------------------------


def link_colors(view: ClientView, link_index: int) -> np.ndarray:
    """The colours the tab's hand nodes hold for one link's visual instances."""
    rows = [
        node.batched_colors[batch.links == link_index]
        for batch, node in zip(view.drawing._batches, view.drawing._nodes, strict=True)
    ]
    return np.concatenate(rows)


def test_a_tab_marks_the_penetrating_link_red_with_a_red_sphere(tmp_path: Path) -> None:
    tiny = TinyLibrary(tmp_path)
    with headless_client() as (_, client):
        view = ClientView(client, ["tiny2", "tiny3"], "tiny3")
        session = Session(client.client_id, tiny, view)
        try:
            session.request_update()
            session.request_action("close")
            settle(session)
            assert session.snapshot().status == "feasible" and "penetrations" not in view.overlay._nodes
            slider = view.panels.hand.sliders["f0_prox"]
            slider.value = float(slider.value) + 10.0  # deg: the finger through the ball
            session.request_update()
            snap = session.snapshot()
            plan = session.result.plan
            assert snap.status == "penetrating" and snap.penetration_markers == len(plan.penetrations) >= 1
            node = view.overlay._nodes["penetrations"]
            n = len(plan.penetrations)
            assert node.visible and np.allclose(node.batched_positions[:n], [d.p_world for d in plan.penetrations])
            assert np.all(node.batched_colors[:n] == PENETRATION_COLOR) and np.all(node.batched_scales[:n] > 0)
            assert "✗ **penetrating** — link 'f0_" in view.panels.status_text
            assert view.panels.quality_text == "quality not assessed: the hand is inside the object"
            names = visual_links(tiny.get_hand("tiny3"))
            red = {names.index(d.link) for d in plan.penetrations}
            assert set(view.drawing.highlighted) == red
            for i, name in enumerate(names):
                colors = link_colors(view, i)
                assert np.all(colors == PENETRATING_RGB) == (i in red), f"{name} red iff it penetrates"

            slider.value = float(slider.value) - 10.0  # back out
            session.request_update()
            settle(session)
            assert session.snapshot().penetration_markers == 0 and node.visible is False
            assert view.drawing.highlighted == () and not np.any(
                np.all(link_colors(view, min(red)) == PENETRATING_RGB, axis=1)
            )
        finally:
            session.close()


def test_a_payload_of_round_off_is_no_payload() -> None:
    """A bounded payload of 6.7e-13 kg (what the panel used to print) reads as no load at all."""
    from dataclasses import replace as with_mass

    from app.workbench.panels import payload_text

    hand = get_hand("tri8")
    plan = plan_grasp(preset_request(hand, grasp_preset(hand, "sphere60")))
    assert plan.payload is not None and plan.payload.status == "bounded"
    tiny = with_mass(plan.payload, mass=6.74e-13, weight=6.74e-13 * 9.81)
    assert payload_text(tiny) == "cannot hold any load (max payload below 0.1 g)"
    heavy = with_mass(plan.payload, mass=3.049, weight=3.049 * 9.81)
    assert payload_text(heavy) == "max payload 3.05 kg"
