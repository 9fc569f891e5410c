"""The lock and mute switch every panel of a tab shares.

viser calls back from a thread pool, and it runs the callbacks of our own programmatic writes too
(e.g. setting a slider when the hand closes). Every panel reads and writes under one re-entrant
lock, and writes done inside `muted()` do not reach the session as user edits.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any


class Guard:
    def __init__(self) -> None:
        self.lock = threading.RLock()
        self._muted = 0
        self._on_change: Callable[[], None] = lambda: None
        self._on_action: Callable[[str, Any], None] = lambda name, payload: None

    def bind(self, on_change: Callable[[], None], on_action: Callable[[str, Any], None]) -> None:
        self._on_change, self._on_action = on_change, on_action

    @contextmanager
    def muted(self) -> Iterator[None]:
        """Hold the lock; callbacks fired by writes in this block are ignored."""
        with self.lock:
            self._muted += 1
            try:
                yield
            finally:
                self._muted -= 1

    def is_muted(self) -> bool:
        with self.lock:
            return self._muted > 0

    def changed(self, *_: object) -> None:
        """A user edit: tell the session (unless it was our own write)."""
        with self.lock:
            if self._muted:
                return
        self._on_change()

    def action(self, name: str, payload: Any = None) -> Callable[..., None]:
        """A callback for a button: runs the session's action `name` (never muted: buttons are the user's)."""

        def run(*_: object) -> None:
            self._on_action(name, payload)

        return run

    def act(self, name: str, payload: Any = None) -> None:
        self._on_action(name, payload)
