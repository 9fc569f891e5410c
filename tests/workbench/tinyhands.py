"""A tiny stand-in for `app.core.library`: two small URDF hands written to a temp folder.

It implements exactly the library contract the workbench codes against (`list_hands`, `get_hand`,
the `HandModel` fields it reads, `joint_values` with couplings), so workbench and browser tests do
not depend on the real hand files. Each finger has a base (spread) and a proximal joint, both
actuated, and a distal joint coupled to the proximal one by `DISTAL_RATIO`; on the last finger the
coupling is also written into the URDF as `<mimic>`, so both of ViserUrdf's paths are exercised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.core.errors import HandNotFoundError

DISTAL_RATIO = 0.8  # distal angle / proximal angle
FINGER_COLORS = ("0.85 0.35 0.2 1", "0.2 0.55 0.85 1", "0.3 0.7 0.35 1")


def _finger(i: int, y: float, mimic: bool) -> str:
    color = FINGER_COLORS[i % len(FINGER_COLORS)]
    mimic_tag = f'<mimic joint="f{i}_prox" multiplier="{DISTAL_RATIO}" offset="0"/>' if mimic else ""
    links = "".join(
        f"""
  <link name="f{i}_{part}">
    <visual><origin xyz="0 0 {length / 2}"/><geometry><box size="0.018 0.018 {length}"/></geometry>
      <material name="f{i}_{part}_mat"><color rgba="{color}"/></material></visual>
  </link>"""
        for part, length in (("base", 0.01), ("prox", 0.045), ("dist", 0.035))
    )
    return f"""{links}
  <joint name="f{i}_base" type="revolute"><parent link="palm"/><child link="f{i}_base"/>
    <origin xyz="0.03 {y} 0.02"/><axis xyz="0 0 1"/><limit lower="-0.35" upper="0.35" effort="1" velocity="1"/></joint>
  <joint name="f{i}_prox" type="revolute"><parent link="f{i}_base"/><child link="f{i}_prox"/>
    <origin xyz="0 0 0.01"/><axis xyz="0 1 0"/><limit lower="-0.2" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="f{i}_dist" type="revolute"><parent link="f{i}_prox"/><child link="f{i}_dist"/>
    <origin xyz="0 0 0.045"/><axis xyz="0 1 0"/><limit lower="-0.2" upper="1.3" effort="1" velocity="1"/>
    {mimic_tag}</joint>"""


def urdf_text(name: str, fingers: int) -> str:
    """A hand with a box palm and `fingers` fingers in a row."""
    ys = np.linspace(-0.03, 0.03, fingers) if fingers > 1 else [0.0]
    body = "".join(_finger(i, float(y), mimic=i == fingers - 1) for i, y in enumerate(ys))
    return f"""<?xml version="1.0"?>
<robot name="{name}">
  <link name="palm">
    <visual><geometry><box size="0.09 0.09 0.04"/></geometry>
      <material name="palm_mat"><color rgba="0.75 0.75 0.78 1"/></material></visual>
  </link>{body}
</robot>
"""


@dataclass
class TinyHandEntry:
    id: str
    title: str
    source: str
    joints: int
    actuated: int
    urdf_path: Path


@dataclass
class TinyHandModel:
    id: str
    title: str
    urdf_path: Path
    fingers: int
    actuated_names: tuple[str, ...] = field(init=False)
    lower: np.ndarray = field(init=False)
    upper: np.ndarray = field(init=False)
    q_neutral: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.actuated_names = tuple(f"f{i}_{j}" for i in range(self.fingers) for j in ("base", "prox"))
        self.lower = np.tile([-0.35, -0.2], self.fingers)
        self.upper = np.tile([0.35, 1.5], self.fingers)
        self.q_neutral = np.tile([0.0, math.radians(20)], self.fingers)

    def joint_values(self, q_act: np.ndarray) -> dict[str, float]:
        q = np.asarray(q_act, dtype=float)
        assert q.shape == (len(self.actuated_names),), q.shape
        values = dict(zip(self.actuated_names, map(float, q), strict=True))
        for i in range(self.fingers):
            values[f"f{i}_dist"] = DISTAL_RATIO * values[f"f{i}_prox"]
        return values


class TinyLibrary:
    """`list_hands()` / `get_hand()` over two generated hands, `tiny2` and `tiny3`."""

    def __init__(self, folder: Path):
        self._models: dict[str, TinyHandModel] = {}
        for fingers in (2, 3):
            hand_id = f"tiny{fingers}"
            path = folder / hand_id / f"{hand_id}.urdf"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(urdf_text(hand_id, fingers))
            self._models[hand_id] = TinyHandModel(hand_id, f"Tiny {fingers}-finger hand", path, fingers)

    def list_hands(self) -> list[TinyHandEntry]:
        return [
            TinyHandEntry(m.id, m.title, "test fixture", 3 * m.fingers, 2 * m.fingers, m.urdf_path)
            for m in self._models.values()
        ]

    def get_hand(self, hand_id: str) -> TinyHandModel:
        if hand_id not in self._models:
            raise HandNotFoundError(
                f"hand '{hand_id}' not found; available: {', '.join(self._models)}", field="hand_id"
            )
        return self._models[hand_id]
