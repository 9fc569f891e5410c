"""The hand library as the workbench sees it: the few names it reads from `app.core.library`.

The protocols below are exactly what the workbench uses, so tests can hand it a tiny library of their own.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np


class HandEntry(Protocol):
    """One row of `list_hands()`."""

    id: str
    title: str
    urdf_path: Path


class HandModel(Protocol):
    """A loaded hand: actuated joints in the model's order, limits and neutral pose in rad."""

    id: str
    title: str
    urdf_path: Path | None  # None: nothing to draw
    actuated_names: tuple[str, ...]
    lower: np.ndarray  # (n_actuated,) rad
    upper: np.ndarray  # (n_actuated,) rad
    q_neutral: np.ndarray  # (n_actuated,) rad

    def joint_values(self, q_act: np.ndarray) -> dict[str, float]:
        """Every movable joint's value (rad), couplings applied, from actuated values `q_act` (rad)."""
        ...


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
