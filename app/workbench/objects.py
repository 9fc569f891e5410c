"""The object a tab grasps: what the panel offers, and the `GraspObject` its fields describe.

Choices, in the picker's order:
- the hand's own grasp presets (`[[grasp_presets]]` of its hand.toml, read by `app.core.presets`:
  the document's object, its size, mass, friction and pose, the open pose from which closing touches
  it, and its load case — margin λ and gravity), labelled "<name> (document)"; presets of one object that
  differ only in their load case are one entry (the first one's name) with a load-case choice;
- the core's named presets (`app.core.objects.presets()`), at the hand's first preset pose;
- a primitive (sphere, cylinder, box, capsule) with the size typed in the panel;
- an uploaded mesh, once one was uploaded (its bytes are kept in the session).

Objects are built at the identity pose and cached by their fields: a gizmo drag only moves the cached
object (`with_pose`), so no collision geometry is rebuilt during a drag.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass

import numpy as np
import trimesh

from app.core import defaults
from app.core.errors import HandbenchError, InvalidInputError
from app.core.hand import HandModel
from app.core.memo import PerHand
from app.core.objects import GraspObject, load_mesh, mesh_object, pose_from, preset, presets, primitive
from app.core.placement import clear_placement, min_gap
from app.core.presets import GraspPreset, grasp_presets

log = logging.getLogger(__name__)

PRIMITIVES = ("sphere", "cylinder", "box", "capsule")
UPLOAD_SUFFIX = " (uploaded mesh)"
DEFAULT_DENSITY = 1000.0  # kg/m^3, a mesh's until the user sets its own (water; many plastics are 900..1400)
DOCUMENT_SUFFIX = " (document)"
SIZE_HINTS = {  # what the panel's size field holds, in mm (round shapes by their diameter, as drawings give them)
    "sphere": "diameter",
    "cylinder": "diameter, length",
    "box": "x, y, z edges",
    "capsule": "diameter, length of the straight part",
}
ROUND = frozenset({"sphere", "cylinder", "capsule"})  # the size's first number: radius inside, diameter shown
MESH_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
FALLBACK_POSITION = (0.0, 0.0, 0.12)  # m, for a hand without presets or fingertips


@dataclass(frozen=True)
class LoadCase:
    """The load a document preset states besides its object (whose μ is an object field): the
    Forces tab's margin and gravity."""

    margin: float  # lambda >= 1
    gravity: tuple[float, float, float]  # m/s^2, hand base frame (= the workbench's world)


@dataclass(frozen=True)
class ObjectInputs:
    """The object fields of the panel."""

    choice: str  # one of `choices(hand)`
    size_mm: tuple[float, ...]  # primitives only, as the core takes them: radius first for round shapes (the
    # panel shows the diameter: `shown_sizes` / `core_sizes`)
    mass_g: float
    mu: float
    mesh_units: str = "mm"
    case: str = ""  # a document entry's load case (`GraspPreset.case_label`; "": its first)


@dataclass(frozen=True)
class Upload:
    """An uploaded mesh file: its bytes as received, and the mesh read from them (recentred, m)."""

    name: str
    data: bytes
    mesh: trimesh.Trimesh
    units: str


def hand_presets(hand: HandModel) -> tuple[GraspPreset, ...]:
    """The hand's grasp presets (read once per hand); a hand whose presets do not check out offers
    none (logged), and still works."""
    return _presets(hand)


def _read_presets(hand: HandModel) -> tuple[GraspPreset, ...]:
    try:
        return grasp_presets(hand)
    except InvalidInputError as exc:
        log.warning("hand %s: grasp presets ignored: %s", hand.id, exc.message)
        return ()


_presets: PerHand[tuple[GraspPreset, ...]] = PerHand(_read_presets)  # hand -> its checked presets


def own_presets(hand: HandModel) -> dict[str, GraspPreset]:
    """The hand's presets by their label, "<name> (document)" (every preset: a scene file may name a load case's
    own preset)."""
    return {p.name + DOCUMENT_SUFFIX: p for p in hand_presets(hand)}


