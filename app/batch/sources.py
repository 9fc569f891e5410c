"""A spec's hands and objects built from their sources, once per process (`Loader`), and checked up front.

Library ids are the shipped `hands/` folder's (`app.core.library`); a URDF path loads with the hand.toml beside
it, as `handbench check` does; a zip is unpacked with the upload's safety checks (`app.storage.zipsafe`) into a
scratch folder of the process and loaded as an upload is (`app.storage.handfiles.validate_hand`). Paths are
read where the job runs: on a Ray cluster every node must see them (a shared file system).
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

from app.batch.spec import BatchSpec, HandSource, ObjectSource
from app.core.errors import HandbenchError, HandNotFoundError
from app.core.hand import HandModel, load_hand
from app.core.library import LibraryFolder, load_library_hand
from app.core.objects import GraspObject, load_mesh, mesh_object, preset, primitive
from app.storage.handfiles import hand_tables, validate_hand
from app.storage.store import UploadLimits
from app.storage.zipsafe import extract_zip
from app.synthesis.search import check_settings


def load_hand_source(src: HandSource, scratch: Path) -> HandModel:
    """The HandModel of `src` (a zip is unpacked under `scratch`)."""
    if src.kind == "library":
        entry = LibraryFolder().entry(src.source)
        if entry is None:
            valid = ", ".join(e.id for e in LibraryFolder().entries())
            raise HandNotFoundError(f"hand {src.source!r} is not in the library; available: {valid}", field="hands")
        return load_library_hand(entry)
    path = Path(src.source)
    if src.kind == "urdf":
        tables, _ = hand_tables(path, path.parent)
        meta = tables | {"id": src.name, "title": str(tables.get("title", src.name)), "source": str(path)}
        return load_hand(path, metadata=meta, hand_id=src.name)
    limits = UploadLimits()
    dest = Path(tempfile.mkdtemp(prefix=f"{src.name}-", dir=scratch))
    urdf = extract_zip(
        path.read_bytes(), dest, max_files=limits.max_files, max_unzipped_bytes=limits.max_unzipped_bytes
    )
    tables, _ = hand_tables(urdf, dest)
    _, base_dir = validate_hand(urdf, dest, tables)  # the upload's checks (hand.toml against the URDF, presets)
    meta = tables | {"id": src.name, "title": str(tables.get("title", src.name)), "source": str(path)}
    return load_hand(urdf, base_dir=base_dir, metadata=meta, hand_id=src.name, mesh_root=dest)


def load_object_source(src: ObjectSource) -> GraspObject:
    """The object of `src`, at the world origin."""
    if src.kind == "preset":
        return preset(src.shape)
    if src.kind == "primitive":
        return primitive(src.shape, src.size, mass=src.mass, density=src.density, mu=src.mu, name=src.name)
    mesh = load_mesh(Path(src.shape), scale=src.scale)
    return mesh_object(mesh, mass=src.mass, density=src.density, mu=src.mu, name=src.name)


class Loader:
    """A process's hands and objects, each built at its first use and kept (a worker loads its hands once)."""

    def __init__(self, hands: tuple[HandSource, ...], objects: tuple[ObjectSource, ...]):
        self._hand_sources = {h.name: h for h in hands}
        self._object_sources = {o.name: o for o in objects}
        self._hands: dict[str, HandModel] = {}
        self._objects: dict[str, GraspObject] = {}
        self._scratch: Path | None = None

    def hand(self, name: str) -> HandModel:
        if name not in self._hands:
            if self._scratch is None:
                self._scratch = Path(tempfile.mkdtemp(prefix="handbench-batch-"))
                atexit.register(shutil.rmtree, self._scratch, True)
            self._hands[name] = load_hand_source(self._hand_sources[name], self._scratch)
        return self._hands[name]

    def object(self, name: str) -> GraspObject:
        if name not in self._objects:
            self._objects[name] = load_object_source(self._object_sources[name])
        return self._objects[name]


def check_sources(spec: BatchSpec, loader: Loader | None = None) -> Loader:
    """Load every hand and object of `spec` once and check the search settings against each hand; the first
    problem is raised with the field it comes from (`hands[1]`, `objects[3]`, `search.fingers`)."""
    loader = loader or Loader(spec.hands, spec.objects)
    for i, src in enumerate(spec.hands):
        where = f"hands[{i}] ({src.name})"
        try:
            hand = loader.hand(src.name)
        except HandbenchError as exc:
            raise type(exc)(f"{where}: {exc.message}", field=f"hands[{i}]") from None
        try:
            check_settings(hand, spec.search)
        except HandbenchError as exc:
            name = exc.field if exc.field in SEARCH_FIELDS else "fingers"  # a missing finger names itself
            raise type(exc)(f"{where}: {exc.message}", field=f"search.{name}") from None
    for i, obj in enumerate(spec.objects):
        try:
            loader.object(obj.name)
        except HandbenchError as exc:
            raise type(exc)(f"objects[{i}] ({obj.name}): {exc.message}", field=f"objects[{i}]") from None
    return loader


SEARCH_FIELDS = ("metric", "max_grasps", "max_candidates", "time_limit", "mu", "gravity", "margin")
