"""The "Simulate" tab: drive, duration and gravity, the controller (open loop, document 004's CFFCA, the PI
baseline: disabled with a note for a hand without sensor sites) with its setpoint F_q and a lift, Run / Cancel
(a job on the tab's simulation thread, its progress in the status block); then the run's playback in the scene
(play, pause, a time slider, speed, back to the live analysis; with pad readings, a bar per pad and the pads'
colour legend), its summary, its plots and its downloads (JSON, CSV).

Run and Cancel reach the session (`actions/simulate.py`); playback and downloads are the view's own
(`ClientView` binds them: `bind`), like the View tab's controls. A time-slider value the server sets (each
frame) arrives with no client and is not a seek.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

from app.core.hand import HandModel
from app.workbench.guard import Guard
from app.workbench.playback import SPEEDS
from app.workbench.plot_slots import PlotSlots
from app.workbench.sim_plots import ASPECT, FIGURES
from app.workbench.simulation import (
    CONTROLLER_LABELS,
    DRIVE_LABELS,
    MAX_DURATION_S,
    SimInputs,
    SimRun,
    document_label,
)

_DRIVE_OF = {label: key for key, label in DRIVE_LABELS.items()}
_CONTROLLER_OF = {label: key for key, label in CONTROLLER_LABELS.items()}
_SETPOINT_OF = {"the document's, else G / f": "document", "typed below": "typed"}
CLOSED_LOOP_NOTE = (
    "*closed loop: the controller moves the servos from the current pose (the drive is unused), 1 ms steps; "
    "F_q from the document for its objects (dhmn5: 004's bottle and pencil), else G / f = m |g| / μ*"
)
LIFT_HINT = "the object is held (no gravity) until then, then let go as gravity comes in over 0.2 s (REST lift_at)"
_SPEED_LABELS = tuple(f"{s:g}×" for s in SPEEDS)
_GRAVITY_OF = {"on from the start": "on", "on once the hand has closed": "after closing", "off": "off"}
GRAVITY_HINT = "the Forces tab's gravity, on the hand and the object; 'once closed': when the drive has settled"


class SimulatePanel:
    def __init__(self, gui: viser.GuiApi, guard: Guard, container: viser.GuiTabHandle):
        self._guard = guard
        self.drive = gui.add_dropdown("Drive", tuple(DRIVE_LABELS.values()), initial_value=DRIVE_LABELS["document"])
        self.drive_note = gui.add_markdown("")
        self.duration = gui.add_number("Duration (s)", 3.0, min=0.1, max=MAX_DURATION_S, step=0.1)
        self.gravity = gui.add_dropdown(
            "Gravity", tuple(_GRAVITY_OF), initial_value=next(iter(_GRAVITY_OF)), hint=GRAVITY_HINT
        )
        self.controller = gui.add_dropdown(
            "Controller", tuple(CONTROLLER_LABELS.values()), initial_value=CONTROLLER_LABELS["none"]
        )
        self.controller_note = gui.add_markdown("")
        self.setpoint = gui.add_dropdown("Setpoint F_q", tuple(_SETPOINT_OF), initial_value=next(iter(_SETPOINT_OF)))
        self.target = gui.add_number("F_q typed (N)", 1.0, min=0.001, max=1000.0, step=0.001)
        self.lift = gui.add_checkbox("Hold until a lift", False, hint=LIFT_HINT)
        self.lift_at = gui.add_number("Lift at (s)", 1.0, min=0.0, max=MAX_DURATION_S, step=0.1, hint=LIFT_HINT)
        self.run = gui.add_button(
            "Run simulation", color="blue", hint="MuJoCo, 2 ms steps (1 ms closed loop), recorded at 100 Hz"
        )
        self.cancel = gui.add_button("Cancel", hint="stop the run")
        self.message = gui.add_markdown("")
        with gui.add_folder("Playback") as self.playback_folder:
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.time = gui.add_slider("Time (s)", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            self.speed = gui.add_dropdown("Speed", _SPEED_LABELS, initial_value="1×")
            self.pads_legend = gui.add_markdown("")
            self.pads = gui.add_html("")
            self.live = gui.add_button("Back to live analysis", hint="the sliders' pose and its static plan")
            self.download_json = gui.add_button("Download JSON", icon=viser.Icon.DOWNLOAD)
            self.download_csv = gui.add_button("Download CSV", icon=viser.Icon.DOWNLOAD)
        self.playback_folder.visible = False
        self.summary = gui.add_markdown("")
        self._plots = PlotSlots(gui, container)
        self.run.on_click(guard.action("simulate"))
        self.cancel.on_click(guard.action("cancel_simulation"))
        self.controller.on_update(lambda _: self._show_closed_loop())
        self.lift.on_update(lambda _: self._show_closed_loop())
        self._sensors = True
        self._show_closed_loop()

    def _show_closed_loop(self) -> None:
        """The setpoint fields with a controller (the drive and its note without: the controller drives); the
        lift time with the lift."""
        closed = self.controller.value != CONTROLLER_LABELS["none"]
        with self._guard.muted():
            self.setpoint.visible = self.target.visible = closed
            self.drive.visible = self.drive_note.visible = not closed
            self.lift_at.visible = bool(self.lift.value)
            if not self._sensors:
                return
            self.controller_note.content = CLOSED_LOOP_NOTE if closed else ""

    def bind(
        self,
        *,
        play: Callable[[], None],
        pause: Callable[[], None],
        seek: Callable[[float], None],
        speed: Callable[[float], None],
        live: Callable[[], None],
        download: Callable[[str], None],
    ) -> None:
        """The view's playback and download callbacks."""
        self.play.on_click(lambda _: play())
        self.pause.on_click(lambda _: pause())
        self.live.on_click(lambda _: live())
        self.download_json.on_click(lambda _: download("json"))
        self.download_csv.on_click(lambda _: download("csv"))

        def seeked(event: Any) -> None:
            if event.client is not None:  # the user's drag, not the frame clock
                seek(float(self.time.value))

        def sped(event: Any) -> None:
            speed(SPEEDS[_SPEED_LABELS.index(self.speed.value)])

        self.time.on_update(seeked)
        self.speed.on_update(sped)

    def show_hand(self, hand: HandModel) -> None:
        with self._guard.muted():
            self.drive_note.content = f"*document drive for {hand.id}: {document_label(hand)}*"
            self._sensors = bool(hand.sensors)
            none = CONTROLLER_LABELS["none"]
            self.controller.options = tuple(CONTROLLER_LABELS.values()) if self._sensors else (none,)
            if not self._sensors:
                self.controller.value = none  # type: ignore[misc]
            self.controller.disabled = not self._sensors
            self.controller_note.content = (
                ""
                if self._sensors
                else f"*closed loop (CFFCA, PI) reads pressure pads: {hand.id} declares no sensor sites "
                "(hand.toml `[[sensors]]`)*"
            )
        self._show_closed_loop()
        with self._guard.muted():
            self.message.content = self.summary.content = ""
            self.playback_folder.visible = False
            self._plots.hide_all()

    def read(self) -> SimInputs:
        with self._guard.lock:
            return SimInputs(
                _DRIVE_OF[self.drive.value],
                float(self.duration.value),
                _GRAVITY_OF[self.gravity.value],
                _CONTROLLER_OF[self.controller.value],
                _SETPOINT_OF[self.setpoint.value],
                float(self.target.value),
                float(self.lift_at.value) if self.lift.value else None,
            )

    def show_message(self, message: str) -> None:
        with self._guard.lock:
            self.message.content = f"**{message}**" if message else ""

    def show_run(self, run: SimRun) -> None:
        """A finished run: its summary; with a series, the playback controls and the plots."""
        with self._guard.muted():
            self.message.content = ""
            self.summary.content = run.summary
            playable = run.track is not None
            self.playback_folder.visible = playable
            if run.track is not None:
                self.time.max = max(run.track.end, 0.01)
                self.time.value = run.track.start  # type: ignore[misc]  # viser's setter
            if run.figures:
                self._plots.reserve(FIGURES, ASPECT)  # every slot in panel order, whichever run comes first
            for key in FIGURES:
                figure = run.figures.get(key)
                if figure is None:
                    self._plots.hide(key)
                else:
                    self._plots.show(key, figure)

    def show_pads(self, bars: str, legend: str | None = None) -> None:
        """The per-pad bar panel (HTML, `pad_readings.pad_bars_html`) and, with a new run, its legend line."""
        with self._guard.muted():
            self.pads.content = bars
            self.pads.visible = bool(bars)
            if legend is not None:
                self.pads_legend.content = f"*{legend}*" if legend else ""
                self.pads_legend.visible = bool(legend)

    def show_time(self, t: float) -> None:
        with self._guard.muted():
            self.time.value = round(t, 2)  # type: ignore[misc]