def entries(hand: HandModel) -> dict[str, tuple[GraspPreset, ...]]:
    """The picker's document entries: one per object (`GraspPreset.object_key`), labelled by its first preset,
    with its presets as load cases, in hand.toml order."""
    groups: dict[tuple, list[GraspPreset]] = {}
    for p in hand_presets(hand):
        groups.setdefault(p.object_key, []).append(p)
    return {g[0].name + DOCUMENT_SUFFIX: tuple(g) for g in groups.values()}


def load_cases(hand: HandModel, choice: str) -> tuple[str, ...]:
    """The load cases (`GraspPreset.case_label`) a document entry offers; () for other choices."""
    return tuple(p.case_label for p in entries(hand).get(choice, ()))


def document_preset(hand: HandModel, choice: str, case: str = "") -> GraspPreset | None:
    """The preset of a document entry and load case (its first when `case` is not one of it); a preset's own
    label; None for other choices."""
    group = entries(hand).get(choice)
    if group:
        return next((p for p in group if p.case_label == case), group[0])
    return own_presets(hand).get(choice)


def load_case(hand: HandModel, choice: str, case: str = "") -> LoadCase | None:
    """The load case of a document preset (its margin and gravity, the defaults where it states
    none); None for other choices, which leave the Forces tab as it is."""
    p = document_preset(hand, choice, case)
    return LoadCase(p.margin, p.gravity) if p is not None else None


def closing_fingers(hand: HandModel, choice: str) -> tuple[str, ...] | None:
    """The fingers "Close until contact" flexes: a document preset's own (e.g. the thumb and index of a
    pinch), all (None) for other objects."""
    p = own_presets(hand).get(choice)
    return p.fingers if p is not None else None


def choices(hand: HandModel, upload: Upload | None = None) -> tuple[str, ...]:
    """The object picker's entries for `hand`: one per object. A core preset that is the object of one of
    the hand's document presets (same shape and size) is offered once, as the document's entry, which
    brings the document's load case."""
    own = hand_presets(hand)
    documented = {(p.kind, _size_key(p.size)) for p in own}
    others = tuple(n for n in presets() if (preset(n).kind, _size_key(preset(n).size)) not in documented)
    return tuple(entries(hand)) + others + PRIMITIVES + ((upload_choice(upload),) if upload is not None else ())


