"""`HandCatalogue`: the one owner of "id -> HandModel", for the seed hands and the uploaded ones.

The seed hands come from `app.core.library.LibraryFolder` (the shipped `hands/` folder), the uploads
from a `Store` (files only). Library ids are never shadowed: an upload cannot take one, and a lookup
tries the library first. Built models are kept in one LRU of `max_hands` entries, keyed by id and, for
an upload, its revision, so a hand deleted and uploaded again under the same id (by this process or
another one sharing the data folder) is built anew and the old model is forgotten.

HandModel is immutable and consumers key their own caches by the model object (weakly, see
`app.core.memo`), so a model the catalogue forgets takes their entries with it.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from app.core.errors import HandNotFoundError
from app.core.hand import HandModel
from app.core.library import HANDS_DIR, HandEntry, LibraryFolder, load_library_hand
from app.storage.handfiles import load_uploaded_hand
from app.storage.store import Store, UploadLimits

MAX_HANDS = 32  # built models kept (a 20-DOF hand with meshes is a few MB)


class HandCatalogue:
    """Lists hands and answers `get_hand(id)`; adds and deletes uploads through its store. Thread-safe."""

    def __init__(self, store: Store, hands_dir: Path = HANDS_DIR, *, max_hands: int = MAX_HANDS):
        if max_hands < 1:
            raise ValueError(f"max_hands must be at least 1, got {max_hands}")
        self.store = store
        self.library = LibraryFolder(hands_dir)
        self.max_hands = max_hands
        self._lock = threading.Lock()
        self._models: OrderedDict[tuple[str, str], HandModel] = OrderedDict()  # (id, "" | revision) -> model

    # ---- listing --------------------------------------------------------------------------------
    def list_hands(self) -> list[HandEntry]:
        """The library hands sorted by id, then the uploaded hands sorted by id."""
        library = self.library.entries()
        taken = {e.id for e in library}
        return library + [self.uploaded_entry(m) for m in self.store.hand_manifests() if m["id"] not in taken]

    def library_ids(self) -> set[str]:
        """The seed hands' ids: reserved, uploads cannot take them."""
        return {e.id for e in self.library.entries()}

    def origin(self, hand_id: str) -> str:
        """ "library" or "upload" (HandNotFoundError listing the hands if neither)."""
        if self.library.entry(hand_id) is not None:
            return "library"
        if self.store.hand_manifest(hand_id) is not None:
            return "upload"
        raise self._not_found(hand_id)

    def uploaded_entry(self, manifest: dict) -> HandEntry:
        """The listing row of an uploaded hand, from its store manifest."""
        counts = manifest["counts"]
        return HandEntry(
            manifest["id"],
            manifest["title"],
            manifest["source"],
            counts["joints"],
            counts["actuated"],
            counts["actuators"],
            self.store.hand_folder(manifest["id"]) / manifest["urdf"],
            manifest,
            "upload",
        )

    # ---- lookup ---------------------------------------------------------------------------------
    def get_hand(self, hand_id: str) -> HandModel:
        """The hand `hand_id` (library first, then uploads), built once and kept while it is among the
        `max_hands` most recently used; HandNotFoundError listing every hand if there is none."""
        entry = self.library.entry(hand_id)
        if entry is not None:
            return self._kept((hand_id, ""), lambda: load_library_hand(entry))
        manifest = self.store.hand_manifest(hand_id)
        if manifest is None:
            self.forget(hand_id)  # deleted, perhaps by another process
            raise self._not_found(hand_id)
        folder = self.store.hand_folder(hand_id)
        return self._kept((hand_id, manifest["revision"]), lambda: load_uploaded_hand(folder, manifest))

    def forget(self, hand_id: str) -> None:
        """Drop every model kept under `hand_id` (an upload deleted or replaced)."""
        with self._lock:
            for key in [k for k in self._models if k[0] == hand_id]:
                del self._models[key]

    def cached_ids(self) -> list[str]:
        """Ids of the models kept now, least recently used first."""
        with self._lock:
            return [k[0] for k in self._models]

    # ---- uploads --------------------------------------------------------------------------------
    def add_hand(
        self,
        data: bytes,
        filename: str,
        hand_id: str | None = None,
        *,
        limits: UploadLimits = UploadLimits(),  # noqa: B008 (frozen)
    ) -> dict:
        """Store an uploaded URDF or zip as a new hand (see `Store.add_hand`); returns its manifest."""
        manifest = self.store.add_hand(data, filename, hand_id, reserved=self.library_ids(), limits=limits)
        self.forget(manifest["id"])
        return manifest

    def preview_hand(
        self,
        data: bytes,
        filename: str,
        hand_id: str | None = None,
        *,
        limits: UploadLimits = UploadLimits(),  # noqa: B008 (frozen)
    ) -> dict:
        """Check an upload exactly as `add_hand` does, keep nothing (see `Store.preview_hand`): its manifest,
        its check report (`report`) and whether its id is taken (`id_taken`)."""
        return self.store.preview_hand(data, filename, hand_id, reserved=self.library_ids(), limits=limits)

    def delete_hand(self, hand_id: str) -> None:
        """Remove an uploaded hand and forget its model (ForbiddenError for library hands)."""
        self.store.delete_hand(hand_id, reserved=self.library_ids())
        self.forget(hand_id)

    # ---- helpers --------------------------------------------------------------------------------
    def _kept(self, key: tuple[str, str], build: Callable[[], HandModel]) -> HandModel:
        with self._lock:
            if key in self._models:
                self._models.move_to_end(key)
                return self._models[key]
        hand = build()  # outside the lock: building takes tens of ms
        with self._lock:
            for old in [k for k in self._models if k[0] == key[0] and k != key]:
                del self._models[old]  # an earlier upload under the same id, since replaced
            hand = self._models.setdefault(key, hand)
            self._models.move_to_end(key)
            while len(self._models) > self.max_hands:
                self._models.popitem(last=False)
            return hand

    def _not_found(self, hand_id: str) -> HandNotFoundError:
        available = [e.id for e in self.list_hands()]
        return HandNotFoundError(f"hand '{hand_id}' not found; available: {', '.join(available)}", field="hand_id")


@dataclass(frozen=True)
class HandUploader:
    """A catalogue's hand uploads under fixed caps (the app's settings): what a workbench tab calls to
    check an uploaded hand and then add it, through the same path as `POST /api/v1/hands`."""

    catalogue: HandCatalogue
    limits: UploadLimits

    def preview_hand(self, data: bytes, filename: str, hand_id: str | None = None) -> dict:
        """`HandCatalogue.preview_hand`: the checked manifest, its `report` and `id_taken`; nothing kept."""
        return self.catalogue.preview_hand(data, filename, hand_id, limits=self.limits)

    def add_hand(self, data: bytes, filename: str, hand_id: str | None = None) -> dict:
        """`HandCatalogue.add_hand`: the new hand's manifest."""
        return self.catalogue.add_hand(data, filename, hand_id, limits=self.limits)
