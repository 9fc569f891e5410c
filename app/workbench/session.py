"""One browser tab's workbench state and its update pipeline: read inputs -> compute -> show.

A `Session` owns one hand and one configuration; it knows the browser only through a `SessionView`
(the tab's GUI and scene). Viser runs GUI callbacks on a thread pool, possibly out of order, so
`request_update()` never takes an input value from the caller: it only marks the session dirty, and
the one thread that is computing re-reads the newest inputs from the view before each pass. Requests
that arrive while a pass runs collapse into one more pass — never a backlog, never a stale value.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from app.core.errors import HandbenchError
from app.workbench.hands import HandLibrary, HandModel

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SessionInputs:
    """What the user has set in the tab, read from the view at the start of a pass."""

    hand_id: str  # the hand picker's choice
    q: Mapping[str, float]  # actuated joint name -> value (rad); names missing here stay where they are


@dataclass(frozen=True)
class SessionResult:
    """The outcome of one pass; later parts add contacts, forces and quality here."""

    hand_id: str
    q: np.ndarray  # (n_actuated,) rad, in the hand's actuated order, clipped to its limits
    joint_values: dict[str, float]  # every movable joint (couplings applied), rad
    elapsed_s: float  # time spent computing this result, s


@dataclass(frozen=True)
class SessionSnapshot:
    """A read-only copy of a session's state, e.g. for `GET /api/v1/workbench/sessions`."""

    session_id: int  # the viser client id of the tab
    hand_id: str | None  # None until the first pass has loaded a hand
    q: dict[str, float] = field(default_factory=dict)  # actuated joint name -> rad
    passes: int = 0  # completed update passes
    requests: int = 0  # update requests received (passes <= requests: the rest were coalesced)
    error: str | None = None  # message of the last failed pass, if the last pass failed


class SessionView(Protocol):
    """The tab as the session sees it; `app.workbench.view.ClientView` is the viser implementation."""

    def bind(self, on_change: Callable[[], None]) -> None:
        """Call `on_change()` whenever the user changes an input."""

    def read_inputs(self) -> SessionInputs:
        """The inputs as they are now (called from the computing thread)."""

    def show_hand(self, hand: HandModel, q: np.ndarray) -> None:
        """Rebuild the hand-dependent GUI and drawing for `hand`, with sliders at `q` (rad)."""

    def show_result(self, session_id: int, hand: HandModel, result: SessionResult) -> None:
        """Draw a finished pass."""

    def show_error(self, session_id: int, message: str, hand: HandModel | None) -> None:
        """Tell the user a pass failed, and put the picker back on `hand`."""


def compute(hand: HandModel, q: np.ndarray) -> SessionResult:
    """The per-pass computation; the grasp parts will call the core's one pipeline from here."""
    start = time.perf_counter()
    joint_values = hand.joint_values(q)
    return SessionResult(hand.id, q, joint_values, time.perf_counter() - start)


def q_from_inputs(hand: HandModel, inputs: Mapping[str, float], current: np.ndarray) -> np.ndarray:
    """Actuated vector (rad) in `hand`'s order: `inputs` where named, else `current`, clipped to limits."""
    q = np.array(current, dtype=float, copy=True)
    for i, name in enumerate(hand.actuated_names):
        if name in inputs:
            q[i] = float(inputs[name])
    return np.clip(q, hand.lower, hand.upper)


class Session:
    """One tab: its hand, configuration and last result, updated by a coalescing pipeline."""

    def __init__(self, session_id: int, library: HandLibrary, view: SessionView):
        self.session_id = session_id
        self._library = library
        self._view = view
        self._lock = threading.Lock()  # guards every attribute below
        self._hand: HandModel | None = None
        self._q: np.ndarray = np.zeros(0)
        self._result: SessionResult | None = None
        self._error: str | None = None
        self._dirty = False
        self._busy = False
        self._closed = False
        self._passes = 0
        self._requests = 0
        view.bind(self.request_update)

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

    def snapshot(self) -> SessionSnapshot:
        """A consistent copy of the state."""
        with self._lock:
            hand = self._hand
            return SessionSnapshot(
                session_id=self.session_id,
                hand_id=None if hand is None else hand.id,
                q={} if hand is None else dict(zip(hand.actuated_names, map(float, self._q), strict=True)),
                passes=self._passes,
                requests=self._requests,
                error=self._error,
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

    @property
    def closed(self) -> bool:
        with self._lock:
            return self._closed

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
                q = np.clip(np.asarray(hand.q_neutral, dtype=float), hand.lower, hand.upper)
                rebuilding = True
                self._view.show_hand(hand, q)
            else:
                q = q_from_inputs(hand, inputs.q, q)
            result = compute(hand, q)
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
        self._view.show_result(self.session_id, hand, result)

    def _fail(self, message: str, hand: HandModel | None, *, rebuild: bool) -> None:
        """Record the error, put the picker back on `hand`; after a half-done rebuild, redo `hand` once."""
        with self._lock:
            if self._closed:
                return
            self._error = message
            if rebuild and hand is not None:
                self._hand, self._dirty = None, True  # the view now shows neither hand completely
        self._view.show_error(self.session_id, message, hand)
