"""Persisted uploads: hands (a URDF, or a zip of a URDF and its meshes) and object meshes.

Layout under the data folder (`HANDBENCH_DATA_DIR`, default the user data folder, see `default_data_dir`):

    hands/<id>/manifest.json     id, title, source, urdf, base_dir, counts, finger_names, problems, flags, ...
    hands/<id>/files/...         the URDF and its meshes as uploaded (a zip's one common top folder stripped)
    objects/<id>/manifest.json   id, name, format, file, scale, faces, vertices, revision, ...
    objects/<id>/mesh.<ext>      the mesh file as uploaded
    staging/<random>/            uploads being written, and deletions being removed

Nothing is lost and nothing is half there: an upload is written into `staging/` (same filesystem), every
file and folder fsynced, then the folder is renamed to `hands/<id>` in one `os.rename`, which fails when
the target exists. A crash leaves at most a staging folder (removed later), never a half hand; of two
concurrent uploads of one id (threads or processes) exactly one rename wins, the other gets ConflictError.
A delete renames the folder into `staging/` first, so readers see the whole upload or none of it.

The store only reads and writes files (zip safety in `app.storage.zipsafe`, structural caps on the bytes
in `app.storage.caps`); every parse of an uploaded file runs first in its `Sandbox` (`app.storage.sandbox`,
a separate process with memory and time limits), which answers the facts the manifest records. Which hand
an id names, and keeping the built models, is the catalogue's (`app.storage.catalogue`).

An upload is committed only while its request still wants it: `app.core.budget.checkpoint()` runs right
before the rename, so an upload answered 503 (its budget ran out) is never committed afterwards.

Quota: the uploads together may take `UploadLimits.max_storage_bytes` (each manifest records the bytes
it put on disk, `stored_bytes`, so usage is a sum over manifests, not a walk of the tree) and number
`max_uploads`; an upload over either is refused with InsufficientStorageError (507) before it is parsed.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import sys
import threading
import time
import uuid
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

from app.core import budget, report
from app.core.errors import (
    ConflictError,
    ForbiddenError,
    HandNotFoundError,
    InsufficientStorageError,
    InvalidInputError,
    ObjectNotFoundError,
    PayloadTooLargeError,
    UnsupportedMediaError,
)
from app.core.objects import MESH_FORMATS, GraspObject, load_mesh
from app.storage import caps
from app.storage.meshcache import MeshCache
from app.storage.sandbox import Sandbox
from app.storage.zipsafe import display_name, extract_zip, safe_name

ID_PATTERN = re.compile(r"^[a-z0-9][a-z0-9_-]{0,63}$")
ID_RULE = "1 to 64 characters: lower-case letters, digits, '_' or '-', starting with a letter or digit"
STALE_STAGING_S = 3600.0  # s, staging folders older than this are crash leftovers


@dataclass(frozen=True)
class UploadLimits:
    """Caps on one upload (defaults match `app.settings.Settings`)."""

    max_bytes: int = 32 * 1024 * 1024
    """Bytes of the uploaded file (zip or URDF or mesh)."""
    max_unzipped_bytes: int = 128 * 1024 * 1024
    """Bytes of all zip members once decompressed (zip bombs)."""
    max_files: int = 1000
    """Members of a zip."""
    max_faces: int = 200_000
    """Triangles of an uploaded object mesh (from its header before parsing, then counted)."""
    max_links: int = 500
    """`<link>` elements of an uploaded URDF."""
    max_joints: int = 500
    """`<joint>` elements of an uploaded URDF."""
    max_tree_depth: int = 64
    """Links on the longest parent chain of an uploaded URDF."""
    max_hand_faces: int = 1_000_000
    """Triangles of all the meshes of an uploaded hand together (from their headers)."""
    max_storage_bytes: int = 2 * 1024**3
    """Bytes all uploads together may take on disk (hands unpacked)."""
    max_uploads: int = 1000
    """Uploaded hands plus uploaded meshes."""


def default_data_dir() -> Path:
    """`HANDBENCH_DATA_DIR`, else the platform's user data folder + handbench (~/.local/share/handbench)."""
    if env := os.environ.get("HANDBENCH_DATA_DIR"):
        return Path(env).expanduser()
    home = Path.home()
    if sys.platform == "win32":
        return Path(os.environ.get("LOCALAPPDATA", home / "AppData" / "Local")) / "handbench"
    if sys.platform == "darwin":
        return home / "Library" / "Application Support" / "handbench"
    return Path(os.environ.get("XDG_DATA_HOME") or home / ".local" / "share") / "handbench"


