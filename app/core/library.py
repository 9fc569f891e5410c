"""The seed hands: the folders `hands/<id>/` (URDF + hand.toml) shipped with handbench, listed and loaded.

Pure files, no storage: the uploaded hands, and the one catalogue that answers "id -> HandModel" for
both kinds with its caches, are `app.storage.catalogue.HandCatalogue`'s, built by the composition root
(`app.main`). `get_hand` / `list_hands` below are for scripts, tests and benchmarks that want a seed
hand by id; the app never calls them (tests/core/test_architecture.py checks)."""

from __future__ import annotations

import functools
import threading
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
    metadata: dict[str, Any]  # the hand.toml table
    origin: str = "library"  # library | upload (uploads can be deleted)


def read_metadata(folder: Path) -> dict[str, Any]:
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


class LibraryFolder:
    """The seed hands of one `hands/` folder. Listing is polled while workbench tabs are open, so the
    folder's hand.toml files are parsed again only when one appears, disappears or changes (size, mtime)."""

    def __init__(self, hands_dir: Path = HANDS_DIR):
        self.hands_dir = Path(hands_dir)
        self._lock = threading.Lock()
        self._listed: tuple[tuple[tuple[Path, int, int], ...], list[HandEntry]] | None = (
            None  # (the hand.toml files' stat, entries)
        )

    def entries(self) -> list[HandEntry]:
        """Every hand folder with a hand.toml, sorted by id."""
        paths = sorted(self.hands_dir.glob("*/hand.toml"))
        stamp = tuple((p, st.st_mtime_ns, st.st_size) for p in paths for st in (p.stat(),))
        with self._lock:
            known = self._listed
        if known is not None and known[0] == stamp:
            return list(known[1])
        entries = _read_library(paths)
        with self._lock:
            self._listed = (stamp, entries)
        return list(entries)

    def entry(self, hand_id: str) -> HandEntry | None:
        """The listing row of seed hand `hand_id`, or None."""
        return next((e for e in self.entries() if e.id == hand_id), None)


def list_library_hands(hands_dir: Path = HANDS_DIR) -> list[HandEntry]:
    """The seed hands of `hands_dir`, sorted by id (read now; `LibraryFolder` keeps the listing)."""
    return _read_library(sorted(Path(hands_dir).glob("*/hand.toml")))


def load_library_hand(entry: HandEntry) -> HandModel:
    """Build the HandModel of a seed hand from its listing row (every call builds a new one)."""
    return load_hand(entry.urdf_path, metadata=entry.metadata, hand_id=entry.id)


def list_hands(hands_dir: Path = HANDS_DIR) -> list[HandEntry]:
    """The seed hands, sorted by id: `list_library_hands`, under the name scripts and tests use."""
    return list_library_hands(hands_dir)


def get_hand(hand_id: str, hands_dir: Path = HANDS_DIR) -> HandModel:
    """Seed hand `hand_id`, built once per folder and id for scripts, tests and benchmarks (HandNotFoundError
    listing the seed hands). The app looks hands up through its `HandCatalogue` instead."""
    return _seed_hand(hand_id, Path(hands_dir))


@functools.lru_cache(maxsize=32)
def _seed_hand(hand_id: str, hands_dir: Path) -> HandModel:
    entries = {e.id: e for e in list_library_hands(hands_dir)}
    if hand_id not in entries:
        raise HandNotFoundError(f"hand '{hand_id}' not found; available: {', '.join(entries)}", field="hand_id")
    return load_library_hand(entries[hand_id])


def _read_library(paths: list[Path]) -> list[HandEntry]:
    entries = []
    for meta_path in paths:
        meta = read_metadata(meta_path.parent)
        counts = meta["counts"]
        entries.append(
            HandEntry(
                meta["id"],
                meta["title"],
                meta["source"],
                counts["joints"],
                counts["actuated"],
                counts.get("actuators", counts["actuated"]),
                meta_path.parent / meta["urdf"],
                meta,
            )
        )
    return entries
