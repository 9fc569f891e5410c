"""The "Plots" tab: document 000's dynamic analysis (joint torques along a 3 s STEP motion of a finger)
and static analysis (fingertip-force magnitude over the finger's operating joint angles)."""

from __future__ import annotations

import plotly.graph_objects as go
import viser

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.workbench.guard import Guard
from app.workbench.objects import parse_sizes
from app.workbench.plot_slots import PlotSlots


class PlotsPanel:
    def __init__(self, gui: viser.GuiApi, guard: Guard, container: viser.GuiTabHandle):
        self._guard = guard
        self.finger = gui.add_dropdown("Finger", ("-",), initial_value="-")
        self.trajectory = gui.add_button("Plot joint torques (3 s STEP, open → closed)")
        self.torques = gui.add_text(
            "Motor torques (mN·m)", "", hint="the finger's motors (a linkage finger: one); empty: their limits"
        )
        self.force_map = gui.add_button("Plot fingertip force map")
        self.message = gui.add_markdown("")
        self.trajectory.on_click(guard.action("plot_torques"))
        self.force_map.on_click(guard.action("plot_force_map"))
        self._plots = PlotSlots(gui, container)

    def show_hand(self, hand: HandModel) -> None:
        with self._guard.muted():
            names = tuple(f.name for f in hand.fingers) or ("-",)
            planar = hand.metadata.get("extra", {}).get("planar_model", {})
            preferred = next(
                (n for n in names if f"{n}_{planar.get('A_joint', '')}" in hand.actuated_names and planar), names[0]
            )
            self.finger.options = names
            self.finger.value = preferred  # type: ignore[misc]
            self.torques.value = ""  # type: ignore[misc]
            self.message.content = ""
            self._plots.hide_all()

    def read(self) -> tuple[str, tuple[float, ...] | None]:
        """The chosen finger and the typed motor torques (N·m; None: the limits)."""
        with self._guard.lock:
            text = self.torques.value.strip()
            finger = self.finger.value
        if not text:
            return finger, None
        try:
            return finger, tuple(t * 1e-3 for t in parse_sizes(text))
        except InvalidInputError:
            raise InvalidInputError(f"motor torques must be numbers in mN·m, got {text!r}", field="torques") from None

    def show_plot(self, key: str, figure: go.Figure) -> None:
        with self._guard.lock:
            self.message.content = ""
            self._plots.show(key, figure)

    def show_message(self, message: str) -> None:
        with self._guard.lock:
            self.message.content = f"**⚠ {message}**" if message else ""
