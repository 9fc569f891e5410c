"""What the scene shows: the layers a user turns on and off, the see-through (x-ray) hand, the names
drawn in the scene, and the sizes that keep contacts readable whatever the hand (issue 13, "See what
is computed").

Plain values and functions; `app.workbench.view.ClientView` applies them to the viser nodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

LAYERS = ("hand", "object", "contacts", "arrows", "cones", "gizmo", "labels", "sensors")
LAYER_TITLES = {
    "hand": "Hand meshes",  # not "Hand": the Hand tab's picker has that label
    "object": "Object mesh",
    "contacts": "Contacts",
    "arrows": "Force arrows",
    "cones": "Friction cones",
    "gizmo": "Gizmo",
    "labels": "Finger labels",
    "sensors": "Sensor sites",
}
XRAY_MODES = ("auto", "solid", "x-ray")  # auto: the links touching the object are see-through
XRAY_OPACITY = 0.3  # a see-through link's opacity
ARROW_FRACTION = 0.25  # the largest force is drawn this fraction of the hand's size long
FORCE_FLOOR_N = 1e-6  # N: forces below this are solver round-off, drawn as no arrow at all
NICE_STEPS = (1.0, 2.0, 5.0)


@dataclass(frozen=True)
class Layers:
    """Which layers are drawn, and how see-through the hand is."""

    hand: bool = True
    object: bool = True
    contacts: bool = True
    arrows: bool = True
    cones: bool = True
    gizmo: bool = True
    labels: bool = True
    sensors: bool = False  # the hand's sensor sites (hand.toml), cyan dots
    joint_names: bool = False  # the joints' names at their axes, on demand
    xray: str = "auto"  # one of XRAY_MODES

    def with_layer(self, name: str, on: bool) -> Layers:
        if name not in (*LAYERS, "joint_names"):
            raise ValueError(f"unknown layer {name!r}; valid: {', '.join((*LAYERS, 'joint_names'))}")
        return replace(self, **{name: bool(on)})  # type: ignore[arg-type]

    def as_dict(self) -> dict[str, bool | str]:
        return {**{name: getattr(self, name) for name in LAYERS}, "joint_names": self.joint_names, "xray": self.xray}


def link_opacities(links: np.ndarray, touching: frozenset[int], xray: str) -> np.ndarray:
    """(n,) float32 opacity of each visual instance (`links`: its link index): solid 1, see-through
    XRAY_OPACITY — every instance in x-ray mode, the instances of `touching` links in auto mode."""
    if xray not in XRAY_MODES:
        raise ValueError(f"unknown x-ray mode {xray!r}; valid: {', '.join(XRAY_MODES)}")
    links = np.asarray(links, dtype=int)
    if xray == "x-ray":
        see_through = np.ones(len(links), dtype=bool)
    elif xray == "auto":
        see_through = np.isin(links, list(touching))
    else:
        see_through = np.zeros(len(links), dtype=bool)
    return np.where(see_through, XRAY_OPACITY, 1.0).astype(np.float32)


def nice_newtons_per_cm(largest_n: float, longest_cm: float) -> float | None:
    """A round arrow scale (N per cm: 1, 2 or 5 × 10^k) drawing a force of `largest_n` N at most
    `longest_cm` long (and more than 40 % of it); None when there is no force to draw."""
    if not math.isfinite(largest_n) or largest_n < FORCE_FLOOR_N or longest_cm <= 0:
        return None
    raw = largest_n / longest_cm
    decade = 10.0 ** math.floor(math.log10(raw))
    return next((s * decade for s in NICE_STEPS if s * decade >= raw * (1 - 1e-12)), 10.0 * decade)


def arrow_scale(f_world: np.ndarray, hand_size: float) -> float | None:
    """N per cm for the automatic arrows: the largest force ARROW_FRACTION of the hand's size (m)
    long, rounded; None when no force reaches FORCE_FLOOR_N (no arrows, no '1e+04 N per cm')."""
    f = np.asarray(f_world, dtype=float).reshape(-1, 3)
    norms = np.linalg.norm(f[np.all(np.isfinite(f), axis=1)], axis=1)
    largest = float(norms.max()) if norms.size else 0.0
    return nice_newtons_per_cm(largest, ARROW_FRACTION * hand_size * 100.0)


def marker_radius(hand_size: float) -> float:
    """Contact marker radius (m): 2.5 % of the hand's size, 3 .. 7 mm — wider than an arrow's head
    (3 mm), so an arrow pointing at the camera leaves a ring of marker around it."""
    return float(np.clip(0.025 * hand_size, 0.003, 0.007))


def cone_height(object_length: float, hand_size: float) -> float:
    """Friction cone height (m): 60 % of the object's size but at least 8 % of the hand's, 12 .. 30 mm."""
    return float(np.clip(max(0.6 * object_length, 0.08 * hand_size), 0.012, 0.03))


def label_position(anchor: np.ndarray, center: np.ndarray, offset: float) -> np.ndarray:
    """Where a name goes: `offset` m from `anchor` (a fingertip, a joint), away from the hand's
    `center`, so it does not sit on the geometry it names; straight up when anchor is the centre."""
    anchor = np.asarray(anchor, dtype=float)
    away = anchor - np.asarray(center, dtype=float)
    norm = float(np.linalg.norm(away))
    direction = away / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
    return anchor + offset * direction
