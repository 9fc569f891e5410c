"""Names in the scene: each finger's name beside its tip (thumb, index, …) and, on demand, each
joint's name at its axis. Screen-sized labels drawn over the geometry (viser labels skip the depth
test), each `label_position` away from the hand's centre so it does not hide what it names."""

from __future__ import annotations

import numpy as np
import viser

from app.core.hand import HandModel
from app.workbench.layers import label_position

ROOT = "/names"


def finger_anchors(hand: HandModel, origins: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Finger name -> world point (m) of its outermost drawn link (`origins`: visual link -> origin)."""
    anchors = {}
    for finger in hand.fingers:
        drawn = [link for link in (*finger.links, finger.tip_link) if link in origins]
        if drawn:
            anchors[finger.name] = origins[drawn[-1]]
    return anchors


def joint_anchors(hand: HandModel, origins: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Movable joint name -> world point (m) of its axis (its child link's frame origin, URDF's convention)."""
    joints = hand.doc.joints if hand.doc is not None else ()
    return {j.name: origins[j.child] for j in joints if j.type != "fixed" and j.child in origins}


class SceneNames:
    """The finger and joint labels of one tab's scene."""

    def __init__(self, scene: viser.SceneApi):
        self._scene = scene
        self._fingers: dict[str, viser.LabelHandle] = {}
        self._joints: dict[str, viser.LabelHandle] = {}
        self.fingers_shown, self.joints_shown = True, False

    def show(self, hand: HandModel, origins: dict[str, np.ndarray], center: np.ndarray, size: float) -> None:
        """(Re)build the labels for `hand`, placed from `origins` (visual link -> world origin, m)."""
        self.remove()
        for name, anchor in finger_anchors(hand, origins).items():
            self._fingers[name] = self._scene.add_label(
                f"{ROOT}/finger/{name}",
                name,
                position=label_position(anchor, center, 0.08 * size),
                visible=self.fingers_shown,
                anchor="center-center",
            )
        for name, anchor in joint_anchors(hand, origins).items():
            self._joints[name] = self._scene.add_label(
                f"{ROOT}/joint/{name}",
                name,
                position=label_position(anchor, center, 0.03 * size),
                visible=self.joints_shown,
                font_screen_scale=0.75,
                anchor="center-left",
            )
        self._center, self._size, self._hand = center, size, hand

    def move(self, origins: dict[str, np.ndarray]) -> None:
        """Follow a new pose (only the labels on show are sent)."""
        if not self._fingers and not self._joints:
            return
        if self.fingers_shown:
            for name, anchor in finger_anchors(self._hand, origins).items():
                self._fingers[name].position = label_position(anchor, self._center, 0.08 * self._size)
        if self.joints_shown:
            for name, anchor in joint_anchors(self._hand, origins).items():
                self._joints[name].position = label_position(anchor, self._center, 0.03 * self._size)

    def set_shown(self, fingers: bool, joints: bool, origins: dict[str, np.ndarray] | None = None) -> None:
        changed = (fingers, joints) != (self.fingers_shown, self.joints_shown)
        self.fingers_shown, self.joints_shown = fingers, joints
        if changed and origins is not None:
            self.move(origins)
        for label in self._fingers.values():
            label.visible = fingers
        for label in self._joints.values():
            label.visible = joints

    @property
    def finger_names(self) -> tuple[str, ...]:
        return tuple(self._fingers)

    def remove(self) -> None:
        for label in (*self._fingers.values(), *self._joints.values()):
            label.remove()
        self._fingers, self._joints = {}, {}
