"""`PerHand`: a cache of values computed from one hand, owned by the module that fills it.

HandModel is immutable and compared by identity (`eq=False`), so it is a dictionary key of its own. The
cache holds it weakly: when the catalogue forgets a hand (evicted, or an upload deleted), every
consumer's entries for it go with it, and no consumer writes into the hand itself.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from typing import Generic, TypeVar

from app.core.hand import HandModel

V = TypeVar("V")


class PerHand(Generic[V]):
    """One value per live hand, made on first use by `make(hand)`. Thread-safe; two threads asking at
    once may both make it, the first one stored wins (values are pure functions of the hand)."""

    def __init__(self, make: Callable[[HandModel], V]):
        self._make = make
        self._values: weakref.WeakKeyDictionary[HandModel, V] = weakref.WeakKeyDictionary()
        self._lock = threading.Lock()

    def __call__(self, hand: HandModel) -> V:
        with self._lock:
            if hand in self._values:
                return self._values[hand]
        value = self._make(hand)
        with self._lock:
            return self._values.setdefault(hand, value)

    def __len__(self) -> int:
        """Hands with a value now."""
        with self._lock:
            return len(self._values)


class Bounded(Generic[V]):
    """A small dictionary that forgets its oldest entry beyond `size` entries (per-hand sub-caches keyed
    by an input, e.g. a gravity vector, so a stream of distinct inputs cannot grow it without end)."""

    def __init__(self, size: int):
        self.size = size
        self._values: dict[object, V] = {}
        self._lock = threading.Lock()

    def get(self, key: object, make: Callable[[], V]) -> V:
        """The value under `key`, made by `make()` if absent."""
        with self._lock:
            if key in self._values:
                return self._values[key]
        value = make()
        with self._lock:
            if key not in self._values and len(self._values) >= self.size:
                self._values.pop(next(iter(self._values)))
            return self._values.setdefault(key, value)

    def __len__(self) -> int:
        with self._lock:
            return len(self._values)
