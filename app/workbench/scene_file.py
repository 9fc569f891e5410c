"""A workbench tab's whole state as a versioned JSON document: a scene file, an undo step, a shared link.

The document (`format` "handbench-scene", `version` 1) has two parts:

- `plan_request`: exactly a valid body of `POST /api/v1/grasp-plans` — hand_id, q (rad by actuated
  joint), object (a primitive with its size in m, or a preset by name; mass kg, μ, pose: position m and
  quaternion [w, x, y, z]), friction (μ, margin λ), gravity (m/s²), external_wrench (N, N·m) and method.
  POSTed as it is, it plans what the tab shows. These are the fields the tab reads back on loading.
- `workbench`: what only the tab has — the object picker's entry (e.g. "sphere60 (document)"), Live,
  the arrow scale, the mesh units.

The rule for other fields: `plan_request` keys the workbench does not set (close, torque_limits, …) are
refused when a file is loaded, naming the key, because the tab would plan something else than the REST
call; the API ignores nothing either (it refuses unknown fields). A mesh uploaded in a tab lives in that
tab only: its scene has no `object` in `plan_request` (the file says so in `workbench.note`).
"""

from __future__ import annotations

import base64
import functools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

from app.core import defaults
from app.core.errors import InvalidInputError
from app.core.gfo import METHODS
from app.core.hand import HandModel
from app.core.objects import GraspObject, presets
from app.workbench.contract import PlanSettings
from app.workbench.objects import MESH_UNITS, PRIMITIVES, ObjectInputs, Upload, choices, is_upload, kind_of

FORMAT = "handbench-scene"
VERSION = 1
MAX_BYTES = 256 * 1024  # a scene file is a few kB; more is not one ...
MAX_MESH_BYTES = 16 * 1024 * 1024  # ... unless it carries the tab's uploaded mesh (base64: 4/3 of its bytes)
QUAT_TOLERANCE = 1e-6  # | ||q|| - 1 | above this is refused (as POST /grasp-plans does)
SIZE_COUNT = {"sphere": 1, "cylinder": 2, "box": 3, "capsule": 2}
PLAN_KEYS = ("hand_id", "q", "object", "friction", "gravity", "external_wrench", "method", "quality")
WORKBENCH_KEYS = ("object", "load_case", "live", "arrow_newtons_per_cm", "mesh_units", "note", "mesh")
UPLOAD_NOTE = "the object is a mesh uploaded in the tab: not part of plan_request"
MESH_NOTE = "the object is a mesh uploaded in the tab, carried in workbench.mesh: not part of plan_request"


@dataclass(frozen=True)
class MeshFile:
    """An uploaded mesh carried in a scene file (`workbench.mesh`): the file as uploaded."""

    name: str  # the file's name (its suffix says the format)
    units: str  # the unit its numbers are in (MESH_UNITS)
    data: bytes = field(repr=False)


@dataclass(frozen=True)
class SceneObject:
    """The object of a scene."""

    choice: str  # the picker's entry: a "<name> (document)" preset, a core preset, a primitive, "uploaded mesh"
    kind: str  # sphere | cylinder | box | capsule | preset (a core preset by name) | upload (the tab's mesh)
    size: tuple[float, ...]  # m, primitives only (SIZE_COUNT numbers)
    mass: float  # kg
    mu: float  # friction coefficient
    position: tuple[float, float, float]  # m, world
    wxyz: tuple[float, float, float, float]  # unit quaternion
    mesh_units: str = "mm"  # the tab's mesh-units field
    case: str = ""  # a document entry's load case (app.workbench.objects.load_cases)


