"""A hand's grasp presets: the `[[grasp_presets]]` entries of its hand.toml, read and checked.

A preset is a design document's object placed in the open hand, with the load case the document
analyses: the object (primitive kind, size in m, mass in kg, friction coefficient), its pose in the hand
base frame, the open configuration from which closing touches it, the fingers that grasp it, the cone
margin λ and the gravity vector (m/s², hand base frame). `grasp_presets(hand)` is the one reader: the
REST API, the workbench and the tests all take presets from here. Entries come from our own library
or from a user's upload, so every field is checked and a bad one is named in an `InvalidInputError`.

    [[grasp_presets]]
    name = "sphere60"
    object = "sphere"            # sphere | cylinder | box | capsule (cylinders and capsules along z)
    size = [0.03]                # m, as app.core.objects.primitive takes it
    mass = 0.0385                # kg
    xyz = [0.0, 0.0, 0.1345]     # m, object centre in the hand base frame
    quat_wxyz = [1, 0, 0, 0]     # object orientation
    open_q = { middle_mcp = -0.52 }  # rad, actuated joints (unnamed: neutral)
    fingers = ["middle", "left", "right"]
    mu = 0.3                     # default app.core.defaults.MU
    margin = 1.2                 # λ >= 1, default app.core.defaults.MARGIN
    gravity = [0, 0, -9.81]      # m/s², default app.core.defaults.GRAVITY (−z)
    load_case = "palm down"      # a short name of the load case (optional; default: its gravity and λ)
    note = "..."

Presets that differ only in their load case (margin, gravity, note) are one object with several load cases:
the workbench offers them as one object entry with a load-case choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.core import defaults
from app.core.errors import HandbenchError, InvalidInputError
from app.core.grasp import check_margin
from app.core.hand import HandModel
from app.core.objects import KINDS, GraspObject, pose_from, primitive


@dataclass(frozen=True)
class GraspPreset:
    """One checked `[[grasp_presets]]` entry (SI units, hand base frame)."""

    name: str
    kind: str  # sphere | cylinder | box | capsule
    size: tuple[float, ...]  # m
    mass: float  # kg
    mu: float
    position: tuple[float, float, float]  # m
    wxyz: tuple[float, float, float, float]
    open_q: dict[str, float]  # actuated joint -> rad
    fingers: tuple[str, ...]
    margin: float = defaults.MARGIN
    gravity: tuple[float, float, float] = defaults.GRAVITY
    note: str = ""
    load_case: str = ""  # a short name of the load case ("" : `case_label` describes it by gravity and λ)

    @property
    def case_label(self) -> str:
        """The load case in a few words: its own name, else its gravity and margin."""
        if self.load_case:
            return self.load_case
        g = ", ".join(f"{v:g}" for v in self.gravity)
        return f"g = ({g}) m/s², λ = {self.margin:g}"

    @property
    def object_key(self) -> tuple[object, ...]:
        """Equal for presets of the same object in the same place, opened and closed the same way (they may
        differ in their load case)."""

        def rounded(xs: tuple[float, ...]) -> tuple[float, ...]:
            return tuple(round(float(x), 7) for x in xs)  # 0.1 µm, 1e-7

        return (
            self.kind,
            rounded(self.size),
            round(self.mass, 9),
            round(self.mu, 9),
            rounded(self.position),
            rounded(self.wxyz),
            tuple(sorted((k, round(float(v), 7)) for k, v in self.open_q.items())),
            self.fingers,
        )

    def grasp_object(self, T_world_hand: np.ndarray | None = None) -> GraspObject:
        """The object at its preset pose (world = hand base unless `T_world_hand` is given)."""
        T = pose_from(self.position, self.wxyz)
        if T_world_hand is not None:
            T = np.asarray(T_world_hand, dtype=float) @ T
        return primitive(self.kind, self.size, mass=self.mass, mu=self.mu, pose=T, name=self.name)

    def q_open(self, hand: HandModel) -> np.ndarray:
        """The open configuration, (n_act,) rad."""
        return hand.q_from_names(self.open_q)


def grasp_presets(hand: HandModel) -> tuple[GraspPreset, ...]:
    """The hand's presets, in hand.toml order (none for a hand without them)."""
    entries = hand.metadata.get("grasp_presets", [])
    if not isinstance(entries, list):
        raise InvalidInputError(f"hand '{hand.id}': grasp_presets must be a list of tables", field="grasp_presets")
    presets = tuple(read_preset(hand, entry, i) for i, entry in enumerate(entries))
    names = [p.name for p in presets]
    if len(set(names)) != len(names):
        raise InvalidInputError(f"hand '{hand.id}': grasp preset names repeat: {names}", field="grasp_presets")
    return presets


