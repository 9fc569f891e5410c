"""Every library hand in a workbench session: pick it, take its first document preset with that
preset's load case, close until contact, and the plan shown is feasible (the real library, the
session's own pipeline; a fake view stands in for the browser)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.core import library
from app.core.presets import grasp_presets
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