@dataclass(frozen=True)
class Scene:
    """What a tab shows, enough to show it again."""

    hand_id: str
    q: Mapping[str, float] = field(default_factory=dict)  # rad by actuated joint name
    obj: SceneObject | None = None
    settings: PlanSettings = PlanSettings()  # method, margin, gravity, wrench, live, arrow scale

    @functools.cached_property
    def parts(self) -> Mapping[str, object]:
        """The parts one control changes: the hand, each joint, the object's pose, the object's fields, each
        setting; numbers rounded to 1e-9 of their unit (computed once: the history compares every pass's)."""
        out: dict[str, object] = {"hand": self.hand_id}
        out |= {f"q.{name}": round(float(v), 9) for name, v in self.q.items()}
        obj = self.obj
        if obj is not None:
            out["pose"] = tuple(round(float(x), 9) for x in (*obj.position, *obj.wxyz))
            sizes = tuple(round(float(x), 9) for x in obj.size)
            out["object"] = (
                obj.choice,
                obj.kind,
                sizes,
                round(obj.mass, 9),
                round(obj.mu, 9),
                obj.mesh_units,
                obj.case,
            )
        for f in fields(self.settings):
            value = getattr(self.settings, f.name)
            out[f"settings.{f.name}"] = tuple(round(float(v), 9) for v in value) if isinstance(value, tuple) else value
        return out

    def key(self) -> tuple:
        """Equal for scenes a user cannot tell apart (numbers rounded to 1e-9 of their unit)."""
        return tuple(sorted(self.parts.items()))


def scene_of(
    hand_id: str,
    q: Mapping[str, float],
    inputs: ObjectInputs | None,
    obj: GraspObject | None,
    pose: tuple[tuple[float, ...], tuple[float, ...]] | None,
    settings: PlanSettings,
) -> Scene:
    """The scene of a pass: its joints (rad), the object built from the fields `inputs` at the gizmo's
    `pose` (position m, wxyz, normalised here) and the settings."""
    if inputs is None or obj is None or pose is None:
        return Scene(hand_id, dict(q), None, settings)
    kind = ("upload" if is_upload(inputs.choice) else "preset") if obj.kind == "mesh" else obj.kind
    w = math.sqrt(sum(c * c for c in pose[1]))
    wxyz = tuple(float(c) / w for c in pose[1])
    position = tuple(float(x) for x in pose[0])
    size = () if kind in ("preset", "upload") else tuple(float(s) for s in obj.size)
    placed = SceneObject(
        inputs.choice,
        kind,
        size,
        float(obj.mass),
        float(obj.mu),
        position,  # type: ignore[arg-type]
        wxyz,  # type: ignore[arg-type]
        inputs.mesh_units,
        inputs.case,
    )
    return Scene(hand_id, dict(q), placed, settings)


def object_inputs(obj: SceneObject) -> ObjectInputs:
    """The Object tab's fields for `obj` (sizes mm, mass g)."""
    return ObjectInputs(obj.choice, tuple(s * 1e3 for s in obj.size), obj.mass * 1e3, obj.mu, obj.mesh_units, obj.case)


def pose_of(obj: SceneObject) -> tuple[tuple[float, ...], tuple[float, ...]]:
    return tuple(obj.position), tuple(obj.wxyz)


# ---- writing -----------------------------------------------------------------------------------------


def to_document(scene: Scene, mesh: MeshFile | None = None) -> dict[str, Any]:
    """The JSON document (plain dicts and lists); `mesh`: the tab's uploaded mesh, carried along when the scene's
    object is it."""
    s = scene.settings
    obj = scene.obj
    plan: dict[str, Any] = {"hand_id": scene.hand_id, "q": {k: float(v) for k, v in scene.q.items()}}
    workbench: dict[str, Any] = {"live": bool(s.live), "arrow_newtons_per_cm": float(s.newtons_per_cm)}
    if obj is not None:
        workbench["object"] = obj.choice
        if obj.case:
            workbench["load_case"] = obj.case
        workbench["mesh_units"] = obj.mesh_units
        if obj.kind == "upload" and mesh is not None:
            workbench["note"] = MESH_NOTE
            workbench["mesh"] = {
                "file": mesh.name,
                "units": mesh.units,
                "mass": float(obj.mass),
                "pose": {"position": [float(x) for x in obj.position], "quaternion": [float(x) for x in obj.wxyz]},
                "base64": base64.b64encode(mesh.data).decode(),
            }
        elif obj.kind == "upload":
            workbench["note"] = UPLOAD_NOTE
        else:
            plan["object"] = _object_body(obj)
    plan["friction"] = {"margin": float(s.margin)} | ({} if obj is None else {"mu": float(obj.mu)})
    plan["gravity"] = [float(g) for g in s.gravity]
    plan["external_wrench"] = [float(w) for w in s.wrench]
    plan["method"] = s.method
    return {"format": FORMAT, "version": VERSION, "plan_request": plan, "workbench": workbench}


