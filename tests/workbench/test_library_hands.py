"""Every library hand in a workbench session: pick it, take its first document preset with that
preset's load case, close until contact, and the plan shown is feasible (the real library, the
session's own pipeline; a fake view stands in for the browser)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.core import library
from app.core.presets import grasp_presets
from app.workbench import objects
from app.workbench.session import Session
from tests.workbench.fakeview import FakeView

HANDS = ("tri8", "quad4", "tri9", "linkage3", "dhmn5")


def settle(session: Session) -> None:
    for _ in range(2):
        assert session.worker.wait_idle(60.0)
        time.sleep(0.05)


def test_the_library_is_the_five_document_hands() -> None:
    assert {e.id for e in library.list_hands() if e.origin == "library"} == set(HANDS)


@pytest.mark.parametrize("hand_id", HANDS)
def test_a_session_closes_each_hand_on_its_first_preset_feasibly(hand_id: str) -> None:
    other = next(h for h in HANDS if h != hand_id)
    view = FakeView(other)
    session = Session(1, library, view)
    try:
        session.request_update()
        view.set_inputs(hand_id)  # the picker
        session.request_update()
        hand = library.get_hand(hand_id)
        first = grasp_presets(hand)[0]
        assert view.obj is not None and view.obj.choice == f"{first.name} (document)"
        assert view.settings.margin == first.margin and view.settings.gravity == first.gravity
        assert view.obj.mu == pytest.approx(first.mu)

        session.request_action("close")
        settle(session)

        snap = session.snapshot()
        request = view.last.request
        assert snap.hand_id == hand_id and snap.object == first.name
        assert snap.contacts > 0, "closing touches the object"
        assert snap.status == "feasible", snap.reason
        assert request.margin == first.margin and np.allclose(request.gravity, first.gravity)
        assert request.mu == pytest.approx(first.mu)
        quality = view.qualities[-1]
        assert quality.epsilon is not None and quality.payload is not None, "quality follows"  # payload may be inf
        assert snap.epsilon is not None
    finally:
        session.close()


def test_picking_the_pencil_opens_the_pinch_and_closing_moves_only_thumb_and_index() -> None:
    """004's pencil is a thumb-index precision grasp: picking it sets its pre-pinch pose and load case,
    and "Close until contact" flexes only the preset's two fingers; the other three stay straight."""
    view = FakeView("dhmn5")
    session = Session(1, library, view)
    try:
        session.request_update()
        settle(session)
        hand = library.get_hand("dhmn5")
        pencil = next(p for p in grasp_presets(hand) if p.name == "pencil")
        view.set_object(inputs=objects.default_inputs(hand, "pencil (document)"))  # what the picker does
        session.request_action("object_picked")
        settle(session)
        opened = session.snapshot().q
        np.testing.assert_allclose([opened[n] for n in hand.actuated_names], pencil.q_open(hand), atol=1e-12)
        session.request_action("close")
        settle(session)
        snap = session.snapshot()
        assert snap.status == "feasible", snap.reason
        fingers = {c.finger for c in view.last.plan.contacts}
        assert fingers == {"thumb", "index"}, fingers
        q = np.array([snap.q[n] for n in hand.actuated_names])
        others = [i for i, n in enumerate(hand.actuated_names) if not n.startswith(("thumb", "index"))]
        np.testing.assert_allclose(q[others], pencil.q_open(hand)[others], atol=1e-12)
        moved = [
            n
            for n in hand.actuated_names
            if n.startswith(("thumb", "index"))
            and abs(snap.q[n] - pencil.q_open(hand)[hand.actuated_names.index(n)]) > 1e-6
        ]
        assert moved, "thumb and index flexed onto the pencil"
    finally:
        session.close()
