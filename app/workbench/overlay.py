"""What a grasp plan looks like in the scene: contact points, force arrows, friction cones, and red
markers where the hand is inside the object.

Four batched nodes, whatever the number of contacts (each handle update is a message and a props
re-derivation, so one node per contact would not fit a live update; DESIGN.md's viser quirks):
- contact points: one `add_batched_meshes_simple` of small spheres;
- force arrows: one `add_arrows` node, arrow i from contact i along f_world_i, |f| × scale long;
- friction cones: one `add_batched_meshes_simple` of the unit cone, instance i with its apex at the
  contact, its axis the inward normal, half-angle atan(mu / lambda), coloured by the share of the
  friction the force uses (`app.core.analyses.margin_class_index`: green inside, amber near the
  boundary, red slipping; grey while the forces are unknown, e.g. an infeasible plan not yet diagnosed);
- penetration markers: one `add_batched_meshes_simple` of red spheres, one per link deeper inside the
  object than the plan's tolerance, centred on the link's point deepest inside the object (inside the
  translucent object, so the marker shows even where the link hides the contact point).

The instance arithmetic lives in plain functions (tested without a browser); `ContactOverlay`
only moves their results into viser, and re-creates a node only when its instance count changes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import viser

from app.core.analyses import MARGIN_CLASSES
from app.core.grasp import Contact
from app.core.plan import Penetration
from app.core.rotations import wxyz_from_matrices
from app.workbench.props import set_props
from app.workbench.shapes import unit_mesh

ROOT = "/grasp"
MARGIN_COLORS = {"inside": (46, 184, 92), "near": (240, 180, 30), "violated": (225, 45, 45), "unknown": (150, 150, 150)}
_CLASS_COLORS = np.array([MARGIN_COLORS[k] for k in MARGIN_CLASSES], dtype=np.uint8)
ARROW_COLOR = (255, 90, 0)
POINT_COLOR = (235, 0, 235)  # magenta: no hand, object, cone or arrow colour comes near it
DEFAULT_CONE_HEIGHT = 0.015  # m
POINT_RADIUS = 0.0025  # m
CONE_OPACITY = 0.35  # faint enough that a marker seen through its own cone (camera inside it) stays magenta
PENETRATION_COLOR = (230, 0, 0)
PENETRATION_RADIUS = 0.004  # m, the red marker at a penetrating link's deepest point
MIN_CAPACITY = 8  # instances a batched node starts with; it doubles when more contacts appear


@dataclass(frozen=True)
class Instances:
    """Per-instance transforms of one batched node."""

    positions: np.ndarray  # (n, 3) m, world
    wxyzs: np.ndarray  # (n, 4) unit quaternions
    scales: np.ndarray  # (n, 3)
    colors: np.ndarray  # (n, 3) uint8

    def __len__(self) -> int:
        return len(self.positions)


@dataclass(frozen=True)
class ContactArrays:
    """The contacts' points and frames as arrays, built once per pass for all three nodes."""

    positions: np.ndarray  # (n, 3) m, world
    frames: np.ndarray  # (n, 3, 3) R_world_contact, z = inward normal

    @classmethod
    def of(cls, contacts: Sequence[Contact]) -> ContactArrays:
        n = len(contacts)
        return cls(
            np.array([c.p_world for c in contacts], dtype=float).reshape(n, 3),
            np.array([c.R_world_contact for c in contacts], dtype=float).reshape(n, 3, 3),
        )

    def __len__(self) -> int:
        return len(self.positions)


def _arrays(contacts: Sequence[Contact] | ContactArrays) -> ContactArrays:
    return contacts if isinstance(contacts, ContactArrays) else ContactArrays.of(contacts)


