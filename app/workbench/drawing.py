"""The hand and the object in one tab's scene, drawn from Pinocchio's link poses.

The hand's URDF visuals (as the core parsed them: kind, size, origin, colour) become a handful of
batched nodes, one per primitive kind (spheres, cylinders, boxes; a capsule is a cylinder and two
spheres), each instance one visual with its URDF colour. A new pose is then 2 messages per kind —
positions and orientations — whatever the number of links (ViserUrdf sends 2 per link; `bench_update`
compares the two). Mesh visuals get one node each. A link deeper inside the object than the plan's
tolerance is drawn red (`highlight`: one colour message per batch, only when the set changes). The
object hangs under its transform gizmo, so the browser moves it while the user drags, before the
server answers.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import trimesh
import viser

from app.core.geometry import load_mesh_file
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.rotations import matrices_from_wxyz, wxyz_from_matrices
from app.workbench.layers import XRAY_OPACITY, link_opacities
from app.workbench.props import set_props
from app.workbench.shapes import UnitMesh, unit_mesh

log = logging.getLogger(__name__)

HAND_ROOT = "/hand"
OBJECT_GIZMO = "/object"  # transform controls; the object mesh is its child
DEFAULT_RGB = (0.7, 0.7, 0.72)
OBJECT_COLOR = (140, 175, 225)
OBJECT_OPACITY = 0.35
PENETRATING_RGB = (230, 0, 0)  # a hand link deeper inside the object than the plan's tolerance
JOINT_RGB = (255, 200, 0)  # the joint picked in the View tab (its child link)


@dataclass(frozen=True)
class VisualBatch:
    """Visuals drawn with one mesh: instance i sits at link_poses[links[i]] @ T_link[i], scaled by scales[i]."""

    kind: str  # sphere | cylinder | box (the unit meshes of shapes.py) | mesh
    links: np.ndarray  # (n,) int, index into `visual_links(hand)`
    T_link: np.ndarray  # (n, 4, 4) instance pose in its link frame
    scales: np.ndarray  # (n, 3) per-axis scale of the mesh
    colors: np.ndarray  # (n, 3) uint8
    mesh: UnitMesh | None = None  # kind "mesh": the file's triangles (its URDF scale applied); else the unit mesh

    @property
    def geometry(self) -> UnitMesh:
        return self.mesh if self.mesh is not None else unit_mesh(self.kind)


def visual_links(hand: HandModel) -> tuple[str, ...]:
    """The links that carry visuals, in URDF order: the poses the drawing needs each pass."""
    seen: dict[str, None] = {}
    for shape in hand.doc.visuals if hand.doc is not None else ():
        seen.setdefault(shape.link, None)
    return tuple(seen)


def visual_batches(hand: HandModel) -> list[VisualBatch]:
    """The hand's visuals grouped by mesh: one batch per primitive kind, one per distinct mesh file
    (a finger mesh used by four fingers is one batch of four instances)."""
    links = {name: i for i, name in enumerate(visual_links(hand))}
    rows: dict[object, list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]] = {"sphere": [], "cylinder": [], "box": []}
    meshes: dict[object, UnitMesh | None] = {}
    for shape in hand.doc.visuals if hand.doc is not None else ():
        i, T = links[shape.link], np.asarray(shape.T_link_shape, dtype=float)
        rgb = np.asarray((shape.rgba or DEFAULT_RGB)[:3], dtype=float)
        color = np.clip(np.round(rgb * 255), 0, 255).astype(np.uint8)
        if shape.kind == "sphere":
            rows["sphere"].append((i, T, np.full(3, shape.size[0]), color))
        elif shape.kind == "box":
            rows["box"].append((i, T, np.asarray(shape.size, dtype=float), color))
        elif shape.kind in ("cylinder", "capsule"):
            r, length = shape.size
            rows["cylinder"].append((i, T, np.array([r, r, length]), color))
            if shape.kind == "capsule":
                for end in (-0.5, 0.5):
                    offset = np.eye(4)
                    offset[2, 3] = end * length
                    rows["sphere"].append((i, T @ offset, np.full(3, r), color))
        elif shape.kind == "mesh":
            key = (str(shape.mesh_path), tuple(shape.scale))
            if key not in meshes:
                meshes[key] = _read_visual_mesh(hand, shape)
            if meshes[key] is not None:
                rows.setdefault(key, []).append((i, T, np.ones(3), color))
    return [
        VisualBatch(
            kind if isinstance(kind, str) else "mesh",
            np.array([r[0] for r in rs], dtype=int),
            np.stack([r[1] for r in rs]),
            np.stack([r[2] for r in rs]),
            np.stack([r[3] for r in rs]),
            None if isinstance(kind, str) else meshes[kind],
        )
        for kind, rs in rows.items()
        if rs
    ]


def _read_visual_mesh(hand: HandModel, shape) -> UnitMesh | None:
    try:
        mesh = load_mesh_file(shape.mesh_path, shape.scale)
    except Exception as exc:  # a visual that cannot be read is not drawn; the hand still is
        log.warning("hand %s: visual mesh of %s not drawn: %s", hand.id, shape.link, exc)
        return None
    return UnitMesh(np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.uint32))


DEFAULT_VIEW = np.array([0.55, -0.65, 0.5])  # from the front right, above


def view_direction(points: np.ndarray | None, center: np.ndarray, focus: np.ndarray) -> np.ndarray:
    """Unit vector from the target to the camera.

    Horizontally: perpendicular to the principal axis of the hand's visuals (the row of fingers of a
    flat hand), on the object's side; for a round hand (no clear axis) the default diagonal. Then
    tilted 20 % along the axis and raised, so depth stays readable."""
    horizontal = DEFAULT_VIEW[:2] / np.linalg.norm(DEFAULT_VIEW[:2])
    if points is not None and len(points) >= 3:
        xy = points[:, :2] - points[:, :2].mean(axis=0)
        evals, evecs = np.linalg.eigh(xy.T @ xy)
        if evals[1] > 1.5 * max(evals[0], 1e-12):  # an elongated hand: look across its long axis
            axis = evecs[:, 1]
            across = np.array([-axis[1], axis[0]])
            side = (focus - center)[:2] @ across
            across = across if (side > 1e-3 or (abs(side) <= 1e-3 and across @ horizontal >= 0)) else -across
            tilt = axis if axis @ horizontal >= 0 else -axis
            horizontal = across + 0.2 * tilt
            horizontal /= np.linalg.norm(horizontal)
    direction = np.array([horizontal[0], horizontal[1], 0.75])
    return direction / np.linalg.norm(direction)


def _concatenated(batches: list[VisualBatch]) -> VisualBatch:
    """All batches as one (kind "mixed"), to pose every instance in one matrix product."""
    if not batches:
        return VisualBatch("mixed", np.zeros(0, int), np.zeros((0, 4, 4)), np.zeros((0, 3)), np.zeros((0, 3), np.uint8))
    links, T_link, scales, colors = (
        np.concatenate([getattr(b, f) for b in batches]) for f in ("links", "T_link", "scales", "colors")
    )
    return VisualBatch("mixed", links, T_link, scales, colors)


def highlighted_colors(batch: VisualBatch, links: frozenset[int], joint: frozenset[int] = frozenset()) -> np.ndarray:
    """(n, 3) uint8: the batch's URDF colours, JOINT_RGB for the instances on `joint` (a picked joint's
    child link), PENETRATING_RGB for those on `links` (penetrating wins)."""
    colors = batch.colors.copy()
    colors[np.isin(batch.links, list(joint))] = JOINT_RGB
    colors[np.isin(batch.links, list(links))] = PENETRATING_RGB
    return colors


def instance_poses(link_poses: np.ndarray, batch: VisualBatch) -> tuple[np.ndarray, np.ndarray]:
    """World positions (n, 3) and orientations (n, 4, wxyz) of a batch's instances."""
    T = link_poses[batch.links] @ batch.T_link
    return T[:, :3, 3], wxyz_from_matrices(T[:, :3, :3])


