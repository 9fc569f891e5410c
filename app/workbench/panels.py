"""The GUI panel of one tab: hand picker, status line, one slider per actuated joint (degrees).

All elements are created through the tab's own `client.gui`, so they are local to that tab.
Programmatic changes (rebuilding sliders, putting the picker back) are muted: only the user's
edits reach the session.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence

import numpy as np
import viser

from app.workbench.hands import HandModel
from app.workbench.session import SessionInputs, SessionResult

SLIDER_STEP_DEG = 0.1


def status_markdown(session_id: int, hand: HandModel | None, detail: str) -> str:
    """The status line; its first words, `Session <id>`, let a reader (or a test) tell tabs apart."""
    head = f"**Session {session_id}**"
    if hand is not None:
        head += f" · {hand.title} (`{hand.id}`) · {len(hand.actuated_names)} actuated joints"
    return f"{head}\n\n{detail}"


def result_detail(result: SessionResult) -> str:
    """One line on a finished pass."""
    return f"Updated in {result.elapsed_s * 1e3:.2f} ms."


class Panels:
    """The tab's GUI handles; every reader and writer holds `_lock` (viser calls back from a thread pool)."""

    def __init__(self, gui: viser.GuiApi, hand_ids: Sequence[str], initial_hand_id: str):
        self._gui = gui
        self._lock = threading.RLock()
        self._on_change: Callable[[], None] = lambda: None
        self._muted = 0
        gui.set_panel_label("handbench")
        self.hand_picker = gui.add_dropdown("Hand", tuple(hand_ids), initial_value=initial_hand_id)
        self.status = gui.add_markdown("Loading the hand…")
        self._joints_folder: viser.GuiFolderHandle | None = None
        self._sliders: dict[str, viser.GuiSliderHandle] = {}
        self.hand_picker.on_update(lambda _: self._changed())

    def bind(self, on_change: Callable[[], None]) -> None:
        """Call `on_change()` after each user edit."""
        self._on_change = on_change

    def read_inputs(self) -> SessionInputs:
        """The picker's hand id and the sliders' values in rad."""
        with self._lock:
            q = {name: math.radians(slider.value) for name, slider in self._sliders.items()}
            return SessionInputs(hand_id=self.hand_picker.value, q=q)

    def show_hand(self, hand: HandModel, q: np.ndarray) -> None:
        """Replace the joint sliders by `hand`'s, within its limits, at `q` (rad)."""
        with self._lock, self._muting():
            if self._joints_folder is not None:
                self._joints_folder.remove()
            self._sliders = {}
            self.hand_picker.value = hand.id  # type: ignore[misc]  # viser's setter, hidden by its typing
            with self._gui.add_folder("Joints (deg)") as folder:
                self._joints_folder = folder
                for name, lo, hi, value in zip(hand.actuated_names, hand.lower, hand.upper, q, strict=True):
                    slider = self._gui.add_slider(
                        name,
                        min=round(math.degrees(lo), 1),
                        max=round(math.degrees(hi), 1),
                        step=SLIDER_STEP_DEG,
                        initial_value=round(math.degrees(value), 1),
                    )
                    slider.on_update(lambda _: self._changed())
                    self._sliders[name] = slider

    def show_status(self, markdown: str) -> None:
        with self._lock:
            self.status.content = markdown

    def select_hand(self, hand_id: str) -> None:
        """Put the picker on `hand_id` without triggering an update."""
        with self._lock, self._muting():
            self.hand_picker.value = hand_id  # type: ignore[misc]

    def _changed(self) -> None:
        with self._lock:
            if self._muted:
                return
        self._on_change()

    def _muting(self) -> _Mute:
        return _Mute(self)


class _Mute:
    """Context manager: callbacks fired by our own writes (viser runs them synchronously) are ignored."""

    def __init__(self, panels: Panels):
        self._panels = panels

    def __enter__(self) -> None:
        self._panels._muted += 1

    def __exit__(self, *exc: object) -> None:
        self._panels._muted -= 1
