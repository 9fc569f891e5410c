"""Keyboard shortcuts of the workbench (issue 13, "Layers ... keyboard shortcuts ... listed under `?`").

viser 1.1 sends Python no key events, so the page's own script (`app.workbench.page`) listens for keys outside
form fields and POSTs each shortcut key to `/api/v1/workbench/tabs/<tab key>/keys` (`app.workbench.routes`);
the server finds the tab's session by its key and does what the matching control does — the View tab's boxes
and buttons, the Scene tab's undo and redo — by setting that control, so the panel shows the change too. `?`
shows this list in the page (built from `SHORTCUTS`, the one source). viser's own camera keys (W A S D, Q E,
the arrows) are left alone.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Shortcut:
    key: str  # KeyboardEvent.key as the page sends it; "ctrl+" in front when Ctrl (or ⌘) is held
    label: str  # what it does, as `?` lists it
    action: str  # layer:<name> | xray | frame:<preset or fit> | undo | redo


SHORTCUTS: tuple[Shortcut, ...] = (
    Shortcut("c", "contacts on / off", "layer:contacts"),
    Shortcut("v", "force arrows (vectors) on / off", "layer:arrows"),
    Shortcut("o", "friction cones on / off", "layer:cones"),
    Shortcut("h", "hand meshes on / off", "layer:hand"),
    Shortcut("b", "object (body) on / off", "layer:object"),
    Shortcut("g", "gizmo on / off", "layer:gizmo"),
    Shortcut("l", "finger labels on / off", "layer:labels"),
    Shortcut("n", "joint names on / off", "layer:joint_names"),
    Shortcut("p", "sensor pads on / off", "layer:sensors"),
    Shortcut("x", "see-through: auto → solid → x-ray", "xray"),
    Shortcut("f", "fit the view", "frame:fit"),
    Shortcut("1", "view from: isometric", "frame:isometric"),
    Shortcut("2", "view from: palm", "frame:palm"),
    Shortcut("3", "view from: side", "frame:side"),
    Shortcut("4", "view from: top", "frame:top"),
    Shortcut("ctrl+z", "undo", "undo"),
    Shortcut("ctrl+y", "redo", "redo"),
)
BY_KEY = {s.key: s for s in SHORTCUTS}


def find(key: str) -> Shortcut | None:
    """The shortcut of `key` (case-insensitive for letters), or None."""
    return BY_KEY.get(key.lower())
