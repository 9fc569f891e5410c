"""An uploaded hand's files as a HandModel: the hand.toml tables an upload may carry, the check of a
staged upload before it is committed, and the loading of a committed one from its manifest.

Pure reading: the store (`app.storage.store`) decides where the files are, the catalogue
(`app.storage.catalogue`) decides when a hand is loaded and how long it is kept.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path, PurePosixPath

from app.core.errors import MeshError, UrdfError
from app.core.hand import HandModel, load_hand
from app.core.presets import grasp_presets
from app.core.report import check_lines

# the tables an upload's hand.toml may set
HAND_TABLES = ("title", "fingers", "thumb", "joints", "actuators", "linkages", "sensors", "grasp_presets")
MAX_TOML_NUMBER = 1e9  # |x| of any number in an uploaded hand.toml (SI units): beyond it the value is absurd


def hand_tables(urdf: Path, files: Path) -> tuple[dict, Path | None]:
    """The hand.toml uploaded with the URDF (beside it, else at the zip's root), reduced to the tables that
    describe the hand (the library's hand.toml format, see hands/*/hand.toml); ({}, None) without one."""
    for path in dict.fromkeys((urdf.parent / "hand.toml", files / "hand.toml")):
        if path.is_file():
            return read_tables(path), path
    return {}, None


def read_tables(path: Path) -> dict:
    """The hand-describing tables (`HAND_TABLES`) of a hand.toml file; UrdfError if it is not TOML."""
    try:
        meta = tomllib.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise UrdfError(f"hand.toml is not valid TOML: {exc}", field="hand.toml") from None
    tables = {key: meta[key] for key in HAND_TABLES if key in meta}
    _check_numbers(tables, "")
    return tables


def _check_numbers(value: object, where: str) -> None:
    """UrdfError naming the first NaN, infinite or absurd (> MAX_TOML_NUMBER) number, by its TOML path.
    An iterative walk: a deeply nested table cannot exhaust the stack."""
    stack = [(value, where)]
    while stack:
        item, path = stack.pop()
        if isinstance(item, dict):
            stack.extend((v, f"{path}.{k}" if path else str(k)) for k, v in item.items())
        elif isinstance(item, list):
            stack.extend((v, f"{path}[{i}]") for i, v in enumerate(item))
        elif isinstance(item, int) and not isinstance(item, bool) and abs(item) > MAX_TOML_NUMBER:
            raise UrdfError(f"hand.toml {path} = {item}: beyond ±{MAX_TOML_NUMBER:g}", field=f"hand.toml:{path}")
        elif isinstance(item, float) and not (math.isfinite(item) and abs(item) <= MAX_TOML_NUMBER):
            raise UrdfError(
                f"hand.toml {path} = {item!r}: numbers must be finite and within ±{MAX_TOML_NUMBER:g}",
                field=f"hand.toml:{path}",
            )


def validate_hand(urdf: Path, files: Path, tables: dict) -> tuple[HandModel, Path]:
    """Load the staged hand (meshes relative to the URDF's folder, else to the upload's root; `package://`
    in the package folder found inside the upload, see MeshResolver; never outside the upload) with the
    uploaded hand.toml's tables; a table that does not fit the URDF is named in a UrdfError."""
    meta = tables | {"id": "upload", "title": str(tables.get("title", "upload")), "source": "upload"}

    def load(base_dir: Path) -> HandModel:
        try:
            hand = load_hand(urdf, base_dir=base_dir, metadata=meta, mesh_root=files)
        except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
            what = f"missing key {exc}" if isinstance(exc, KeyError) else str(exc)
            raise UrdfError(f"hand.toml does not describe this URDF: {what}", field="hand.toml") from None
        grasp_presets(hand)  # every preset checked against the hand (InvalidInputError names the field)
        return hand

    try:
        return load(urdf.parent), urdf.parent
    except MeshError:
        if urdf.parent == files:
            raise
        try:
            return load(files), files
        except MeshError:
            pass
        raise


def hand_facts(urdf: Path, files: Path) -> dict:
    """Check a staged upload (`validate_hand` with its hand.toml) and return what its manifest records, as
    plain data (this runs in the sandbox, `app.storage.sandbox`): name, title, hand_toml and base_dir
    (absolute paths or None), counts, finger_names, problems, flags, and `check_lines`: the body of the
    report `handbench check` prints (`app.core.report`), which the workbench shows before a hand is added."""
    tables, toml_path = hand_tables(urdf, files)
    hand, base_dir = validate_hand(urdf, files, tables)
    doc = hand.doc
    assert doc is not None  # load_hand keeps the parsed URDF
    return {
        "name": doc.name,
        "title": hand.title if toml_path is not None and "title" in tables else doc.name,
        "hand_toml": None if toml_path is None else str(toml_path),
        "base_dir": str(base_dir),
        "counts": {
            "joints": hand.n_joints,
            "actuated": hand.n_act,
            "actuators": len(tables.get("actuators", ())) or hand.n_act,
        },
        "finger_names": [f.name for f in hand.fingers],
        "problems": list(hand.problems),
        "flags": [f.as_dict() for f in hand.flags],
        "check_lines": check_lines(hand),
    }


def load_uploaded_hand(folder: Path, manifest: dict) -> HandModel:
    """Build the HandModel of the upload in `folder` (`hands/<id>/`) from its manifest: its URDF, its
    hand.toml's tables, meshes resolved inside the upload's `files/` folder only."""
    tables = read_tables(folder / manifest["hand_toml"]) if manifest.get("hand_toml") else {}
    meta = tables | {"id": manifest["id"], "title": manifest["title"], "source": manifest["source"]}
    root = folder / PurePosixPath(manifest["urdf"]).parts[0]  # the upload's files/ folder: meshes stay inside
    return load_hand(
        folder / manifest["urdf"],
        base_dir=folder / manifest["base_dir"],
        metadata=meta,
        hand_id=manifest["id"],
        mesh_root=root,
    )
