"""What a grasp plan looks like in the scene: contact points, force arrows, friction cones.

Three batched nodes, whatever the number of contacts (each handle update costs ~50 µs, so one node
per contact would not fit a live update):
- contact points: one `add_batched_meshes_simple` of small spheres;
- force arrows: one `add_arrows` node, arrow i from contact i along f_world_i, |f| × scale long;
- friction cones: one `add_batched_meshes_simple` of the unit cone, instance i with its apex at the
  contact, its axis the inward normal, half-angle atan(mu / lambda), coloured by the share of the
  friction the force uses (green inside, amber near the boundary, red slipping).

The instance arithmetic lives in plain functions (tested without a browser); `ContactOverlay`
only moves their results into viser, and re-creates a node only when its instance count changes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import viser

from app.core.grasp import Contact, cone_half_angle
from app.workbench.shapes import unit_mesh, wxyz_from_matrices

ROOT = "/grasp"
NEAR_USED = 0.9  # a force using more than 90 % of the friction is "near the cone's boundary"
VIOLATION_TOL = 1e-6  # relative: solver tolerance on ||f_t|| <= mu f_n
MARGIN_CLASSES = ("inside", "near", "violated")
MARGIN_COLORS = {"inside": (46, 184, 92), "near": (240, 180, 30), "violated": (225, 45, 45)}
ARROW_COLOR = (255, 90, 0)
POINT_COLOR = (20, 20, 20)
DEFAULT_CONE_HEIGHT = 0.015  # m
POINT_RADIUS = 0.0025  # m
NICE_STEPS = (1.0, 2.0, 5.0)


@dataclass(frozen=True)
class Instances:
    """Per-instance transforms of one batched node."""

    positions: np.ndarray  # (n, 3) m, world
    wxyzs: np.ndarray  # (n, 4) unit quaternions
    scales: np.ndarray  # (n, 3)
    colors: np.ndarray  # (n, 3) uint8

    def __len__(self) -> int:
        return len(self.positions)


def friction_used(f_contact: np.ndarray, mu: float) -> np.ndarray:
    """||f_t|| / (mu f_n) per contact: the share of the available (untightened) friction a force uses."""
    f = np.asarray(f_contact, dtype=float).reshape(len(f_contact), -1)
    tangential, normal = np.linalg.norm(f[:, :2], axis=1), f[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        used = tangential / (mu * normal)
    used = np.where((tangential == 0.0) & (normal >= 0.0), 0.0, used)  # no force, or a purely normal one
    return np.where(normal < 0.0, np.inf, used)  # pulling on the object: never allowed


def margin_classes(f_contact: np.ndarray, mu: float) -> list[str]:
    """'inside' (uses <= 90 % of the friction), 'near' (90 .. 100 %) or 'violated' (slips) per contact.

    Measured against the physical cone mu, not the lambda-tightened one drawn: a minimum-force plan
    with lambda = 1.2 sits on the tightened boundary, 83 % of the friction, and is shown inside."""
    out = []
    for used in friction_used(f_contact, mu):
        if not np.isfinite(used) or used > 1.0 + VIOLATION_TOL:
            out.append("violated")
        elif used > NEAR_USED:
            out.append("near")
        else:
            out.append("inside")
    return out


def cone_instances(
    contacts: Sequence[Contact], mu: float, margin: float, classes: Sequence[str] | None = None,
    height: float = DEFAULT_CONE_HEIGHT,
) -> Instances:
    """Friction cones: apex at each contact point, axis along its inward normal (the contact frame's z),
    half-angle atan(mu / lambda), `height` m tall; colour by margin class (default all 'inside')."""
    n = len(contacts)
    radius = height * math.tan(cone_half_angle(mu, margin))
    positions = np.array([c.p_world for c in contacts], dtype=float).reshape(n, 3)
    frames = np.array([c.R_world_contact for c in contacts], dtype=float).reshape(n, 3, 3)
    classes = classes if classes is not None else ["inside"] * n
    colors = np.array([MARGIN_COLORS[k] for k in classes], dtype=np.uint8).reshape(n, 3)
    scales = np.tile([radius, radius, height], (n, 1))
    return Instances(positions, wxyz_from_matrices(frames) if n else np.zeros((0, 4)), scales, colors)


def point_instances(contacts: Sequence[Contact], radius: float = POINT_RADIUS) -> Instances:
    """Small spheres at the contact points."""
    n = len(contacts)
    positions = np.array([c.p_world for c in contacts], dtype=float).reshape(n, 3)
    return Instances(positions, np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)), np.full((n, 3), radius),
                     np.tile(np.array(POINT_COLOR, np.uint8), (n, 1)))


def arrow_points(contacts: Sequence[Contact], f_world: np.ndarray, scale: float) -> np.ndarray:
    """(k, 2, 3) arrow start and end points: from each contact along its force, |f| × `scale` (m/N) long.

    Contacts whose force is not finite (no solution) or zero get no arrow."""
    f = np.asarray(f_world, dtype=float).reshape(-1, 3)
    p = np.array([c.p_world for c in contacts], dtype=float).reshape(-1, 3)
    keep = np.all(np.isfinite(f), axis=1) & (np.linalg.norm(f, axis=1) > 0.0)
    return np.stack([p[keep], p[keep] + scale * f[keep]], axis=1) if np.any(keep) else np.zeros((0, 2, 3))


def auto_newtons_per_cm(f_world: np.ndarray, longest_cm: float = 3.0) -> float:
    """A round arrow scale (N per cm: 1, 2 or 5 × 10^k) that draws the largest force about `longest_cm` long."""
    f = np.asarray(f_world, dtype=float).reshape(-1, 3)
    norms = np.linalg.norm(f[np.all(np.isfinite(f), axis=1)], axis=1)
    largest = float(norms.max()) if norms.size else 0.0
    if largest <= 0.0:
        return 1.0
    raw = largest / longest_cm
    decade = 10.0 ** math.floor(math.log10(raw))
    return next((s * decade for s in NICE_STEPS if s * decade >= raw), 10.0 * decade)


def scale_from_newtons_per_cm(newtons_per_cm: float) -> float:
    """Arrow scale in m per N from a 'N per cm' figure."""
    return 0.01 / newtons_per_cm


@dataclass(frozen=True)
class Drawn:
    """What the overlay currently shows (for the debug endpoint and the tests)."""

    contacts: int = 0
    arrows: int = 0
    cones: int = 0
    newtons_per_cm: float | None = None


class ContactOverlay:
    """The three batched nodes of one client's scene."""

    def __init__(self, scene: viser.SceneApi):
        self._scene = scene
        self._nodes: dict[str, viser.BatchedMeshHandle] = {}
        self._arrows: viser.ArrowsHandle | None = None
        self.drawn = Drawn()

    def show(self, points: Instances, cones: Instances, arrows: np.ndarray, newtons_per_cm: float | None) -> Drawn:
        """Draw these instances (in place when the counts are unchanged)."""
        self._batched("points", "sphere", points, opacity=None)
        self._batched("cones", "cone", cones, opacity=0.75)
        self._show_arrows(arrows)
        self.drawn = Drawn(len(points), len(arrows), len(cones), newtons_per_cm)
        return self.drawn

    def clear(self) -> Drawn:
        empty = Instances(np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 3)), np.zeros((0, 3), np.uint8))
        return self.show(empty, empty, np.zeros((0, 2, 3)), None)

    def remove(self) -> None:
        for node in self._nodes.values():
            node.remove()
        self._nodes.clear()
        if self._arrows is not None:
            self._arrows.remove()
            self._arrows = None
        self.drawn = Drawn()

    def _batched(self, key: str, mesh: str, inst: Instances, opacity: float | None) -> None:
        node = self._nodes.get(key)
        if len(inst) == 0:
            if node is not None:
                node.visible = False
            return
        if node is None or len(node.batched_positions) != len(inst):
            if node is not None:
                node.remove()
            unit = unit_mesh(mesh)
            self._nodes[key] = self._scene.add_batched_meshes_simple(
                f"{ROOT}/{key}", unit.vertices, unit.faces,
                batched_wxyzs=inst.wxyzs, batched_positions=inst.positions, batched_scales=inst.scales,
                batched_colors=inst.colors, opacity=opacity, lod="off", cast_shadow=False, receive_shadow=False,
            )
            return
        node.batched_positions = inst.positions
        node.batched_wxyzs = inst.wxyzs
        node.batched_scales = inst.scales
        node.batched_colors = inst.colors
        node.visible = True

    def _show_arrows(self, points: np.ndarray) -> None:
        if len(points) == 0:
            if self._arrows is not None:
                self._arrows.visible = False
            return
        if self._arrows is None:
            self._arrows = self._scene.add_arrows(
                f"{ROOT}/arrows", points, ARROW_COLOR, shaft_radius=0.0012, head_radius=0.003, head_length=0.006,
            )
            return
        self._arrows.points = points
        self._arrows.visible = True
