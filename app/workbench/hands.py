"""The hand library as the workbench sees it: the two methods it calls, and a watcher that tells the
open tabs when the list of hands changes.

The protocol below is exactly what the workbench uses: the composition root (`app.main`) passes the
app's `HandCatalogue` (`app.storage`), tests a library of their own (tests/workbench/tinyhands.py).
The hands themselves are the core's `HandModel`s: the session hands them to the core's one pipeline, and
the drawing reads their parsed URDF visuals.

Hands come and go while tabs are open (`POST /api/v1/hands`, a delete, another process sharing the
data folder). The library announces nothing, so `HandListWatcher` asks it: one thread per server
lists the hands every second while a tab is open (the catalogue re-reads a hand.toml only when it
changed) and passes the new ids on when they changed; every tab's picker then offers them.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Sequence
from typing import Protocol

from app.core.hand import HandModel

log = logging.getLogger(__name__)

HAND_LIST_POLL_S = 1.0  # how often the watcher lists the hands while a tab is open


class HandEntry(Protocol):
    """One row of `list_hands()` (read-only: the catalogue's rows are frozen dataclasses)."""

    @property
    def id(self) -> str: ...

    @property
    def title(self) -> str: ...


class HandLibrary(Protocol):
    """The app's `HandCatalogue`, or a stand-in with the same two methods."""

    def list_hands(self) -> Sequence[HandEntry]: ...

    def get_hand(self, hand_id: str) -> HandModel: ...


class HandUploads(Protocol):
    """Adding a hand from a tab: the app's `HandUploader` (`app.storage`: the catalogue under the app's
    upload caps), the same path as `POST /api/v1/hands` (caps, quota, the sandboxed parse)."""

    def preview_hand(self, data: bytes, filename: str, hand_id: str | None = None) -> dict:
        """Check the upload, keep nothing: its manifest (id, title, counts, problems, flags), `report`
        (what `handbench check` prints) and `id_taken` (why the id cannot be used, or "")."""
        ...

    def add_hand(self, data: bytes, filename: str, hand_id: str | None = None) -> dict:
        """Add the upload as a hand (ConflictError if `hand_id` is taken); its manifest."""
        ...


def initial_hand_id(library: HandLibrary, preferred: str) -> tuple[list[str], str]:
    """All hand ids, and `preferred` if it is one of them, else the first one (ValueError if none)."""
    ids = hand_ids(library)
    if not ids:
        raise ValueError("the hand library is empty")
    return ids, preferred if preferred in ids else ids[0]


def hand_ids(library: HandLibrary) -> list[str]:
    """The ids of `library.list_hands()`, in its order."""
    return [entry.id for entry in library.list_hands()]


class HandListWatcher:
    """Calls `on_change(ids)` when the hand ids `list_ids()` returns change (e.g. `lambda:
    hand_ids(library)`); polls every `period` s on its own thread, only while `active()` (a tab is open)."""

    def __init__(
        self,
        list_ids: Callable[[], list[str]],
        on_change: Callable[[list[str]], None],
        *,
        period: float = HAND_LIST_POLL_S,
        active: Callable[[], bool] = lambda: True,
    ):
        self._list_ids, self._on_change, self._period, self._active = list_ids, on_change, period, active
        self._ids: list[str] | None = None  # the last list seen
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Take the current list as the known one, then watch."""
        self.check()
        self._thread = threading.Thread(target=self._loop, name="hand-list-watcher", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None

    def check(self) -> bool:
        """List the hands now; True (after calling `on_change`) if the ids differ from the last list."""
        try:
            ids = list(self._list_ids())
        except Exception:  # no library, a folder gone: the next poll tries again
            log.exception("listing the hands failed")
            return False
        known, self._ids = self._ids, ids
        if known is None or ids == known:
            return False
        self._on_change(ids)
        return True

    def _loop(self) -> None:
        while not self._stop.wait(self._period):
            if self._active():
                try:
                    self.check()
                except Exception:  # a failing on_change must not end the watching
                    log.exception("passing on the new hand list failed")
