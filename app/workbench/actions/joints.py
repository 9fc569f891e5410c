"""Buttons that move the joints or refresh the hand picker: open, reset, refresh hands."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from app.core.hand import HandModel
from app.workbench import objects
from app.workbench.hands import hand_ids

if TYPE_CHECKING:
    from app.workbench.session import Session


def open_hand(session: Session, hand: HandModel, _: Any) -> None:
    """The object preset's open pose (the hand's first preset for other objects; else neutral)."""
    inputs = session.view.read_inputs()
    session.set_q(hand, objects.open_pose(hand, inputs.obj.choice if inputs.obj else None))


def reset(session: Session, hand: HandModel, _: Any) -> None:
    """The hand's neutral configuration."""
    session.set_q(hand, np.asarray(hand.q_neutral, dtype=float))


def refresh_hands(session: Session, hand: HandModel, _: Any) -> None:
    """The picker lists the library again (the button; the server's watcher does it by itself)."""
    session.hands_changed(hand_ids(session.library))
