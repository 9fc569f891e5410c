"""The "Hand" tab: hand picker, open / close-until-contact / reset, one slider per actuated joint (degrees)."""

from __future__ import annotations

import html
import math
from collections.abc import Sequence

import numpy as np
import viser
from viser._gui_handles import GuiModalHandle  # not re-exported by viser 1.1.1

from app.core.hand import HandModel
from app.workbench.guard import Guard

SLIDER_STEP_DEG = 0.1


def joint_groups(hand: HandModel) -> list[tuple[str, tuple[str, ...]]]:
    """The hand's joints by finger, thumb first, then the other fingers in the hand's order; joints of no
    finger (a wrist, a palm) last, as "palm"; each group's joints in the hand's joint order."""
    fingers = sorted(hand.fingers, key=lambda f: f.name != hand.thumb)  # stable: the others keep their order
    groups = [(f.name, tuple(j.name for j in hand.joints if j.name in f.joints)) for f in fingers]
    placed = {name for _, names in groups for name in names}
    rest = tuple(j.name for j in hand.joints if j.name not in placed)
    return [g for g in groups if g[1]] + ([("palm", rest)] if rest else [])


def slider_hint(hand: HandModel, name: str) -> str:
    """A slider's tooltip: what drives the joint, its range (deg) and torque limit (N·m)."""
    j = hand.joint(name)
    drive = {"motor": "motor", "passive": "passive: no motor (the linkage or a spring holds it)"}.get(j.drive, j.drive)
    limit = "unknown" if j.effort_limit is None else f"{j.effort_limit:.3g} N·m"
    span = f"{math.degrees(j.lower):.1f} … {math.degrees(j.upper):.1f} deg"
    return f"{name}: {drive}; range {span}" + (f"; torque limit {limit}" if j.drive != "passive" else "")


def coupling_lines(hand: HandModel, names: tuple[str, ...] | None = None) -> list[str]:
    """'`b` = 0.67 × `a`' for each coupled joint (of `names`, default all; they follow their source; no slider)."""
    lines = []
    for j in hand.joints:
        if names is not None and j.name not in names:
            continue
        if not j.actuated and j.source is not None:
            offset = f" {'+' if j.offset >= 0 else '−'} {abs(math.degrees(j.offset)):.3g}°" if j.offset else ""
            lines.append(f"`{j.name}` = {j.multiplier:.3g} × `{j.source}`{offset}")
    return lines


FLAG_LINES_SHOWN = 3  # flags listed in the panel; `handbench check` and GET /hands/{id} list them all


def flag_lines(hand: HandModel) -> list[str]:
    """The hand file's implausible values (`HandModel.flags`), for the Hand tab: a count, the first few."""
    if not hand.flags:
        return []
    lines = [
        f"⚠ {len(hand.flags)} implausible value{'s' if len(hand.flags) > 1 else ''} in the hand file "
        "(results that use them are marked):"
    ]
    lines += [f"- {f.message}" for f in hand.flags[:FLAG_LINES_SHOWN]]
    if len(hand.flags) > FLAG_LINES_SHOWN:
        more = len(hand.flags) - FLAG_LINES_SHOWN
        lines.append(f"- … and {more} more (`handbench check`, `GET /api/v1/hands/{hand.id}`)")
    return lines