def slug(text: str) -> str:
    """An id from a free name: lower case, runs of other characters -> '-', at most 64 characters."""
    s = re.sub(r"[^a-z0-9_-]+", "-", text.lower()).strip("-_")[:64].strip("-_")
    return s


def check_id(value: str, what: str = "id") -> str:
    """`value` if it is a valid id, else InvalidInputError naming the rule."""
    if not ID_PATTERN.match(value):
        raise InvalidInputError(f"{what} {value!r} is not valid: {ID_RULE}", field="id")
    return value


class Store:
    """The uploads under one data folder. Safe for concurrent use by threads and processes."""

    def __init__(self, root: Path | str, sandbox: Sandbox | None = None, *, meshes: MeshCache | None = None):
        """`sandbox` parses uploads (default: one of its own with default limits); `meshes` keeps loaded
        object meshes and the objects built from them (default: `MeshCache()`)."""
        self.root = Path(root).expanduser().resolve()
        self._lock = threading.Lock()
        self.sandbox = sandbox if sandbox is not None else Sandbox()  # no process runs until the first upload
        """The parsing processes of this store's uploads."""
        self.meshes = meshes if meshes is not None else MeshCache()
        """Loaded object meshes and the objects built from them (one bounded LRU)."""

    @property
    def hands_dir(self) -> Path:
        return self.root / "hands"

    @property
    def objects_dir(self) -> Path:
        return self.root / "objects"

    @property
    def staging_dir(self) -> Path:
        return self.root / "staging"

    # ---- reading --------------------------------------------------------------------------------
    def hand_manifests(self) -> list[dict]:
        """Manifests of every uploaded hand, sorted by id."""
        return _manifests(self.hands_dir)

    def hand_manifest(self, hand_id: str) -> dict | None:
        """The manifest of uploaded hand `hand_id`, or None."""
        return _manifest(self.hands_dir, hand_id)

    def hand_folder(self, hand_id: str) -> Path:
        """The folder of uploaded hand `hand_id` (`hands/<id>/`; its manifest's paths are relative to it)."""
        return self.hands_dir / hand_id

    def object_manifests(self) -> list[dict]:
        """Manifests of every uploaded object mesh, sorted by id."""
        return _manifests(self.objects_dir)

    def object_manifest(self, object_id: str) -> dict | None:
        return _manifest(self.objects_dir, object_id)

    def require_object(self, object_id: str) -> dict:
        """The manifest of uploaded mesh `object_id`; ObjectNotFoundError listing the uploads if absent."""
        manifest = self.object_manifest(object_id)
        if manifest is None:
            self.meshes.forget(object_id)  # deleted, perhaps by another process
            ids = ", ".join(m["id"] for m in self.object_manifests()) or "(none)"
            raise ObjectNotFoundError(f"uploaded mesh {object_id!r} not found; uploaded: {ids}", field="mesh_id")
        return manifest

    def mesh(self, object_id: str):
        """(trimesh.Trimesh in m, manifest) of an uploaded mesh, loaded once per revision (kept in `meshes`)."""
        manifest = self.require_object(object_id)
        key = (object_id, manifest["revision"], ())
        faces = int(manifest.get("faces", 0))

        def load():  # accepted by the sandbox at upload: no cap again (a header may count more than trimesh keeps)
            path = self.objects_dir / object_id / manifest["file"]
            return load_mesh(path, manifest["file"], scale=manifest["scale"], max_faces=10**9)

        return self.meshes.get(key, load, faces), manifest

    def mesh_object(self, object_id: str, build, *options) -> GraspObject:
        """The GraspObject `build(mesh, *options)` makes of uploaded mesh `object_id`, kept in `meshes` per
        (id, revision, options) and forgotten when the mesh is deleted."""
        mesh, manifest = self.mesh(object_id)
        key = (object_id, manifest["revision"], tuple(options))
        return self.meshes.get(key, lambda: build(mesh, *options), int(manifest.get("faces", 0)))

    # ---- hands ------------------------------------------------------------------------------------
    def add_hand(
        self,
        data: bytes,
        filename: str,
        hand_id: str | None = None,
        *,
        reserved: Collection[str] = (),
        limits: UploadLimits = UploadLimits(),  # noqa: B008 (frozen)
        commit: bool = True,
    ) -> dict:
        """Store an uploaded URDF or zip as a new hand; returns its manifest.

        The id is `hand_id`, else derived from the robot name. Raises ConflictError if the id is taken
        (by `reserved`, the library's ids, or by an upload), PayloadTooLargeError over `limits`,
        UnsupportedMediaError for other files, UrdfError / MeshError / InvalidInputError for bad content.

        With `commit=False` (a preview: `preview_hand`) every check runs the same way, nothing is kept, and
        the manifest has two more keys: `report`, what `handbench check` prints for it, and `id_taken`,
        the ConflictError's message if the id is taken ("" if it is free) instead of raising it.
        """
        _check_size(data, limits)
        if hand_id is not None:
            check_id(hand_id, "hand id")
            if commit:  # a taken id fails early; a preview says so with its report instead
                self._check_free(self.hands_dir, hand_id, reserved, "hand")
        kind = _hand_file_kind(data, filename)
        if kind == "urdf":
            caps.check_urdf(data, **_urdf_caps(limits))
        self._check_quota(len(data), limits)
        stage = self._stage()
        try:
            files = stage / "files"
            if kind == "zip":
                urdf = extract_zip(
                    data, files, max_files=limits.max_files, max_unzipped_bytes=limits.max_unzipped_bytes
                )
                caps.check_urdf(urdf.read_bytes(), **_urdf_caps(limits))
                caps.check_hand_meshes(files, max_faces=limits.max_hand_faces)
            else:
                urdf = files / safe_name(filename, ".urdf")
                _write(urdf, data)
            stored = _tree_bytes(files)
            self._check_quota(stored, limits)
            facts = self.sandbox.check_hand(urdf, files)  # every parser runs in the sandbox first
            hid = hand_id or slug(facts["name"])
            if not hid:
                raise InvalidInputError(
                    f"cannot derive an id from the robot name {facts['name']!r}; give the form field 'id'", field="id"
                )
            check_id(hid, "hand id")
            id_taken = ""
            try:
                self._check_free(self.hands_dir, hid, reserved, "hand")
            except ConflictError as exc:
                if commit:
                    raise
                id_taken = exc.message
            toml_path = facts["hand_toml"]
            manifest = {
                "id": hid,
                "title": facts["title"],
                "source": f"upload: {display_name(filename)}",
                "urdf": urdf.relative_to(stage).as_posix(),
                "base_dir": Path(facts["base_dir"]).relative_to(stage).as_posix(),
                "hand_toml": Path(toml_path).relative_to(stage).as_posix() if toml_path is not None else None,
                "counts": facts["counts"],
                "finger_names": facts["finger_names"],
                "problems": facts["problems"],
                "flags": facts["flags"],
                "stored_bytes": stored,
                **_provenance(data, filename),
            }
            if not commit:
                return manifest | {"report": _report(manifest, facts["check_lines"]), "id_taken": id_taken}
            _write(stage / "manifest.json", json.dumps(manifest, indent=1).encode())
            self._commit(stage, self.hands_dir, hid, "hand")
            return manifest
        finally:
            shutil.rmtree(stage, ignore_errors=True)

    def preview_hand(
        self,
        data: bytes,
        filename: str,
        hand_id: str | None = None,
        *,
        reserved: Collection[str] = (),
        limits: UploadLimits = UploadLimits(),  # noqa: B008 (frozen)
    ) -> dict:
        """Check an upload as `add_hand` would (caps, quota, the sandboxed parse) without keeping it: its
        manifest with its check report (`report`) and whether its id is taken (`id_taken`)."""
        return self.add_hand(data, filename, hand_id, reserved=reserved, limits=limits, commit=False)

    def delete_hand(self, hand_id: str, *, reserved: Collection[str] = ()) -> None:
        """Remove an uploaded hand (ForbiddenError for `reserved` library ids, HandNotFoundError if absent)."""
        if hand_id in reserved:
            raise ForbiddenError(
                f"hand {hand_id!r} is a library hand; only uploaded hands can be deleted", field="hand_id"
            )
        if not self._remove(self.hands_dir, hand_id):
            raise HandNotFoundError(f"uploaded hand {hand_id!r} not found", field="hand_id")

    # ---- objects ----------------------------------------------------------------------------------
    def add_object(
        self,
        data: bytes,
        filename: str,
        object_id: str | None = None,
        *,
        scale: float = 1.0,
        reserved: Collection[str] = (),
        limits: UploadLimits = UploadLimits(),  # noqa: B008 (frozen)
    ) -> dict:
        """Store an uploaded STL / OBJ / PLY / GLB mesh (`scale`: file units -> m); returns its manifest.

        The id is `object_id`, else the file name's stem plus 8 hex digits of the content's SHA-256.
        """
        _check_size(data, limits)
        ext = Path(filename or "").suffix.lower().lstrip(".")
        if ext not in MESH_FORMATS:
            raise UnsupportedMediaError(
                f"unsupported mesh file {display_name(filename)!r}; valid: {', '.join(MESH_FORMATS)}", field="file"
            )
        provenance = _provenance(data, filename)
        oid = object_id or (slug(Path(filename).stem)[:55].strip("-_") or "mesh") + "-" + provenance["sha256"][:8]
        check_id(oid, "object id")
        self._check_free(self.objects_dir, oid, reserved, "object")
        caps.check_mesh(data, ext, display_name(filename), max_faces=limits.max_faces)
        self._check_quota(len(data), limits)
        stage = self._stage()
        try:
            _write(stage / f"mesh.{ext}", data)
            facts = self.sandbox.check_mesh(stage / f"mesh.{ext}", f"mesh.{ext}", scale, limits.max_faces)
            manifest = {
                "id": oid,
                "name": Path(display_name(filename)).stem,
                "format": ext,
                "file": f"mesh.{ext}",
                "scale": float(scale),
                **facts,
                "stored_bytes": len(data),
                **provenance,
            }
            _write(stage / "manifest.json", json.dumps(manifest, indent=1).encode())
            self._commit(stage, self.objects_dir, oid, "object")
            return manifest
        finally:
            shutil.rmtree(stage, ignore_errors=True)

    def delete_object(self, object_id: str, *, reserved: Collection[str] = ()) -> None:
        """Remove an uploaded mesh (ForbiddenError for presets, ObjectNotFoundError if absent)."""
        if object_id in reserved:
            raise ForbiddenError(
                f"object {object_id!r} is a preset; only uploaded meshes can be deleted", field="object_id"
            )
        removed = self._remove(self.objects_dir, object_id)
        self.meshes.forget(object_id)
        if not removed:
            raise ObjectNotFoundError(f"uploaded mesh {object_id!r} not found", field="object_id")

    # ---- quota ------------------------------------------------------------------------------------
    def usage(self) -> tuple[int, int]:
        """(bytes, count) of all uploads, summed from their manifests (`stored_bytes`, else `bytes`)."""
        manifests = self.hand_manifests() + self.object_manifests()
        return sum(int(m.get("stored_bytes", m.get("bytes", 0))) for m in manifests), len(manifests)

    def _check_quota(self, incoming: int, limits: UploadLimits) -> None:
        used, count = self.usage()
        if count >= limits.max_uploads:
            raise InsufficientStorageError(
                f"the data folder holds {count} uploads, the cap is {limits.max_uploads} (HANDBENCH_MAX_UPLOADS); "
                "delete some first",
                field="file",
            )
        if used + incoming > limits.max_storage_bytes:
            raise InsufficientStorageError(
                f"the upload needs {incoming} bytes but the uploads use {used} of their quota of "
                f"{limits.max_storage_bytes} bytes (HANDBENCH_MAX_STORAGE_BYTES); delete some first",
                field="file",
            )

    # ---- staging and commits ----------------------------------------------------------------------
    def clean_staging(self, older_than: float = STALE_STAGING_S) -> int:
        """Remove staging folders older than `older_than` s (leftovers of crashes); returns how many."""
        removed = 0
        if not self.staging_dir.is_dir():
            return 0
        for entry in self.staging_dir.iterdir():
            try:
                if time.time() - entry.stat().st_mtime >= older_than:
                    shutil.rmtree(entry, ignore_errors=True)
                    removed += 1
            except FileNotFoundError:
                continue
        return removed

    def _stage(self) -> Path:
        for folder in (self.staging_dir, self.hands_dir, self.objects_dir):
            folder.mkdir(parents=True, exist_ok=True)
        stage = self.staging_dir / uuid.uuid4().hex
        stage.mkdir()
        return stage

    def _check_free(self, parent: Path, item_id: str, reserved: Collection[str], what: str) -> None:
        if item_id in reserved or (parent / item_id).exists():
            origin = "the library" if what == "hand" else "the presets"
            where = origin if item_id in reserved else "the uploads"
            raise ConflictError(f"{what} id {item_id!r} is already taken (by {where}); choose another id", field="id")

    def _commit(self, stage: Path, parent: Path, item_id: str, what: str) -> None:
        budget.checkpoint()  # the request was answered with an error (its budget ran out): never commit it
        _fsync_tree(stage)
        target = parent / item_id
        try:
            os.rename(stage, target)  # atomic; fails if the target exists (a non-empty folder)
        except OSError as exc:
            if target.exists():
                raise ConflictError(
                    f"{what} id {item_id!r} was uploaded concurrently; choose another id", field="id"
                ) from None
            raise exc
        _fsync_dir(parent)

    def _remove(self, parent: Path, item_id: str) -> bool:
        if not ID_PATTERN.match(item_id):
            return False
        self.staging_dir.mkdir(parents=True, exist_ok=True)
        trash = self.staging_dir / f"deleted-{uuid.uuid4().hex}"
        try:
            os.rename(parent / item_id, trash)
        except FileNotFoundError:
            return False
        _fsync_dir(parent)
        shutil.rmtree(trash, ignore_errors=True)
        return True


