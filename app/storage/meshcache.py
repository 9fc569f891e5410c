"""`MeshCache`: the one bounded LRU of uploaded object meshes and the objects built from them.

Keys are `(object id, revision, options)`: the trimesh of a mesh under `options == ()`, a GraspObject
built from it under its build options (mass, density, mu). The cache holds at most `max_entries` entries
and at most `max_faces` faces over all of them (each entry weighs its mesh's faces, so a few big meshes
evict many small ones); `forget(id)` drops every entry of a deleted mesh at once.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import TypeVar

T = TypeVar("T")

MAX_ENTRIES = 64  # meshes and built objects kept
MAX_FACES = 4_000_000  # faces over all kept entries (a 200k-face mesh and its hull are ~30 MB)


class MeshCache:
    """A thread-safe LRU bounded by entry count and by total faces."""

    def __init__(self, max_entries: int = MAX_ENTRIES, max_faces: int = MAX_FACES):
        if max_entries < 1 or max_faces < 1:
            raise ValueError(f"max_entries and max_faces must be at least 1, got {max_entries}, {max_faces}")
        self.max_entries = max_entries
        self.max_faces = max_faces
        self._lock = threading.Lock()
        self._items: OrderedDict[tuple, tuple[object, int]] = OrderedDict()  # key -> (value, faces)
        self._faces = 0

    def get(self, key: tuple, build: Callable[[], T], faces: int) -> T:
        """The value under `key`, else `build()` (outside the lock) kept under it with weight `faces`.
        A newer revision of the same id replaces the older one's entries."""
        with self._lock:
            if key in self._items:
                self._items.move_to_end(key)
                return self._items[key][0]  # type: ignore[return-value]
        value = build()
        with self._lock:
            for old in [k for k in self._items if k[0] == key[0] and k[1] != key[1]]:
                self._drop(old)  # an earlier revision under the same id, since replaced
            if key not in self._items:
                self._items[key] = (value, max(0, int(faces)))
                self._faces += max(0, int(faces))
            self._items.move_to_end(key)
            kept = self._items[key][0]
            while len(self._items) > 1 and (len(self._items) > self.max_entries or self._faces > self.max_faces):
                self._drop(next(iter(self._items)))
            return kept  # type: ignore[return-value]

    def forget(self, item_id: Hashable) -> None:
        """Drop every entry of `item_id` (a deleted or replaced mesh)."""
        with self._lock:
            for key in [k for k in self._items if k[0] == item_id]:
                self._drop(key)

    def entries(self) -> list[tuple]:
        """The keys kept now, least recently used first."""
        with self._lock:
            return list(self._items)

    @property
    def faces(self) -> int:
        """Faces over all kept entries."""
        with self._lock:
            return self._faces

    def _drop(self, key: tuple) -> None:
        _, faces = self._items.pop(key)
        self._faces -= faces
