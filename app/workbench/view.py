"""`ClientView`: one viser client (browser tab) as a `SessionView` — its panels plus its drawing."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import viser

from app.core.analyses import margin_class_index
from app.core.defaults import mu_for
from app.core.hand import HandModel
from app.core.plan import GraspPlan
from app.workbench.contract import HandSetup, PlanSettings, SceneState, SessionInputs, SessionResult
from app.workbench.drawing import HandDrawing, ObjectDrawing
from app.workbench.objects import LoadCase, ObjectInputs
from app.workbench.overlay import (
    ContactArrays,
    ContactOverlay,
    Drawn,
    arrow_points,
    auto_newtons_per_cm,
    cone_instances,
    penetration_instances,
    point_instances,
    scale_from_newtons_per_cm,
)
from app.workbench.panels import Panels, plan_line, quality_line

CONE_HEIGHT_RANGE = (0.01, 0.025)  # m


DEFAULT_LENGTH = 0.03  # m, the object size assumed without an object


def cone_height(length: float) -> float:
    """Cones 60 % as tall as the object's size (`length`, m), within 10 .. 25 mm."""
    return float(np.clip(0.6 * length, *CONE_HEIGHT_RANGE))


def arrow_cm(length: float) -> float:
    """How long (cm) the automatic scale draws the largest force: 80 % of the object's size (`length`,
    m), 1.5 .. 4 cm."""
    return float(np.clip(80.0 * length, 1.5, 4.0))


def status_detail(result: SessionResult) -> str:
    """The plan lines, and what is wrong with the object's fields (the last valid object is used meanwhile)."""
    lines = [plan_line(result.plan, live=result.settings.live, error=result.plan_error)]
    if result.object_error:
        lines.append(f"⚠ object: {result.object_error}")
    return "  \n".join(lines)


class ClientView:
    """Glue between a `Session` and the tab's own GUI (`client.gui`) and scene (`client.scene`)."""

    def __init__(
        self, client: viser.ClientHandle, hand_ids: Sequence[str], initial_hand_id: str, *, uploads: bool = True
    ):
        self.client = client
        self.panels = Panels(client.gui, hand_ids, initial_hand_id, session_id=client.client_id, uploads=uploads)
        self.drawing = HandDrawing(client)
        self.object = ObjectDrawing(client)
        self.overlay = ContactOverlay(client.scene)
        self._length: tuple[object, float] = (None, DEFAULT_LENGTH)  # (object geometry, its size in m)

    def bind(self, on_change: Callable[[], None], on_action: Callable[[str, Any], None]) -> None:
        self.panels.guard.bind(on_change, on_action)

    def read_inputs(self) -> SessionInputs:
        panels = self.panels
        with panels.guard.lock:
            obj, error = panels.object.read()
            gizmo = self.object.gizmo
            pose = None if gizmo is None else (tuple(gizmo.position), tuple(gizmo.wxyz))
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

    def show_hand(self, hand: HandModel, setup: HandSetup) -> None:
        self.panels.show_hand(hand, setup.q)
        self.panels.object.set_volumes(setup.object_volumes)
        self.panels.object.show(hand, setup.object_choices, setup.object_inputs, setup.object_note)
        self.overlay.remove()
        self.drawing.show_hand(hand, setup.link_poses, np.asarray(setup.object_pose[0], dtype=float))
        gizmo_was = self.object.gizmo
        gizmo = self.object.ensure_gizmo(float(np.clip(0.18 * self.drawing.size, 0.025, 0.05)))
        if gizmo is not gizmo_was:
            gizmo.on_update(self.panels.guard.changed)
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
        with self.client.atomic(), self.panels.batch():  # the pose, forces and status arrive in one frame
            self.drawing.show_pose(result.link_poses)
            plan = result.plan
            self.drawing.highlight([] if plan is None else [d.link for d in plan.penetrations])
            self._show_object(result)
            drawn, newtons_per_cm = self._show_forces(hand, result)
            self.panels.show_status(hand, status_detail(result))
            self.panels.forces.show_scale(newtons_per_cm, auto=not result.settings.newtons_per_cm)
            self.panels.show_quality(quality_line(result.plan))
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
            )

    def _show_object(self, result: SessionResult) -> None:
        self.object.show_object(result.obj)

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
        cones = cone_instances(contacts, mu, margin, classes, height=cone_height(length))
        newtons_per_cm = result.settings.newtons_per_cm or auto_newtons_per_cm(f.f_world, arrow_cm(length))
        arrows = arrow_points(contacts, f.f_world, scale_from_newtons_per_cm(newtons_per_cm))
        markers = penetration_instances(plan.penetrations)
        drawn = self.overlay.show(point_instances(contacts), cones, arrows, newtons_per_cm, markers)
        self.panels.show_torques(hand, f.joint_names, f.torque_utilisation)
        return drawn, newtons_per_cm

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