class HandPanel:
    def __init__(
        self,
        gui: viser.GuiApi,
        guard: Guard,
        container: viser.GuiTabHandle,
        hand_ids: Sequence[str],
        initial_hand_id: str,
        *,
        uploads: bool = True,
    ):
        self._gui, self._guard, self._container = gui, guard, container
        self.picker = gui.add_dropdown("Hand", tuple(hand_ids), initial_value=initial_hand_id)
        self.picker.on_update(guard.changed)
        self.refresh = gui.add_button(
            "Refresh hand list",
            icon=viser.Icon.REFRESH,
            hint="hands uploaded since also appear by themselves within a second",
        )
        self.refresh.on_click(guard.action("refresh_hands"))
        self.upload = gui.add_upload_button(
            "Upload a hand (URDF or zip)",
            icon=viser.Icon.UPLOAD,
            hint="a .urdf, or a .zip of one URDF, its meshes and an optional hand.toml: checked first "
            "(what `handbench check` prints), added only when you say so",
            visible=uploads,
        )
        self.upload.on_upload(self._uploaded)
        self.upload_note = gui.add_markdown("")  # why an upload was refused, until the next one
        self.preview = HandPreview(gui, guard)
        self.open = gui.add_button("Open", hint="the grasp preset's open pose (else neutral)")
        self.close = gui.add_button(
            "Close until contact",
            color="green",
            hint="flex each finger, proximal joint first, until it touches the object",
        )
        self.reset = gui.add_button("Reset", hint="every joint to neutral (0, within its limits)")
        self.open.on_click(guard.action("open"))
        self.close.on_click(guard.action("close"))
        self.reset.on_click(guard.action("reset"))
        self._folder: viser.GuiFolderHandle | None = None
        self.sliders: dict[str, viser.GuiSliderHandle] = {}

    def read_q(self) -> dict[str, float]:
        """Slider values in rad."""
        with self._guard.lock:
            return {name: math.radians(s.value) for name, s in self.sliders.items()}

    def show_hand(self, hand: HandModel, q: np.ndarray) -> None:
        """Replace the sliders by `hand`'s, within its limits, at `q` (rad): one folder per finger, thumb
        first, then the joints of no finger (a wrist, a palm); a finger's coupled joints listed under it."""
        with self._guard.muted():
            if self._folder is not None:
                self._folder.remove()
            self.sliders = {}
            self.picker.value = hand.id  # type: ignore[misc]  # viser's setter, hidden by its typing
            values = dict(zip(hand.actuated_names, q, strict=True))
            with self._container, self._gui.add_folder(None) as folder:  # back into the Hand tab
                self._folder = folder
                self._gui.add_markdown(f"*{hand.title}*")
                flags = flag_lines(hand)
                if flags:
                    self._gui.add_markdown("  \n".join(flags))
                for group, names in joint_groups(hand):
                    with self._gui.add_folder(f"{group} (deg)"):
                        for name in names:
                            joint = hand.joint(name)
                            if joint.actuated:
                                self._add_slider(hand, name, values[name])
                        lines = coupling_lines(hand, names)
                        if lines:
                            self._gui.add_markdown("coupled (follow their source):  \n" + "  \n".join(lines))

    def _add_slider(self, hand: HandModel, name: str, value: float) -> None:
        joint = hand.joint(name)
        passive = joint.drive == "passive"
        slider = self._gui.add_slider(
            f"{name} · passive" if passive else name,
            min=round(math.degrees(joint.lower), 1),
            max=round(math.degrees(joint.upper), 1),
            step=SLIDER_STEP_DEG,
            initial_value=round(math.degrees(value), 1),
            hint=slider_hint(hand, name),
        )
        slider.on_update(self._guard.changed)
        self.sliders[name] = slider

    def set_q(self, hand: HandModel, q: np.ndarray) -> None:
        """Move the sliders to `q` (rad), without reporting it as a user edit."""
        with self._guard.muted():
            for name, value in zip(hand.actuated_names, q, strict=True):
                slider = self.sliders.get(name)
                if slider is not None:
                    slider.value = float(np.clip(round(math.degrees(value), 1), slider.min, slider.max))  # type: ignore[misc]

    def set_hand_ids(self, hand_ids: Sequence[str]) -> None:
        """Offer these hands; the one picked stays picked (and listed, even if it was just deleted:
        the tab holds its model)."""
        with self._guard.muted():
            current = self.picker.value
            options = tuple(hand_ids) + (() if current in hand_ids else (current,))
            if options != tuple(self.picker.options):
                self.picker.options = options

    def _uploaded(self, event: viser.GuiEvent) -> None:
        upload = event.target.value
        self._guard.act("upload_hand", (upload.name, bytes(upload.content)))

    def show_message(self, message: str) -> None:
        with self._guard.lock:
            self.upload_note.content = f"**⚠ {message}**" if message else ""

    def select(self, hand_id: str) -> None:
        """Put the picker on `hand_id`, offering it if it is not (a hand the Design tab rebuilt)."""
        with self._guard.muted():
            if hand_id not in self.picker.options:
                self.picker.options = (*self.picker.options, hand_id)
            self.picker.value = hand_id  # type: ignore[misc]


class HandPreview:
    """The modal that shows an uploaded hand's check report before it is added: the report (scrolling in
    its own box), the id it will get (editable), why that id is taken if it is, and Add / Cancel."""

    def __init__(self, gui: viser.GuiApi, guard: Guard):
        self._gui, self._guard = gui, guard
        self._modal: GuiModalHandle | None = None
        self.id: viser.GuiTextHandle | None = None
        self.message: viser.GuiMarkdownHandle | None = None

    def show(self, preview: dict) -> None:
        """Open the modal for `preview` (a `HandUploads.preview_hand` answer), replacing an open one."""
        with self._guard.lock:
            self.close()
            with self._gui.add_modal(f"Add the uploaded hand '{preview['id']}'?") as modal:
                self._modal = modal
                self._gui.add_markdown(preview_summary(preview))
                self._gui.add_html(f'<pre class="hb-report">{html.escape(preview["report"])}</pre>')
                self.id = self._gui.add_text("Hand id", preview["id"], hint=ID_HINT)
                self.message = self._gui.add_markdown(f"**⚠ {preview['id_taken']}**" if preview["id_taken"] else "")
                add = self._gui.add_button("Add and pick", color="green", icon=viser.Icon.CHECK)
                cancel = self._gui.add_button("Cancel", color="gray")
            add.on_click(lambda _: self._guard.act("add_hand", self.read_id()))
            cancel.on_click(self._guard.action("cancel_hand"))

    def read_id(self) -> str:
        with self._guard.lock:
            return "" if self.id is None else self.id.value.strip()

    def show_message(self, message: str) -> None:
        """Why adding failed (e.g. the id is taken), in the modal."""
        with self._guard.lock:
            if self.message is not None:
                self.message.content = f"**⚠ {message}**" if message else ""

    def close(self) -> None:
        with self._guard.lock:
            if self._modal is not None:
                self._modal.close()
            self._modal = self.id = self.message = None

    @property
    def open(self) -> bool:
        with self._guard.lock:
            return self._modal is not None


ID_HINT = "lower-case letters, digits, '_' or '-', starting with a letter or digit (1 to 64 characters)"


def preview_summary(preview: dict) -> str:
    """The upload in a few words above its report: title, file, joints counted once, fingers, thumb, and
    how many problems and flagged values the report lists."""
    counts = preview["counts"]
    fingers = preview["finger_names"]
    lines = [
        f"**{preview['title']}** ({preview['source'].removeprefix('upload: ')})",
        f"{counts['joints']} joints · {counts['actuated']} actuated · {counts['actuators']} motors · "
        f"{len(fingers)} finger{'s' if len(fingers) != 1 else ''}: {', '.join(fingers) or 'none found'}",
    ]
    problems, flags = len(preview["problems"]), len(preview["flags"])
    if problems or flags:
        lines.append(f"⚠ {_count(problems, 'problem')} · {_count(flags, 'flagged value')} (listed below)")
    return "  \n".join(lines)


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' if n != 1 else ''}"
