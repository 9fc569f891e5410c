"""A tiny stand-in for `app.core.library`: two small hands written to a temp folder and loaded by the core.

`tiny2` (two fingers facing each other) and `tiny3` (three at 120°) are real core `HandModel`s
(`app.core.hand.load_hand`), so the session can run the real pipeline on them in milliseconds, but
they do not depend on the library's hand files. Each finger has a base (spread, about z) and a
proximal (flexion) joint, both actuated (links are named apart from joints: Pinocchio refuses a
link and a joint of the same name), and a distal joint coupled to the proximal one by
`DISTAL_RATIO` (`<mimic>`). Positive flexion bends a finger towards the hand's axis. Each hand has a
grasp preset: a 36 mm ball between the fingertips, touched by closing the proximal joints from
`OPEN_PROX` rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from app.core.errors import HandNotFoundError
from app.core.hand import HandModel, load_hand

DISTAL_RATIO = 0.8  # distal angle / proximal angle
FINGER_COLORS = ("0.85 0.35 0.2 1", "0.2 0.55 0.85 1", "0.3 0.7 0.35 1")
BASE_RADIUS = 0.03  # m, finger bases on this circle
BALL_RADIUS = 0.018  # m
BALL_Z = 0.06  # m
OPEN_PROX = -0.15  # rad, fingers leaning out


def _box_link(name: str, size: tuple[float, float, float], z: float, color: str) -> str:
    box = f'<geometry><box size="{size[0]} {size[1]} {size[2]}"/></geometry>'
    return f"""
  <link name="{name}">
    <inertial><origin xyz="0 0 {z}"/><mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <visual><origin xyz="0 0 {z}"/>{box}<material name="{name}_mat"><color rgba="{color}"/></material></visual>
    <collision><origin xyz="0 0 {z}"/>{box}</collision>
  </link>"""


def _finger(i: int, angle: float) -> str:
    color = FINGER_COLORS[i % len(FINGER_COLORS)]
    x, y = BASE_RADIUS * math.cos(angle), BASE_RADIUS * math.sin(angle)
    links = "".join(
        _box_link(f"f{i}_{part}", (0.018, 0.018, length), length / 2, color)
        for part, length in (("knuckle", 0.01), ("proximal", 0.045), ("distal", 0.035))
    )
    return f"""{links}
  <link name="f{i}_tip"/>
  <joint name="f{i}_base" type="revolute"><parent link="palm"/><child link="f{i}_knuckle"/>
    <origin xyz="{x:.6f} {y:.6f} 0.02" rpy="0 0 {angle:.6f}"/><axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="1" velocity="1"/></joint>
  <joint name="f{i}_prox" type="revolute"><parent link="f{i}_knuckle"/><child link="f{i}_proximal"/>
    <origin xyz="0 0 0.01"/><axis xyz="0 -1 0"/><limit lower="-0.2" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="f{i}_dist" type="revolute"><parent link="f{i}_proximal"/><child link="f{i}_distal"/>
    <origin xyz="0 0 0.045"/><axis xyz="0 -1 0"/><limit lower="-0.2" upper="1.3" effort="1" velocity="1"/>
    <mimic joint="f{i}_prox" multiplier="{DISTAL_RATIO}" offset="0"/></joint>
  <joint name="f{i}_tip_joint" type="fixed"><parent link="f{i}_distal"/><child link="f{i}_tip"/>
    <origin xyz="0 0 0.035"/></joint>"""


def urdf_text(name: str, fingers: int) -> str:
    """A hand with a box palm and `fingers` fingers evenly spaced on a circle, facing its centre."""
    body = "".join(_finger(i, 2 * math.pi * i / fingers) for i in range(fingers))
    return f"""<?xml version="1.0"?>
<robot name="{name}">{_box_link("palm", (0.09, 0.09, 0.02), 0.01, "0.75 0.75 0.78 1")}{body}
</robot>
"""


def metadata(hand_id: str, fingers: int) -> dict:
    names = [f"f{i}" for i in range(fingers)]
    return {
        "id": hand_id,
        "title": f"Tiny {fingers}-finger hand",
        "source": "test fixture",
        "fingers": [
            {"name": n, "links": [f"{n}_knuckle", f"{n}_proximal", f"{n}_distal"], "tip_link": f"{n}_tip"}
            for n in names
        ],
        "grasp_presets": [
            {
                "name": "ball",
                "object": "sphere",
                "size": [BALL_RADIUS],
                "mass": 0.02,
                "mu": 0.6,
                "xyz": [0.0, 0.0, BALL_Z],
                "quat_wxyz": [1.0, 0.0, 0.0, 0.0],
                "open_q": {f"{n}_prox": OPEN_PROX for n in names},
                "note": "a test ball between the fingertips",
            }
        ]
        + (
            [
                {  # tiny3 only: a load case of its own (margin, gravity, mu)
                    "name": "ball sideways",
                    "object": "sphere",
                    "size": [BALL_RADIUS],
                    "mass": 0.02,
                    "mu": 0.8,
                    "margin": 1.5,
                    "gravity": [0.0, -9.81, 0.0],
                    "xyz": [0.0, 0.0, BALL_Z],
                    "open_q": {f"{n}_prox": OPEN_PROX for n in names},
                }
            ]
            if fingers == 3
            else []
        ),
    }


@dataclass
class TinyHandEntry:
    id: str
    title: str
    source: str
    urdf_path: Path
    metadata: dict


class TinyLibrary:
    """`list_hands()` / `get_hand()` over generated hands: `tiny2` and `tiny3`, and those `add_hand` writes."""

    def __init__(self, folder: Path):
        self._folder = folder
        self._entries: dict[str, TinyHandEntry] = {}
        self._models: dict[str, HandModel] = {}
        for fingers in (2, 3):
            self.add_hand(f"tiny{fingers}", fingers)

    def add_hand(self, hand_id: str, fingers: int) -> None:
        """Write one more hand (as an upload would add one)."""
        path = self._folder / hand_id / f"{hand_id}.urdf"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(urdf_text(hand_id, fingers))
        meta = metadata(hand_id, fingers)
        self._entries[hand_id] = TinyHandEntry(hand_id, meta["title"], "test fixture", path, meta)

    def remove_hand(self, hand_id: str) -> None:
        self._entries.pop(hand_id, None)

    def list_hands(self) -> list[TinyHandEntry]:
        return list(self._entries.values())

    def get_hand(self, hand_id: str) -> HandModel:
        if hand_id not in self._entries:
            raise HandNotFoundError(
                f"hand '{hand_id}' not found; available: {', '.join(self._entries)}", field="hand_id"
            )
        if hand_id not in self._models:
            entry = self._entries[hand_id]
            self._models[hand_id] = load_hand(entry.urdf_path, metadata=entry.metadata, hand_id=hand_id)
        return self._models[hand_id]