def _object_body(obj: SceneObject) -> dict[str, Any]:
    body: dict[str, Any] = {"kind": obj.kind}
    if obj.kind == "preset":
        body["name"] = obj.choice
    else:
        body["size"] = [float(x) for x in obj.size]
    body |= {
        "mass": float(obj.mass),
        "mu": float(obj.mu),
        "pose": {"position": [float(x) for x in obj.position], "quaternion": [float(x) for x in obj.wxyz]},
    }
    return body


def dumps(scene: Scene, mesh: MeshFile | None = None) -> bytes:
    """The scene file's bytes (indented JSON, UTF-8), with `mesh` if the scene's object is that upload."""
    return (json.dumps(to_document(scene, mesh), indent=2, ensure_ascii=False) + "\n").encode()


# ---- reading -----------------------------------------------------------------------------------------


def loads(data: bytes | str) -> Scene:
    """A scene from a file's bytes; InvalidInputError naming what is wrong (field: the key's path)."""
    return loads_with_mesh(data)[0]


def loads_with_mesh(data: bytes | str) -> tuple[Scene, MeshFile | None]:
    """A scene and the uploaded mesh it carries (None: it carries none)."""
    cap = MAX_BYTES + MAX_MESH_BYTES * 4 // 3
    if len(data) > cap:
        raise InvalidInputError(
            f"a scene file is at most {cap // 2**20} MiB (with its mesh), this one is {len(data)} bytes"
        )
    try:
        doc = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidInputError(f"not a scene file: not JSON ({exc})", field="scene") from None
    scene = from_document(doc)
    entry = doc["workbench"].get("mesh") if isinstance(doc.get("workbench"), dict) else None
    if entry is None:
        return scene, None
    mesh, placed = _mesh_file(entry)
    if scene.obj is None or scene.obj.kind != "upload":
        raise InvalidInputError("workbench.mesh: the scene's object is not an uploaded mesh", field="workbench.mesh")
    return replace(scene, obj=replace(scene.obj, **placed)), mesh


def _mesh_file(entry: Any) -> tuple[MeshFile, dict[str, Any]]:
    """The mesh file and the object's mass and pose (SceneObject fields) a `workbench.mesh` entry holds."""
    p = "workbench.mesh."
    if not isinstance(entry, dict):
        raise InvalidInputError("workbench.mesh must be a table (file, units, base64)", field="workbench.mesh")
    _only(entry, ("file", "units", "mass", "pose", "base64"), p)
    pose = _table(entry, "pose", p, required=False)
    _only(pose, ("position", "quaternion"), p + "pose.")
    position = _vector(pose.get("position", [0.0, 0.0, 0.0]), 3, p + "pose.position", 1e3)
    wxyz = _vector(pose.get("quaternion", [1.0, 0.0, 0.0, 0.0]), 4, p + "pose.quaternion", 2.0)
    norm = math.sqrt(sum(c * c for c in wxyz))
    if abs(norm - 1.0) > QUAT_TOLERANCE:
        raise InvalidInputError(f"{p}pose.quaternion must have unit norm, got {norm:.9g}", field=p + "pose.quaternion")
    placed = {
        "mass": _number(entry.get("mass", 0.1), p + "mass", 0.0, 1e4, open_low=True),
        "position": position,
        "wxyz": tuple(c / norm for c in wxyz),
    }
    name, units, text = entry.get("file"), entry.get("units", "mm"), entry.get("base64")
    if not isinstance(name, str) or not name or len(name) > 255:
        raise InvalidInputError(f"{p}file must be the mesh's file name", field=p + "file")
    if units not in MESH_UNITS:
        raise InvalidInputError(f"{p}units {units!r} is unknown; valid: {', '.join(MESH_UNITS)}", field=p + "units")
    if not isinstance(text, str):
        raise InvalidInputError(f"{p}base64 must be the file's bytes in base64", field=p + "base64")
    try:
        data = base64.b64decode(text, validate=True)
    except ValueError:
        raise InvalidInputError(f"{p}base64 is not base64", field=p + "base64") from None
    if len(data) > MAX_MESH_BYTES:
        raise InvalidInputError(f"{p}base64: a mesh is at most {MAX_MESH_BYTES // 2**20} MiB", field=p + "base64")
    return MeshFile(name, units, data), placed