def grasp_preset(hand: HandModel, name: str) -> GraspPreset:
    """The preset called `name` (InvalidInputError listing the valid names otherwise)."""
    presets = {p.name: p for p in grasp_presets(hand)}
    if name not in presets:
        valid = ", ".join(presets) or "none"
        raise InvalidInputError(f"hand '{hand.id}' has no grasp preset {name!r}; valid: {valid}", field="preset")
    return presets[name]


def read_preset(hand: HandModel, entry: object, index: int = 0) -> GraspPreset:
    """Check one entry against `hand`; the error names the preset and the field."""
    where = f"hand '{hand.id}', grasp preset {index + 1}"
    if not isinstance(entry, dict):
        raise InvalidInputError(f"{where} must be a table", field="grasp_presets")
    name = entry.get("name")
    if not isinstance(name, str) or not name:
        raise InvalidInputError(f"{where}: 'name' must be a non-empty string", field="name")
    where = f"hand '{hand.id}', grasp preset '{name}'"

    def numbers(key: str, n: int | None, default: object = None) -> tuple[float, ...]:
        value = entry.get(key, default)
        if value is None:
            raise InvalidInputError(f"{where}: '{key}' is missing", field=key)
        values = value if isinstance(value, list | tuple) else [value]
        ok = all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in values)
        if not ok or (n is not None and len(values) != n):
            count = f"{n} finite numbers" if n is not None else "finite numbers"
            raise InvalidInputError(f"{where}: '{key}' must be {count}, got {value!r}", field=key)
        return tuple(float(v) for v in values)

    kind = entry.get("object")
    if kind not in KINDS[:-1]:
        raise InvalidInputError(
            f"{where}: 'object' must be one of {', '.join(KINDS[:-1])}, got {kind!r}", field="object"
        )
    (mass,) = numbers("mass", 1)
    (mu,) = numbers("mu", 1, defaults.MU)
    (margin,) = numbers("margin", 1, defaults.MARGIN)
    if not mu >= 0:
        raise InvalidInputError(f"{where}: need μ >= 0, got μ = {mu}", field="mu")
    check_margin(margin, where=f"{where}: ")
    open_q = entry.get("open_q", {})
    if not isinstance(open_q, dict):
        raise InvalidInputError(f"{where}: 'open_q' must be a table of joint = rad", field="open_q")
    fingers = entry.get("fingers", [f.name for f in hand.fingers])
    known = {f.name for f in hand.fingers}
    if not isinstance(fingers, list) or not all(isinstance(f, str) and f in known for f in fingers):
        raise InvalidInputError(
            f"{where}: 'fingers' must name fingers of the hand ({', '.join(sorted(known))}), got {fingers!r}",
            field="fingers",
        )
    note = entry.get("note", "")
    load_case = entry.get("load_case", "")
    if not isinstance(load_case, str) or len(load_case) > 80:
        raise InvalidInputError(f"{where}: 'load_case' must be a short text (80 characters at most)", field="load_case")
    size = numbers("size", None)
    x, y, z = numbers("xyz", 3)
    qw, qx, qy, qz = numbers("quat_wxyz", 4, (1.0, 0, 0, 0))
    gx, gy, gz = numbers("gravity", 3, defaults.GRAVITY)
    preset = GraspPreset(
        name,
        kind,
        size,
        mass,
        mu,
        (x, y, z),
        (qw, qx, qy, qz),
        {str(k): v for k, v in open_q.items()},
        tuple(fingers),
        margin,
        (gx, gy, gz),
        note if isinstance(note, str) else str(note),
        load_case,
    )
    try:  # the object and the open pose must be buildable: size count and sign, unit quaternion, joint names
        preset.grasp_object()
        preset.q_open(hand)
    except HandbenchError as exc:
        raise InvalidInputError(f"{where}: {exc.message}", field=getattr(exc, "field", None)) from None
    return preset
