"""The hand library as the workbench sees it: the two functions it calls in `app.core.library`.

The protocol below is exactly what the workbench uses, so tests can hand it a library of their own
(tests/workbench/tinyhands.py). The hands themselves are the core's `HandModel`s: the session hands
them to the core's one pipeline, and the drawing reads their parsed URDF visuals.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from typing import Protocol

from app.core.hand import HandModel


class HandEntry(Protocol):
    """One row of `list_hands()`."""

    id: str
    title: str


class HandLibrary(Protocol):
    """`app.core.library`, or a stand-in with the same two functions."""

    def list_hands(self) -> Sequence[HandEntry]: ...

    def get_hand(self, hand_id: str) -> HandModel: ...


def default_library() -> HandLibrary:
    """The project's hand library, imported on first use (the workbench starts even if it fails to)."""
    return importlib.import_module("app.core.library")  # type: ignore[return-value]


def initial_hand_id(library: HandLibrary, preferred: str) -> tuple[list[str], str]:
    """All hand ids, and `preferred` if it is one of them, else the first one (ValueError if none)."""
    ids = [entry.id for entry in library.list_hands()]
    if not ids:
        raise ValueError("the hand library is empty")
    return ids, preferred if preferred in ids else ids[0]