# ---- helpers ------------------------------------------------------------------------------------------


def _manifests(parent: Path) -> list[dict]:
    if not parent.is_dir():
        return []
    out = [m for entry in sorted(parent.iterdir()) if (m := _manifest(parent, entry.name)) is not None]
    return out


def _manifest(parent: Path, item_id: str) -> dict | None:
    if not ID_PATTERN.match(item_id):
        return None
    try:
        return json.loads((parent / item_id / "manifest.json").read_text())
    except (FileNotFoundError, NotADirectoryError):
        return None
    except (OSError, ValueError):
        return None  # unreadable: treated as absent rather than failing every listing


def _urdf_caps(limits: UploadLimits) -> dict[str, int]:
    return {"max_links": limits.max_links, "max_joints": limits.max_joints, "max_tree_depth": limits.max_tree_depth}


def _report(manifest: dict, lines: list[str]) -> str:
    """What `handbench check` prints for a staged upload: its header (the id it will get, its source), the
    sandbox's `check_lines`, and which uploaded hand.toml described it."""
    toml = manifest["hand_toml"].removeprefix("files/") if manifest["hand_toml"] else None
    header = report.header_lines(manifest["id"], manifest["title"], manifest["source"])
    return "\n".join([*header, *lines, "", report.toml_line(toml, where="in the upload")])


