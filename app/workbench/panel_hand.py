"""The "Hand" tab: hand picker, open / close-until-contact / reset, one slider per actuated joint (degrees).

A hand whose transmission has passive joints (a linkage finger, hand.toml `[[linkages]]`) gets a slider per
linkage **motor** instead: the finger's θ1, θ2, θ3 sliders become read-only readouts ("follows motor",
"passive") that the motor moves through the free motion q(θ) of `app.core.linkage.finger` (nothing touching:
θ2, θ3 on their stops, held by their springs, θ1 from the loop). "Close until contact" closes such a finger
through its motor (`app.core.enveloping`) and the readouts show where the linkage wrapped.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np
import viser
from viser._gui_handles import GuiModalHandle  # not re-exported by viser 1.1.1

from app.core.enveloping import finger_configuration
from app.core.errors import HandbenchError, InvalidInputError
from app.core.hand import HandModel
from app.core.hand.transmission import LinkageDrive
from app.core.linkage.finger import LinkageFinger, motor_angle, solve_joint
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


WRAP_STEP = math.radians(2.0)  # rad: the search for the end of the spring-balanced wrap past θ1's upper stop


def _free_end(d: LinkageDrive) -> float:
    """θa (rad) where the free finger's θ1 reaches its upper stop (θ2, θ3 on their lower stops)."""
    f = d.finger
    return f.upper[0] if d.mode == "pinch" else motor_angle(f, [f.upper[0], f.lower[1], f.lower[2]])


def _wrapped(d: LinkageDrive, motor: float) -> np.ndarray | None:
    """θ past the free end: θ1 on its upper stop, θ2, θ3 where their springs balance the linkage
    (`app.core.enveloping.finger_configuration`); None where the loop cannot close or a joint passes its stop."""
    f = d.finger
    try:
        theta = finger_configuration(d, motor, np.array([f.upper[0], f.lower[1], f.lower[2]]), 0)
    except HandbenchError:
        return None
    return theta if np.all(theta[1:] <= np.asarray(f.upper[1:]) + 1e-9) else None


def motor_range(d: LinkageDrive) -> tuple[float, float]:
    """(min, max) deg of a linkage motor's slider, rounded inward to the slider's step: from the open finger
    (θ1 on its lower stop, θ2, θ3 on theirs) through the free swing to θ1's upper stop, then on while θ2, θ3 wrap
    against their springs, until a joint reaches its upper stop or the loop cannot turn further."""
    return _range(d.finger, d.mode)


@lru_cache(maxsize=16)
def _range(f: LinkageFinger, mode: str) -> tuple[float, float]:
    """`motor_range` of a finger geometry (fingers of one design share it: ~0.1 s of closures, once)."""
    d = LinkageDrive("", ("", "", ""), f, mode)
    if d.mode == "pinch":
        lo, hi = f.lower[0], f.upper[0]
    else:
        lo, hi = motor_angle(f, [f.lower[0], f.lower[1], f.lower[2]]), _free_end(d)
        while _wrapped(d, hi + WRAP_STEP) is not None:
            hi += WRAP_STEP
        step = WRAP_STEP
        for _ in range(30):  # bisect the last step to ~1e-9 rad
            step /= 2.0
            if _wrapped(d, hi + step) is not None:
                hi += step
    grid = SLIDER_STEP_DEG
    inward = math.ceil(math.degrees(lo) / grid - 1e-9) * grid, math.floor(math.degrees(hi) / grid + 1e-9) * grid
    return round(inward[0], 1), round(inward[1], 1)


