"""The hand's sensor sites (hand.toml `[[sensors]]`, e.g. pressure pads) drawn as their pads: one batched node of
thin boxes, each the pad's footprint in its site frame (x along the segment, y across: the site's `size`, else
the simulator's default pad, `app.sim.sensors.PAD_HALF_SIZE`) and `PAD_THICKNESS` thick, lifted `PAD_LIFT` off
the surface along the site's outward z so it shows on the link. Moved with the hand; cyan, or coloured by their
readings during a run's playback (`set_colors`); drawn when the View tab's "Sensor sites" layer is on, or while a
run with readings plays back (`force_shown`).
"""

from __future__ import annotations

import numpy as np
import viser

from app.core.hand import HandModel
from app.core.rotations import wxyz_from_matrices
from app.sim.sensors import PAD_HALF_SIZE
from app.workbench.props import set_props
from app.workbench.shapes import unit_mesh

SITE_COLOR = (0, 190, 230)
PAD_THICKNESS = 0.0012  # m, drawn (the simulated pad reaches ± its half size about the surface)
PAD_LIFT = 0.0004  # m, the drawn slab's centre off the surface, outward


class SensorSites:
    """Sensor sites of one tab's hand (those on links that are drawn)."""

    def __init__(self, scene: viser.SceneApi):
        self._scene = scene
        self._node: viser.BatchedMeshHandle | None = None
        self._links = np.zeros(0, dtype=int)
        self._T = np.zeros((0, 4, 4))
        self.names: tuple[str, ...] = ()  # the drawn sites, in node order
        self.shown = False  # the layer's switch
        self.forced = False  # shown for playback whatever the layer says
        self.colors = np.zeros((0, 3), np.uint8)  # (n, 3) as drawn now
        self.count = 0

    def show(self, hand: HandModel, link_index: dict[str, int], link_poses: np.ndarray) -> None:
        """(Re)build for `hand`: `link_index` maps a drawn link to its row of `link_poses`."""
        self.remove()
        sites = [s for s in hand.sensors if s.link in link_index]
        self.count = len(sites)
        self.names = tuple(s.name for s in sites)
        if not sites:
            return
        self._links = np.array([link_index[s.link] for s in sites], dtype=int)
        lift = np.eye(4)
        lift[2, 3] = PAD_LIFT
        self._T = np.stack([np.asarray(s.T_link_site, dtype=float) @ lift for s in sites])
        half = np.array([(s.half_size or PAD_HALF_SIZE)[:2] for s in sites], dtype=float)
        scales = np.column_stack([2.0 * half, np.full(len(sites), PAD_THICKNESS)])
        unit = unit_mesh("box")
        positions, wxyzs = self._placement(link_poses)
        self.colors = np.tile(np.array(SITE_COLOR, np.uint8), (len(sites), 1))
        self._node = self._scene.add_batched_meshes_simple(
            "/sites",
            unit.vertices,
            unit.faces,
            batched_wxyzs=wxyzs,
            batched_positions=positions,
            batched_scales=scales,
            batched_colors=self.colors,
            lod="off",
            visible=self.shown,
        )

    def move(self, link_poses: np.ndarray) -> None:
        if self._node is not None and (self.shown or self.forced):
            positions, wxyzs = self._placement(link_poses)
            set_props(self._node, batched_positions=positions, batched_wxyzs=wxyzs)

    def set_shown(self, shown: bool, link_poses: np.ndarray | None = None) -> None:
        self.shown = shown
        self._apply(link_poses)

    def force_shown(self, forced: bool, link_poses: np.ndarray | None = None) -> None:
        """Show the pads whatever the layer says (playback of a run with readings), or give the layer back."""
        self.forced = forced
        self._apply(link_poses)

    def set_colors(self, colors: np.ndarray | None) -> None:
        """(n, 3) uint8 per drawn site, in `names` order; None: the idle cyan."""
        if self._node is None:
            return
        c = np.tile(np.array(SITE_COLOR, np.uint8), (self.count, 1)) if colors is None else colors
        self.colors = np.ascontiguousarray(c, dtype=np.uint8)
        set_props(self._node, batched_colors=self.colors)

    def _apply(self, link_poses: np.ndarray | None) -> None:
        if self._node is not None:
            visible = self.shown or self.forced
            if visible and link_poses is not None:
                self.move(link_poses)
            self._node.visible = visible

    @property
    def visible(self) -> bool:
        return self._node is not None and bool(self._node.visible)

    def _placement(self, link_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        T = link_poses[self._links] @ self._T
        return T[:, :3, 3], wxyz_from_matrices(T[:, :3, :3])

    def remove(self) -> None:
        if self._node is not None:
            self._node.remove()
            self._node = None
        self.count = 0
        self.names = ()
