"""Undo / redo of a tab's changes: a bounded list of scenes with a cursor, a drag coalesced into one step.

Every finished pass offers its scene (`record`). A scene equal to the current one (`Scene.key`) is no
step. A change of the same parts as the change before it (`Scene.parts`: one joint, the object's pose, one
setting), within `coalesce_s` of it, replaces it: a slider or gizmo drag is one step however slowly the
browser sends its updates (a software-rendered tab on a loaded machine: seconds apart), moving two sliders is two.
The current entry is never replaced when it is a fresh start (the first scene, or one reached by undo /
redo). A new step drops the redo
entries; beyond `capacity` the oldest step is forgotten. `undo` / `redo` move the cursor and return the
scene to show; the pass that shows it is `expected`, so it replaces the entry instead of adding one.
Thread-safe: passes and buttons run on different threads.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from app.workbench.scene_file import Scene

CAPACITY = 100  # steps kept
COALESCE_S = 5.0  # s: changes of the same parts closer together than this are one step (a drag)


class History:
    def __init__(
        self, capacity: int = CAPACITY, coalesce_s: float = COALESCE_S, clock: Callable[[], float] = time.monotonic
    ):
        if capacity < 2:
            raise ValueError(f"an undo history needs at least 2 entries, got {capacity}")
        self._lock = threading.Lock()
        self._entries: list[Scene] = []
        self._cursor = -1
        self._capacity, self._coalesce_s, self._clock = capacity, coalesce_s, clock
        self._last_change = -float("inf")  # when the current entry was last changed by the user
        self._fresh = True  # the current entry must not be overwritten by a coalesced change
        self._expected = False  # the next scene is the one undo / redo asked for

    def record(self, scene: Scene) -> bool:
        """The scene a pass showed; True if it made or changed a step."""
        now = self._clock()
        with self._lock:
            if self._expected:  # the pass that shows an undo / redo: it is that entry
                self._expected = False
                self._entries[self._cursor] = scene
                return False
            if self._entries and scene.key() == self._entries[self._cursor].key():
                return False
            first = not self._entries
            del self._entries[self._cursor + 1 :]  # a new change: no redo past it
            if self._continues(scene) and now - self._last_change < self._coalesce_s:
                self._entries[self._cursor] = scene
            else:
                self._entries.append(scene)
                if len(self._entries) > self._capacity:
                    del self._entries[0]
                self._cursor = len(self._entries) - 1
            self._fresh = first  # the tab's first scene is where undo ends: never merged into
            self._last_change = now
            return True

    def _continues(self, scene: Scene) -> bool:
        """`scene` changes the same parts of the current entry as the current entry changed of the one before."""
        if self._fresh or self._cursor < 1:
            return False
        before, current = self._entries[self._cursor - 1], self._entries[self._cursor]
        return changed(before, current) == changed(current, scene)

    def undo(self) -> Scene | None:
        """The scene before the current one (None: nothing to undo)."""
        return self._move(-1)

    def redo(self) -> Scene | None:
        """The scene an undo left (None: nothing to redo)."""
        return self._move(+1)

    def _move(self, step: int) -> Scene | None:
        with self._lock:
            target = self._cursor + step
            if not 0 <= target < len(self._entries):
                return None
            self._cursor, self._fresh, self._expected = target, True, True
            return self._entries[target]

    def cancel_expected(self) -> None:
        """The scene undo / redo returned could not be shown: the next pass is a change again."""
        with self._lock:
            self._expected = False

    @property
    def current(self) -> Scene | None:
        with self._lock:
            return self._entries[self._cursor] if self._entries else None

    def counts(self) -> tuple[int, int]:
        """(steps that can be undone, steps that can be redone)."""
        with self._lock:
            return max(self._cursor, 0), len(self._entries) - 1 - self._cursor


def changed(a: Scene, b: Scene) -> frozenset[str]:
    """The parts that differ between two scenes."""
    pa, pb = a.parts, b.parts
    return frozenset(k for k in pa.keys() | pb.keys() if pa.get(k) != pb.get(k))