def from_document(doc: Any) -> Scene:
    """A scene from its parsed JSON document, every value checked."""
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise InvalidInputError(f"not a scene file: 'format' must be {FORMAT!r}, got {got!r}", field="format")
    version = doc.get("version")
    if version != VERSION:
        raise InvalidInputError(
            f"scene file version {version!r} is not supported; this handbench reads {VERSION}", field="version"
        )
    _only(doc, ("format", "version", "plan_request", "workbench"), "")
    plan = _table(doc, "plan_request", "")
    bench = _table(doc, "workbench", "", required=False)
    _only(plan, PLAN_KEYS, "plan_request.")
    _only(bench, WORKBENCH_KEYS, "workbench.")
    hand_id = plan.get("hand_id")
    if not isinstance(hand_id, str) or not hand_id:
        raise InvalidInputError("plan_request.hand_id must name a hand", field="plan_request.hand_id")
    q = _table(plan, "q", "plan_request.", required=False)
    joints = {str(k): _number(v, f"plan_request.q.{k}", -1e3, 1e3) for k, v in q.items()}
    friction = _table(plan, "friction", "plan_request.", required=False)
    _only(friction, ("mu", "margin"), "plan_request.friction.")
    margin = _number(friction.get("margin", defaults.MARGIN), "plan_request.friction.margin", 1.0, 1e6)
    method = plan.get("method", defaults.METHOD)
    if method not in METHODS:
        raise InvalidInputError(
            f"plan_request.method {method!r} is unknown; valid: {', '.join(METHODS)}", field="plan_request.method"
        )
    settings = PlanSettings(
        live=_flag(bench.get("live", True), "workbench.live"),
        method=method,
        margin=margin,
        gravity=_vector(plan.get("gravity", list(defaults.GRAVITY)), 3, "plan_request.gravity"),  # type: ignore[arg-type]
        wrench=_vector(plan.get("external_wrench", [0.0] * 6), 6, "plan_request.external_wrench"),
        newtons_per_cm=_number(bench.get("arrow_newtons_per_cm", 0.0), "workbench.arrow_newtons_per_cm", 0.0, 1e9),
    )
    obj = _scene_object(plan, bench, friction)
    case = bench.get("load_case", "")
    if not isinstance(case, str) or len(case) > 80:
        raise InvalidInputError("workbench.load_case must be a load case's name (text)", field="workbench.load_case")
    return Scene(hand_id, joints, None if obj is None else replace(obj, case=case), settings)


def _scene_object(plan: dict, bench: dict, friction: dict) -> SceneObject | None:
    units = bench.get("mesh_units", "mm")
    if units not in MESH_UNITS:
        raise InvalidInputError(
            f"workbench.mesh_units {units!r} is unknown; valid: {', '.join(MESH_UNITS)}", field="workbench.mesh_units"
        )
    choice = bench.get("object")
    if choice is not None and not isinstance(choice, str):
        raise InvalidInputError("workbench.object must be the object picker's entry (text)", field="workbench.object")
    if "object" not in plan or plan["object"] is None:
        if choice is not None and is_upload(choice):  # the tab's own mesh: the tab that has it shows it again
            return SceneObject(choice, "upload", (), 0.1, defaults.MU, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), units)
        return None
    body = _table(plan, "object", "plan_request.")
    p = "plan_request.object."
    kind = body.get("kind")
    kinds = (*PRIMITIVES, "preset")
    if kind == "mesh":
        raise InvalidInputError(
            "a scene's object cannot be an uploaded mesh id yet; use a primitive or a preset", field=p + "kind"
        )
    if kind not in kinds:
        raise InvalidInputError(f"{p}kind {kind!r} is unknown; valid: {', '.join(kinds)}", field=p + "kind")
    _only(body, ("kind", "name", "size", "mass", "mu", "pose"), p)
    pose = _table(body, "pose", p, required=False)
    _only(pose, ("position", "quaternion"), p + "pose.")
    position = _vector(pose.get("position", [0.0, 0.0, 0.0]), 3, p + "pose.position", 1e3)
    wxyz = _vector(pose.get("quaternion", [1.0, 0.0, 0.0, 0.0]), 4, p + "pose.quaternion", 2.0)
    norm = math.sqrt(sum(c * c for c in wxyz))
    if abs(norm - 1.0) > QUAT_TOLERANCE:
        raise InvalidInputError(
            f"{p}pose.quaternion [w, x, y, z] must have unit norm, got {norm:.9g}", field=p + "pose.quaternion"
        )
    mass = _number(body.get("mass"), p + "mass", 0.0, 1e4, open_low=True)
    mu_value = friction.get("mu", body.get("mu", defaults.MU))
    mu = _number(mu_value, "plan_request.friction.mu" if "mu" in friction else p + "mu", 0.0, 1e6)
    if kind == "preset":
        name = body.get("name")
        if not isinstance(name, str) or not name:
            raise InvalidInputError(f"{p}name must name a preset object", field=p + "name")
        return SceneObject(name, "preset", (), mass, mu, position, wxyz, units)  # type: ignore[arg-type]
    size = _vector(body.get("size"), SIZE_COUNT[kind], p + "size", 10.0)
    if not all(s > 0 for s in size):
        raise InvalidInputError(f"{p}size must be positive numbers in m, got {list(size)}", field=p + "size")
    return SceneObject(choice or kind, kind, size, mass, mu, position, wxyz, units)  # type: ignore[arg-type]