def _tree_bytes(folder: Path) -> int:
    """Bytes of the files below `folder` (an upload being staged)."""
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def _check_size(data: bytes, limits: UploadLimits) -> None:
    if len(data) > limits.max_bytes:
        raise PayloadTooLargeError(
            f"upload of {len(data)} bytes is over the cap of {limits.max_bytes} bytes", field="file"
        )
    if not data:
        raise InvalidInputError("the uploaded file is empty", field="file")


def _hand_file_kind(data: bytes, filename: str) -> str:
    ext = Path(filename or "").suffix.lower()
    if data[:4] == b"PK\x03\x04" or ext == ".zip":
        return "zip"
    head = data[:512].lstrip(b"\xef\xbb\xbf \t\r\n")
    if ext in (".urdf", ".xml") or head.startswith((b"<?xml", b"<robot")):
        return "urdf"
    raise UnsupportedMediaError(
        f"unsupported hand file {display_name(filename)!r}: upload a .urdf or a .zip of the URDF and its meshes",
        field="file",
    )


def _provenance(data: bytes, filename: str) -> dict:
    return {
        "filename": display_name(filename),
        "bytes": len(data),
        "sha256": hashlib.sha256(data).hexdigest(),
        "revision": uuid.uuid4().hex,
        "uploaded": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def _write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "xb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some filesystems do not fsync folders
    finally:
        os.close(fd)


def _fsync_tree(root: Path) -> None:
    """fsync every folder below `root` (files are fsynced as they are written)."""
    for folder, _, _ in os.walk(root, topdown=False):
        _fsync_dir(Path(folder))
