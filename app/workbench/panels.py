"""The GUI panel of one tab: the status block on top (`app.workbench.status`, always in view), then the tabs
— Hand, Object, Forces, Plots, Simulate, Scene, Grasps, Design (and View, added by `ClientView`). The status texts are
built here, one way for every hand: units N, N·m, g / kg, ms; symbols μ, λ, ε, ΣFn.

All elements are created through the tab's own `client.gui`, so they are local to that tab.
Programmatic changes are muted (`Guard`): only the user's edits reach the session.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np
import viser

from app.core.gfo import UNDIAGNOSED
from app.core.hand import HandModel
from app.core.memo import PerHand
from app.core.plan import GraspPlan
from app.core.quality import PayloadResult
from app.workbench.guard import Guard
from app.workbench.panel_design import DesignPanel
from app.workbench.panel_forces import ForcesPanel, bar_color, torque_bars_html
from app.workbench.panel_grasps import GraspsPanel
from app.workbench.panel_hand import HandPanel, joint_groups
from app.workbench.panel_object import ObjectPanel
from app.workbench.panel_plots import PlotsPanel
from app.workbench.panel_scene import ScenePanel
from app.workbench.panel_simulate import SimulatePanel
from app.workbench.status import STYLE, StatusBlock

FORCE_RESOLUTION_N = 1e-6  # N: a total force below this is solver round-off (e.g. -2e-17 N), shown as 0
MIN_PAYLOAD_KG = 1e-4  # kg: a payload below 0.1 g is no load at all (e.g. 6.7e-13 kg)


def newtons(value: float) -> str:
    """A force for people: 3 significant digits, round-off shown as 0, undefined as a dash."""
    if not math.isfinite(value):
        return "–"
    return "0 N" if abs(value) < FORCE_RESOLUTION_N else f"{value:.3g} N"


def milliseconds(seconds: float) -> str:
    """A duration for people: 3 significant digits in ms (0.84 ms, 12.3 ms, 1230 ms)."""
    return f"{seconds * 1e3:.3g} ms" if seconds < 1.0 else f"{seconds:.3g} s"


def kilograms(mass: float) -> str:
    """A mass for people: grams below 1 kg (38.5 g), else kg (3.05 kg), 3 significant digits."""
    return f"{mass * 1e3:.3g} g" if mass < 1.0 else f"{mass:.3g} kg"


def hand_line(hand: HandModel | None) -> str:
    """The hand in one line: its id and its joints counted once (linkage3: "11 joints: 4 motors, 6 passive,
    1 coupled"); the title (which often states counts of its own) is the Hand tab's."""
    if hand is None:
        return ""
    drives = Counter(j.drive for j in hand.joints)
    motors = drives.pop("motor", 0)
    rest = "".join(f", {n} {drive}" for drive, n in sorted(drives.items()))
    joints = f"{hand.n_joints} joint{'s' if hand.n_joints != 1 else ''}"
    return f"**{hand.id}** · {joints}: {motors} motor{'s' if motors != 1 else ''}{rest}"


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
    lines.append(f"{len(plan.contacts)} contacts · {total} · solved in {milliseconds(f.solve_time)}")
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


_orders: PerHand[dict[tuple[str, ...], tuple[int, ...]]] = PerHand(lambda hand: {})  # hand -> names -> order


def _slider_order(hand: HandModel, names: tuple[str, ...]) -> tuple[int, ...]:
    """Indices that put `names` in the sliders' order (`panel_hand.joint_groups`); unknown names last."""
    cache = _orders(hand)
    if names not in cache:
        rank = {n: k for k, n in enumerate(n for _, group in joint_groups(hand) for n in group)}
        cache[names] = tuple(sorted(range(len(names)), key=lambda i: rank.get(names[i], len(rank))))
    return cache[names]


class Panels:
    """The tab's GUI handles; every reader and writer holds the shared guard's lock."""

    def __init__(
        self,
        gui: viser.GuiApi,
        hand_ids: Sequence[str],
        initial_hand_id: str,
        session_id: int = 0,
        *,
        uploads: bool = True,
    ):
        self.guard = Guard()
        gui.set_panel_label("handbench")
        self._block = StatusBlock(session_id, plan="Loading the hand…")
        self._progress: dict[str, str] = {}  # slot (job, hand) -> label
        self._torques_key: tuple | None = None  # what the torque bars show now
        self._batching, self._sent = 0, ""
        gui.add_html(STYLE)
        self.header = gui.add_html(self._block.html())  # sticky: always in view
        tabs = gui.add_tab_group()
        with tabs.add_tab("Hand", viser.Icon.HAND_STOP) as hand_tab:
            self.hand = HandPanel(gui, self.guard, hand_tab, hand_ids, initial_hand_id, uploads=uploads)
        with tabs.add_tab("Object", viser.Icon.BALL_BASKETBALL):
            self.object = ObjectPanel(gui, self.guard)
        with tabs.add_tab("Forces", viser.Icon.ARROW_BIG_RIGHT) as forces_tab:
            self.forces = ForcesPanel(gui, self.guard, forces_tab)
        with tabs.add_tab("Plots", viser.Icon.CHART_LINE) as plots_tab:
            self.plots = PlotsPanel(gui, self.guard, plots_tab)
        with tabs.add_tab("Simulate", viser.Icon.PLAYER_PLAY) as simulate_tab:
            self.simulate = SimulatePanel(gui, self.guard, simulate_tab)
        with tabs.add_tab("Scene", viser.Icon.DEVICE_FLOPPY):
            self.scene = ScenePanel(gui, self.guard)
        with tabs.add_tab("Grasps", viser.Icon.HAND_GRAB) as grasps_tab:
            self.grasps = GraspsPanel(gui, self.guard, grasps_tab)
        with tabs.add_tab("Design", viser.Icon.RULER_2) as design_tab:
            self.design = DesignPanel(gui, self.guard, design_tab)
        self.tabs = tabs

    @property
    def status_text(self) -> str:
        """The hand and plan lines shown now (Markdown)."""
        with self.guard.lock:
            return f"{self._block.hand}\n\n{self._block.plan}"

    @property
    def quality_text(self) -> str:
        with self.guard.lock:
            return self._block.quality

    @property
    def progress_text(self) -> str:
        with self.guard.lock:
            return self._block.progress

    def show_status(self, hand: HandModel | None, markdown: str) -> None:
        self._show(hand=hand_line(hand), plan=markdown)

    def show_quality(self, markdown: str) -> None:
        self._show(quality=markdown)

    def show_progress(self, label: str, slot: str = "job") -> None:
        """An animated bar and what runs, while slow work runs in `slot` (a job, loading a hand); an empty
        `label` ends that slot's (the newest label of a slot still running is shown)."""
        with self.guard.lock:
            self._progress.pop(slot, None)
            if label:
                self._progress[slot] = label
            self._show(progress=next(reversed(self._progress.values()), ""))

    def show_torques(self, hand: HandModel | None, names=(), utilisation: np.ndarray | None = None) -> None:
        """The torque bars of every joint, in the sliders' order (by finger, thumb first): these `names`' values
        (`utilisation`), or the hand's actuated joints without a bar when there are no forces (None); the hand's
        passive joints are labelled so. Rebuilt only when what they show changes: a whole percentage or a colour."""
        key: tuple | None = None
        if utilisation is not None:
            u = np.asarray(utilisation, dtype=float)
            shown = np.round(np.nan_to_num(u, nan=-1.0) * 100)
            key = (tuple(names), shown.tobytes(), tuple(bar_color(x) for x in u.tolist()))
        elif hand is not None:
            key = (hand.id,)
        with self.guard.lock:
            if key == self._torques_key:
                return
            self._torques_key = key
            if hand is None:
                self._show(torques="")
                return
            passive = frozenset(j.name for j in hand.joints if j.drive == "passive")
            if utilisation is None:
                names, values, note = hand.actuated_names, np.full(hand.n_act, np.nan), "no forces"
            else:
                order = list(_slider_order(hand, tuple(names)))
                names, values, note = [names[i] for i in order], np.asarray(utilisation, float)[order], ""
            self._show(torques=torque_bars_html(names, values, passive, note=note))

    @contextmanager
    def batch(self) -> Iterator[None]:
        """Changes to the status block inside are sent as one message, at the end."""
        with self.guard.lock:
            self._batching += 1
            try:
                yield
            finally:
                self._batching -= 1
                self._send()

    def _show(self, **fields: str) -> None:
        with self.guard.lock:
            self._block = self._block.with_(**fields)
            self._send()

    def _send(self) -> None:
        with self.guard.lock:
            if self._batching:
                return
            content = self._block.html()
            if content != self._sent:  # viser re-renders the element on every assignment
                self._sent = self.header.content = content

    def show_hand(self, hand: HandModel, q: np.ndarray) -> None:
        self.hand.show_hand(hand, q)
        self.plots.show_hand(hand)
        self.grasps.show_hand(hand)
        self.simulate.show_hand(hand)
        self.design.show_hand(hand)
