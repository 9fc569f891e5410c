"""A `SessionView` without viser: inputs set by the test, everything shown recorded (thread-safe)."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from app.core.hand import HandModel
from app.core.plan import GraspPlan
from app.workbench.contract import HandSetup, PlanSettings, SessionInputs, SessionResult
from app.workbench.design_study import DesignInputs, DesignRun
from app.workbench.objects import ObjectInputs
from app.workbench.overlay import Drawn
from app.workbench.panel_grasps import GraspRow, GraspSearchInputs
from app.workbench.simulation import SimInputs, SimRun


class FakeView:
    def __init__(self, hand_id: str = "tiny3", delay_s: float = 0.0):
        self._lock = threading.Lock()
        self.hand_id = hand_id
        self.q: dict[str, float] = {}
        self.obj: ObjectInputs | None = None
        self.pose: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self.settings = PlanSettings()
        self.input_error = ""
        self.plot_inputs: tuple[str, tuple[float, ...] | None] = ("f0", None)
        self.delay_s = delay_s
        self.on_change: Callable[[], None] | None = None
        self.on_action: Callable[[str, Any], None] | None = None
        self.hands_shown: list[str] = []
        self.results: list[SessionResult] = []
        self.qualities: list[GraspPlan] = []
        self.errors: list[tuple[str, str | None]] = []
        self.messages: dict[str, str] = {}
        self.progress: list[str] = []
        self.progress_slots: list[str] = []  # the slot of each progress label
        self.previews: list[dict | None] = []  # hand upload windows shown (None: closed)
        self.plots: dict[str, Any] = {}
        self.choices: tuple[str, ...] = ()
        self.active = 0
        self.max_active = 0
        self.fail_show_hand: set[str] = set()
        self.loads: list[Any] = []  # load cases set by the session (preset picked)
        self.history: tuple[int, int] = (0, 0)  # (undo, redo) steps the Scene tab shows
        self.link = ""  # the share link shown
        self.files: dict[str, bytes] = {}  # files sent for download, by name
        self.png = b"\x89PNG fake"  # what render_png returns
        self.grasp_inputs = GraspSearchInputs("epsilon", 5.0, None)  # the Grasps tab's fields
        self.grasp_lists: list[tuple[list[GraspRow], int | None, str]] = []  # every list shown, in order
        self.grasp_progress: list[float | None] = []  # every progress bar value (None: hidden)
        self.sim_inputs = SimInputs()  # the Simulate tab's fields
        self.simulations: list[tuple[SimRun | None, str]] = []  # (run, message) shown, in order
        self.pin: Any = None  # the Forces tab's pin (None: the pin check is off)
        self.pins = ""  # the pin bars shown
        self.design_inputs = DesignInputs()  # the Design tab's fields
        self.designs: list[tuple[DesignRun | None, int | None, str]] = []  # (run, picked, message) shown, in order
        self.design_progress: list[float | None] = []  # every progress bar value (None: hidden)

    # -- what the test does -----------------------------------------------------------------------
    def set_inputs(self, hand_id: str | None = None, **q_deg: float) -> None:
        with self._lock:
            if hand_id is not None:
                self.hand_id = hand_id
            self.q.update({name: math.radians(v) for name, v in q_deg.items()})

    def set_object(self, hand: HandModel | None = None, choices=None, inputs=None, pose=None, **fields: Any) -> None:
        """As the session calls it, or from a test with field overrides (e.g. mass_g=-5)."""
        with self._lock:
            if choices is not None:
                self.choices = tuple(choices)
            if inputs is not None:
                self.obj = inputs
            if fields:
                assert self.obj is not None
                self.obj = replace(self.obj, **fields)
            if pose is not None:
                self.pose = (tuple(pose[0]), tuple(pose[1]))

    def set_load_case(self, load) -> None:
        self.loads.append(load)
        self.set_settings(margin=load.margin, gravity=tuple(load.gravity))

    def set_settings(self, settings: PlanSettings | None = None, **fields: Any) -> None:
        """As the session calls it (a whole `PlanSettings`), or from a test with field overrides."""
        with self._lock:
            self.settings = replace(settings or self.settings, **fields)

    @property
    def last(self) -> SessionResult:
        return self.results[-1]

    # -- SessionView ------------------------------------------------------------------------------
    def bind(self, on_change: Callable[[], None], on_action: Callable[[str, Any], None]) -> None:
        self.on_change, self.on_action = on_change, on_action

    def read_inputs(self) -> SessionInputs:
        with self._lock:
            return SessionInputs(self.hand_id, dict(self.q), self.obj, self.pose, self.settings, self.input_error)

    def read_plot_inputs(self) -> tuple[str, tuple[float, ...] | None]:
        return self.plot_inputs

    def read_sim_inputs(self) -> SimInputs:
        return self.sim_inputs

    def show_simulation(self, run: SimRun | None, message: str) -> None:
        with self._lock:
            self.simulations.append((run, message))

    def show_hand(self, hand: HandModel, setup: HandSetup) -> None:
        if hand.id in self.fail_show_hand:
            raise RuntimeError(f"cannot draw {hand.id}")
        self.hands_shown.append(hand.id)
        with self._lock:
            self.q = dict(zip(hand.actuated_names, setup.q, strict=True))
            self.choices, self.obj, self.pose = setup.object_choices, setup.object_inputs, setup.object_pose
        if setup.load is not None:
            self.set_load_case(setup.load)

    def set_hand_ids(self, hand_ids: list[str]) -> None:
        self.hand_ids = list(hand_ids)

    def set_volumes(self, volumes) -> None:
        with self._lock:
            self.volumes = dict(volumes)

    def select_hand(self, hand_id: str) -> None:
        with self._lock:
            self.hand_id = hand_id

    def show_hand_preview(self, preview: dict | None) -> None:
        with self._lock:
            self.previews.append(preview)

    def set_joints(self, hand: HandModel, q: np.ndarray) -> None:
        with self._lock:
            self.q = {
                name: math.radians(round(math.degrees(v), 1)) for name, v in zip(hand.actuated_names, q, strict=True)
            }

    def show_result(self, session_id: int, hand: HandModel, result: SessionResult) -> Drawn:
        with self._lock:
            self.active += 1
            self.max_active = max(self.max_active, self.active)
        time.sleep(self.delay_s)
        self.results.append(result)
        with self._lock:
            self.active -= 1
        plan = result.plan
        n = 0 if plan is None or plan.forces is None else len(plan.contacts)
        return Drawn(n, n, n)

    def show_quality(self, plan: GraspPlan) -> None:
        self.qualities.append(plan)

    def read_pin(self) -> Any:
        return self.pin

    def show_pins(self, content: str) -> None:
        self.pins = content

    def show_error(self, session_id: int, message: str, hand: HandModel | None) -> None:
        self.errors.append((message, None if hand is None else hand.id))
        with self._lock:
            if hand is not None:
                self.hand_id = hand.id

    def show_message(self, where: str, message: str) -> None:
        self.messages[where] = message

    def show_progress(self, label: str, slot: str = "job") -> None:
        self.progress.append(label)
        self.progress_slots.append(slot)

    def show_plot(self, key: str, figure: Any) -> None:
        self.plots[key] = figure

    def show_history(self, undo: int, redo: int) -> None:
        self.history = (undo, redo)

    def show_link(self, path: str) -> None:
        self.link = path

    def send_file(self, name: str, data: bytes) -> None:
        self.files[name] = data

    def render_png(self) -> bytes:
        return self.png

    def scene_state(self) -> None:
        return None

    def read_grasp_inputs(self) -> GraspSearchInputs:
        return self.grasp_inputs

    def show_grasps(self, rows, selected: int | None, message: str) -> None:
        with self._lock:
            self.grasp_lists.append((list(rows), selected, message))

    def show_grasp_progress(self, fraction: float | None) -> None:
        with self._lock:
            self.grasp_progress.append(fraction)

    def read_design_inputs(self) -> DesignInputs:
        return self.design_inputs

    def show_design(self, run: DesignRun | None, picked: int | None, message: str) -> None:
        with self._lock:
            self.designs.append((run, picked, message))

    def show_design_progress(self, fraction: float | None) -> None:
        with self._lock:
            self.design_progress.append(fraction)