def cone_instances(
    contacts: Sequence[Contact] | ContactArrays,
    mu: float,
    margin: float,
    classes: np.ndarray | None = None,
    height: float = DEFAULT_CONE_HEIGHT,
) -> Instances:
    """Friction cones: apex at each contact point, axis along its inward normal (the contact frame's z),
    half-angle atan(mu / lambda), `height` m tall; coloured by margin class index (`margin_class_index`,
    default all inside)."""
    c = _arrays(contacts)
    n = len(c)
    radius = height * mu / margin  # tan(atan(mu / lambda)); mu and lambda were checked by the plan
    index = np.zeros(n, dtype=int) if classes is None else np.asarray(classes, dtype=int)
    scales = np.tile([radius, radius, height], (n, 1))
    return Instances(c.positions, wxyz_from_matrices(c.frames), scales, _CLASS_COLORS[index])


def point_instances(contacts: Sequence[Contact] | ContactArrays, radius: float = POINT_RADIUS) -> Instances:
    """Small spheres at the contact points."""
    c = _arrays(contacts)
    n = len(c)
    return Instances(
        c.positions,
        np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        np.full((n, 3), radius),
        np.tile(np.array(POINT_COLOR, np.uint8), (n, 1)),
    )


def penetration_instances(penetrations: Sequence[Penetration], radius: float = PENETRATION_RADIUS) -> Instances:
    """Red spheres at each penetrating link's point deepest inside the object."""
    n = len(penetrations)
    positions = np.array([d.p_world for d in penetrations], dtype=float).reshape(n, 3)
    return Instances(
        positions,
        np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        np.full((n, 3), radius),
        np.tile(np.array(PENETRATION_COLOR, np.uint8), (n, 1)),
    )


def arrow_points(contacts: Sequence[Contact] | ContactArrays, f_world: np.ndarray, scale: float) -> np.ndarray:
    """(k, 2, 3) arrow start and end points: from each contact along its force, |f| × `scale` (m/N) long.

    Contacts whose force is not finite (no solution) or zero get no arrow."""
    f = np.asarray(f_world, dtype=float).reshape(-1, 3)
    p = _arrays(contacts).positions
    keep = np.all(np.isfinite(f), axis=1) & np.any(f != 0.0, axis=1)
    return np.stack([p[keep], p[keep] + scale * f[keep]], axis=1) if np.any(keep) else np.zeros((0, 2, 3))


def scale_from_newtons_per_cm(newtons_per_cm: float) -> float:
    """Arrow scale in m per N from a 'N per cm' figure."""
    return 0.01 / newtons_per_cm


def _padded(inst: Instances, capacity: int) -> Instances:
    """`inst` followed by invisible instances (scale 0 at the first one's place) up to `capacity`."""
    extra = capacity - len(inst)
    if extra == 0:
        return inst

    def pad(a: np.ndarray, fill: np.ndarray) -> np.ndarray:
        return np.concatenate([a, np.broadcast_to(fill, (extra, a.shape[1]))])

    return Instances(
        pad(inst.positions, inst.positions[0]),
        pad(inst.wxyzs, inst.wxyzs[0]),
        pad(inst.scales, np.zeros(3)),
        pad(inst.colors, inst.colors[0]),
    )


@dataclass(frozen=True)
class Drawn:
    """What the overlay currently shows (for the debug endpoint and the tests)."""

    contacts: int = 0
    arrows: int = 0
    cones: int = 0
    newtons_per_cm: float | None = None
    penetrations: int = 0  # red penetration markers


_EMPTY = Instances(np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 3)), np.zeros((0, 3), np.uint8))


