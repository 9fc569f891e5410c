"""`ClientView`: one viser client (browser tab) as a `SessionView` — its panels plus its drawing."""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import viser

from app.core.analyses import margin_class_index
from app.core.defaults import mu_for
from app.core.hand import HandModel
from app.core.joint_loads import Pin
from app.core.objects import GraspObject
from app.core.plan import GraspPlan
from app.workbench.camera import CameraShot, fit_view, preset_direction
from app.workbench.contact_card import contact_card
from app.workbench.contract import HandSetup, PlanSettings, SceneState, SessionInputs, SessionResult
from app.workbench.design_study import DesignInputs, DesignRun
from app.workbench.drawing import HandDrawing, ObjectDrawing, view_direction
from app.workbench.layers import Layers, arrow_scale, cone_height, marker_radius
from app.workbench.names import SceneNames
from app.workbench.objects import LoadCase, ObjectInputs
from app.workbench.overlay import (
    ContactArrays,
    ContactOverlay,
    Drawn,
    arrow_points,
    cone_instances,
    penetration_instances,
    point_instances,
    scale_from_newtons_per_cm,
)
from app.workbench.panel_grasps import GraspRow, GraspSearchInputs
from app.workbench.panel_view import ViewPanel
from app.workbench.panels import Panels, plan_line, quality_line
from app.workbench.sim_view import SimulationView
from app.workbench.simulation import SimInputs, SimRun
from app.workbench.sites import SensorSites

DEFAULT_LENGTH = 0.03  # m, the object size assumed without an object
RENDER_TIMEOUT_S = 30.0  # s: a software-rendered (SwiftShader) tab takes seconds


def png_bytes(image: np.ndarray) -> bytes:
    """An (H, W, 3 or 4) uint8 image as PNG bytes (imageio: viser's own encoder dependency)."""
    import imageio.v3 as iio

    return bytes(iio.imwrite("<bytes>", np.ascontiguousarray(image), extension=".png"))


