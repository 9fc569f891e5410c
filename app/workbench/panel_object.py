"""The "Object" tab: pick a preset or a primitive, its size, mass and friction, upload a mesh, reset its pose.

The object's pose is the scene's transform gizmo (drag and rotate it); this tab only puts it back.
Field errors (a negative mass, a size that does not parse) are shown under the fields; the session
keeps the last valid object meanwhile.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import viser

from app.core import defaults
from app.core.errors import HandbenchError
from app.core.hand import HandModel
from app.core.objects import MESH_FORMATS
from app.workbench.guard import Guard
from app.workbench.objects import (
    DEFAULT_DENSITY,
    MESH_UNITS,
    SIZE_HINTS,
    ObjectInputs,
    core_sizes,
    default_inputs,
    document_preset,
    is_upload,
    kind_of,
    load_cases,
    parse_sizes,
    shown_sizes,
)


def size_text(size_mm: tuple[float, ...]) -> str:
    return ", ".join(f"{s:.4g}" for s in size_mm)


def volume_text(volume: float | None) -> str:
    """A mesh's volume for people (cm³), or why it has none."""
    if volume is None:
        return "volume: none (the mesh is not watertight): type its mass"
    return f"volume {volume * 1e6:.3g} cm³ · mass = density × volume"


class ObjectPanel:
    def __init__(self, gui: viser.GuiApi, guard: Guard):
        self._guard = guard
        self._hand: HandModel | None = None
        self.picker = gui.add_dropdown("Object", ("sphere",), initial_value="sphere")
        self.case = gui.add_dropdown(
            "Load case",
            ("-",),
            visible=False,
            hint="the document's load case: sets the Forces tab's margin, gravity",
        )
        self.size = gui.add_text("Size (mm)", "30")
        self.size_hint = gui.add_markdown("")
        self.mass = gui.add_number("Mass (g)", 100.0, step=0.01)
        self.density = gui.add_number(
            "Density (kg/m³)",
            DEFAULT_DENSITY,
            min=1.0,
            step=1.0,
            hint="a mesh's mass is its density times its volume",
            visible=False,
        )
        self.volume_note = gui.add_markdown("")
        self._volumes: dict[str, float] = {}  # m^3, the entries that are watertight meshes
        self.mu = gui.add_number("Friction μ", defaults.MU, step=0.01)
        self.reset_pose = gui.add_button("Reset object pose", hint="back to where the preset holds it")
        formats = ", ".join(f.upper() for f in MESH_FORMATS)
        self.upload = gui.add_upload_button(f"Upload mesh ({formats})", icon=viser.Icon.UPLOAD)
        self.units = gui.add_dropdown("Mesh units", tuple(MESH_UNITS), initial_value="mm")
        self.message = gui.add_markdown("")  # field errors, cleared by the next valid pass
        self.notice = gui.add_markdown("")  # upload / closing problems, until the next attempt
        self.note = gui.add_markdown("")
        self.picker.on_update(self._picked)
        self.case.on_update(self._case_picked)
        for handle in (self.size, self.mass, self.mu):
            handle.on_update(guard.changed)
        self.density.on_update(self._density_changed)
        self.reset_pose.on_click(guard.action("reset_object_pose"))
        self.upload.on_upload(self._uploaded)

    def read(self) -> tuple[ObjectInputs | None, str]:
        """The fields as an `ObjectInputs`, or None and the reason when the size does not parse."""
        with self._guard.lock:
            try:
                shown = parse_sizes(self.size.value)
            except HandbenchError as exc:
                return None, exc.message
            kind = kind_of(self._hand, self.picker.value) if self._hand is not None else ""
            return ObjectInputs(
                self.picker.value,
                core_sizes(kind, shown),
                float(self.mass.value),
                float(self.mu.value),
                self.units.value,
                str(self.case.value) if self.case.visible else "",
            ), ""

    def set_volumes(self, volumes: Mapping[str, float]) -> None:
        with self._guard.lock:
            self._volumes = dict(volumes)

    def show(self, hand: HandModel, choices: tuple[str, ...], inputs: ObjectInputs, note: str = "") -> None:
        """Offer `choices` and fill the fields from `inputs`."""
        with self._guard.muted():
            self._hand = hand
            self.picker.options = choices
            self.picker.value = inputs.choice  # type: ignore[misc]
            self._fill(inputs)

    def show_message(self, message: str, *, sticky: bool = False) -> None:
        with self._guard.lock:
            (self.notice if sticky else self.message).content = f"**⚠ {message}**" if message else ""

    def _fill(self, inputs: ObjectInputs) -> None:
        kind = kind_of(self._hand, inputs.choice) if self._hand is not None else ""
        self.size.value = size_text(shown_sizes(kind, inputs.size_mm))  # type: ignore[misc]  # viser's setter
        hint = SIZE_HINTS.get(kind)
        self.size.disabled = not inputs.size_mm
        self.size_hint.content = f"size: {hint} (mm)" if hint and inputs.size_mm else ""
        volume = self._volumes.get(inputs.choice)
        self.density.visible = volume is not None
        self.mass.disabled = volume is not None  # a mesh's mass follows its density
        if volume is not None:
            self.density.value = round(inputs.mass_g * 1e-3 / volume, 1)  # type: ignore[misc]
        self.volume_note.content = volume_text(volume) if kind == "mesh" else ""
        self.mass.value = round(inputs.mass_g, 4)  # type: ignore[misc]
        self.mu.value = round(inputs.mu, 4) if math.isfinite(inputs.mu) else defaults.MU  # type: ignore[misc]
        self._fill_case(inputs.choice, inputs.case)

    def _fill_case(self, choice: str, case: str) -> None:
        """The load-case choice of a document entry with several (hidden otherwise), and the preset's note."""
        cases = load_cases(self._hand, choice) if self._hand is not None else ()
        self.case.visible = len(cases) > 1
        if cases:
            self.case.options = cases
            self.case.value = case if case in cases else cases[0]  # type: ignore[misc]
        p = document_preset(self._hand, choice, str(self.case.value)) if self._hand is not None else None
        self.note.content = f"*{p.note}*" if p is not None and p.note else ""

    def _density_changed(self, _: object) -> None:
        """A mesh's density: its mass is density × volume (then the pass uses it)."""
        with self._guard.lock:
            if self._guard.is_muted():
                return
            volume = self._volumes.get(self.picker.value)
            if volume is None:
                return
            with self._guard.muted():
                self.mass.value = round(float(self.density.value) * volume * 1e3, 4)  # type: ignore[misc]
        self._guard.changed()

    def _picked(self, _: object) -> None:
        """A new choice: its own size, mass and friction, and (through the session) its preset pose."""
        with self._guard.lock:
            if self._hand is None or self._guard.is_muted():
                return
            with self._guard.muted():
                inputs = default_inputs(self._hand, self.picker.value)
                volume = self._volumes.get(inputs.choice)
                if volume is not None and is_upload(inputs.choice):
                    inputs = replace(inputs, mass_g=DEFAULT_DENSITY * volume * 1e3)
                self._fill(inputs)
        self._guard.act("object_picked")

    def _case_picked(self, _: object) -> None:
        """Another load case of the document's object: its note, and (through the session) its margin and gravity."""
        with self._guard.lock:
            if self._hand is None or self._guard.is_muted():
                return
            with self._guard.muted():
                self._fill_case(str(self.picker.value), str(self.case.value))
        self._guard.act("load_case_picked")

    def _uploaded(self, event: viser.GuiEvent) -> None:
        upload = event.target.value
        self._guard.act("upload", (upload.name, bytes(upload.content), self.units.value))