def _size_key(size: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(round(float(x), 7) for x in size)  # 0.1 µm: the same object written twice


def upload_choice(upload: Upload) -> str:
    """The picker's entry for an uploaded mesh: its file's name."""
    return upload.name + UPLOAD_SUFFIX


def is_upload(choice: str) -> bool:
    return choice.endswith(UPLOAD_SUFFIX)


def mesh_volumes(hand: HandModel, upload: Upload | None = None) -> dict[str, float]:
    """The volume (m^3) of each entry that is a watertight mesh (a preset's, an upload's): its mass is then
    its density times this volume. A mesh that is not watertight has no volume (its mass is typed in)."""
    meshes = {n: preset(n).mesh for n in choices(hand) if n in presets() and preset(n).kind == "mesh"}
    if upload is not None:
        meshes[upload_choice(upload)] = upload.mesh
    return {n: float(m.volume) for n, m in meshes.items() if m is not None and m.is_watertight}


def shown_sizes(kind: str, size_mm: tuple[float, ...]) -> tuple[float, ...]:
    """The sizes as the panel shows them (`SIZE_HINTS`): a round shape's diameter, not its radius."""
    return (2 * size_mm[0], *size_mm[1:]) if kind in ROUND and size_mm else size_mm


def core_sizes(kind: str, shown: tuple[float, ...]) -> tuple[float, ...]:
    """The panel's sizes as `ObjectInputs.size_mm` holds them (radius first for a round shape)."""
    return (shown[0] / 2, *shown[1:]) if kind in ROUND and shown else shown


def default_inputs(hand: HandModel, choice: str | None = None) -> ObjectInputs:
    """The fields for `choice` (default: the hand's first preset, else a 30 mm sphere)."""
    own = own_presets(hand)
    choice = choice or next(iter(own), "sphere")
    if choice in own:
        p = own[choice]
        cases = load_cases(hand, choice)
        return ObjectInputs(choice, tuple(s * 1e3 for s in p.size), p.mass * 1e3, p.mu, case=cases[0] if cases else "")
    if choice in presets():
        obj = preset(choice)
        size = obj.size if obj.kind != "mesh" else ()
        return ObjectInputs(choice, tuple(s * 1e3 for s in size), obj.mass * 1e3, obj.mu)
    sizes = {"sphere": (30.0,), "cylinder": (30.0, 100.0), "box": (60.0, 40.0, 30.0), "capsule": (25.0, 60.0)}
    return ObjectInputs(choice, sizes.get(choice, ()), 100.0, defaults.MU)


def preset_pose(
    hand: HandModel, choice: str, inputs: ObjectInputs | None = None, upload: Upload | None = None
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Where a newly picked object goes: its own preset's pose, else the hand's first preset's; in a hand
    without presets, clear of the hand (`fallback_position`) for the object `inputs` (default: the
    choice's default fields) and `upload` describe."""
    own = own_presets(hand)
    p = own.get(choice) or next(iter(own.values()), None)
    if p is None:
        return fallback_position(hand, inputs or default_inputs(hand, choice), upload), (1.0, 0.0, 0.0, 0.0)
    if choice in own:
        return p.position, p.wxyz
    # another object in the first preset's place: kept there only if it clears the hand's open pose (a big
    # box would start inside the fingers), else moved clear along the closing side
    try:
        obj = _build(hand, inputs or default_inputs(hand, choice), upload).with_pose(pose_from(p.position, p.wxyz))
    except HandbenchError:
        return p.position, p.wxyz  # fields that describe no object: the pass reports them
    q_open = hand.q_from_names(p.open_q)
    if min_gap(hand, obj, q_open) >= 0.0:
        return p.position, p.wxyz
    return tuple(float(x) for x in clear_placement(hand, obj, q_open)), p.wxyz


_PLACEMENTS_PER_HAND = 16
_placements: PerHand[dict[tuple, tuple[float, float, float]]] = PerHand(lambda hand: {})  # (fields, mesh) -> xyz


def fallback_position(
    hand: HandModel, inputs: ObjectInputs | None = None, upload: Upload | None = None
) -> tuple[float, float, float]:
    """Where an object goes in a hand without presets (e.g. an uploaded one): the fingertips' centroid
    at the neutral pose, moved along the side the fingers close toward until the object clears every
    link (`app.core.placement.clear_placement`), so a session never starts in penetration. Fields that
    do not describe an object place the default 30 mm sphere. Cached per hand and fields."""
    if not hand.fingers:
        return FALLBACK_POSITION
    inputs = inputs or default_inputs(hand, "sphere")
    cache = _placements(hand)
    key = (inputs, id(upload.mesh) if upload is not None else None)
    if key not in cache:
        try:
            obj = _build(hand, inputs, upload)
        except HandbenchError:
            obj = _build(hand, default_inputs(hand, "sphere"), None)
        if len(cache) >= _PLACEMENTS_PER_HAND:
            cache.pop(next(iter(cache)))
        x, y, z = clear_placement(hand, obj, hand.q_neutral)
        cache[key] = (float(x), float(y), float(z))
    return cache[key]


def open_pose(hand: HandModel, choice: str | None) -> np.ndarray:
    """The preset's open configuration (rad; the hand's first preset for other objects), else neutral."""
    own = own_presets(hand)
    p = own.get(choice or "") or next(iter(own.values()), None)
    return hand.q_from_names(p.open_q) if p is not None else np.asarray(hand.q_neutral, dtype=float)


def kind_of(hand: HandModel, choice: str) -> str:
    """The object kind a choice stands for (sphere, cylinder, box, capsule, mesh)."""
    own = own_presets(hand)
    if choice in own:
        return own[choice].kind
    if choice in presets():
        return preset(choice).kind
    return "mesh" if is_upload(choice) else choice


def parse_sizes(text: str) -> tuple[float, ...]:
    """'30, 100' -> (30.0, 100.0); numbers separated by commas, spaces or 'x'."""
    parts = [p for p in re.split(r"[,\sx×;]+", text.strip()) if p]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise InvalidInputError(f"size must be numbers in mm separated by commas, got {text!r}", field="size") from None
    return values


def read_upload(name: str, data: bytes, units: str) -> Upload:
    """Read an uploaded mesh (MeshError with the reason if it is not one), centred on its bounding box."""
    if units not in MESH_UNITS:
        raise InvalidInputError(f"unknown mesh unit {units!r}; valid: {', '.join(MESH_UNITS)}", field="units")
    mesh = load_mesh(data, name, scale=MESH_UNITS[units])
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    return Upload(name, data, mesh, units)


class ObjectCache:
    """Builds the `GraspObject` an `ObjectInputs` describes, once per distinct set of fields."""

    def __init__(self) -> None:
        self._key: tuple | None = None
        self._obj: GraspObject | None = None
        self._placed: GraspObject | None = None  # _obj at the last pose asked for
        self._placed_from: object = None  # the array that pose was given as

    def build(self, hand: HandModel, inputs: ObjectInputs, upload: Upload | None, T_world_object) -> GraspObject:
        """The object at `T_world_object` (4, 4); InvalidInputError / MeshError on bad fields."""
        key = (hand.id, inputs, id(upload.mesh) if upload is not None else None)
        if key != self._key or self._obj is None:
            self._obj, self._placed = _build(hand, inputs, upload), None
            self._key = key
        placed, placed_from = self._placed, self._placed_from
        if placed is None or (
            T_world_object is not placed_from and not np.array_equal(placed.T_world_object, T_world_object)
        ):
            placed = self._placed = self._obj.with_pose(T_world_object)
        self._placed_from = T_world_object  # the caller passes the same array for an unchanged pose
        return placed


def _build(hand: HandModel, inputs: ObjectInputs, upload: Upload | None) -> GraspObject:
    mass = inputs.mass_g * 1e-3
    if not (math.isfinite(mass) and mass > 0):
        raise InvalidInputError(f"mass must be a positive number of grams, got {inputs.mass_g:g} g", field="mass")
    if not (math.isfinite(inputs.mu) and inputs.mu >= 0):
        raise InvalidInputError(f"friction coefficient μ must be >= 0, got {inputs.mu:g}", field="mu")
    choice = inputs.choice
    if is_upload(choice):
        if upload is None:
            raise InvalidInputError("no mesh uploaded yet: use 'Upload mesh' first", field="object")
        return mesh_object(upload.mesh, mass=mass, mu=inputs.mu, name=upload.name, provenance="uploaded mesh")
    own = own_presets(hand)
    kind = kind_of(hand, choice)
    if choice in presets() and kind == "mesh":
        base = preset(choice)
        assert base.mesh is not None, "a mesh preset carries its mesh"
        return mesh_object(base.mesh, mass=mass, mu=inputs.mu, name=choice, provenance=base.provenance)
    if kind not in PRIMITIVES:
        valid = ", ".join(choices(hand, upload))
        raise InvalidInputError(f"unknown object {choice!r}; valid: {valid}", field="object")
    n = {"sphere": 1, "cylinder": 2, "box": 3, "capsule": 2}[kind]
    if len(inputs.size_mm) != n or not all(math.isfinite(s) and s > 0 for s in inputs.size_mm):
        got = ", ".join(f"{s:g}" for s in inputs.size_mm) or "nothing"
        raise InvalidInputError(
            f"{kind} size must be {n} positive number(s) in mm ({SIZE_HINTS[kind]}), got {got}", field="size"
        )
    provenance = own[choice].note if choice in own else (preset(choice).provenance if choice in presets() else "")
    return primitive(
        kind,
        tuple(s * 1e-3 for s in inputs.size_mm),
        mass=mass,
        mu=inputs.mu,
        name=choice.removesuffix(DOCUMENT_SUFFIX),
        provenance=provenance,
    )


def T_from_pose(position, wxyz) -> np.ndarray:
    """(4, 4) object pose from the gizmo's position (m) and orientation (w, x, y, z), renormalised."""
    q = np.asarray(wxyz, dtype=float)
    return pose_from(position, q / np.linalg.norm(q))