# ---- checks ------------------------------------------------------------------------------------------


def _only(table: dict, allowed: tuple[str, ...], prefix: str) -> None:
    for key in table:
        if key not in allowed:
            raise InvalidInputError(
                f"{prefix}{key} is not a scene field; valid: {', '.join(allowed)}", field=f"{prefix}{key}"
            )


def _table(parent: dict, key: str, prefix: str, *, required: bool = True) -> dict:
    value = parent.get(key)
    if value is None and not required:
        return {}
    if not isinstance(value, dict):
        what = "missing" if value is None else f"a {type(value).__name__}"
        raise InvalidInputError(f"{prefix}{key} must be a JSON object, got {what}", field=prefix + key)
    return value


def _number(value: Any, where: str, low: float, high: float, *, open_low: bool = False) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if ok and (value > low if open_low else value >= low) and value <= high:
        return float(value)
    bound = f"{'>' if open_low else '>='} {low:g} and <= {high:g}"
    raise InvalidInputError(f"{where} must be a number {bound}, got {value!r}", field=where)


def _vector(value: Any, n: int, where: str, bound: float = 1e6) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        raise InvalidInputError(f"{where} must be a list of {n} numbers, got {value!r}", field=where)
    return tuple(_number(v, f"{where}[{i}]", -bound, bound) for i, v in enumerate(value))


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise InvalidInputError(f"{where} must be true or false, got {value!r}", field=where)
    return value


# ---- against a hand ----------------------------------------------------------------------------------


def resolve(hand: HandModel, scene: Scene, upload: Upload | None) -> Scene:
    """`scene` checked against `hand` (its joint names) and the tab's objects: a primitive whose picker
    entry the hand does not offer becomes the plain primitive; InvalidInputError names what cannot be shown."""
    if scene.hand_id != hand.id:
        raise InvalidInputError(
            f"the scene is for hand {scene.hand_id!r}, not {hand.id!r}", field="plan_request.hand_id"
        )
    try:
        hand.q_from_names(dict(scene.q))
    except InvalidInputError as exc:
        raise InvalidInputError(f"plan_request.q: {exc.message}", field=f"plan_request.q.{exc.field}") from None
    obj = scene.obj
    if obj is None:
        return scene
    if obj.kind == "upload":
        if upload is None:
            raise InvalidInputError(
                "the scene's object is a mesh uploaded in another tab: upload it here first (Object tab)",
                field="workbench.object",
            )
        return scene
    if obj.kind == "preset":
        if obj.choice not in presets():
            raise InvalidInputError(
                f"plan_request.object.name {obj.choice!r} is no preset; valid: {', '.join(presets())}",
                field="plan_request.object.name",
            )
        return scene
    if obj.choice in choices(hand, upload) and kind_of(hand, obj.choice) == obj.kind:
        return scene
    return replace(scene, obj=replace(obj, choice=obj.kind))
