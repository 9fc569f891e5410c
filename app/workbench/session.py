"""One browser tab's workbench state and its update pipeline: read inputs -> compute -> show.

A `Session` owns one hand, one object and one configuration; it knows the browser only through a
`SessionView` (the tab's GUI and scene). Viser runs GUI callbacks on a thread pool, possibly out of
order, so `request_update()` never takes an input value from the caller: it only marks the session
dirty, and the one thread that is computing re-reads the newest inputs from the view before each
pass. Requests that arrive while a pass runs collapse into one more pass — never a backlog, never a
stale value.

A pass is the fast path (kinematics -> contacts -> forces -> redraw, a few ms): `compute` calls the
core's one pipeline, `plan_grasp`, with `quality=False` and `diagnose=False` (an infeasible plan
says so without the re-solves that name its cause). Everything slower runs on the session's worker
thread (`app.workbench.jobs`): quality (ε, payload) and the cause of an infeasible plan once the
inputs are quiet, closing the hand, the on-demand plan, plots, reading an uploaded mesh. A job's
result is shown only if the inputs it was computed for are still the newest.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from app.core import defaults
from app.core.contact import close_until_contact
from app.core.errors import HandbenchError
from app.core.gfo import UNDIAGNOSED
from app.core.hand import HandModel
from app.core.kinematics import finger_actuated
from app.core.memo import PerHand
from app.core.objects import GraspObject
from app.core.plan import GraspPlan, GraspRequest, plan_grasp
from app.core.rotations import wxyz_from_matrices
from app.workbench import objects, plots
from app.workbench.drawing import visual_links
from app.workbench.hands import HandLibrary, hand_ids
from app.workbench.jobs import Job, Worker
from app.workbench.objects import LoadCase, ObjectCache, ObjectInputs, Upload
from app.workbench.overlay import Drawn

log = logging.getLogger(__name__)

QUALITY_DELAY_S = 0.15  # quality waits for this long a pause in the updates (e.g. a drag that stops)
SLIDER_TOLERANCE = np.radians(0.0501)  # a slider within half a step of the exact value keeps the exact value


@dataclass(frozen=True)
class PlanSettings:
    """How forces are planned (the Forces tab)."""

    live: bool = True  # re-plan on every change (else only on "Plan grasp forces")
    method: str = defaults.METHOD  # socp | iterative
    margin: float = defaults.MARGIN  # lambda >= 1: cones tightened to mu / lambda (document 000's 1.2)
    gravity: tuple[float, float, float] = defaults.GRAVITY  # m/s^2, world (= hand base)
    wrench: tuple[float, ...] = (0.0,) * 6  # extra wrench on the object: N, N·m about its centre of mass
    newtons_per_cm: float = 0.0  # arrow scale; 0 = automatic


@dataclass(frozen=True)
class SessionInputs:
    """What the user has set in the tab, read from the view at the start of a pass."""

    hand_id: str  # the hand picker's choice
    q: Mapping[str, float]  # actuated joint name -> value (rad); names missing here stay where they are
    obj: ObjectInputs | None = None  # None: no object, or fields that do not parse (see input_error)
    object_pose: tuple[tuple[float, ...], tuple[float, ...]] | None = None  # gizmo position (m), wxyz
    settings: PlanSettings = PlanSettings()
    input_error: str = ""  # why `obj` is None, if it is


@dataclass(frozen=True)
class HandSetup:
    """What the view needs to (re)build a tab for a newly picked hand."""

    q: np.ndarray  # (n_actuated,) rad: the preset's open pose
    link_poses: np.ndarray  # (n_links, 4, 4), `visual_links(hand)` order
    object_choices: tuple[str, ...]
    object_inputs: ObjectInputs
    object_pose: tuple[tuple[float, ...], tuple[float, ...]]  # position (m), wxyz
    object_note: str = ""
    load: LoadCase | None = None  # the object's preset's margin and gravity (None: not a preset)


@dataclass(frozen=True)
class SessionResult:
    """The outcome of one pass."""

    hand_id: str
    q: np.ndarray  # (n_actuated,) rad, in the hand's actuated order, clipped to its limits
    joint_values: dict[str, float]  # every movable joint (couplings applied), rad
    elapsed_s: float  # time spent computing this result, s
    link_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))  # (n_links, 4, 4) world
    obj: GraspObject | None = None
    settings: PlanSettings = PlanSettings()
    plan: GraspPlan | None = None  # None when live planning is off, or without an object
    request: GraspRequest | None = None  # what `plan` answered (quality=False, diagnose=False)
    object_error: str = ""  # the object fields are invalid; `obj` is the last valid object
    plan_error: str = ""  # the settings are invalid (e.g. lambda < 1)


@dataclass(frozen=True)
class SceneState:
    """Where a tab's 3-D view looks from and where its object gizmo is: enough to aim a mouse at the
    gizmo (the browser tests drag it)."""

    camera_position: tuple[float, float, float]  # m, world
    camera_wxyz: tuple[float, float, float, float]  # R_world_camera, OpenCV convention: +z forward, +y down
    fov: float  # rad, vertical field of view
    image_size: tuple[int, int]  # px, width and height of the canvas
    gizmo_position: tuple[float, float, float]  # m, world
    gizmo_wxyz: tuple[float, float, float, float]
    gizmo_scale: float  # m, length of its arrows


@dataclass(frozen=True)
class SessionSnapshot:
    """A read-only copy of a session's state, e.g. for `GET /api/v1/workbench/sessions`."""

    session_id: int  # the viser client id of the tab
    hand_id: str | None  # None until the first pass has loaded a hand
    q: dict[str, float] = field(default_factory=dict)  # actuated joint name -> rad
    passes: int = 0  # completed update passes
    requests: int = 0  # update requests received (passes <= requests: the rest were coalesced)
    error: str | None = None  # message of the last failed pass, if the last pass failed
    object: str | None = None  # name of the object in the hand
    live: bool = True
    contacts: int = 0  # contacts of the plan shown
    status: str | None = None  # feasible | infeasible | penetrating | None (no plan shown)
    reason: str = ""
    warnings: tuple[str, ...] = ()  # the plan's warnings, as the status line shows them
    max_penetration: float = 0.0  # m, deepest hand link inside the object
    penetrating_links: tuple[str, ...] = ()  # links deeper than the tolerance, deepest first
    penetration_markers: int = 0  # red markers drawn at the penetrating links
    total_normal_force: float | None = None  # N
    epsilon: float | None = None  # once quality is computed
    payload_kg: float | None = None
    arrows: int = 0  # force arrows drawn
    cones: int = 0  # friction cones drawn
    message: str = ""  # the last input problem shown in the panel (object fields, upload, plots)
    busy: tuple[str, ...] = ()  # background jobs running or waiting
    upload: str | None = None  # name of the uploaded mesh the session keeps
    object_position: tuple[float, ...] | None = None  # m, world: where the last pass placed the object
    object_wxyz: tuple[float, ...] | None = None
    scene: SceneState | None = None  # the tab's camera and gizmo, as the browser last reported them


