"""Session pipeline without a browser: a fake view stands in for the tab's GUI and scene."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from app.workbench.session import Session, SessionInputs, SessionResult
from tests.workbench.tinyhands import DISTAL_RATIO, TinyHandModel, TinyLibrary


class FakeView:
    """Records what the session shows; inputs are set by the test (thread-safe)."""

    def __init__(self, hand_id: str = "tiny2", delay_s: float = 0.0):
        self._lock = threading.Lock()
        self.hand_id = hand_id
        self.q: dict[str, float] = {}
        self.delay_s = delay_s
        self.on_change: Callable[[], None] | None = None
        self.hands_shown: list[str] = []
        self.results: list[SessionResult] = []
        self.errors: list[tuple[str, str | None]] = []
        self.picker_reset_to: str | None = None
        self.active = 0
        self.max_active = 0
        self.fail_show_hand: set[str] = set()

    def set_inputs(self, hand_id: str | None = None, **q_deg: float) -> None:
        with self._lock:
            if hand_id is not None:
                self.hand_id = hand_id
            self.q.update({name: math.radians(v) for name, v in q_deg.items()})

    def bind(self, on_change: Callable[[], None]) -> None:
        self.on_change = on_change

    def read_inputs(self) -> SessionInputs:
        with self._lock:
            self.active += 1
            self.max_active = max(self.max_active, self.active)
            return SessionInputs(self.hand_id, dict(self.q))

    def show_hand(self, hand: TinyHandModel, q: np.ndarray) -> None:
        if hand.id in self.fail_show_hand:
            raise RuntimeError(f"cannot draw {hand.id}")
        self.hands_shown.append(hand.id)
        with self._lock:
            self.q = dict(zip(hand.actuated_names, q, strict=True))

    def show_result(self, session_id: int, hand: TinyHandModel, result: SessionResult) -> None:
        time.sleep(self.delay_s)
        self.results.append(result)
        with self._lock:
            self.active -= 1

    def show_error(self, session_id: int, message: str, hand: TinyHandModel | None) -> None:
        self.errors.append((message, None if hand is None else hand.id))
        with self._lock:
            self.active -= 1
            if hand is not None:
                self.hand_id = hand.id


@pytest.fixture(scope="module")
def library(tmp_path_factory: pytest.TempPathFactory) -> TinyLibrary:
    return TinyLibrary(Path(tmp_path_factory.mktemp("hands")))


def test_first_pass_loads_the_picked_hand_at_neutral(library: TinyLibrary) -> None:
    view = FakeView("tiny2")
    session = Session(7, library, view)
    assert view.on_change == session.request_update

    session.request_update()

    snap = session.snapshot()
    hand = library.get_hand("tiny2")
    assert view.hands_shown == ["tiny2"]
    assert snap.session_id == 7
    assert snap.hand_id == "tiny2"
    assert list(snap.q) == list(hand.actuated_names)
    assert np.allclose(list(snap.q.values()), hand.q_neutral)
    assert snap.passes == 1 and snap.requests == 1 and snap.error is None


def test_slider_values_drive_q_and_coupled_joints(library: TinyLibrary) -> None:
    view = FakeView("tiny2")
    session = Session(1, library, view)
    session.request_update()

    view.set_inputs(f0_prox=60.0, f1_base=-5.0)
    session.request_update()

    snap = session.snapshot()
    assert snap.q["f0_prox"] == pytest.approx(math.radians(60.0))
    assert snap.q["f1_base"] == pytest.approx(math.radians(-5.0))
    result = session.result
    assert result is not None
    assert result.joint_values["f0_dist"] == pytest.approx(DISTAL_RATIO * math.radians(60.0))
    assert view.hands_shown == ["tiny2"], "same hand: no rebuild"


def test_values_outside_the_limits_are_clipped(library: TinyLibrary) -> None:
    view = FakeView("tiny2")
    session = Session(1, library, view)
    session.request_update()
    view.set_inputs(f0_prox=500.0)
    session.request_update()
    assert session.snapshot().q["f0_prox"] == pytest.approx(library.get_hand("tiny2").upper[1])


def test_picking_another_hand_rebuilds_at_its_neutral(library: TinyLibrary) -> None:
    view = FakeView("tiny2")
    session = Session(1, library, view)
    session.request_update()
    view.set_inputs("tiny3")
    session.request_update()
    snap = session.snapshot()
    assert view.hands_shown == ["tiny2", "tiny3"]
    assert snap.hand_id == "tiny3"
    assert len(snap.q) == len(library.get_hand("tiny3").actuated_names)


def test_unknown_hand_keeps_the_current_one_and_says_why(library: TinyLibrary) -> None:
    view = FakeView("tiny2")
    session = Session(1, library, view)
    session.request_update()
    view.set_inputs("nope")
    session.request_update()
    snap = session.snapshot()
    assert snap.hand_id == "tiny2"
    assert snap.error is not None and "available: tiny2, tiny3" in snap.error
    assert view.errors[-1][1] == "tiny2", "the picker goes back to the current hand"


def test_a_failed_rebuild_redraws_the_previous_hand(library: TinyLibrary) -> None:
    view = FakeView("tiny2")
    session = Session(1, library, view)
    session.request_update()
    view.fail_show_hand.add("tiny3")
    view.set_inputs("tiny3")
    session.request_update()
    snap = session.snapshot()
    assert "cannot draw tiny3" in view.errors[-1][0]
    assert view.hands_shown == ["tiny2", "tiny2"], "redrawn once, since the view showed neither fully"
    assert snap.hand_id == "tiny2" and snap.error is None


def test_concurrent_requests_coalesce_to_the_newest_inputs(library: TinyLibrary) -> None:
    """Many pool threads asking at once: one pass at a time, far fewer passes than requests, and the
    last pass sees the last inputs (as viser's out-of-order callbacks would)."""
    view = FakeView("tiny2", delay_s=0.02)
    session = Session(1, library, view)
    session.request_update()
    view.delay_s = 0.02

    def user_drags(i: int) -> None:
        view.set_inputs(f0_prox=float(i))
        session.request_update()

    threads = []
    for i in range(1, 61):
        threads.append(threading.Thread(target=user_drags, args=(i,)))
        threads[-1].start()
        time.sleep(0.002)
    for thread in threads:
        thread.join()

    snap = session.snapshot()
    assert view.max_active == 1, "passes never overlap"
    assert snap.requests == 61
    assert snap.passes < snap.requests / 2, "requests during a pass collapse into one"
    assert snap.q["f0_prox"] == pytest.approx(math.radians(60.0)), "the newest value wins"


def test_a_closed_session_stops_updating(library: TinyLibrary) -> None:
    view = FakeView("tiny2")
    session = Session(1, library, view)
    session.request_update()
    session.close()
    view.set_inputs(f0_prox=50.0)
    session.request_update()
    assert session.closed
    assert len(view.results) == 1
    assert session.snapshot().requests == 1
