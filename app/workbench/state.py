"""What one workbench session holds, and the lock that guards it.

Viser runs callbacks on a thread pool, and the session's worker thread applies job results, so
every field of `SessionState` is read and written under `lock`; `draw_lock` lets one drawer at a
time (a pass, or a job showing its result) talk to the view. The methods are the state's small
atomic steps (request a pass, claim it, record it, fail, close) and its read-only copy
(`snapshot`); what to compute and when lives in `app.workbench.session` and the action modules.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.plan import GraspPlan
from app.core.rotations import wxyz_from_matrices
from app.workbench.contract import SceneState, SessionResult, SessionSnapshot
from app.workbench.objects import Upload
from app.workbench.overlay import Drawn
from app.workbench.scene_file import Scene


@dataclass(eq=False)
class SessionState:
    """One tab's mutable state; every field below the locks is guarded by `lock`."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    draw_lock: threading.Lock = field(default_factory=threading.Lock)  # one drawer at a time
    hand: HandModel | None = None  # None until the first pass loaded one (or after a half-done rebuild)
    q: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n_actuated,) rad, the hand's actuated order
    result: SessionResult | None = None  # the last finished pass
    shown: GraspPlan | None = None  # the plan drawn now (a pass's, or the on-demand one)
    drawn: Drawn = field(default_factory=Drawn)  # what the overlay shows
    error: str | None = None  # message of the last failed pass
    messages: dict[str, str] = field(default_factory=dict)  # where (fields, object, plots) -> message shown
    dirty: bool = False  # a pass was requested and not yet claimed
    busy: bool = False  # a thread is running passes
    closed: bool = False  # the tab is gone
    passes: int = 0  # completed passes
    requests: int = 0  # update requests received
    generation: int = 0  # passes shown; a quality job belongs to one generation
    last_object: GraspObject | None = None  # the last object whose fields were valid
    upload: Upload | None = None  # the uploaded mesh the session keeps
    pending_scene: Scene | None = None  # a scene to show at the next pass (loaded, undone, shared)
    hand_load_s: float | None = None  # s, the last hand load: rebuild, first pass, its frame sent
    hand_upload: tuple[str, bytes] | None = None  # an uploaded hand's file name and bytes, checked, not yet added

    def begin_request(self) -> bool:
        """Count a request and mark the state dirty; True if the caller must run the passes (nobody is)."""
        with self.lock:
            if self.closed:
                return False
            self.requests += 1
            self.dirty = True
            if self.busy:
                return False
            self.busy = True
            return True

    def claim_pass(self) -> bool:
        """Take the pending request, or leave the busy state; atomic, so no request is ever dropped."""
        with self.lock:
            if self.closed or not self.dirty:
                self.busy = False
                return False
            self.dirty = False
            return True

    def leave_busy(self) -> None:
        """The passing thread stops (an exception escaped): the next request starts afresh."""
        with self.lock:
            self.busy = False

    def record_pass(self, hand: HandModel, q: np.ndarray, result: SessionResult) -> int | None:
        """Keep a finished pass; its generation, or None if the tab closed meanwhile."""
        with self.lock:
            if self.closed:
                return None
            self.hand, self.q, self.result, self.error = hand, q, result, None
            self.passes += 1
            self.generation += 1
            return self.generation

    def record_drawn(self, plan: GraspPlan | None, drawn: Drawn | None) -> None:
        """The view now shows `plan` (and, unless None, these overlay counts)."""
        with self.lock:
            self.shown = plan
            if drawn is not None:
                self.drawn = drawn

    def record_failure(self, message: str, hand: HandModel | None, *, rebuild: bool) -> bool:
        """Keep a failed pass's message; after a half-done rebuild forget the hand and ask for a pass
        (the view shows neither hand completely). False if the tab closed."""
        with self.lock:
            if self.closed:
                return False
            self.error = message
            if rebuild and hand is not None:
                self.hand, self.dirty = None, True
            return True

    def set_message(self, where: str, message: str) -> bool:
        """Keep the message shown at `where`; False if it is already shown there."""
        with self.lock:
            if self.messages.get(where, "") == message:
                return False
            self.messages[where] = message
            return True

    def take_scene(self) -> Scene | None:
        """The scene waiting to be shown, once."""
        with self.lock:
            scene, self.pending_scene = self.pending_scene, None
            return scene

    def close(self) -> None:
        with self.lock:
            self.closed = True
            self.dirty = False

    def is_closed(self) -> bool:
        with self.lock:
            return self.closed

    def unchanged(self, hand: HandModel, requests: int) -> Callable[[], bool]:
        """True while the user changed nothing since `requests` and the hand is the same."""
        return lambda: self.hand is hand and self.requests == requests and not self.closed

    def snapshot(self, session_id: int, busy: tuple[str, ...], scene: SceneState | None) -> SessionSnapshot:
        """A consistent copy of the state (`busy`: the worker's jobs; `scene`: the view's camera and gizmo)."""
        with self.lock:
            hand, plan, result = self.hand, self.shown, self.result
            obj = None if result is None else result.obj
            return SessionSnapshot(
                session_id=session_id,
                hand_id=None if hand is None else hand.id,
                q={} if hand is None else dict(zip(hand.actuated_names, map(float, self.q), strict=True)),
                passes=self.passes,
                requests=self.requests,
                error=self.error,
                object=None if obj is None else obj.name,
                live=True if result is None else result.settings.live,
                **_plan_fields(plan),
                penetration_markers=self.drawn.penetrations,
                arrows=self.drawn.arrows,
                cones=self.drawn.cones,
                message=next((m for m in self.messages.values() if m), ""),
                busy=busy,
                upload=None if self.upload is None else self.upload.name,
                **_pose_fields(None if obj is None else obj.T_world_object),
                scene=scene,
                hand_load_s=self.hand_load_s,
            )


def _plan_fields(plan: GraspPlan | None) -> dict:
    """The snapshot's fields that describe the plan shown."""
    if plan is None:
        return {}
    f = plan.forces
    return dict(
        contacts=len(plan.contacts),
        status=plan.status,
        reason=plan.reason,
        warnings=plan.warnings,
        max_penetration=float(plan.max_penetration),
        penetrating_links=tuple(d.link for d in plan.penetrations),
        total_normal_force=None if f is None else _finite(f.total_normal_force),
        epsilon=None if plan.epsilon is None else _finite(plan.epsilon.value),
        payload_kg=None if plan.payload is None else _finite(plan.payload.mass),
    )


def _pose_fields(T: np.ndarray | None) -> dict:
    """Where the last pass placed the object: position (m) and wxyz."""
    if T is None:
        return {}
    return dict(
        object_position=tuple(map(float, T[:3, 3])),
        object_wxyz=tuple(map(float, wxyz_from_matrices(T[None, :3, :3])[0])),
    )


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None