class SessionView(Protocol):
    """The tab as the session sees it; `app.workbench.view.ClientView` is the viser implementation."""

    def bind(self, on_change: Callable[[], None], on_action: Callable[[str, Any], None]) -> None:
        """Call `on_change()` whenever the user changes an input, `on_action(name, payload)` on buttons."""

    def read_inputs(self) -> SessionInputs:
        """The inputs as they are now (called from the computing thread)."""

    def read_plot_inputs(self) -> tuple[str, tuple[float, ...] | None]:
        """The plots tab's finger and motor torques (N·m; None = limits); InvalidInputError if unparsable."""

    def show_hand(self, hand: HandModel, setup: HandSetup) -> None:
        """Rebuild the hand-dependent GUI and drawing for `hand`."""

    def set_hand_ids(self, hand_ids: list[str]) -> None:
        """Offer these hands in the picker."""

    def set_joints(self, hand: HandModel, q: np.ndarray) -> None:
        """Put the sliders at `q` (rad) without it counting as a user edit."""

    def set_object(self, hand: HandModel, choices: tuple[str, ...] | None, inputs: ObjectInputs | None,
                   pose: tuple[tuple[float, ...], tuple[float, ...]] | None) -> None:
        """Update the object picker's choices / fields / gizmo pose (None: leave as is)."""

    def set_load_case(self, load: LoadCase) -> None:
        """Put the Forces tab's margin and gravity at a preset's, without it counting as a user edit."""

    def show_result(self, session_id: int, hand: HandModel, result: SessionResult) -> Drawn:
        """Draw a finished pass (or an on-demand plan); return what was drawn."""

    def show_quality(self, plan: GraspPlan) -> None:
        """Show ε, force closure and payload of `plan` (a plan with quality)."""

    def show_error(self, session_id: int, message: str, hand: HandModel | None) -> None:
        """Tell the user a pass failed, and put the picker back on `hand`."""

    def show_message(self, where: str, message: str) -> None:
        """A problem with the user's input: `where` is fields (object fields), object (upload, closing,
        planning) or plots; empty clears it."""

    def show_progress(self, label: str) -> None:
        """Slow work running (`label`), or done (empty)."""

    def show_plot(self, key: str, figure: Any) -> None:
        """Show a plotly figure: 'torques', 'force_map' (Plots tab) or 'utilisation' (Forces tab)."""

    def scene_state(self) -> SceneState | None:
        """The tab's camera and gizmo (None before the browser reported its camera)."""


