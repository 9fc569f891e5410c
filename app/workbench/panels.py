"""The GUI panel of one tab: status lines on top, then five tabs — Hand, Object, Forces, Plots, Scene.

All elements are created through the tab's own `client.gui`, so they are local to that tab.
Programmatic changes are muted (`Guard`): only the user's edits reach the session.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import viser

from app.core.gfo import UNDIAGNOSED
from app.core.hand import HandModel
from app.core.plan import GraspPlan
from app.core.quality import PayloadResult
from app.workbench.guard import Guard
from app.workbench.panel_forces import ForcesPanel
from app.workbench.panel_hand import HandPanel
from app.workbench.panel_object import ObjectPanel
from app.workbench.panel_plots import PlotsPanel
from app.workbench.panel_scene import ScenePanel

FORCE_RESOLUTION_N = 1e-6  # N: a total force below this is solver round-off (e.g. -2e-17 N), shown as 0
MIN_PAYLOAD_KG = 1e-4  # kg: a payload below 0.1 g is no load at all (e.g. 6.7e-13 kg)


def newtons(value: float) -> str:
    """A force for people: 3 significant digits, round-off shown as 0, undefined as a dash."""
    if not math.isfinite(value):
        return "–"
    return "0 N" if abs(value) < FORCE_RESOLUTION_N else f"{value:.3g} N"


def kilograms(mass: float) -> str:
    """A mass for people: grams below 1 kg (38.5 g), else kg (3.05 kg), 3 significant digits."""
    return f"{mass * 1e3:.3g} g" if mass < 1.0 else f"{mass:.3g} kg"


def status_markdown(session_id: int, hand: HandModel | None, detail: str) -> str:
    """The status line; its first words, `Session <id>`, let a reader (or a test) tell tabs apart."""
    head = f"**Session {session_id}**"
    if hand is not None:
        head += f" · {hand.title} (`{hand.id}`) · {len(hand.actuated_names)} actuated joints"
    return f"{head}\n\n{detail}"


def plan_line(plan: GraspPlan | None, *, live: bool, error: str = "") -> str:
    """The status line: status and reason first (✓ feasible, ⚠ feasible with warnings, ✗ infeasible or
    penetrating), then one ⚠ line per warning, then contacts, total normal force and solve time."""
    if error:
        return f"✗ **cannot plan:** {error}"
    if plan is None:
        return "Live planning is off: press **Plan grasp forces** (Forces tab)." if not live else "No object."
    if plan.forces is None:
        return f"○ **no contact** — {plan.reason}"
    f = plan.forces
    lines = [status_head(plan), *(f"⚠ {w}" for w in plan.warnings)]
    total = f"ΣFn = {newtons(f.total_normal_force)}"
    lines.append(f"{len(plan.contacts)} contacts · {total} · solve {f.solve_time * 1e3:.2f} ms ({f.method})")
    return "  \n".join(lines)


def status_head(plan: GraspPlan) -> str:
    """The plan's status and reason in one line; a green tick only for a feasible plan without warnings."""
    if plan.status == "feasible":
        return "⚠ **feasible**, with warnings:" if plan.warnings else "✓ **feasible**"
    reason = "finding the cause…" if plan.reason == UNDIAGNOSED else plan.reason  # the quality job names it
    return f"✗ **{plan.status}** — {reason}"


def quality_line(plan: GraspPlan | None) -> str:
    """ε, force closure and maximum payload, once computed, in words that agree with the status: closure
    of an infeasible plan is the contacts' geometry only; a penetrating plan has no quality."""
    if plan is None or plan.forces is None:
        return ""
    if plan.status == "penetrating":
        return "quality not assessed: the hand is inside the object"
    if plan.epsilon is None:
        return "ε, payload: computing…"
    closed = plan.closure is not None and plan.closure.closed
    eps = f"ε = {plan.epsilon.value:.3g}"
    if plan.status == "infeasible":
        closure = "the contacts' geometry has force closure" if closed else "the contacts have no force closure"
        parts = [f"{closure} ({eps}), {'but' if closed else 'and'} no forces within the limits hold this load"]
    else:
        parts = [eps, "force closure ✓" if closed else "no force closure"]
    if plan.payload is not None and not (plan.status == "infeasible" and plan.payload.status == "infeasible"):
        parts.append(payload_text(plan.payload))  # an infeasible plan's "cannot hold even zero load" says it twice
    return " · ".join(parts)


def payload_text(payload: PayloadResult) -> str:
    """The maximum payload in words: its mass, unlimited (no limit binds, e.g. the palm carries it), or none."""
    if payload.status == "bounded":
        if payload.mass < MIN_PAYLOAD_KG:
            return f"cannot hold any load (max payload below {kilograms(MIN_PAYLOAD_KG)})"
        return f"max payload {kilograms(payload.mass)}"
    if payload.status == "unbounded":
        return "max payload unlimited (no friction, torque or force limit binds)"
    return f"no payload: {payload.reason}"


class Panels:
    """The tab's GUI handles; every reader and writer holds the shared guard's lock."""

    def __init__(self, gui: viser.GuiApi, hand_ids: Sequence[str], initial_hand_id: str):
        self.guard = Guard()
        gui.set_panel_label("handbench")
        self.status = gui.add_markdown("Loading the hand…")
        self.quality = gui.add_markdown("")
        self.progress = gui.add_progress_bar(100.0, animated=True, visible=False)
        self.progress_label = gui.add_markdown("")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Hand", viser.Icon.HAND_STOP) as hand_tab:
            self.hand = HandPanel(gui, self.guard, hand_tab, hand_ids, initial_hand_id)
        with tabs.add_tab("Object", viser.Icon.BALL_BASKETBALL):
            self.object = ObjectPanel(gui, self.guard)
        with tabs.add_tab("Forces", viser.Icon.ARROW_BIG_RIGHT) as forces_tab:
            self.forces = ForcesPanel(gui, self.guard, forces_tab)
        with tabs.add_tab("Plots", viser.Icon.CHART_LINE) as plots_tab:
            self.plots = PlotsPanel(gui, self.guard, plots_tab)
        with tabs.add_tab("Scene", viser.Icon.DEVICE_FLOPPY):
            self.scene = ScenePanel(gui, self.guard)
        self.tabs = tabs

    def show_status(self, markdown: str) -> None:
        with self.guard.lock:
            if self.status.content != markdown:  # viser re-parses the markdown on every assignment
                self.status.content = markdown

    def show_quality(self, markdown: str) -> None:
        with self.guard.lock:
            if self.quality.content != markdown:
                self.quality.content = markdown

    def show_progress(self, label: str) -> None:
        """An animated bar and what runs, while a slow job works; empty `label` hides them."""
        with self.guard.lock:
            self.progress.visible = bool(label)
            self.progress_label.content = f"*{label}*" if label else ""

    def show_hand(self, hand: HandModel, q: np.ndarray) -> None:
        self.hand.show_hand(hand, q)
        self.plots.show_hand(hand)
