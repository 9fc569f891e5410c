"""Hands the generic tests walk: every library hand, a coupled test hand, and the public hands if present."""

from __future__ import annotations

from app.core.hand import load_hand
from app.core.library import get_hand, list_hands
from tests.conftest import PUBLIC_HANDS
from tests.core.test_urdf import two_fingers

PUBLIC = [
    PUBLIC_HANDS / "allegro_right" / "allegro_hand_right.urdf",
    PUBLIC_HANDS / "leap_right" / "leap_hand_right.urdf",
]


def hand_ids() -> list[str]:
    ids = [e.id for e in list_hands()] + ["coupled-test"]
    return ids + [p.parent.name for p in PUBLIC if p.is_file()]


def hand_by_id(hand_id: str):
    if hand_id == "coupled-test":
        return load_hand(two_fingers(mimic_first=True))
    for p in PUBLIC:
        if p.parent.name == hand_id:
            return load_hand(p)
    return get_hand(hand_id)
