"""The "Scene" tab: undo / redo, save and load a scene file, a link that reopens the scene, exports.

What the buttons do is in `app.workbench.actions.scene`; this tab only shows their state (how many steps
can be undone), the share link, and what went wrong (a bad scene file, nothing to export).
"""

from __future__ import annotations

import viser

from app.workbench.guard import Guard


class ScenePanel:
    def __init__(self, gui: viser.GuiApi, guard: Guard):
        self._guard = guard
        self.undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP, disabled=True, hint="the last change")
        self.redo = gui.add_button("Redo", icon=viser.Icon.ARROW_FORWARD_UP, disabled=True, hint="what undo took back")
        self.save = gui.add_button(
            "Download scene",
            icon=viser.Icon.DEVICE_FLOPPY,
            hint="hand, joints, object and pose, load case, forces settings",
        )
        self.load = gui.add_upload_button("Load scene file", icon=viser.Icon.UPLOAD, mime_type="application/json")
        self.share = gui.add_button("Share link", icon=viser.Icon.LINK, hint="a link that opens this scene")
        self.link = gui.add_markdown("")
        self.export_json = gui.add_button("Export plan (JSON)", icon=viser.Icon.JSON, hint="the REST answer's shape")
        self.export_contacts = gui.add_button(
            "Contacts CSV", icon=viser.Icon.FILE_SPREADSHEET, hint="positions, normals, forces (contact and world)"
        )
        self.export_torques = gui.add_button(
            "Torques CSV", icon=viser.Icon.FILE_SPREADSHEET, hint="joint torques, limits, utilisation"
        )
        self.screenshot = gui.add_button("Screenshot (PNG)", icon=viser.Icon.CAMERA)
        self.message = gui.add_markdown("")
        self._counts = (0, 0)
        for handle, name in (
            (self.undo, "undo"),
            (self.redo, "redo"),
            (self.save, "save_scene"),
            (self.share, "share_scene"),
            (self.export_json, "export_json"),
            (self.export_contacts, "export_contacts"),
            (self.export_torques, "export_torques"),
            (self.screenshot, "screenshot"),
        ):
            handle.on_click(guard.action(name))
        self.load.on_upload(self._uploaded)

    def show_history(self, undo: int, redo: int) -> None:
        """How many steps undo and redo can take (0 disables the button)."""
        with self._guard.lock:
            if (undo, redo) == self._counts:
                return
            self._counts = (undo, redo)
            self.undo.disabled, self.redo.disabled = undo == 0, redo == 0

    def show_link(self, path: str) -> None:
        with self._guard.lock:
            self.link.content = f"Open this scene: [{path}]({path})" if path else ""

    def show_message(self, message: str) -> None:
        with self._guard.lock:
            self.message.content = f"**⚠ {message}**" if message else ""

    def _uploaded(self, event: viser.GuiEvent) -> None:
        upload = event.target.value
        self._guard.act("load_scene", (upload.name, bytes(upload.content)))
