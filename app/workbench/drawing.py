"""Scene drawing for one tab: the hand (through viser's URDF helper), a ground grid, the camera framing.

Everything is drawn with the tab's own `client.scene`, so two tabs never see each other's scene.
Later parts add their batched nodes (contacts, force arrows, friction cones) as further `HandDrawing`
methods fed from `SessionResult`.
"""

from __future__ import annotations

import logging
from functools import partial
from pathlib import Path

import numpy as np
import viser
import yourdfpy
from viser.extras import ViserUrdf

from app.workbench.hands import HandModel

log = logging.getLogger(__name__)

HAND_ROOT = "/hand"  # scene node the URDF geometry hangs under


def load_urdf(path: Path) -> yourdfpy.URDF:
    """A fresh yourdfpy model with its visual meshes (one per tab: `update_cfg` mutates it)."""
    return yourdfpy.URDF.load(
        path,
        build_scene_graph=True,
        load_meshes=True,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
        filename_handler=partial(yourdfpy.filename_handler_magic, dir=path.parent),
    )


def urdf_cfg(names: tuple[str, ...], joint_values: dict[str, float]) -> np.ndarray:
    """`joint_values` as the vector `ViserUrdf.update_cfg` expects: yourdfpy's actuated (non-mimic,
    non-fixed) joints in URDF order. Joints the dict lacks stay at 0; mimic joints follow yourdfpy."""
    return np.array([joint_values.get(name, 0.0) for name in names], dtype=float)


class HandDrawing:
    """The hand in one client's scene: `show_hand` once per hand, `show_pose` once per pass."""

    def __init__(self, client: viser.ClientHandle):
        self._client = client
        self._urdf: ViserUrdf | None = None
        self._names: tuple[str, ...] = ()
        self._grid: viser.SceneNodeHandle | None = None

    def show_hand(self, hand: HandModel) -> None:
        """Replace the drawn hand by `hand` and frame the camera on it."""
        self.remove()
        if hand.urdf_path is None:  # e.g. a hand built from URDF text: nothing on disk for yourdfpy to read
            log.warning("hand %s has no URDF file; not drawn", hand.id)
            return
        scene = self._client.scene
        scene.add_frame(HAND_ROOT, show_axes=False)
        model = load_urdf(Path(hand.urdf_path))
        self._urdf = ViserUrdf(self._client, model, root_node_name=HAND_ROOT)
        self._names = self._urdf.get_actuated_joint_names()
        missing = set(self._names) - set(hand.joint_values(np.asarray(hand.q_neutral, dtype=float)))
        if missing:
            log.warning("hand %s: URDF joints without a value from the model: %s", hand.id, sorted(missing))
        center, size, bottom = _bounds(model)
        self._grid = scene.add_grid(  # a scale reference: 1 cm cells, 10 cm sections, under the hand
            "/grid",
            infinite_grid=True,
            cell_size=0.01,
            section_size=0.1,
            fade_distance=10 * size,
            position=(center[0], center[1], bottom),
        )
        self._frame_camera(center, size)

    def show_pose(self, joint_values: dict[str, float]) -> None:
        """Move the drawn hand to `joint_values` (every movable joint, rad)."""
        if self._urdf is not None:
            self._urdf.update_cfg(urdf_cfg(self._names, joint_values))

    def remove(self) -> None:
        """Remove everything this drawing added."""
        if self._urdf is not None:
            self._urdf.remove()
            self._urdf = None
        if self._grid is not None:
            self._grid.remove()
            self._grid = None

    def _frame_camera(self, center: np.ndarray, size: float) -> None:
        camera = self._client.camera
        camera.position = tuple(center + size * np.array([1.3, -1.3, 0.9]))
        camera.look_at = tuple(center)  # after position: setting position drags look_at along


def _bounds(model: yourdfpy.URDF) -> tuple[np.ndarray, float, float]:
    """Center (m), size (m, at least 5 cm) and lowest z (m) of a URDF's visual geometry as loaded."""
    scene = model.scene
    if scene is None or len(scene.geometry) == 0:
        return np.zeros(3), 0.2, 0.0
    lo, hi = scene.bounds
    return (lo + hi) / 2, max(float(np.max(hi - lo)), 0.05), float(lo[2])