def grasp_request(hand: HandModel, q: np.ndarray, obj: GraspObject, settings: PlanSettings, *,
                  quality: bool = False, diagnose: bool = True) -> GraspRequest:
    """The core request for this tab's state."""
    return GraspRequest(hand=hand, q=q, obj=obj, mu=obj.mu, margin=settings.margin,
                        gravity=np.asarray(settings.gravity, dtype=float),
                        external_wrench=np.asarray(settings.wrench, dtype=float), method=settings.method,
                        quality=quality, diagnose=diagnose)


def undiagnosed(plan: GraspPlan | None) -> bool:
    """An infeasible plan whose cause is not known yet (the fast path skips the diagnosis)."""
    return plan is not None and plan.forces is not None and plan.status == "infeasible" and plan.reason == UNDIAGNOSED


def status_changed(live: GraspPlan | None, full: GraspPlan) -> bool:
    """The full plan (quality, diagnosis) says something the fast one's status line did not: its cause, or
    a warning only quality finds (no force closure)."""
    return live is None or undiagnosed(live) or (live.status, live.reason, live.warnings) != (
        full.status, full.reason, full.warnings)


_visual_frames: PerHand[list[int]] = PerHand(lambda hand: [hand.frame_id(name) for name in visual_links(hand)])


def link_poses(hand: HandModel, q: np.ndarray, data: Any = None) -> np.ndarray:
    """(n_links, 4, 4) world poses of the links the drawing shows (the hand base is the world frame).

    `data`: a `pin.Data` of `hand.model` to compute in (default a new one, ~50 µs for the 20-DOF hand).
    Joint placements, then only the drawn frames (reading `data.oMf[i]` costs more than updating it)."""
    ids = _visual_frames(hand)
    model, data = hand.model, data if data is not None else hand.create_data()
    pin.forwardKinematics(model, data, hand.q_joints(hand.check_q(q)))
    return np.array([pin.updateFramePlacement(model, data, i).homogeneous for i in ids]).reshape(-1, 4, 4)


class _PoseMemo:
    """The last configuration's link poses: an object drag leaves q unchanged, so no kinematics."""

    def __init__(self) -> None:
        self._key: tuple[int, bytes] | None = None
        self._poses = np.zeros((0, 4, 4))
        self._data: tuple[HandModel | None, Any] = (None, None)  # the pin.Data it computes in, per hand

    def __call__(self, hand: HandModel, q: np.ndarray) -> np.ndarray:
        key = (id(hand), np.asarray(q, dtype=float).tobytes())
        if key != self._key:
            owner, data = self._data
            if owner is not hand:
                self._data = (hand, data := hand.create_data())
            self._poses, self._key = link_poses(hand, q, data), key
        return self._poses


