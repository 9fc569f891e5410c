"""`ClientView` against a real viser server whose client is a headless websocket (no browser)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.workbench.session import Session
from app.workbench.view import ClientView
from tests.workbench.headless import headless_client
from tests.workbench.tinyhands import TinyLibrary


@pytest.fixture(scope="module")
def library(tmp_path_factory: pytest.TempPathFactory) -> TinyLibrary:
    return TinyLibrary(Path(tmp_path_factory.mktemp("hands")))


@pytest.fixture
def tab(library: TinyLibrary):
    with headless_client() as (_, client):
        view = ClientView(client, ["tiny2", "tiny3"], "tiny3")
        session = Session(client.client_id, library, view)
        session.request_update()
        yield session, view
        session.close()


def settle(session: Session) -> None:
    for _ in range(2):
        assert session.worker.wait_idle(20.0)


def test_a_tab_draws_the_hand_as_batched_nodes_and_its_object(tab) -> None:
    session, view = tab
    assert f'data-session-id="{session.session_id}"' in view.panels.header.content, "the tab's id: an attribute"
    assert "Session" not in view.panels.header.content, "no internal words in the panel"
    # 3 fingers of a spread, a proximal and a distal joint coupled to the proximal one (tinyhands.py)
    assert view.panels.status_text.startswith("**tiny3** · 9 joints: 6 motors, 3 coupled\n")
    assert view.drawing.instance_count == 10 and len(view.drawing._nodes) == 1, "10 boxes in one node"
    assert view.object.gizmo is not None and np.allclose(view.object.pose()[0], (0.0, 0.0, 0.06))
    offset = np.asarray(view.object.gizmo.position) - (0.0, 0.0, 0.06)
    assert offset[2] > 0.018, "the gizmo sits above the ball (away from the palm), outside it: it covers no contact"
    assert np.allclose(view.object._mesh.position, -view.object.offset), "the ball hangs back at its own place"
    assert list(view.panels.hand.sliders) == ["f0_base", "f0_prox", "f1_base", "f1_prox", "f2_base", "f2_prox"]
    assert view.panels.object.picker.value == "ball (document)"
    hand_tab = view.panels.hand._container
    assert view.panels.hand._folder._impl.parent_container_id == hand_tab._id, "the sliders live in the Hand tab"


def test_closing_draws_one_arrows_node_and_one_cones_node(tab) -> None:
    session, view = tab
    session.request_action("close")
    settle(session)
    snap = session.snapshot()
    assert snap.contacts == 3 and snap.arrows == 3 and snap.cones == 3 and snap.status == "feasible"
    cones = view.overlay._nodes["cones"]
    assert cones.batched_positions.shape == (8, 3), "room for 8 cones: contacts coming and going re-send arrays"
    assert np.all(cones.batched_scales[3:] == 0) and np.all(cones.batched_scales[:3] > 0), "5 hidden instances"
    assert view.overlay._arrows is not None and view.overlay._arrows.points.shape == (3, 2, 3)
    assert "feasible" in view.panels.status_text and "ε =" in view.panels.quality_text
    assert view.panels.header.content.count('data-hb-joint="f0_') == 2, "one torque bar per actuated joint"
    assert float(view.panels.hand.sliders["f0_prox"].value) > -8.0


def test_the_gizmo_moves_the_object_and_contacts_follow(tab) -> None:
    session, view = tab
    session.request_action("close")
    settle(session)
    view.object.gizmo.position = (0.0, 0.0, 0.2)  # as a drag would leave it
    session.request_update()
    snap = session.snapshot()
    assert snap.contacts == 0 and snap.arrows == 0
    expected = np.array([0.0, 0.0, 0.2]) + snap.scene.object_in_gizmo  # the gizmo holds the object at its offset
    assert snap.object_position == pytest.approx(expected) and snap.object_wxyz == pytest.approx((1, 0, 0, 0))
    assert snap.scene is not None and snap.scene.image_size == (800, 600), "the camera the (fake) browser reported"
    assert snap.scene.gizmo_position == pytest.approx((0.0, 0.0, 0.2)) and 0.015 <= snap.scene.gizmo_scale <= 0.035
    assert view.overlay._arrows.visible is False
    assert "no contact" in view.panels.status_text


def test_a_bad_mass_is_shown_in_the_object_tab(tab) -> None:
    session, view = tab
    view.panels.object.mass.value = -3.0
    session.request_update()
    assert "mass must be a positive number" in view.panels.object.message.content
    assert session.snapshot().error is None and session.snapshot().object == "ball"


def test_picking_a_preset_sets_the_forces_tab_and_the_friction(tab) -> None:
    session, view = tab
    forces = view.panels.forces
    assert forces.margin.value == 1.2 and tuple(forces.gravity.value) == (0.0, 0.0, -9.81)
    requests = session.snapshot().requests
    view.panels.object.picker.value = "ball sideways (document)"  # the panel's own callback runs, as on a click
    assert forces.margin.value == 1.5 and tuple(forces.gravity.value) == (0.0, -9.81, 0.0)
    assert view.panels.object.mu.value == 0.8
    snap = session.snapshot()
    assert snap.requests == requests + 1, "one pass for the new object, none for the fields set with it"
    assert session.result.request.margin == 1.5 and session.result.obj.mu == 0.8


def test_an_infeasible_plan_says_it_is_finding_the_cause_then_names_it(tab) -> None:
    session, view = tab
    session.request_action("close")
    settle(session)
    view.panels.object.mu.value = 0.0  # frictionless: the ball slips
    session.request_update()
    assert "infeasible** — finding the cause…" in view.panels.status_text
    assert np.all(view.overlay._nodes["cones"].batched_colors[:3] == (150, 150, 150)), "grey: forces unknown yet"
    settle(session)
    status = view.panels.status_text
    assert "infeasible" in status and "finding the cause" not in status
    assert session.snapshot().reason in status, "the cause, as the session reports it"
    assert "ε =" in view.panels.quality_text


def test_clicking_a_contact_shows_its_forces_as_the_plan_has_them(tab) -> None:
    session, view = tab
    session.request_action("close")
    settle(session)
    plan = session.result.plan
    view.inspect_contact(1)
    card = view.view_panel.inspect.content
    c, f = plan.contacts[1], plan.forces
    assert card.startswith("**Contact 2**") and f"`{c.link}`" in card
    assert f"Fn = {f.f_contact[1, 2]:.3g} N" in card and f"cone margin {f.cone_margin[1]:.3g} N" in card
    assert f"|Ft| = {np.hypot(*f.f_contact[1, :2]):.3g} N" in card


def test_layers_switch_nodes_and_the_touching_links_go_see_through(tab) -> None:
    session, view = tab
    session.request_action("close")
    settle(session)
    touching = {c.link for c in session.result.plan.contacts}
    see_through = view.drawing.opacities < 1.0
    links = view.drawing._all.links
    expected = np.isin(links, [view.drawing._link_index[n] for n in touching if n in view.drawing._link_index])
    assert see_through.any() and np.array_equal(see_through, expected), "auto: exactly the links in contact"
    solid_scales = np.concatenate([n.batched_scales for n in view.drawing._nodes])
    assert np.all(solid_scales[see_through] == 0) and np.all(solid_scales[~see_through] > 0), "drawn by the x-ray node"
    view.apply_layers(view.layers.with_layer("contacts", False))
    assert view.overlay._nodes["points"].visible is False and view.overlay._nodes["cones"].visible is True
    assert session.snapshot().scene.visible["contacts"] is False
    view.apply_layers(replace(view.layers, xray="x-ray", hand=False))
    assert np.all(view.drawing.opacities < 1.0) and not view.drawing.visible
    view.highlight_joint("f0_prox")
    assert view.drawing.joint_highlighted == (view.drawing._link_index["f0_proximal"],)


def test_the_top_preset_looks_down_and_the_fit_uses_the_reported_canvas(tab) -> None:
    session, view = tab
    view.frame("top")
    camera = view.client.camera
    axis = np.subtract(camera.look_at, camera.position)
    assert axis[2] / np.linalg.norm(axis) < -0.99, "from above"
    shot, assumed = view._shot()
    assert shot.canvas == (800, 600) and not assumed
