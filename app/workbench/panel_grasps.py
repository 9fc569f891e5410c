"""The "Grasps" tab: find grasps of the object for the tab's hand (the grasp search, `app.synthesis`), browse
them ranked, show one in the scene, export the list.

"Find grasps" takes the metric, a budget in seconds and an optional subset of fingers; a progress bar fills as
candidates are checked and the ranked list grows while the search runs. Each entry is a button (metric,
contacts, payload, torque margin): pressing it shows that grasp. The rows are a fixed pool of buttons
relabelled in place (viser re-renders only what changed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import viser

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.synthesis import METRICS
from app.workbench.guard import Guard

MAX_ROWS = 20  # grasps listed at most
DEFAULT_BUDGET_S = 2.0  # s, the search's time limit
MAX_BUDGET_S = 30.0
MAX_PHYSICS = 10  # grasps the physics check holds at most (as REST caps it)
METRIC_LABELS = {"epsilon": "ε", "payload": "payload", "min_normal": "least ΣFn", "torque_margin": "torque margin"}


@dataclass(frozen=True)
class GraspSearchInputs:
    """What the tab asks the search for."""

    metric: str  # app.synthesis.METRICS
    budget: float  # s, the search's time limit
    fingers: tuple[str, ...] | None  # close only these; None: each preshape's own
    max_grasps: int = 10
    physics_check: int = 0  # the best N grasps held in MuJoCo afterwards (app.sim.hold_test, the search's check)


@dataclass(frozen=True)
class GraspRow:
    """One listed grasp, as the list shows it."""

    metric: str  # the metric's value in words
    contacts: int
    payload: str  # e.g. "248 g", "unlimited", "–"
    torque_margin: float  # 1 − the largest motor's |τ| / τ_max (nan: unknown)
    physics: str = ""  # the physics check's verdict in words ("held 0.3 mm"), "" when none ran

    def label(self, rank: int, selected: bool) -> str:
        margin = "–" if math.isnan(self.torque_margin) else f"{self.torque_margin:.0%}"
        mark = "▶ " if selected else ""
        held = f"{self.physics} · " if self.physics else ""  # first: the row is clipped at the panel's edge
        return f"{mark}#{rank} · {held}{self.metric} · {self.contacts} contacts · {self.payload} · τ {margin}"


class GraspsPanel:
    def __init__(self, gui: viser.GuiApi, guard: Guard, container: viser.GuiTabHandle):
        self._gui, self._guard = gui, guard
        self.metric = gui.add_dropdown("Metric", tuple(METRICS), initial_value="epsilon")
        self.budget = gui.add_number("Budget (s)", DEFAULT_BUDGET_S, min=0.1, max=MAX_BUDGET_S, step=0.1)
        self.fingers = gui.add_text("Fingers", "", hint="comma-separated finger names; empty: every preshape's")
        self.physics = gui.add_number(
            "Physics check", 0, min=0, max=MAX_PHYSICS, step=1, hint="hold the best N in MuJoCo for 1 s (0: none)"
        )
        self.find = gui.add_button("Find grasps", icon=viser.Icon.SEARCH)
        self.stop = gui.add_button("Stop search", visible=False)
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.message = gui.add_markdown("")
        self.rows = [gui.add_button(f"grasp {i + 1}", visible=False) for i in range(MAX_ROWS)]
        with gui.add_folder("Browse", expand_by_default=True):
            self.previous = gui.add_button("Previous grasp", disabled=True)
            self.next = gui.add_button("Next grasp", disabled=True)
            self.export = gui.add_button("Export grasps (JSON)", disabled=True)
        self.find.on_click(guard.action("find_grasps"))
        self.stop.on_click(guard.action("stop_grasps"))
        for i, row in enumerate(self.rows):
            row.on_click(guard.action("show_grasp", i))
        self.previous.on_click(guard.action("step_grasp", -1))
        self.next.on_click(guard.action("step_grasp", 1))
        self.export.on_click(guard.action("export_grasps"))
        self._labels: list[str] = [""] * MAX_ROWS

    def show_hand(self, hand: HandModel) -> None:
        """A new hand: its fingers offered, the list emptied."""
        with self._guard.muted():
            names = ", ".join(f.name for f in hand.fingers)
            self.fingers.value = ""  # type: ignore[misc]
            self.fingers.hint = f"comma-separated, of: {names}; empty: every preshape's fingers"
        self.show_list((), None, "")
        self.show_running(None)

    def read(self) -> GraspSearchInputs:
        """The metric, budget (s) and fingers; InvalidInputError naming a bad field."""
        with self._guard.lock:
            metric, budget, text = self.metric.value, float(self.budget.value), self.fingers.value.strip()
            physics = float(self.physics.value)
        if not (math.isfinite(budget) and 0 < budget <= MAX_BUDGET_S):
            raise InvalidInputError(f"the budget must be in (0, {MAX_BUDGET_S:g}] s, got {budget:g}", field="budget")
        if not (physics == int(physics) and 0 <= physics <= MAX_PHYSICS):
            raise InvalidInputError(
                f"the physics check takes a whole number of grasps from 0 to {MAX_PHYSICS}, got {physics:g}",
                field="physics",
            )
        fingers = tuple(n.strip() for n in text.split(",") if n.strip()) if text else None
        return GraspSearchInputs(metric, budget, fingers, physics_check=int(physics))

    def show_running(self, fraction: float | None) -> None:
        """The progress bar at `fraction` (0–1) while a search runs; None hides it."""
        with self._guard.lock:
            self.progress.visible = self.stop.visible = self.find.disabled = fraction is not None
            percent = round(100.0 * float(fraction)) if fraction is not None else 0
            if percent != self.progress.value:  # one message per whole percent, not per candidate
                self.progress.value = percent  # type: ignore[misc]

    def show_list(self, rows: Sequence[GraspRow], selected: int | None, message: str) -> None:
        """The ranked rows (best first), the selected one marked, and a message (why none, what runs)."""
        with self._guard.lock:
            for i, button in enumerate(self.rows):
                label = rows[i].label(i + 1, i == selected) if i < len(rows) else ""
                if label != self._labels[i]:
                    self._labels[i] = label
                    if label:
                        button.label = label
                    button.visible = bool(label)
            has = len(rows) > 0
            self.previous.disabled = not has
            self.next.disabled = not has
            self.export.disabled = not has
            self.message.content = message
