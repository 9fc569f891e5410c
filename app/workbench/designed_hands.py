"""A tab's hand library: the app's hands, plus the hands its Design tab rebuilt with a picked design.

A rebuilt hand (`app.core.hand.redesign`) lives in its tab only: it is not stored and not listed (the picker
offers it beside the library's hands while it is picked), and `get_hand` answers it by id before the library.
At most `MAX_DESIGNED` are kept, the oldest forgotten first.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence

from app.core.hand import HandModel
from app.workbench.hands import HandEntry, HandLibrary

MAX_DESIGNED = 8  # rebuilt hands a tab keeps


class DesignedHands:
    """`library` (a `HandLibrary`) and the tab's rebuilt hands. Thread-safe."""

    def __init__(self, library: HandLibrary):
        self.library = library
        self._lock = threading.Lock()
        self._hands: OrderedDict[str, HandModel] = OrderedDict()

    def list_hands(self) -> Sequence[HandEntry]:
        return self.library.list_hands()

    def get_hand(self, hand_id: str) -> HandModel:
        with self._lock:
            hand = self._hands.get(hand_id)
        return hand if hand is not None else self.library.get_hand(hand_id)

    def add(self, hand: HandModel) -> None:
        """Keep `hand` under its id (replacing one of that id)."""
        with self._lock:
            self._hands.pop(hand.id, None)
            self._hands[hand.id] = hand
            while len(self._hands) > MAX_DESIGNED:
                self._hands.popitem(last=False)
