"""The "Object" tab: pick a preset or a primitive, its size, mass and friction, upload a mesh, reset its pose.

The object's pose is the scene's transform gizmo (drag and rotate it); this tab only puts it back.
Field errors (a negative mass, a size that does not parse) are shown under the fields; the session
keeps the last valid object meanwhile.
"""

from __future__ import annotations

import math

import viser

from app.core import defaults
from app.core.errors import HandbenchError
from app.core.hand import HandModel
from app.core.objects import MESH_FORMATS
from app.workbench.guard import Guard
from app.workbench.objects import MESH_UNITS, SIZE_HINTS, ObjectInputs, default_inputs, kind_of, parse_sizes


def size_text(size_mm: tuple[float, ...]) -> str:
    return ", ".join(f"{s:.4g}" for s in size_mm)


class ObjectPanel:
    def __init__(self, gui: viser.GuiApi, guard: Guard):
        self._guard = guard
        self._hand: HandModel | None = None
        self.picker = gui.add_dropdown("Object", ("sphere",), initial_value="sphere")
        self.size = gui.add_text("Size (mm)", "30")
        self.size_hint = gui.add_markdown("")
        self.mass = gui.add_number("Mass (g)", 100.0, step=0.01)
        self.mu = gui.add_number("Friction μ", defaults.MU, step=0.01)
        self.reset_pose = gui.add_button("Reset object pose", hint="back to where the preset holds it")
        formats = ", ".join(f.upper() for f in MESH_FORMATS)
        self.upload = gui.add_upload_button(f"Upload mesh ({formats})", icon=viser.Icon.UPLOAD)
        self.units = gui.add_dropdown("Mesh units", tuple(MESH_UNITS), initial_value="mm")
        self.message = gui.add_markdown("")  # field errors, cleared by the next valid pass
        self.notice = gui.add_markdown("")  # upload / closing problems, until the next attempt
        self.note = gui.add_markdown("")
        self.picker.on_update(self._picked)
        for handle in (self.size, self.mass, self.mu):
            handle.on_update(guard.changed)
        self.reset_pose.on_click(guard.action("reset_object_pose"))
        self.upload.on_upload(self._uploaded)

    def read(self) -> tuple[ObjectInputs | None, str]:
        """The fields as an `ObjectInputs`, or None and the reason when the size does not parse."""
        with self._guard.lock:
            try:
                sizes = parse_sizes(self.size.value)
            except HandbenchError as exc:
                return None, exc.message
            return ObjectInputs(
                self.picker.value, sizes, float(self.mass.value), float(self.mu.value), self.units.value
            ), ""

    def show(self, hand: HandModel, choices: tuple[str, ...], inputs: ObjectInputs, note: str = "") -> None:
        """Offer `choices` and fill the fields from `inputs`."""
        with self._guard.muted():
            self._hand = hand
            self.picker.options = choices
            self.picker.value = inputs.choice  # type: ignore[misc]
            self._fill(inputs)
            self.note.content = f"*{note}*" if note else ""

    def show_message(self, message: str, *, sticky: bool = False) -> None:
        with self._guard.lock:
            (self.notice if sticky else self.message).content = f"**⚠ {message}**" if message else ""

    def _fill(self, inputs: ObjectInputs) -> None:
        self.size.value = size_text(inputs.size_mm)  # type: ignore[misc]  # viser's setter
        hint = SIZE_HINTS.get(kind_of(self._hand, inputs.choice)) if self._hand is not None else None
        self.size.disabled = not inputs.size_mm
        self.size_hint.content = f"size: {hint} (mm)" if hint and inputs.size_mm else ""
        self.mass.value = round(inputs.mass_g, 4)  # type: ignore[misc]
        self.mu.value = round(inputs.mu, 4) if math.isfinite(inputs.mu) else defaults.MU  # type: ignore[misc]

    def _picked(self, _: object) -> None:
        """A new choice: its own size, mass and friction, and (through the session) its preset pose."""
        with self._guard.lock:
            if self._hand is None or self._guard.is_muted():
                return
            with self._guard.muted():
                self._fill(default_inputs(self._hand, self.picker.value))
        self._guard.act("object_picked")

    def _uploaded(self, event: viser.GuiEvent) -> None:
        upload = event.target.value
        self._guard.act("upload", (upload.name, bytes(upload.content), self.units.value))