def free_motion(d: LinkageDrive, motor: float) -> np.ndarray:
    """θ1, θ2, θ3 (rad) of a linkage finger whose motor is at `motor` (rad) with nothing touching: the free swing
    (θ2, θ3 on their stops, held by their springs) up to θ1's upper stop, then the springs' balance (`_wrapped`)."""
    f = d.finger
    if d.mode == "pinch":
        return np.array([min(max(motor, f.lower[0]), f.upper[0]), f.lower[1], f.lower[2]])
    if motor > _free_end(d):
        theta = _wrapped(d, motor)
        if theta is None:
            raise InvalidInputError(f"motor {d.motor} at {math.degrees(motor):.1f}° is past its range", field=d.motor)
        return theta
    theta = solve_joint(f, motor, [0.0, f.lower[1], f.lower[2]], 0)
    theta[0] = min(max(theta[0], f.lower[0]), f.upper[0])  # the slider's rounded ends: within 0.05° of a stop
    return theta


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
        self.motors: dict[str, viser.GuiSliderHandle] = {}  # linkage motors (deg), by motor name
        self._drives: dict[str, LinkageDrive] = {}
        self._exact: dict[str, tuple[float, float]] = {}  # readout name -> (value shown, deg; exact value, rad)
        self._readouts: frozenset[str] = frozenset()  # joints a linkage motor moves (read-only sliders)

    def read_q(self) -> dict[str, float]:
        """Slider values in rad (a readout the motor moved: its exact value, not the slider's 0.1° rounding)."""
        with self._guard.lock:
            out = {}
            for name, s in self.sliders.items():
                shown, exact = self._exact.get(name, (math.nan, 0.0))
                out[name] = exact if s.value == shown else math.radians(s.value)
            return out

    def show_hand(self, hand: HandModel, q: np.ndarray) -> None:
        """Replace the sliders by `hand`'s, within its limits, at `q` (rad): one folder per finger, thumb
        first, then the joints of no finger (a wrist, a palm); a finger's coupled joints listed under it."""
        with self._guard.muted():
            if self._folder is not None:
                self._folder.remove()
            self.sliders, self.motors, self._exact = {}, {}, {}
            self._drives = {d.motor: d for d in hand.transmission.linkages}
            driven = {n: d for d in hand.transmission.linkages for n in d.joints}
            self._readouts = frozenset(driven)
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
                            d = driven.get(name)
                            if d is not None and name == d.joints[0]:
                                self._add_motor(hand, d, q)
                            if joint.actuated:
                                self._add_slider(hand, name, values[name], readout=d is not None)
                        lines = coupling_lines(hand, names)
                        if lines:
                            self._gui.add_markdown("coupled (follow their source):  \n" + "  \n".join(lines))

    def _add_slider(self, hand: HandModel, name: str, value: float, *, readout: bool = False) -> None:
        """A joint's slider; a `readout` (a joint a linkage motor moves) is read-only."""
        joint = hand.joint(name)
        passive = joint.drive == "passive"
        label = f"{name} · passive" if passive else (f"{name} · follows motor" if readout else name)
        hint = slider_hint(hand, name) + ("; read-only: set by its linkage motor" if readout else "")
        slider = self._gui.add_slider(
            label,
            min=round(math.degrees(joint.lower), 1),
            max=round(math.degrees(joint.upper), 1),
            step=SLIDER_STEP_DEG,
            initial_value=round(math.degrees(value), 1),
            hint=hint,
            disabled=readout,
        )
        slider.on_update(self._guard.changed)
        self.sliders[name] = slider

    def _add_motor(self, hand: HandModel, d: LinkageDrive, q: np.ndarray) -> None:
        """A linkage motor's slider (deg): moving it moves the finger's readouts through the free motion."""
        lo, hi = motor_range(d)
        value = self._motor_value(hand, q, d)
        slider = self._gui.add_slider(
            f"{d.motor} · motor",
            min=round(lo, 1),
            max=round(hi, 1),
            step=SLIDER_STEP_DEG,
            initial_value=round(float(np.clip(value, lo, hi)), 1),
            hint=(
                f"{d.motor}: the finger's motor (angle of its input link, deg); it turns "
                f"{', '.join(d.joints)} through the four-bars. With nothing touching, θ2, θ3 stay on their stops "
                "(springs) and θ1 follows; past θ1's upper stop θ2, θ3 wrap where their springs balance; torque limit "
                f"{hand.joint(d.joints[0]).effort_limit or float('nan'):.3g} N·m"
            ),
        )
        slider.on_update(lambda _: self.motor_moved(d.motor))
        self.motors[d.motor] = slider

    @staticmethod
    def _motor_value(hand: HandModel, q: np.ndarray, d: LinkageDrive) -> float:
        """The motor angle (deg) at coordinates q; the lower end of its range where the loop cannot close."""
        try:
            theta = np.asarray(q, dtype=float)[list(d.index)]
            return math.degrees(theta[0] if d.mode == "pinch" else motor_angle(d.finger, theta))
        except HandbenchError:
            return motor_range(d)[0]

    def motor_moved(self, motor: str) -> None:
        """A user moved a linkage motor: its finger's readouts follow the free motion, then the pass runs."""
        with self._guard.lock:
            if self._guard.is_muted() or motor not in self.motors:
                return
            d = self._drives[motor]
            try:
                theta = free_motion(d, math.radians(self.motors[motor].value))
            except HandbenchError as exc:
                self.show_message(exc.message)
                return
            with self._guard.muted():
                for name, value in zip(d.joints, theta, strict=True):
                    slider = self.sliders[name]
                    shown = float(np.clip(round(math.degrees(value), 1), slider.min, slider.max))
                    slider.value = shown  # type: ignore[misc]  # viser's setter
                    self._exact[name] = (shown, float(value))
        self._guard.changed()

    def set_q(self, hand: HandModel, q: np.ndarray) -> None:
        """Move the sliders to `q` (rad), without reporting it as a user edit."""
        with self._guard.muted():
            self._exact = {}
            for name, value in zip(hand.actuated_names, q, strict=True):
                slider = self.sliders.get(name)
                if slider is not None:
                    slider.value = float(np.clip(round(math.degrees(value), 1), slider.min, slider.max))  # type: ignore[misc]
                    if name in self._readouts:  # set by the session (closed, opened): keep its exact value
                        self._exact[name] = (slider.value, float(value))
            for motor, slider in self.motors.items():
                value = self._motor_value(hand, q, self._drives[motor])
                slider.value = round(float(np.clip(value, slider.min, slider.max)), 1)  # type: ignore[misc]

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
