"""Hands added to (or removed from) the library while tabs are open reach every tab's hand picker."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from app.workbench.hands import HandListWatcher, hand_ids
from app.workbench.server import Workbench
from tests.workbench.headless import fake_browser
from tests.workbench.tinyhands import TinyLibrary


def wait_until(condition, timeout_s: float = 10.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


@pytest.fixture
def library(tmp_path: Path) -> TinyLibrary:
    return TinyLibrary(tmp_path)


def test_the_watcher_reports_a_changed_list_once(library: TinyLibrary) -> None:
    seen: list[list[str]] = []
    watcher = HandListWatcher(lambda: hand_ids(library), seen.append)
    assert watcher.check() is False and seen == [], "the first list is the known one"
    assert watcher.check() is False, "unchanged: nothing to say"
    library.add_hand("tiny4", 4)
    assert watcher.check() is True and seen == [["tiny2", "tiny3", "tiny4"]]
    assert watcher.check() is False
    library.remove_hand("tiny4")
    assert watcher.check() is True and seen[-1] == ["tiny2", "tiny3"]


def test_the_watcher_polls_only_while_active_and_survives_failures(library: TinyLibrary) -> None:
    seen: list[list[str]] = []
    active = threading.Event()
    calls = {"n": 0}

    def list_ids() -> list[str]:
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError("store being written")
        return hand_ids(library)

    watcher = HandListWatcher(list_ids, seen.append, period=0.02, active=active.is_set)
    watcher.start()
    try:
        time.sleep(0.1)
        assert calls["n"] == 1, "no tab open: no polling"
        active.set()
        library.add_hand("tiny5", 5)
        wait_until(lambda: seen == [["tiny2", "tiny3", "tiny5"]], what="the new hand, after a failed poll")
    finally:
        watcher.stop()


def test_a_hand_added_while_a_tab_is_open_appears_in_its_picker(library: TinyLibrary) -> None:
    workbench = Workbench("tiny3", library=library)
    workbench.start()
    try:
        with fake_browser(workbench.port):
            wait_until(lambda: workbench.sessions() and workbench.sessions()[0].passes > 0, what="the tab's session")
            session = workbench.session(workbench.sessions()[0].session_id)
            picker = session.view.panels.hand.picker
            assert picker.options == ("tiny2", "tiny3")

            library.add_hand("tiny4", 4)  # e.g. POST /api/v1/hands

            wait_until(
                lambda: picker.options == ("tiny2", "tiny3", "tiny4"),
                timeout_s=5.0,
                what="the picker to offer tiny4 without a refresh",
            )
            picker.value = "tiny4"  # the user picks it
            wait_until(lambda: workbench.sessions()[0].hand_id == "tiny4", what="the session to load tiny4")

            library.remove_hand("tiny4")  # deleted while shown: the tab keeps it, the others stay listed
            library.remove_hand("tiny2")
            wait_until(lambda: picker.options == ("tiny3", "tiny4"), timeout_s=5.0, what="tiny2 to leave the picker")
            assert picker.value == "tiny4"
    finally:
        workbench.stop()