class ContactOverlay:
    """The three batched nodes of one client's scene."""

    def __init__(self, scene: viser.SceneApi):
        self._scene = scene
        self._nodes: dict[str, viser.BatchedMeshHandle] = {}
        self._arrows: viser.ArrowsHandle | None = None
        self.drawn = Drawn()
        self.shown = {"points": True, "cones": True, "arrows": True, "penetrations": True}  # layer switches
        self.on_click_point: Callable[[int], None] = lambda index: None  # a contact marker clicked

    def show(
        self,
        points: Instances,
        cones: Instances,
        arrows: np.ndarray,
        newtons_per_cm: float | None,
        markers: Instances | None = None,
    ) -> Drawn:
        """Draw these instances (in place when the counts are unchanged); `markers`: penetration markers."""
        markers = _EMPTY if markers is None else markers
        self._batched("points", "sphere", points, opacity=None)
        self._batched("cones", "cone", cones, opacity=CONE_OPACITY)
        self._batched("penetrations", "sphere", markers, opacity=None)
        self._show_arrows(arrows)
        self.drawn = Drawn(len(points), len(arrows), len(cones), newtons_per_cm, len(markers))
        return self.drawn

    def clear(self) -> Drawn:
        return self.show(_EMPTY, _EMPTY, np.zeros((0, 2, 3)), None)

    def remove(self) -> None:
        for node in self._nodes.values():
            node.remove()
        self._nodes.clear()
        if self._arrows is not None:
            self._arrows.remove()
            self._arrows = None
        self.drawn = Drawn()

    def _batched(self, key: str, mesh: str, inst: Instances, opacity: float | None) -> None:
        """Update the node in place; its instance count is a capacity (unused instances have scale 0),
        so a contact appearing or vanishing mid-drag re-sends arrays, not a whole new node."""
        node = self._nodes.get(key)
        n = len(inst)
        if n == 0 or not self.shown[key]:
            if node is not None:
                node.visible = False
            if n == 0:
                return
        capacity = len(node.batched_positions) if node is not None else 0
        if n > capacity:
            capacity = max(MIN_CAPACITY, 1 << (n - 1).bit_length())
        padded = _padded(inst, capacity)
        if node is None or len(node.batched_positions) != capacity:
            if node is not None:
                node.remove()
            unit = unit_mesh(mesh)
            node = self._nodes[key] = self._scene.add_batched_meshes_simple(
                f"{ROOT}/{key}",
                unit.vertices,
                unit.faces,
                batched_wxyzs=padded.wxyzs,
                batched_positions=padded.positions,
                batched_scales=padded.scales,
                batched_colors=padded.colors,
                opacity=opacity,
                lod="off",
                cast_shadow=False,
                receive_shadow=False,
                visible=self.shown[key],
            )
            if key == "points":
                node.on_click(self._clicked)
            return
        set_props(
            node,
            batched_positions=padded.positions,
            batched_wxyzs=padded.wxyzs,
            batched_scales=padded.scales,
            batched_colors=padded.colors,
        )
        node.visible = self.shown[key]

    def _clicked(self, event: viser.SceneNodePointerEvent) -> None:
        if event.instance_index is not None and event.instance_index < self.drawn.contacts:
            self.on_click_point(int(event.instance_index))

    def set_shown(self, **layers: bool) -> None:
        """Turn nodes on or off (points, cones, arrows, penetrations); an empty node stays hidden."""
        self.shown.update(layers)
        counts = {"points": self.drawn.contacts, "cones": self.drawn.cones, "penetrations": self.drawn.penetrations}
        for key, node in self._nodes.items():
            node.visible = self.shown[key] and counts[key] > 0
        if self._arrows is not None:
            self._arrows.visible = self.shown["arrows"] and self.drawn.arrows > 0

    def visible(self) -> dict[str, bool]:
        """Which nodes the browser is told to draw now."""
        seen = {key: bool(node.visible) for key, node in self._nodes.items()}
        seen["arrows"] = self._arrows is not None and bool(self._arrows.visible)
        return seen

    def _show_arrows(self, points: np.ndarray) -> None:
        if len(points) == 0:
            if self._arrows is not None:
                self._arrows.visible = False
            return
        if self._arrows is None:
            self._arrows = self._scene.add_arrows(
                f"{ROOT}/arrows",
                points,
                ARROW_COLOR,
                shaft_radius=0.0012,
                head_radius=0.003,
                head_length=0.006,
                visible=self.shown["arrows"],
            )
            return
        self._arrows.points = points
        self._arrows.visible = self.shown["arrows"]