def compute(hand: HandModel, q: np.ndarray, obj: GraspObject | None = None, settings: PlanSettings = PlanSettings(),
            *, object_error: str = "", pose_fn: Callable[[HandModel, np.ndarray], np.ndarray] = link_poses
            ) -> SessionResult:
    """The per-pass computation: link poses, and (live, with an object) the fast plan: no quality, and
    an infeasible plan undiagnosed (`undiagnosed(plan)`; the quality job names the cause)."""
    start = time.perf_counter()
    joint_values = hand.joint_values(q)
    poses = pose_fn(hand, q)
    plan = request = None
    plan_error = ""
    if obj is not None and settings.live:
        request = grasp_request(hand, q, obj, settings, diagnose=False)
        try:
            plan = plan_grasp(request)
        except HandbenchError as exc:  # invalid settings: say so, keep drawing the hand
            plan_error, request = exc.message, None
    return SessionResult(hand.id, q, joint_values, time.perf_counter() - start, poses, obj, settings, plan, request,
                         object_error, plan_error)


def q_from_inputs(hand: HandModel, inputs: Mapping[str, float], current: np.ndarray) -> np.ndarray:
    """Actuated vector (rad) in `hand`'s order: `inputs` where named, else `current`, clipped to limits.

    A slider shows 0.1° steps; a value within half a step of `current` keeps `current` (e.g. the exact
    angle close-until-contact found)."""
    q = np.array(current, dtype=float, copy=True)
    for i, name in enumerate(hand.actuated_names):
        if name in inputs and abs(float(inputs[name]) - q[i]) > SLIDER_TOLERANCE:
            q[i] = float(inputs[name])
    return np.clip(q, hand.lower, hand.upper)


