"""The "View" tab: layers on and off, the see-through hand, names in the scene, framing the camera
(fit and presets), and what a clicked contact carries.

Everything here changes only what this tab draws: no pass of the session runs (the view applies it
itself, `ClientView.apply_layers` / `frame`).
"""

from __future__ import annotations

from collections.abc import Callable

import viser

from app.workbench.camera import PRESETS
from app.workbench.layers import LAYER_TITLES, LAYERS, XRAY_MODES, Layers

HELP = """**Mouse:** drag to orbit, right-drag (or shift-drag) to pan, wheel to zoom.
**Keys:** press **?** for the workbench's shortcuts (layers, see-through, fit, views, undo);
viser's own, with the scene focused: W A S D move, Q E down and up, arrows turn.
**Click a contact marker** to see its forces below."""


class ViewPanel:
    """The View tab's handles; `on_layers(Layers)` and `on_frame(preset)` go to the view."""

    def __init__(
        self,
        gui: viser.GuiApi,
        on_layers: Callable[[Layers], None],
        on_frame: Callable[[str], None],
        on_joint: Callable[[str], None],
    ):
        self._on_layers = on_layers
        self._on_frame = on_frame
        self.fit = gui.add_button("Fit view", hint="hand and object fill the view")
        self.preset = gui.add_button_group("View from", PRESETS)
        self.fit.on_click(lambda _: on_frame("fit"))
        self.preset.on_click(lambda event: on_frame(str(event.target.value)))
        self.xray = gui.add_dropdown(
            "See-through", XRAY_MODES, initial_value="auto", hint="auto: the links touching the object are see-through"
        )
        self.xray.on_update(self._changed)
        self.boxes: dict[str, viser.GuiCheckboxHandle] = {}
        defaults = Layers()
        with gui.add_folder("Layers"):
            for name in LAYERS:
                box = gui.add_checkbox(LAYER_TITLES[name], getattr(defaults, name))
                box.on_update(self._changed)
                self.boxes[name] = box
            self.joint_names = gui.add_checkbox("Joint names", defaults.joint_names)
            self.joint_names.on_update(self._changed)
        self.joint = gui.add_dropdown("Highlight joint", ("none",), hint="drawn in the scene: the joint's child link")
        self.joint.on_update(lambda _: on_joint(str(self.joint.value)))
        self.inspect = gui.add_markdown("*Click a contact marker to inspect it.*")
        with gui.add_folder("Help (?)", expand_by_default=False):
            gui.add_markdown(HELP)

    def press(self, action: str) -> str:
        """Do what a shortcut's `action` (app.workbench.shortcuts) names, through the control it stands for (the
        box changes, its callback redraws); what it did, in words. Unknown actions: ValueError."""
        kind, _, name = action.partition(":")
        if kind == "layer":
            box = self.joint_names if name == "joint_names" else self.boxes.get(name)
            if box is None:
                raise ValueError(f"no layer {name!r}")
            box.value = not box.value  # type: ignore[misc]  # viser's setter (runs the box's callback)
            return f"{box.label}: {'on' if box.value else 'off'}"
        if kind == "xray":
            following = XRAY_MODES[(XRAY_MODES.index(str(self.xray.value)) + 1) % len(XRAY_MODES)]
            self.xray.value = following  # type: ignore[misc]
            return f"see-through: {self.xray.value}"
        if kind == "frame":
            self._on_frame(name)
            return f"view: {name}"
        raise ValueError(f"no view action {action!r}")

    def pick_joint(self, name: str) -> str:
        """Highlight joint `name` through the joint picker, as picking it there does; the same joint again:
        none. What is highlighted now. Not a joint of the hand: ValueError."""
        options = tuple(self.joint.options)
        if name not in options:
            raise ValueError(f"{name[:64]!r} is no joint of this hand")
        self.joint.value = "none" if self.joint.value == name else name  # type: ignore[misc]  # runs on_joint
        return str(self.joint.value)

    def read(self) -> Layers:
        flags = {name: bool(box.value) for name, box in self.boxes.items()}
        return Layers(**flags, joint_names=bool(self.joint_names.value), xray=str(self.xray.value))

    def set_joints(self, names: tuple[str, ...]) -> None:
        self.joint.options = ("none", *names)  # the value goes back to the first option, "none"

    def show_inspect(self, markdown: str) -> None:
        if self.inspect.content != markdown:
            self.inspect.content = markdown

    def _changed(self, _: object) -> None:
        self._on_layers(self.read())
