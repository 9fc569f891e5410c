"""One browser tab's workbench session: read inputs -> compute -> show, with a coalescing pipeline.

A `Session` owns one hand, one object and one configuration; it knows the browser only through a
`SessionView` (`app.workbench.contract`: the tab's GUI and scene). Viser runs GUI callbacks on a
thread pool, possibly out of order, so `request_update()` never takes an input value from the caller:
it only marks the session dirty, and the one thread that is computing re-reads the newest inputs from
the view before each pass. Requests that arrive while a pass runs collapse into one more pass — never a
backlog, never a stale value.

The parts: the contract with the view (`contract.py`), the state and its lock (`state.py`), one pass
as plain functions (`pipeline.py`: the fast path, `plan_grasp` with `quality=False` and
`diagnose=False`), and the buttons (`actions/`: closing the hand, the on-demand plan, quality once the
inputs are quiet, plots, uploads — slow work on the session's worker thread, `app.workbench.jobs`;
a job's result is shown only if the inputs it was computed for are still the newest). This module
composes them.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app.core.errors import HandbenchError
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.workbench import objects, scene_file
from app.workbench.actions import ACTIONS
from app.workbench.actions.grasp import QUALITY_DELAY_S, after_pass
from app.workbench.contract import (
    HandSetup,
    PlanSettings,
    SceneState,
    SessionInputs,
    SessionResult,
    SessionSnapshot,
    SessionView,
)
from app.workbench.design_study import DesignRun
from app.workbench.designed_hands import DesignedHands
from app.workbench.hands import HandLibrary, HandUploads
from app.workbench.history import History
from app.workbench.jobs import Worker
from app.workbench.objects import ObjectCache
from app.workbench.pipeline import (
    SLIDER_TOLERANCE,
    PoseMemo,
    compute,
    error_message,
    grasp_request,
    link_poses,
    q_from_inputs,
    status_changed,
    undiagnosed,
)
from app.workbench.scene_file import Scene
from app.workbench.scene_store import SharedScenes
from app.workbench.state import SessionState

__all__ = [
    "QUALITY_DELAY_S",
    "SLIDER_TOLERANCE",
    "HandSetup",
    "PlanSettings",
    "SceneState",
    "Session",
    "SessionInputs",
    "SessionResult",
    "SessionSnapshot",
    "SessionView",
    "compute",
    "grasp_request",
    "link_poses",
    "q_from_inputs",
    "status_changed",
    "undiagnosed",
]

log = logging.getLogger(__name__)


class Session:
    """One tab: its hand, configuration and last result, updated by a coalescing pipeline."""

    def __init__(
        self,
        session_id: int,
        library: HandLibrary,
        view: SessionView,
        *,
        shared: SharedScenes | None = None,
        keep: Callable[[Scene], None] | None = None,
        uploads: HandUploads | None = None,
    ):
        """`shared`: where "Share link" stores scenes; `keep`: called with the scene of every pass (the
        tab's latest, for a reload); `uploads`: adds hands uploaded in the tab (None: not offered)."""
        self.session_id = session_id
        self.library = DesignedHands(library)  # the app's hands and the ones this tab's Design tab rebuilt
        self.uploads = uploads  # adds hands uploaded in the tab (None: not offered)
        self.view = view
        self.state = SessionState()
        self.history = History()
        self.shared = shared
        self._keep = keep
        self._objects = ObjectCache()  # the rest: the passing thread's own, no lock
        self._poses = PoseMemo()
        self._pose_memo: tuple[object, np.ndarray] = (None, np.eye(4))  # (gizmo pose, its T_world_object)
        self.worker = Worker(f"session-{session_id}-jobs", on_progress=view.show_progress)
        self.sim_worker = Worker(
            f"session-{session_id}-sim", on_progress=lambda label: view.show_progress(label, "sim")
        )
        self.design_worker = Worker(
            f"session-{session_id}-design", on_progress=lambda label: view.show_progress(label, "design")
        )
        self.design_run: DesignRun | None = None  # the Design tab's last finished run
        self.design_runs = 0  # runs started in this tab
        view.bind(self.request_update, self.request_action)

    # ---- the fast path ------------------------------------------------------------------------
    def request_update(self) -> None:
        """Ask for a pass with the newest inputs; returns at once if another thread is computing."""
        if not self.state.begin_request():
            return
        try:
            while self.state.claim_pass():
                self._run_pass()
        except BaseException:
            self.state.leave_busy()
            raise

    def _run_pass(self) -> None:
        """Read inputs, (re)load the hand if the picker changed, compute, show. Only the busy thread runs this."""
        with self.state.lock:
            current, q = self.state.hand, self.state.q
        hand, rebuilding, loading, t0 = current, False, False, 0.0
        try:
            pending = self.state.take_scene()
            inputs = self.view.read_inputs()
            if hand is None or inputs.hand_id != hand.id:
                loading, t0 = True, time.perf_counter()  # until the new hand's first frame is drawn
                self.view.show_progress(f"Loading {inputs.hand_id}…", "hand")
                hand = self.library.get_hand(inputs.hand_id)
                rebuilding = True  # from here on a failure leaves the view half rebuilt
                q = self._show_new_hand(hand)
                inputs = self.view.read_inputs()
            shown = None if pending is None else self._apply_scene(hand, pending)
            if shown is not None:
                q, inputs = shown, self.view.read_inputs()
            q = q_from_inputs(hand, inputs.q, q)
            obj, object_error = self._object(hand, inputs)
            result = compute(hand, q, obj, inputs.settings, object_error=object_error, pose_fn=self._poses)
        except Exception as exc:
            if not isinstance(exc, HandbenchError):  # a bug: keep the tab alive and say so
                log.exception("session %d: update failed", self.session_id)
            self._fail(error_message(exc), current, rebuild=rebuilding)
            if loading:
                self.view.show_progress("", "hand")
            return
        generation = self.state.record_pass(hand, q, result)
        if generation is not None:
            self._show_pass(hand, result, generation, object_error or inputs.input_error)
            if not (object_error or inputs.input_error):
                self._remember(hand, q, inputs, result)
        if loading:
            with self.state.lock:
                self.state.hand_load_s = time.perf_counter() - t0
            self.view.show_progress("", "hand")

    def _show_new_hand(self, hand: HandModel) -> np.ndarray:
        """Rebuild the tab for a newly picked hand, in its open pose; that pose (rad)."""
        q = np.clip(objects.open_pose(hand, None), hand.lower, hand.upper)
        with self.state.lock:
            self.state.last_object = None
        self.view.show_hand(hand, self._setup(hand, q))
        return q

    def _show_pass(self, hand: HandModel, result: SessionResult, generation: int, field_error: str) -> None:
        """Draw a recorded pass, say what is wrong with the fields, then queue its quality."""
        try:
            with self.state.draw_lock:
                drawn = self.view.show_result(self.session_id, hand, result)
                self.state.record_drawn(result.plan, drawn)
            self.say("fields", field_error)
        except Exception:  # e.g. the tab closed while drawing; the next pass (if any) draws afresh
            log.exception("session %d: drawing failed", self.session_id)
            return
        after_pass(self, hand, result, generation)

    def _setup(self, hand: HandModel, q: np.ndarray) -> HandSetup:
        inputs = objects.default_inputs(hand)
        preset = objects.document_preset(hand, inputs.choice, inputs.case)
        note = preset.note if preset is not None else ""
        with self.state.lock:
            upload = self.state.upload
        return HandSetup(
            q,
            link_poses(hand, q),
            objects.choices(hand, upload),
            inputs,
            objects.preset_pose(hand, inputs.choice, inputs, upload),
            note,
            objects.load_case(hand, inputs.choice, inputs.case),
            objects.mesh_volumes(hand, upload),
        )

    def _object(self, hand: HandModel, inputs: SessionInputs) -> tuple[GraspObject | None, str]:
        """The object the fields describe, at the gizmo's pose; on bad fields the last valid one, and why."""
        pose = inputs.object_pose or ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
        last_pose, T = self._pose_memo  # a slider pass leaves the pose as it was: same T, same placed object
        if pose != last_pose:
            T = objects.T_from_pose(*pose)
            self._pose_memo = (pose, T)
        with self.state.lock:
            upload, last = self.state.upload, self.state.last_object
        if inputs.obj is None:
            return (last.with_pose(T) if last is not None else None), inputs.input_error
        try:
            obj = self._objects.build(hand, inputs.obj, upload, T)
        except HandbenchError as exc:
            return (last.with_pose(T) if last is not None else None), exc.message
        with self.state.lock:
            self.state.last_object = obj
        return obj, ""

    # ---- scenes: undo, files, links ----------------------------------------------------------------
    def _remember(self, hand: HandModel, q: np.ndarray, inputs: SessionInputs, result: SessionResult) -> None:
        """The pass's scene: a step of the history, and the tab's latest (for a reload)."""
        names = dict(zip(hand.actuated_names, map(float, q), strict=True))
        scene = scene_file.scene_of(hand.id, names, inputs.obj, result.obj, inputs.object_pose, inputs.settings)
        self.history.record(scene)
        self.view.show_history(*self.history.counts())
        if self._keep is not None:
            self._keep(scene)

    def check_scene(self, scene: Scene, upload: objects.Upload | None = None) -> Scene:
        """`scene` checked against its hand (built if need be) and `upload` (default: this tab's upload);
        InvalidInputError / HandNotFoundError name what cannot be shown."""
        if upload is None:
            with self.state.lock:
                upload = self.state.upload
        return scene_file.resolve(self.library.get_hand(scene.hand_id), scene, upload)

    def open_scene(self, scene: Scene) -> None:
        """Show `scene` at the next pass (its hand first, if it is another)."""
        with self.state.lock:
            self.state.pending_scene = scene
        self.view.select_hand(scene.hand_id)
        self.request_update()

    def _apply_scene(self, hand: HandModel, scene: Scene) -> np.ndarray | None:
        """Put the tab's joints, object, pose and settings at `scene` (its hand is shown); its q (rad), or
        None, and the panel says why, if it cannot be shown."""
        with self.state.lock:
            upload = self.state.upload
        try:
            scene = scene_file.resolve(hand, scene, upload)
        except HandbenchError as exc:
            self.history.cancel_expected()
            self.say("scene", exc.message)
            return None
        q = np.clip(hand.q_from_names(dict(scene.q)), hand.lower, hand.upper)
        with self.state.lock:
            if self.state.hand is hand:  # a newly picked hand's q is kept with it by the pass (record_pass): the
                self.state.q = q  # state never pairs one hand with another's joints (a snapshot zips the two)
        if scene.obj is not None:
            choices = objects.choices(hand, upload)
            self.view.set_object(hand, choices, scene_file.object_inputs(scene.obj), scene_file.pose_of(scene.obj))
        self.view.set_settings(scene.settings)
        self.view.set_joints(hand, q)
        return q

    # ---- what the actions use -----------------------------------------------------------------
    def request_action(self, name: str, payload: Any = None) -> None:
        """A button (`app.workbench.actions.ACTIONS`): quick ones set inputs and update; slow ones become jobs."""
        with self.state.lock:
            hand, closed = self.state.hand, self.state.closed
        if hand is None or closed:
            return
        if name not in ACTIONS:
            raise ValueError(f"unknown action {name!r}; valid: {', '.join(ACTIONS)}")
        ACTIONS[name](self, hand, payload)

    def current(self, hand: HandModel) -> tuple[np.ndarray, GraspObject | None, PlanSettings, int]:
        """The configuration (rad), object and settings the tab shows now, and the request count they belong to."""
        inputs = self.view.read_inputs()
        with self.state.lock:
            q, requests = self.state.q.copy(), self.state.requests
        obj, _ = self._object(hand, inputs)
        return q_from_inputs(hand, inputs.q, q), obj, inputs.settings, requests

    def set_q(self, hand: HandModel, q: np.ndarray, *, update: bool = True) -> None:
        """Put the joints at `q` (rad, clipped to the limits) and the sliders with them; then a pass."""
        q = np.clip(np.asarray(q, dtype=float), hand.lower, hand.upper)
        with self.state.lock:
            if self.state.hand is not hand:
                return
            self.state.q = q
        self.view.set_joints(hand, q)
        if update:
            self.request_update()

    def say(self, where: str, message: str) -> None:
        """Show (or clear, with "") the message of one place: fields (object fields, per pass), object, plots."""
        if self.state.set_message(where, message):
            self.view.show_message(where, message)

    def hands_changed(self, ids: list[str]) -> None:
        """The library's hands are now `ids` (one was uploaded or deleted): offer them in the picker."""
        if not self.closed:
            self.view.set_hand_ids(list(ids))

    # ---- state --------------------------------------------------------------------------------
    def snapshot(self) -> SessionSnapshot:
        """A consistent copy of the state."""
        busy = self.worker.busy + self.sim_worker.busy + self.design_worker.busy
        return self.state.snapshot(self.session_id, busy, self.view.scene_state())

    @property
    def result(self) -> SessionResult | None:
        """The last finished pass, if any."""
        with self.state.lock:
            return self.state.result

    def close(self) -> None:
        """Stop updating (the tab is gone); a pass in flight finishes without drawing."""
        self.state.close()
        self.worker.close()
        self.sim_worker.close()
        self.design_worker.close()

    @property
    def closed(self) -> bool:
        return self.state.is_closed()

    def _fail(self, message: str, hand: HandModel | None, *, rebuild: bool) -> None:
        """Record the error, put the picker back on `hand`; after a half-done rebuild, redo `hand` once."""
        if self.state.record_failure(message, hand, rebuild=rebuild):
            self.view.show_error(self.session_id, message, hand)
