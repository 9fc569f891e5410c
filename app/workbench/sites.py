"""The hand's sensor sites (hand.toml `[[sensors]]`, e.g. pressure pads) as small cyan spheres: one
batched node, moved with the hand, drawn when the View tab's "Sensor sites" layer is on."""

from __future__ import annotations

import numpy as np
import viser

from app.core.hand import HandModel
from app.workbench.props import set_props
from app.workbench.shapes import unit_mesh

SITE_COLOR = (0, 190, 230)
SITE_RADIUS = 0.002  # m


class SensorSites:
    """Sensor sites of one tab's hand (those on links that are drawn)."""

    def __init__(self, scene: viser.SceneApi):
        self._scene = scene
        self._node: viser.BatchedMeshHandle | None = None
        self._links = np.zeros(0, dtype=int)
        self._T = np.zeros((0, 4, 4))
        self.shown = False
        self.count = 0

    def show(self, hand: HandModel, link_index: dict[str, int], link_poses: np.ndarray) -> None:
        """(Re)build for `hand`: `link_index` maps a drawn link to its row of `link_poses`."""
        self.remove()
        sites = [s for s in hand.sensors if s.link in link_index]
        self.count = len(sites)
        if not sites:
            return
        self._links = np.array([link_index[s.link] for s in sites], dtype=int)
        self._T = np.stack([np.asarray(s.T_link_site, dtype=float) for s in sites])
        unit = unit_mesh("sphere")
        self._node = self._scene.add_batched_meshes_simple(
            "/sites",
            unit.vertices,
            unit.faces,
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (len(sites), 1)),
            batched_positions=self._positions(link_poses),
            batched_scales=np.full((len(sites), 3), SITE_RADIUS),
            batched_colors=np.tile(np.array(SITE_COLOR, np.uint8), (len(sites), 1)),
            lod="off",
            visible=self.shown,
        )

    def move(self, link_poses: np.ndarray) -> None:
        if self._node is not None and self.shown:
            set_props(self._node, batched_positions=self._positions(link_poses))

    def set_shown(self, shown: bool, link_poses: np.ndarray | None = None) -> None:
        self.shown = shown
        if self._node is not None:
            if shown and link_poses is not None:
                self.move(link_poses)
            self._node.visible = shown

    @property
    def visible(self) -> bool:
        return self._node is not None and bool(self._node.visible)

    def _positions(self, link_poses: np.ndarray) -> np.ndarray:
        return (link_poses[self._links] @ self._T)[:, :3, 3]

    def remove(self) -> None:
        if self._node is not None:
            self._node.remove()
            self._node = None
        self.count = 0
