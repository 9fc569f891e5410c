"""The hand library: the seed hands in `hands/<id>/` (URDF + hand.toml) and the uploaded hands of the
store (`app.core.store`), listed and loaded by id. Library ids are never shadowed: uploads cannot take them."""

from __future__ import annotations

import threading
import tomllib
from dataclasses import dataclass
from pathlib import Path

from app.core.errors import HandNotFoundError, UrdfError
from app.core.hand import HandModel, load_hand
from app.core.store import Store, default_store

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
    origin: str = "library"  # library | upload (uploads can be deleted)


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


_cache: dict[tuple, HandModel] = {}  # (hands_dir, id) for library hands, (store root, id, revision) for uploads
_lock = threading.Lock()
_listed: dict[Path, tuple[tuple, list[HandEntry]]] = {}  # hands_dir -> (its hand.toml files' stat, entries)


def list_library_hands(hands_dir: Path = HANDS_DIR) -> list[HandEntry]:
    """Every hand folder with a hand.toml, sorted by id. Read again only when a hand.toml appears,
    disappears or changes (size, mtime): listing is polled while workbench tabs are open."""
    paths = sorted(hands_dir.glob("*/hand.toml"))
    stamp = tuple((p, st.st_mtime_ns, st.st_size) for p in paths for st in (p.stat(),))
    with _lock:
        known = _listed.get(hands_dir)
    if known is not None and known[0] == stamp:
        return list(known[1])
    entries = _read_library(paths)
    with _lock:
        _listed[hands_dir] = (stamp, entries)
    return list(entries)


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


def uploaded_entry(store: Store, manifest: dict) -> HandEntry:
    """The listing row of an uploaded hand, from its store manifest."""
    counts = manifest["counts"]
    return HandEntry(
        manifest["id"],
        manifest["title"],
        manifest["source"],
        counts["joints"],
        counts["actuated"],
        counts["actuators"],
        store.hands_dir / manifest["id"] / manifest["urdf"],
        manifest,
        "upload",
    )


def list_hands(hands_dir: Path = HANDS_DIR, *, store: Store | None = None) -> list[HandEntry]:
    """The library hands sorted by id, then the uploaded hands of `store` (default: the process's store)."""
    store = store if store is not None else default_store()
    library = list_library_hands(hands_dir)
    taken = {e.id for e in library}
    return library + [uploaded_entry(store, m) for m in store.hand_manifests() if m["id"] not in taken]




def get_hand(hand_id: str, hands_dir: Path = HANDS_DIR, *, store: Store | None = None) -> HandModel:
    """The hand `hand_id` (library first, then uploads), loaded once and cached (HandModel is immutable)."""
    key = (hands_dir, hand_id)
    with _lock:
        if key in _cache:
            return _cache[key]
    store = store if store is not None else default_store()
    manifest = store.hand_manifest(hand_id)
    if manifest is None or (hands_dir / hand_id / "hand.toml").is_file():
        entries = {e.id: e for e in list_library_hands(hands_dir)}
        if hand_id in entries:
            entry = entries[hand_id]
            hand = load_hand(entry.urdf_path, metadata=entry.metadata, hand_id=hand_id)
            with _lock:
                return _cache.setdefault(key, hand)
        if manifest is None:
            available = [*entries, *(m["id"] for m in store.hand_manifests())]
            raise HandNotFoundError(f"hand '{hand_id}' not found; available: {', '.join(available)}", field="hand_id")
    return _uploaded_hand(store, manifest)


def _uploaded_hand(store: Store, manifest: dict) -> HandModel:
    key = (store.root, manifest["id"], manifest["revision"])
    with _lock:
        if key in _cache:
            return _cache[key]
    hand = store.load_hand(manifest)
    with _lock:
        for old in [k for k in _cache if len(k) == 3 and k[:2] == key[:2]]:
            del _cache[old]  # an earlier upload under the same id, since deleted
        return _cache.setdefault(key, hand)