def gizmo_offset(obj: GraspObject, hand_center: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Where the gizmo sits on the object (m, object frame): just outside its box, on the side away
    from the hand (straight up when the object is at the hand's centre), so it covers no contact."""
    T = np.asarray(obj.T_world_object, dtype=float)
    away = T[:3, 3] - np.asarray(hand_center, dtype=float)
    away = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-6 else np.array([0.0, 0.0, 1.0])
    reach = float(np.max((np.asarray(corners) - T[:3, 3]) @ away)) if len(corners) else 0.0
    return T[:3, :3].T @ (away * 1.15 * max(reach, 0.005))


def status_detail(result: SessionResult) -> str:
    """The plan lines, and what is wrong with the object's fields (the last valid object is used meanwhile)."""
    lines = [plan_line(result.plan, live=result.settings.live, error=result.plan_error)]
    if result.object_error:
        lines.append(f"⚠ object: {result.object_error}")
    return "  \n".join(lines)


class ClientView:
    """Glue between a `Session` and the tab's own GUI (`client.gui`) and scene (`client.scene`)."""

    def __init__(
        self,
        client: viser.ClientHandle,
        hand_ids: Sequence[str],
        initial_hand_id: str,
        *,
        uploads: bool = True,
        pixel_ratio: float = 1.0,
    ):
        self.client = client
        self.pixel_ratio = pixel_ratio  # the browser's devicePixelRatio (app.workbench.tabkey): CSS px -> canvas px
        self.panels = Panels(client.gui, hand_ids, initial_hand_id, session_id=client.client_id, uploads=uploads)
        self.drawing = HandDrawing(client)
        self.object = ObjectDrawing(client)
        self.overlay = ContactOverlay(client.scene)
        self.names = SceneNames(client.scene)
        self.sites = SensorSites(client.scene)
        self._length: tuple[object, float] = (None, DEFAULT_LENGTH)  # (object geometry, its size in m)
        self.layers = Layers()
        self._lock = threading.RLock()  # the View tab's callbacks and the session's drawing
        self._hand: HandModel | None = None
        self._result: SessionResult | None = None
        self._fit_for: object = None  # (hand, object geometry) the camera was last fitted to
        self._offset_for: object = None  # (hand id, object geometry) the gizmo offset was placed for
        self._fit_assumed = False  # fitted before the browser reported its canvas
        self._preset = "isometric"
        self._framed: np.ndarray = np.zeros((0, 3))  # the points the last fit kept in view
        self.inspected: int | None = None
        self.joint_highlight: str = "none"
        with self.panels.tabs.add_tab("View", viser.Icon.EYE):
            self.view_panel = ViewPanel(client.gui, self.apply_layers, self.frame, self.highlight_joint)
        self.overlay.on_click_point = self.inspect_contact
        self.simulation = SimulationView(self)  # the Simulate tab's runs and their playback
        client.camera.on_update(self._camera_reported)

    def bind(self, on_change: Callable[[], None], on_action: Callable[[str, Any], None]) -> None:
        self.panels.guard.bind(on_change, on_action)

    def read_inputs(self) -> SessionInputs:
        self.simulation.playback.leave()  # a pass is coming: the gizmo back at the live pose first
        panels = self.panels
        with panels.guard.lock:
            obj, error = panels.object.read()
            pose = self.object.pose()
            return SessionInputs(
                hand_id=panels.hand.picker.value,
                q=panels.hand.read_q(),
                obj=obj,
                object_pose=pose,
                settings=PlanSettings(**panels.forces.read()),
                input_error=error,
            )

    def read_plot_inputs(self) -> tuple[str, tuple[float, ...] | None]:
        return self.panels.plots.read()

    def read_grasp_inputs(self) -> GraspSearchInputs:
        return self.panels.grasps.read()

    def show_grasps(self, rows: Sequence[GraspRow], selected: int | None, message: str) -> None:
        self.panels.grasps.show_list(rows, selected, message)

    def show_grasp_progress(self, fraction: float | None) -> None:
        self.panels.grasps.show_running(fraction)

    def read_design_inputs(self) -> DesignInputs:
        return self.panels.design.read()

    def show_design(self, run: DesignRun | None, picked: int | None, message: str) -> None:
        self.panels.design.show_run(run, picked)
        self.panels.design.show_message(message)

    def show_design_progress(self, fraction: float | None) -> None:
        self.panels.design.show_running(fraction)

    def read_sim_inputs(self) -> SimInputs:
        return self.panels.simulate.read()

    def show_simulation(self, run: SimRun | None, message: str) -> None:
        self.simulation.show(run, message)

    def show_hand(self, hand: HandModel, setup: HandSetup) -> None:
        self.simulation.forget()
        self.panels.show_hand(hand, setup.q)
        self.panels.object.set_volumes(setup.object_volumes)
        self.panels.object.show(hand, setup.object_choices, setup.object_inputs, setup.object_note)
        with self._lock:
            self.overlay.remove()
            self.drawing.show_hand(hand, setup.link_poses)
            self.drawing.set_visible(self.layers.hand)
            origins = self.drawing.link_origins(setup.link_poses)
            self.names.show(hand, origins, self.drawing.center, self.drawing.size)
            self.sites.show(hand, self.drawing.link_rows, setup.link_poses)
            self._hand, self._result, self._fit_for = hand, None, None
            self.view_panel.set_joints(tuple(j.name for j in hand.joints))
            self.view_panel.show_inspect("*Click a contact marker to inspect it.*")
            gizmo_was = self.object.gizmo
            gizmo = self.object.ensure_gizmo(float(np.clip(0.12 * self.drawing.size, 0.015, 0.035)))
            if gizmo is not gizmo_was:
                gizmo.on_update(self.panels.guard.changed)
            self.object.set_gizmo_shown(self.layers.gizmo)
            self.object.set_pose(*setup.object_pose)
        if setup.load is not None:
            self.set_load_case(setup.load)

    def set_hand_ids(self, hand_ids: list[str]) -> None:
        self.panels.hand.set_hand_ids(hand_ids)

    def select_hand(self, hand_id: str) -> None:
        self.panels.hand.select(hand_id)

    def show_hand_preview(self, preview: dict | None) -> None:
        if preview is None:
            self.panels.hand.preview.close()
        else:
            self.panels.hand.preview.show(preview)

    def set_joints(self, hand: HandModel, q: np.ndarray) -> None:
        self.panels.hand.set_q(hand, q)

    def set_object(
        self,
        hand: HandModel,
        choices: tuple[str, ...] | None,
        inputs: ObjectInputs | None,
        pose: tuple[tuple[float, ...], tuple[float, ...]] | None,
    ) -> None:
        if choices is not None and inputs is not None:
            self.panels.object.show(hand, choices, inputs)
        if pose is not None:
            with self.panels.guard.muted():
                self.object.set_pose(*pose)

    def set_volumes(self, volumes: Mapping[str, float]) -> None:
        self.panels.object.set_volumes(volumes)

    def set_load_case(self, load: LoadCase) -> None:
        self.panels.forces.set_load_case(load.margin, load.gravity)

    def show_result(self, session_id: int, hand: HandModel, result: SessionResult) -> Drawn:
        self.simulation.playback.leave(redraw=False)  # drawn here
        with self._lock, self.client.atomic(), self.panels.batch():  # pose, forces and status in one frame
            self.drawing.show_pose(result.link_poses)
            self.names.move(self.drawing.link_origins(result.link_poses))
            self.sites.move(result.link_poses)
            self._hand, self._result = hand, result
            self._highlight()
            self._show_object(result)
            drawn, newtons_per_cm = self._show_forces(hand, result)
            if self._fit_for != (hand.id, None if result.obj is None else result.obj.geometry):
                self.frame("fit")  # a new hand or object: frame them
            self.panels.show_status(hand, status_detail(result))
            forces = result.plan is not None and result.plan.forces is not None
            self.panels.forces.show_scale(newtons_per_cm, auto=not result.settings.newtons_per_cm, forces=forces)
            self.panels.show_quality(quality_line(result.plan))
            self.panels.design.show_forces(hand, result.plan)
        return drawn

    def show_quality(self, plan: GraspPlan) -> None:
        self.panels.show_quality(quality_line(plan))

    def show_error(self, session_id: int, message: str, hand: HandModel | None) -> None:
        if hand is not None:
            self.panels.hand.select(hand.id)
        self.panels.show_status(hand, f"✗ **error:** {message}")

    def show_message(self, where: str, message: str) -> None:
        if where == "plots":
            self.panels.plots.show_message(message)
        elif where == "scene":
            self.panels.scene.show_message(message)
        elif where == "hand":
            self.panels.hand.show_message(message)
        elif where == "hand_preview":
            self.panels.hand.preview.show_message(message)
        else:
            self.panels.object.show_message(message, sticky=where != "fields")

    def show_progress(self, label: str, slot: str = "job") -> None:
        self.panels.show_progress(label, slot)

    def show_plot(self, key: str, figure: Any) -> None:
        if key == "utilisation":
            self.panels.forces.show_chart(figure)
        else:
            self.panels.plots.show_plot(key, figure)

    def set_settings(self, settings: PlanSettings) -> None:
        self.panels.forces.set_settings(settings)

    def show_history(self, undo: int, redo: int) -> None:
        self.panels.scene.show_history(undo, redo)

    def show_link(self, path: str) -> None:
        self.panels.scene.show_link(path)

    def send_file(self, name: str, data: bytes) -> None:
        self.client.send_file_download(name, data, save_immediately=True)

    def render_png(self) -> bytes:
        camera = self.client.camera
        width, height = max(int(camera.image_width), 64), max(int(camera.image_height), 64)
        image = self.client.get_render(height, width, transport_format="png", timeout=RENDER_TIMEOUT_S)
        return png_bytes(image)

    def scene_state(self) -> SceneState | None:
        camera, gizmo = self.client.camera, self.object.gizmo
        with self.panels.guard.lock:
            if gizmo is None or camera.update_timestamp == 0.0 or camera.image_width <= 0:  # no camera yet
                return None
            cx, cy, cz = map(float, camera.position)
            cw, cqx, cqy, cqz = map(float, camera.wxyz)
            gx, gy, gz = map(float, gizmo.position)
            gw, gqx, gqy, gqz = map(float, gizmo.wxyz)
            return SceneState(
                (cx, cy, cz),
                (cw, cqx, cqy, cqz),
                float(camera.fov),
                (int(camera.image_width), int(camera.image_height)),
                (gx, gy, gz),
                (gw, gqx, gqy, gqz),
                float(gizmo.scale),
                tuple(map(float, -self.object.offset)),  # type: ignore[arg-type]
                self._visible(),
                self.layers.xray,
                int(np.sum(self.drawing.opacities < 1.0)),
                self.names.finger_names if self.names.fingers_shown else (),
                self.joint_highlight,
                str(self.view_panel.inspect.content),
                self._markers(),
                tuple((float(p[0]), float(p[1]), float(p[2])) for p in self._framed),
                self.simulation.state(),
            )

    def _show_object(self, result: SessionResult) -> None:
        obj = result.obj
        key = None if obj is None else (self._hand.id if self._hand else None, obj.geometry)
        if obj is not None and key != self._offset_for:
            self._offset_for = key
            self.object.set_offset(gizmo_offset(obj, self.drawing.center, self.object.world_points(obj)))
        self.object.show_object(obj)

    def _show_forces(self, hand: HandModel, result: SessionResult) -> tuple[Drawn, float | None]:
        plan = result.plan
        if plan is None or plan.forces is None or result.request is None:
            self.panels.show_torques(hand)
            return self.overlay.clear(), None
        f, margin = plan.forces, float(result.request.margin)
        mu = mu_for(result.request.mu, result.obj.mu if result.obj else None)
        length = self._object_length(result)
        contacts = ContactArrays.of(plan.contacts)
        classes = margin_class_index(f.f_contact, mu)
        size = self.drawing.size
        cones = cone_instances(contacts, mu, margin, classes, height=cone_height(length, size))
        newtons_per_cm = result.settings.newtons_per_cm or arrow_scale(f.f_world, size)
        scale = 0.0 if newtons_per_cm is None else scale_from_newtons_per_cm(newtons_per_cm)
        arrows = arrow_points(contacts, f.f_world, scale) if scale > 0 else np.zeros((0, 2, 3))
        markers = penetration_instances(plan.penetrations)
        points = point_instances(contacts, radius=marker_radius(size))
        drawn = self.overlay.show(points, cones, arrows, newtons_per_cm, markers)
        self.panels.show_torques(hand, f.joint_names, f.torque_utilisation)
        return drawn, newtons_per_cm

    def read_pin(self) -> Pin | None:
        return self.panels.forces.read_pin()

    def show_pins(self, content: str) -> None:
        self.panels.forces.show_pins(content)

    # ---- the View tab ---------------------------------------------------------------------------
    def apply_layers(self, layers: Layers) -> None:
        """Draw what `layers` asks for (a View tab change; no pass runs)."""
        with self._lock:
            self.layers = layers
            self.drawing.set_visible(layers.hand)
            self.object.set_visible(layers.object)
            self.object.set_gizmo_shown(layers.gizmo)
            self.overlay.set_shown(points=layers.contacts, cones=layers.cones, arrows=layers.arrows)
            origins = self.drawing.link_origins(self._result.link_poses) if self._result is not None else None
            self.names.set_shown(layers.labels, layers.joint_names, origins)
            self.sites.set_shown(layers.sensors, None if self._result is None else self._result.link_poses)
            self._see_through()

    def press(self, action: str) -> str:
        """A keyboard shortcut's action (app.workbench.shortcuts): the View tab's controls, or the Scene tab's
        undo / redo as their buttons do it. What it did, in words."""
        if action in ("undo", "redo"):
            self.panels.guard.act(action)
            return action
        return self.view_panel.press(action)

    def pick_joint(self, name: str) -> str:
        """A torque bar clicked: joint `name` highlighted (again: none), as the View tab's picker does it."""
        return self.view_panel.pick_joint(name)

    def frame(self, preset: str) -> None:
        """Fit the camera to the hand and the object, from `preset` (camera.PRESETS) or, for "fit",
        from the last preset; the panel's side of the canvas is left free."""
        with self._lock:
            result = self._result
            if result is None or len(result.link_poses) == 0:
                return
            if preset != "fit":
                self._preset = preset
            hand_points = self.drawing.world_points(result.link_poses)
            points = np.concatenate([hand_points, self.object.world_points(result.obj), self.object.gizmo_points()])
            if len(points) == 0:
                return
            center = self.drawing.center
            focus = np.asarray(result.obj.T_world_object[:3, 3]) if result.obj is not None else center
            isometric = view_direction(hand_points, center, focus)
            direction = preset_direction(self._preset, center, focus, isometric)
            shot, assumed = self._shot()
            pose = fit_view(points, direction, shot)
            self._framed = points
            camera = self.client.camera
            camera.up_direction = tuple(pose.up)
            camera.position = tuple(pose.position)
            camera.look_at = tuple(pose.look_at)  # after position: setting position drags look_at along
            self._fit_for = (self._hand.id if self._hand else None, None if result.obj is None else result.obj.geometry)
            self._fit_assumed = assumed

    def highlight_joint(self, name: str) -> None:
        """Draw joint `name`'s child link in the highlight colour ("none": no joint)."""
        with self._lock:
            self.joint_highlight = name
            self._highlight()

    def inspect_contact(self, index: int) -> None:
        """Show contact `index` of the plan on screen in the View tab."""
        with self._lock:
            result = self._result
            plan = None if result is None else result.plan
            if plan is None or plan.forces is None or result is None or index >= len(plan.contacts):
                return
            mu = mu_for(result.request.mu if result.request else None, result.obj.mu if result.obj else None)
            f = plan.forces
            text = contact_card(index, plan.contacts[index], f.f_contact, f.cone_margin, mu)
            self.view_panel.show_inspect(text)
            self.inspected = index

    def _visible(self) -> dict[str, bool]:
        """Layer -> whether its nodes are drawn now, read from the nodes themselves."""
        nodes = self.overlay.visible()
        gizmo = self.object.gizmo
        return {
            "hand": self.drawing.visible,
            "object": self.object.visible,
            "contacts": nodes.get("points", False),
            "arrows": nodes.get("arrows", False),
            "cones": nodes.get("cones", False),
            "gizmo": gizmo is not None and not bool(gizmo.disable_axes),
            "labels": self.names.fingers_shown and bool(self.names.finger_names),
            "joint_names": self.names.joints_shown,
            "sensors": self.sites.visible,
        }

    def _markers(self) -> tuple[tuple[float, float, float], ...]:
        plan = None if self._result is None else self._result.plan
        if plan is None or plan.forces is None or not self.layers.contacts:
            return ()
        return tuple((float(c.p_world[0]), float(c.p_world[1]), float(c.p_world[2])) for c in plan.contacts)

    def _shot(self) -> tuple[CameraShot, bool]:
        """The camera's field of view and canvas as the browser reported them (defaults before it has)."""
        camera = self.client.camera
        try:
            width, height = int(camera.image_width), int(camera.image_height)
            fov = float(camera.fov)
        except AssertionError:  # viser asserts the browser reported the camera first
            return CameraShot(), True
        if width <= 0 or height <= 0:
            return CameraShot(), True
        return CameraShot.on_canvas(fov, (width, height), self.pixel_ratio), False

    def _camera_reported(self, _: object) -> None:
        """The browser's first camera report: refit if the fit used an assumed canvas."""
        if self._fit_assumed:
            self._fit_assumed = False
            self.frame("fit")

    def _highlight(self) -> None:
        plan = None if self._result is None else self._result.plan
        red = [] if plan is None else [d.link for d in plan.penetrations]
        joint = []
        if self._hand is not None and self._hand.doc is not None and self.joint_highlight != "none":
            joint = [j.child for j in self._hand.doc.joints if j.name == self.joint_highlight]
        self.drawing.highlight(red, joint)
        self._see_through()

    def _see_through(self) -> None:
        """Links in contact go see-through (auto mode), except penetrating ones: their red is the message."""
        plan = None if self._result is None else self._result.plan
        red = set() if plan is None else {d.link for d in plan.penetrations}
        touching = [] if plan is None else [c.link for c in plan.contacts if c.link and c.link not in red]
        self.drawing.set_see_through(touching, self.layers.xray)

    def _object_length(self, result: SessionResult) -> float:
        """The object's characteristic length (m), computed once per object geometry (a mesh's costs a
        pass over its vertices; a drag only moves the object)."""
        if result.obj is None:
            return DEFAULT_LENGTH
        key, length = self._length
        if key is not result.obj.geometry:
            length = float(result.obj.characteristic_length)
            self._length = (result.obj.geometry, length)
        return length