class Session:
    """One tab: its hand, configuration and last result, updated by a coalescing pipeline."""

    def __init__(self, session_id: int, library: HandLibrary, view: SessionView):
        self.session_id = session_id
        self._library = library
        self._view = view
        self._lock = threading.Lock()  # guards every attribute below
        self._draw_lock = threading.Lock()  # one drawer at a time: a pass, or a job showing its result
        self._hand: HandModel | None = None
        self._q: np.ndarray = np.zeros(0)
        self._result: SessionResult | None = None
        self._shown: GraspPlan | None = None  # the plan drawn now (a pass's, or the on-demand one)
        self._drawn = Drawn()
        self._error: str | None = None
        self._messages: dict[str, str] = {}  # where -> the message shown there
        self._dirty = False
        self._busy = False
        self._closed = False
        self._passes = 0
        self._requests = 0
        self._generation = 0  # passes shown; a quality job belongs to one generation
        self._objects = ObjectCache()
        self._poses = _PoseMemo()
        self._pose_memo: tuple[object, np.ndarray] = (None, np.eye(4))  # (gizmo pose, its T_world_object)
        self._last_object: GraspObject | None = None
        self._upload: Upload | None = None
        self.worker = Worker(f"session-{session_id}-jobs", on_progress=view.show_progress)
        view.bind(self.request_update, self.request_action)

    # ---- the fast path ------------------------------------------------------------------------
    def request_update(self) -> None:
        """Ask for a pass with the newest inputs; returns at once if another thread is computing."""
        with self._lock:
            if self._closed:
                return
            self._requests += 1
            self._dirty = True
            if self._busy:
                return
            self._busy = True
        try:
            while self._claim_pass():
                self._run_pass()
        except BaseException:
            with self._lock:
                self._busy = False
            raise

    def _claim_pass(self) -> bool:
        """Take the pending request, or leave the busy state; atomic, so no request is ever dropped."""
        with self._lock:
            if self._closed or not self._dirty:
                self._busy = False
                return False
            self._dirty = False
            return True

    def _run_pass(self) -> None:
        """Read inputs, (re)load the hand if the picker changed, compute, show. Only the busy thread runs this."""
        with self._lock:
            current, q = self._hand, self._q
        hand, rebuilding = current, False
        try:
            inputs = self._view.read_inputs()
            if hand is None or inputs.hand_id != hand.id:
                hand = self._library.get_hand(inputs.hand_id)
                q, rebuilding = np.clip(objects.open_pose(hand, None), hand.lower, hand.upper), True
                with self._lock:
                    self._last_object = None
                self._view.show_hand(hand, self._setup(hand, q))
                inputs = self._view.read_inputs()
            q = q_from_inputs(hand, inputs.q, q)
            obj, object_error = self._object(hand, inputs)
            result = compute(hand, q, obj, inputs.settings, object_error=object_error, pose_fn=self._poses)
        except Exception as exc:
            if not isinstance(exc, HandbenchError):  # a bug: keep the tab alive and say so
                log.exception("session %d: update failed", self.session_id)
            message = exc.message if isinstance(exc, HandbenchError) else f"internal error: {exc!r}"
            self._fail(message, current, rebuild=rebuilding)
            return
        with self._lock:
            if self._closed:
                return
            self._hand, self._q, self._result, self._error = hand, q, result, None
            self._passes += 1
            self._generation += 1
            generation = self._generation
        try:
            with self._draw_lock:
                drawn = self._view.show_result(self.session_id, hand, result)
                with self._lock:
                    self._shown, self._drawn = result.plan, drawn
            self._say("fields", object_error or inputs.input_error)
        except Exception:  # e.g. the tab closed while drawing; the next pass (if any) draws afresh
            log.exception("session %d: drawing failed", self.session_id)
            return
        self._after_pass(hand, result, generation)

    def _setup(self, hand: HandModel, q: np.ndarray) -> HandSetup:
        inputs = objects.default_inputs(hand)
        own = {p.name + objects.DOCUMENT_SUFFIX: p for p in objects.hand_presets(hand)}
        note = own[inputs.choice].note if inputs.choice in own else ""
        with self._lock:
            upload = self._upload
        return HandSetup(q, link_poses(hand, q), objects.choices(hand, upload), inputs,
                         objects.preset_pose(hand, inputs.choice, inputs, upload), note,
                         objects.load_case(hand, inputs.choice))

    def _object(self, hand: HandModel, inputs: SessionInputs) -> tuple[GraspObject | None, str]:
        """The object the fields describe, at the gizmo's pose; on bad fields the last valid one, and why."""
        pose = inputs.object_pose or ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
        last_pose, T = self._pose_memo  # a slider pass leaves the pose as it was: same T, same placed object
        if pose != last_pose:
            T = objects.T_from_pose(*pose)
            self._pose_memo = (pose, T)
        with self._lock:
            upload, last = self._upload, self._last_object
        if inputs.obj is None:
            return (last.with_pose(T) if last is not None else None), inputs.input_error
        try:
            obj = self._objects.build(hand, inputs.obj, upload, T)
        except HandbenchError as exc:
            return (last.with_pose(T) if last is not None else None), exc.message
        with self._lock:
            self._last_object = obj
        return obj, ""

    def _after_pass(self, hand: HandModel, result: SessionResult, generation: int) -> None:
        """Queue quality (and the cause of an infeasible plan) for this pass's plan, once the updates pause
        (not for a penetrating plan: its status line is final)."""
        plan, request = result.plan, result.request
        if plan is None or plan.forces is None or request is None or plan.status == "penetrating":
            self.worker.cancel("quality")  # a penetrating plan has no quality (plan_grasp skips it)
            return
        def run() -> tuple[GraspPlan, GraspRequest]:  # the request is built here, off the pass's thread
            full = replace(request, quality=True, diagnose=True)
            return plan_grasp(full), full

        self.worker.submit(Job(
            "quality", run=run, apply=lambda answer: self._show_quality(hand, result, generation, *answer),
            fail=lambda exc: self._quality_failed(exc),
            is_current=lambda: self._generation == generation,
        ), delay=QUALITY_DELAY_S)

    def _quality_failed(self, exc: Exception) -> None:
        log.warning("session %d: quality failed: %s", self.session_id, exc)
        self._say("object", f"grasp quality (ε, payload, an infeasible plan's cause) failed: {_message(exc)}")

    def _show_quality(self, hand: HandModel, result: SessionResult, generation: int, plan: GraspPlan,
                      request: GraspRequest) -> None:
        """Show the quality of pass `generation`'s plan; if the full plan's status line differs (an undiagnosed
        plan's cause, the least-relaxed forces as arrows; a warning only quality finds), draw the full one."""
        with self._draw_lock:
            with self._lock:
                if self._generation != generation or self._closed:
                    return
            drawn = None
            if status_changed(result.plan, plan):
                drawn = self._view.show_result(self.session_id, hand, replace(result, plan=plan, request=request))
            self._view.show_quality(plan)
            with self._lock:
                self._shown = plan
                if drawn is not None:
                    self._drawn = drawn

    # ---- actions (buttons) ---------------------------------------------------------------------
    def request_action(self, name: str, payload: Any = None) -> None:
        """A button: quick ones set inputs and update; slow ones become jobs."""
        with self._lock:
            hand, closed = self._hand, self._closed
        if hand is None or closed:
            return
        handlers: dict[str, Callable[[HandModel, Any], None]] = {
            "open": self._open, "reset": self._reset, "close": self._close, "plan": self._plan,
            "object_picked": self._object_picked, "reset_object_pose": self._reset_object_pose,
            "upload": self._upload_mesh, "plot_torques": self._plot_torques, "plot_force_map": self._plot_force_map,
            "refresh_hands": self._refresh_hands,
        }
        if name not in handlers:
            raise ValueError(f"unknown action {name!r}; valid: {', '.join(handlers)}")
        handlers[name](hand, payload)

    def _set_q(self, hand: HandModel, q: np.ndarray, *, update: bool = True) -> None:
        q = np.clip(np.asarray(q, dtype=float), hand.lower, hand.upper)
        with self._lock:
            if self._hand is not hand:
                return
            self._q = q
        self._view.set_joints(hand, q)
        if update:
            self.request_update()

    def _open(self, hand: HandModel, _: Any) -> None:
        inputs = self._view.read_inputs()
        self._set_q(hand, objects.open_pose(hand, inputs.obj.choice if inputs.obj else None))

    def _refresh_hands(self, hand: HandModel, _: Any) -> None:
        """The picker lists the library again (the button; the server's watcher does it by itself)."""
        self.hands_changed(hand_ids(self._library))

    def hands_changed(self, ids: list[str]) -> None:
        """The library's hands are now `ids` (one was uploaded or deleted): offer them in the picker."""
        if not self.closed:
            self._view.set_hand_ids(list(ids))

    def _reset(self, hand: HandModel, _: Any) -> None:
        self._set_q(hand, np.asarray(hand.q_neutral, dtype=float))

    def _object_picked(self, hand: HandModel, _: Any) -> None:
        """A new object (the panel filled its fields): its preset pose; a document preset also brings its
        load case and opens the hand to its own open pose (a pinch's pre-grasp, say)."""
        inputs = self._view.read_inputs()
        if inputs.obj is not None:
            load = objects.load_case(hand, inputs.obj.choice)
            if load is not None:
                self._view.set_load_case(load)
                self._set_q(hand, objects.open_pose(hand, inputs.obj.choice), update=False)
        self._reset_object_pose(hand, None)  # one pass for all of it

    def _reset_object_pose(self, hand: HandModel, _: Any) -> None:
        inputs = self._view.read_inputs()
        if inputs.obj is not None:
            with self._lock:
                upload = self._upload
            self._view.set_object(hand, None, None, objects.preset_pose(hand, inputs.obj.choice, inputs.obj, upload))
        self.request_update()

    def _snapshot_state(self, hand: HandModel) -> tuple[np.ndarray, GraspObject | None, PlanSettings, int]:
        inputs = self._view.read_inputs()
        with self._lock:
            q, requests = self._q.copy(), self._requests
        obj, _ = self._object(hand, inputs)
        return q_from_inputs(hand, inputs.q, q), obj, inputs.settings, requests

    def _unchanged(self, hand: HandModel, requests: int) -> Callable[[], bool]:
        """True while the user changed nothing since `requests` and the hand is the same."""
        return lambda: self._hand is hand and self._requests == requests and not self._closed

    def _close(self, hand: HandModel, _: Any) -> None:
        q, obj, settings, requests = self._snapshot_state(hand)
        if obj is None:
            self._say("object", "no object to close the hand on")
            return
        inputs = self._view.read_inputs().obj
        fingers = objects.closing_fingers(hand, inputs.choice) if inputs is not None else None
        self.worker.submit(Job(  # the closed q only: the pass it triggers plans the forces
            "close", run=lambda: close_until_contact(hand, q, obj, fingers=None if fingers is None else list(fingers)),
            apply=lambda q_closed: self._set_q(hand, q_closed),
            fail=lambda exc: self._say("object", f"closing failed: {_message(exc)}"),
            is_current=self._unchanged(hand, requests), label="Closing the hand until contact…",
        ))

    def _plan(self, hand: HandModel, _: Any) -> None:
        q, obj, settings, requests = self._snapshot_state(hand)
        if obj is None:
            self._say("object", "no object to plan a grasp on")
            return
        request = grasp_request(hand, q, obj, settings, quality=True)
        self.worker.submit(Job(
            "plan", run=lambda: plan_grasp(request), apply=lambda plan: self._show_plan(hand, plan, request),
            fail=lambda exc: self._say("object", f"planning failed: {_message(exc)}"),
            is_current=self._unchanged(hand, requests), label="Planning grasp forces…",
        ))

    def _show_plan(self, hand: HandModel, plan: GraspPlan, request: GraspRequest) -> None:
        with self._draw_lock:
            with self._lock:
                base = self._result
            if base is None:
                return
            shown = replace(base, plan=plan, request=request, plan_error="")
            drawn = self._view.show_result(self.session_id, hand, shown)
            self._view.show_quality(plan)
            with self._lock:
                self._shown, self._drawn = plan, drawn
        if plan.forces is not None:
            self._view.show_plot("utilisation", plots.utilisation_figure(plan.forces.joint_names,
                                                                         plan.forces.torque_utilisation))

    def _upload_mesh(self, hand: HandModel, payload: Any) -> None:
        name, data, units = payload

        def apply(upload: Upload) -> None:
            with self._lock:
                self._upload = upload
            inputs = ObjectInputs(objects.UPLOAD_CHOICE, (), 100.0, defaults.MU, units)
            self._say("object", "")
            self._view.set_object(hand, objects.choices(hand, upload), inputs,
                                  objects.preset_pose(hand, objects.UPLOAD_CHOICE, inputs, upload))
            self.request_update()

        self.worker.submit(Job(
            "upload", run=lambda: objects.read_upload(name, data, units), apply=apply,
            fail=lambda exc: self._say("object", f"upload of {name!r} failed: {_message(exc)}"),
            is_current=lambda: self._hand is hand, label=f"Reading {name}…",
        ))

    def _plot_torques(self, hand: HandModel, _: Any) -> None:
        try:
            finger, _tau = self._view.read_plot_inputs()
        except HandbenchError as exc:
            self._say("plots", exc.message)
            return
        q, obj, settings, _ = self._snapshot_state(hand)
        choice = self._view.read_inputs().obj
        q_open = objects.open_pose(hand, choice.choice if choice else None)

        def run():
            q_closed = q
            moved = finger_actuated(hand, finger)
            if obj is not None and np.allclose(q_closed[moved], q_open[moved]):  # still open: close it first
                q_closed = close_until_contact(hand, q_open, obj)
            curves = plots.trajectory_torques(hand, finger, q_open, q_closed, settings.gravity)
            return plots.torque_figure(curves, finger)

        self._plot_job(hand, "torques", run, "Computing joint torques along the motion…")

    def _plot_force_map(self, hand: HandModel, _: Any) -> None:
        try:
            finger, tau = self._view.read_plot_inputs()
        except HandbenchError as exc:
            self._say("plots", exc.message)
            return
        q, _, _, _ = self._snapshot_state(hand)
        run = lambda: plots.force_map_figure(plots.force_map(hand, finger, tau, q))  # noqa: E731
        self._plot_job(hand, "force_map", run, "Computing the fingertip force map…")

    def _plot_job(self, hand: HandModel, key: str, run: Callable[[], Any], label: str) -> None:
        def apply(figure: Any) -> None:
            self._say("plots", "")
            self._view.show_plot(key, figure)

        self.worker.submit(Job(
            f"plot_{key}", run=run, apply=apply, fail=lambda exc: self._say("plots", _message(exc)),
            is_current=lambda: self._hand is hand, label=label,
        ))

    def _say(self, where: str, message: str) -> None:
        """Show (or clear, with "") the message of one place: fields (object fields, per pass), object, plots."""
        with self._lock:
            if self._messages.get(where, "") == message:
                return
            self._messages[where] = message
        self._view.show_message(where, message)

    # ---- state --------------------------------------------------------------------------------
    def snapshot(self) -> SessionSnapshot:
        """A consistent copy of the state."""
        busy, scene = self.worker.busy, self._view.scene_state()
        with self._lock:
            hand, plan, result = self._hand, self._shown, self._result
            f = plan.forces if plan is not None else None
            T = None if result is None or result.obj is None else result.obj.T_world_object
            return SessionSnapshot(
                session_id=self.session_id,
                hand_id=None if hand is None else hand.id,
                q={} if hand is None else dict(zip(hand.actuated_names, map(float, self._q), strict=True)),
                passes=self._passes,
                requests=self._requests,
                error=self._error,
                object=None if result is None or result.obj is None else result.obj.name,
                live=True if result is None else result.settings.live,
                contacts=0 if plan is None else len(plan.contacts),
                status=None if plan is None else plan.status,
                reason="" if plan is None else plan.reason,
                warnings=() if plan is None else plan.warnings,
                max_penetration=0.0 if plan is None else float(plan.max_penetration),
                penetrating_links=() if plan is None else tuple(d.link for d in plan.penetrations),
                penetration_markers=self._drawn.penetrations,
                total_normal_force=None if f is None else _finite(f.total_normal_force),
                epsilon=None if plan is None or plan.epsilon is None else _finite(plan.epsilon.value),
                payload_kg=None if plan is None or plan.payload is None else _finite(plan.payload.mass),
                arrows=self._drawn.arrows,
                cones=self._drawn.cones,
                message=next((m for m in self._messages.values() if m), ""),
                busy=busy,
                upload=None if self._upload is None else self._upload.name,
                object_position=None if T is None else tuple(map(float, T[:3, 3])),
                object_wxyz=None if T is None else tuple(map(float, wxyz_from_matrices(T[None, :3, :3])[0])),
                scene=scene,
            )

    @property
    def result(self) -> SessionResult | None:
        """The last finished pass, if any."""
        with self._lock:
            return self._result

    def close(self) -> None:
        """Stop updating (the tab is gone); a pass in flight finishes without drawing."""
        with self._lock:
            self._closed = True
            self._dirty = False
        self.worker.close()

    @property
    def closed(self) -> bool:
        with self._lock:
            return self._closed

    def _fail(self, message: str, hand: HandModel | None, *, rebuild: bool) -> None:
        """Record the error, put the picker back on `hand`; after a half-done rebuild, redo `hand` once."""
        with self._lock:
            if self._closed:
                return
            self._error = message
            if rebuild and hand is not None:
                self._hand, self._dirty = None, True  # the view now shows neither hand completely
        self._view.show_error(self.session_id, message, hand)


def _message(exc: Exception) -> str:
    return exc.message if isinstance(exc, HandbenchError) else f"internal error: {exc!r}"


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None