class HandDrawing:
    """The hand in one client's scene: `show_hand` once per hand, `show_pose` once per pass."""

    def __init__(self, client: viser.ClientHandle):
        self._client = client
        self._batches: list[VisualBatch] = []
        self._all = _concatenated([])
        self._nodes: list[viser.BatchedMeshHandle] = []  # one per batch: the solid visuals
        self._ghosts: list[viser.BatchedMeshHandle] = []  # one per batch: the see-through visuals
        self._grid: viser.SceneNodeHandle | None = None
        self._last_poses: np.ndarray | None = None
        self._link_index: dict[str, int] = {}  # visual link name -> index into `visual_links(hand)`
        self._highlighted: frozenset[int] = frozenset()  # links drawn in PENETRATING_RGB
        self._joint_highlighted: frozenset[int] = frozenset()  # links drawn in JOINT_RGB
        self.center = np.zeros(3)  # m, the drawn hand's box centre
        self.size = 0.2  # m, the drawn hand's extent
        self._visible = True
        self._opacity_key: tuple[frozenset[int], str] = (frozenset(), "solid")

    def show_hand(self, hand: HandModel, link_poses: np.ndarray) -> None:
        """Replace the drawn hand by `hand` at `link_poses` ((n_links, 4, 4), `visual_links` order)."""
        self.remove()
        scene = self._client.scene
        scene.add_frame(HAND_ROOT, show_axes=False)
        self._batches = visual_batches(hand)
        self._all = _concatenated(self._batches)
        self._link_index = {name: i for i, name in enumerate(visual_links(hand))}
        self._highlighted = self._joint_highlighted = frozenset()
        for k, batch in enumerate(self._batches):
            positions, wxyzs = instance_poses(link_poses, batch)
            for nodes, opacity in ((self._nodes, None), (self._ghosts, XRAY_OPACITY)):
                nodes.append(
                    scene.add_batched_meshes_simple(
                        f"{HAND_ROOT}/{batch.kind}{k}" + ("_xray" if opacity else ""),
                        batch.geometry.vertices,
                        batch.geometry.faces,
                        batched_wxyzs=wxyzs,
                        batched_positions=positions,
                        batched_scales=batch.scales if opacity is None else np.zeros_like(batch.scales),
                        batched_colors=batch.colors,
                        opacity=opacity,
                        lod="off",
                        visible=self._visible,
                    )
                )
        self._last_poses = None
        self._opacity_key = (frozenset(), "solid")
        self.show_pose(link_poses)
        center, size, bottom = self._bounds(link_poses)
        self.size, self.center = size, center
        self._grid = scene.add_grid(  # a scale reference: 1 cm cells, 10 cm sections, under the hand
            "/grid",
            infinite_grid=True,
            cell_size=0.01,
            section_size=0.1,
            fade_distance=10 * size,
            position=(center[0], center[1], bottom),
        )

    def show_pose(self, link_poses: np.ndarray) -> None:
        """Move the drawn hand to `link_poses`; nothing is sent when the poses did not change."""
        if self._last_poses is not None and np.array_equal(self._last_poses, link_poses):
            return
        self._last_poses = np.array(link_poses, copy=True)
        if self._batches:
            positions, wxyzs = instance_poses(link_poses, self._all)  # every batch in one product
            start = 0
            for batch, node, ghost in zip(self._batches, self._nodes, self._ghosts, strict=True):
                end = start + len(batch.links)
                for n in (node, ghost):
                    set_props(n, batched_positions=positions[start:end], batched_wxyzs=wxyzs[start:end])
                start = end

    def highlight(self, links: Sequence[str], joint_links: Sequence[str] = ()) -> None:
        """Draw these links' visuals in red (penetrating links), `joint_links` in JOINT_RGB (a picked
        joint), every other one in its URDF colour; nothing is sent when the sets are unchanged. Links
        without visuals are ignored."""
        wanted = frozenset(self._link_index[name] for name in links if name in self._link_index)
        joint = frozenset(self._link_index[name] for name in joint_links if name in self._link_index)
        if (wanted, joint) == (self._highlighted, self._joint_highlighted):
            return
        self._highlighted, self._joint_highlighted = wanted, joint
        for batch, node, ghost in zip(self._batches, self._nodes, self._ghosts, strict=True):
            colors = highlighted_colors(batch, wanted, joint)
            set_props(node, batched_colors=colors)
            set_props(ghost, batched_colors=colors)

    @property
    def joint_highlighted(self) -> tuple[int, ...]:
        """Indices (into `visual_links(hand)`) of the links drawn in JOINT_RGB."""
        return tuple(sorted(self._joint_highlighted))

    @property
    def highlighted(self) -> tuple[int, ...]:
        """Indices (into `visual_links(hand)`) of the links drawn red."""
        return tuple(sorted(self._highlighted))

    @property
    def instance_count(self) -> int:
        return sum(len(b.links) for b in self._batches)

    def remove(self) -> None:
        """Remove everything this drawing added."""
        for node in self._nodes + self._ghosts:
            node.remove()
        self._ghosts = []
        self._nodes, self._batches, self._all = [], [], _concatenated([])
        self._link_index, self._highlighted = {}, frozenset()
        if self._grid is not None:
            self._grid.remove()
            self._grid = None

    @property
    def visible(self) -> bool:
        return self._visible and bool(self._nodes) and all(bool(n.visible) for n in self._nodes)

    def set_visible(self, visible: bool) -> None:
        """Show or hide every hand node (the grid stays: it is the scale reference)."""
        self._visible = visible
        for node in self._nodes + self._ghosts:
            node.visible = visible

    def set_see_through(self, links: Sequence[str], xray: str) -> None:
        """Opacity per visual: `links` (those touching the object) see-through in auto mode, every link
        in x-ray mode, none when solid (`layers.link_opacities`); sent only when it changes.

        Each batch is two nodes, a solid one and a see-through one (opacity XRAY_OPACITY); a visual is
        drawn by one of them, scale 0 in the other. Changing a node's opacity instead would make viser
        1.1.1's client build a new material and re-create the instanced mesh, whose first frame Chromium
        reports as GL_INVALID_OPERATION ("Vertex shader input type does not match the type of the bound
        vertex attribute": the uint `instanceIndex` attribute is not bound yet)."""
        wanted = frozenset(self._link_index[name] for name in links if name in self._link_index)
        key = (wanted if xray == "auto" else frozenset(), xray)
        if key == self._opacity_key:
            return
        self._opacity_key = key
        for batch, node, ghost in zip(self._batches, self._nodes, self._ghosts, strict=True):
            ghostly = link_opacities(batch.links, wanted, xray) < 1.0
            set_props(node, batched_scales=np.where(ghostly[:, None], 0.0, batch.scales))
            set_props(ghost, batched_scales=np.where(ghostly[:, None], batch.scales, 0.0))

    @property
    def opacities(self) -> np.ndarray:
        """(n_instances,) the opacity each visual is drawn with now."""
        wanted, xray = self._opacity_key
        return link_opacities(self._all.links, wanted, xray)

    def world_points(self, link_poses: np.ndarray) -> np.ndarray:
        """(8 n, 3) m: the corners of every visual's box at `link_poses` — what framing must keep in view."""
        points = [self._corners(batch, link_poses) for batch in self._batches]
        return np.concatenate(points) if points else np.zeros((0, 3))

    @property
    def link_rows(self) -> dict[str, int]:
        """Visual link name -> its row in the link poses."""
        return dict(self._link_index)

    def link_origins(self, link_poses: np.ndarray) -> dict[str, np.ndarray]:
        """World position (m) of each visual link's frame origin."""
        return {name: np.asarray(link_poses[i][:3, 3], dtype=float) for name, i in self._link_index.items()}

    @staticmethod
    def _corners(batch: VisualBatch, link_poses: np.ndarray) -> np.ndarray:
        v = batch.geometry.vertices
        corners = np.array(np.meshgrid(*zip(v.min(0), v.max(0), strict=True))).reshape(3, -1).T  # (8, 3)
        T = link_poses[batch.links] @ batch.T_link
        local = corners[None] * batch.scales[:, None]  # (n, 8, 3)
        return (np.einsum("nij,nkj->nki", T[:, :3, :3], local) + T[:, None, :3, 3]).reshape(-1, 3)

    def _bounds(self, link_poses: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Center (m), size (m, at least 5 cm) and lowest z (m) of the drawn visuals."""
        points = self.world_points(link_poses)
        if len(points) == 0:
            return np.zeros(3), 0.2, 0.0
        lo, hi = points.min(0), points.max(0)
        if not np.all(np.isfinite(lo)):
            return np.zeros(3), 0.2, 0.0
        return (lo + hi) / 2, max(float(np.max(hi - lo)), 0.05), float(lo[2])


def object_mesh(obj: GraspObject) -> trimesh.Trimesh:
    """The object's surface in its own frame, for drawing (primitives tessellated, meshes as given)."""
    if obj.kind == "mesh":
        assert obj.mesh is not None, "a mesh object carries its mesh"
        return obj.mesh
    if obj.kind == "sphere":
        return trimesh.creation.icosphere(subdivisions=3, radius=obj.size[0])
    if obj.kind == "cylinder":
        return trimesh.creation.cylinder(radius=obj.size[0], height=obj.size[1], sections=48)
    if obj.kind == "capsule":
        return trimesh.creation.capsule(height=obj.size[1], radius=obj.size[0], count=[24, 24])
    return trimesh.creation.box(extents=obj.size)


class ObjectDrawing:
    """The object under a transform gizmo: the user drags the gizmo, the mesh follows in the browser."""

    def __init__(self, client: viser.ClientHandle):
        self._client = client
        self.gizmo: viser.TransformControlsHandle | None = None
        self._mesh: viser.MeshHandle | None = None
        self._shown: object | None = None  # identity of the GraspObject geometry drawn
        self._visible = True
        self.offset = np.zeros(3)  # m, object frame: where the gizmo's centre is on the object

    def ensure_gizmo(self, scale: float) -> viser.TransformControlsHandle:
        """The object's transform gizmo (created once per tab), `scale` m long."""
        if self.gizmo is not None:
            self.gizmo.scale = scale
        else:
            self.gizmo = self._client.scene.add_transform_controls(
                OBJECT_GIZMO,
                scale=scale,
                line_width=1.5,
                depth_test=False,  # drawn over everything (the translucent object would hide it): hence the offset
                opacity=0.7,
            )
        return self.gizmo

    def set_gizmo_shown(self, shown: bool) -> None:
        """Show or hide the gizmo's handles (the object, its child, stays; a hidden gizmo cannot be dragged)."""
        if self.gizmo is not None:
            self.gizmo.disable_axes = self.gizmo.disable_sliders = self.gizmo.disable_rotations = not shown

    @property
    def visible(self) -> bool:
        return self._mesh is not None and bool(self._mesh.visible)

    def set_visible(self, visible: bool) -> None:
        self._visible = visible
        if self._mesh is not None:
            self._mesh.visible = visible

    def world_points(self, obj: GraspObject | None) -> np.ndarray:
        """(8, 3) m: the corners of the object's box in the world (none without an object)."""
        if obj is None:
            return np.zeros((0, 3))
        mesh = object_mesh(obj)
        lo, hi = np.asarray(mesh.bounds, dtype=float)
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(3, -1).T
        T = np.asarray(obj.T_world_object, dtype=float)
        return corners @ T[:3, :3].T + T[:3, 3]

    def show_object(self, obj: GraspObject | None) -> None:
        """Draw `obj`'s surface (rebuilt only when its geometry changes); None hides it."""
        key = None if obj is None else obj.geometry
        if key is self._shown:
            return
        if self._mesh is not None:
            self._mesh.remove()
            self._mesh = None
        self._shown = key
        if obj is None:
            return
        mesh = object_mesh(obj)
        self._mesh = self._client.scene.add_mesh_simple(
            f"{OBJECT_GIZMO}/mesh",
            np.asarray(mesh.vertices, np.float32),
            np.asarray(mesh.faces, np.uint32),
            color=OBJECT_COLOR,
            opacity=OBJECT_OPACITY,
            cast_shadow=False,
            visible=self._visible,
            position=-self.offset,
        )

    def set_pose(self, position, wxyz) -> None:
        """Put the object at a pose (position m, wxyz), e.g. a preset's: the gizmo goes `offset` from it."""
        if self.gizmo is not None:
            q = np.asarray(wxyz, dtype=float)
            self.gizmo.position = np.asarray(position, dtype=float) + matrices_from_wxyz(q[None])[0] @ self.offset
            self.gizmo.wxyz = q

    def gizmo_points(self) -> np.ndarray:
        """(7, 3) m: the gizmo's centre and its arrows' ends, world (none before it exists), to keep in view."""
        if self.gizmo is None:
            return np.zeros((0, 3))
        R = matrices_from_wxyz(np.asarray(self.gizmo.wxyz, dtype=float)[None])[0]
        ends = np.concatenate([np.zeros((1, 3)), float(self.gizmo.scale) * np.concatenate([R.T, -R.T])])
        return np.asarray(self.gizmo.position, dtype=float) + ends

    def pose(self) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
        """The object's pose (position m, wxyz) the gizmo holds it at (None before the gizmo exists)."""
        if self.gizmo is None:
            return None
        q = np.asarray(self.gizmo.wxyz, dtype=float)
        p = np.asarray(self.gizmo.position, dtype=float) - matrices_from_wxyz(q[None])[0] @ self.offset
        return tuple(map(float, p)), tuple(map(float, q))

    def set_offset(self, offset: np.ndarray) -> None:
        """Hold the object `offset` (m, object frame) away from the gizmo's centre, so the gizmo does not
        cover the contacts on the object; the object stays where it is. Its rings turn it about the gizmo."""
        pose = self.pose()
        self.offset = np.asarray(offset, dtype=float)
        if self._mesh is not None:
            self._mesh.position = -self.offset
        if pose is not None:
            self.set_pose(*pose)

    def remove(self) -> None:
        if self._mesh is not None:
            self._mesh.remove()
            self._mesh = None
        self._shown = None
