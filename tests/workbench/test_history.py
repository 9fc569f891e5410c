"""Undo / redo (app/workbench/history.py): a drag is one step, steps are bounded, redo survives only until
the next change, and the pass that shows an undo is not a change. The clock is the test's."""

from __future__ import annotations

import pytest

from app.workbench.history import History
from app.workbench.scene_file import Scene


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def at(angle: float) -> Scene:
    return Scene("tri8", {"middle_mcp": angle})


def angle(scene: Scene | None) -> float:
    assert scene is not None
    return scene.q["middle_mcp"]


@pytest.fixture
def clock() -> Clock:
    return Clock()


def test_a_drag_is_one_step_and_a_pause_starts_the_next(clock: Clock) -> None:
    h = History(coalesce_s=0.5, clock=clock)
    h.record(at(0.0))
    for i in range(1, 21):  # a drag: 20 updates 50 ms apart
        clock.t += 0.05
        h.record(at(i * 0.01))
    assert h.counts() == (1, 0), "the first scene, then the drag's last: one step"
    clock.t += 2.0  # a pause, then a second drag
    for i in range(1, 6):
        clock.t += 0.05
        h.record(at(1.0 + i))
    assert h.counts() == (2, 0)
    assert angle(h.undo()) == pytest.approx(0.2), "undo goes back to where the first drag ended"
    assert angle(h.undo()) == 0.0, "and then to before it"
    assert h.undo() is None


def test_a_scene_equal_to_the_current_one_is_no_step(clock: Clock) -> None:
    h = History(clock=clock)
    h.record(at(0.1))
    clock.t += 5
    assert not h.record(at(0.1 + 1e-12)), "equal within 1e-9: the same scene"
    assert h.counts() == (0, 0)


def test_the_history_is_bounded(clock: Clock) -> None:
    h = History(capacity=5, clock=clock)
    for i in range(12):
        clock.t += 10.0
        h.record(at(float(i)))
    assert h.counts() == (4, 0)
    seen = []
    while (scene := h.undo()) is not None:
        seen.append(angle(scene))
    assert seen == [10.0, 9.0, 8.0, 7.0], "the oldest steps are forgotten"
    with pytest.raises(ValueError, match="at least 2"):
        History(capacity=1)


def test_undo_then_redo_and_a_new_change_drops_the_redo(clock: Clock) -> None:
    h = History(clock=clock)
    for i in range(3):
        clock.t += 10.0
        h.record(at(float(i)))
    assert angle(h.undo()) == 1.0
    h.record(at(1.0))  # the pass that shows the undo
    assert h.counts() == (1, 1), "showing the undone scene is not a change"
    assert angle(h.redo()) == 2.0
    h.record(at(2.0))
    assert h.redo() is None
    assert angle(h.undo()) == 1.0
    h.record(at(1.0))
    clock.t += 0.1  # a change right after the undo: a new step, never merged into the undone entry
    h.record(at(5.0))
    assert h.counts() == (2, 0), "redo is gone after a new change"
    assert angle(h.undo()) == 1.0, "the undone-to scene is still there"


def test_a_failed_undo_leaves_the_next_pass_a_change(clock: Clock) -> None:
    h = History(clock=clock)
    h.record(at(0.0))
    clock.t += 10
    h.record(at(1.0))
    assert angle(h.undo()) == 0.0
    h.cancel_expected()  # the scene could not be shown (e.g. its hand is gone)
    clock.t += 10
    assert h.record(at(3.0)), "recorded as a change"
    assert h.counts() == (1, 0)


def test_a_slow_drag_is_one_step_and_two_sliders_are_two(clock: Clock) -> None:
    """A software-rendered tab sends a slider's updates ~0.7 s apart: still one step per control."""
    h = History(coalesce_s=2.0, clock=clock)
    h.record(Scene("tri8", {"a": 0.0, "b": 0.0}))
    for i in range(1, 6):
        clock.t += 0.7
        h.record(Scene("tri8", {"a": 0.1 * i, "b": 0.0}))
    assert h.counts() == (1, 0), "one slider's slow drag"
    for i in range(1, 4):
        clock.t += 0.3  # right after: but another slider
        h.record(Scene("tri8", {"a": 0.5, "b": 0.1 * i}))
    assert h.counts() == (2, 0), "the second slider is a step of its own"
    assert h.undo() == Scene("tri8", {"a": 0.5, "b": 0.0})
    assert h.undo() == Scene("tri8", {"a": 0.0, "b": 0.0})
