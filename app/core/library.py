"""The hand library: the seed hands in `hands/<id>/` (URDF + hand.toml), listed and loaded by id."""

from __future__ import annotations

import threading
import tomllib
from dataclasses import dataclass
from pathlib import Path

from app.core.errors import HandNotFoundError, UrdfError
from app.core.hand import HandModel, load_hand

HANDS_DIR = Path(__file__).resolve().parents[2] / "hands"


@dataclass(frozen=True)
class HandEntry:
    """One hand of the library, as listed (without loading its model)."""

    id: str
    title: str
    source: str  # design document file name
    joints: int  # movable joints, coupled ones included
    actuated: int  # independent coordinates
    actuators: int  # motors
    urdf_path: Path
    metadata: dict


def read_metadata(folder: Path) -> dict:
    """hand.toml of a library folder, with the URDF path checked."""
    meta_path = folder / "hand.toml"
    try:
        meta = tomllib.loads(meta_path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise UrdfError(f"hand metadata '{meta_path}' is unreadable: {exc}") from None
    for key in ("id", "title", "source", "urdf", "counts"):
        if key not in meta:
            raise UrdfError(f"hand metadata '{meta_path}' lacks '{key}'")
    if not (folder / meta["urdf"]).is_file():
        raise UrdfError(f"hand '{meta['id']}': URDF '{meta['urdf']}' not found in {folder}")
    return meta


def list_hands(hands_dir: Path = HANDS_DIR) -> list[HandEntry]:
    """Every hand folder with a hand.toml, sorted by id."""
    entries = []
    for meta_path in sorted(hands_dir.glob("*/hand.toml")):
        meta = read_metadata(meta_path.parent)
        counts = meta["counts"]
        entries.append(
            HandEntry(meta["id"], meta["title"], meta["source"], counts["joints"], counts["actuated"],
                      counts.get("actuators", counts["actuated"]), meta_path.parent / meta["urdf"], meta)
        )
    return entries


_cache: dict[tuple[Path, str], HandModel] = {}
_lock = threading.Lock()


def get_hand(hand_id: str, hands_dir: Path = HANDS_DIR) -> HandModel:
    """The library hand `hand_id`, loaded once and cached (HandModel is immutable)."""
    key = (hands_dir, hand_id)
    with _lock:
        if key in _cache:
            return _cache[key]
    entries = {e.id: e for e in list_hands(hands_dir)}
    if hand_id not in entries:
        raise HandNotFoundError(f"hand '{hand_id}' not found; available: {', '.join(entries)}", field="hand_id")
    entry = entries[hand_id]
    hand = load_hand(entry.urdf_path, metadata=entry.metadata, hand_id=hand_id)
    with _lock:
        return _cache.setdefault(key, hand)
