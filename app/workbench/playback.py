"""Playback of a finished simulation in the tab's 3-D scene: the same nodes the live analysis draws (the hand's
batched visuals, the object under its gizmo, the contact markers and force arrows) moved along the series.

- `Track`: a run's series arranged for drawing (joint coordinates, object pose, contacts grouped by sample, one
  arrow scale for the whole run so arrows compare across frames).
- `frame_at(track, t)`: the scene at simulated time t — joints and object position linearly interpolated between
  the two samples around t, the orientation normalised-lerped (shortest way), contacts those of the nearest
  sample (a contact has no in-between).
- `Clock`: simulated time from wall time — play, pause, seek, speed (0.25× … 2×); it stops at the run's end.
- `Playback`: a thread drawing `FPS` frames a second while playing (it ends when playing stops); entering
  playback keeps the object's live pose and hides the gizmo's handles, leaving it puts both back (the live
  static analysis then redraws).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from app.core.hand import HandModel
from app.sim.result import SimSeries
from app.workbench.drawing import visual_links
from app.workbench.layers import arrow_scale

FPS = 30.0  # frames a second while playing
SPEEDS = (0.25, 0.5, 1.0, 2.0)  # playback speeds offered (× real time)


@dataclass(frozen=True, eq=False)
class Track:
    """A run's series, ready to draw (T samples, K contacts over all samples)."""

    t: np.ndarray  # (T,) s
    q: np.ndarray  # (T, n_act) rad, actuated joints
    q_joints: np.ndarray  # (T, n_joints) rad, every movable joint as simulated (Pinocchio q)
    object_position: np.ndarray  # (T, 3) m, world
    object_wxyz: np.ndarray  # (T, 4)
    contact_start: np.ndarray  # (T + 1,) int: sample i's contacts are rows contact_start[i] : contact_start[i + 1]
    contact_position: np.ndarray  # (K, 3) m, world
    contact_force: np.ndarray  # (K, 3) N, world, on the object

    @classmethod
    def of(cls, series: SimSeries) -> Track:
        c = series.contacts
        order = np.argsort(c.sample, kind="stable")
        start = np.searchsorted(c.sample[order], np.arange(len(series.t) + 1))
        return cls(
            np.asarray(series.t, dtype=float),
            np.asarray(series.q, dtype=float),
            np.asarray(series.q_joints, dtype=float),
            np.asarray(series.object_position, dtype=float),
            np.asarray(series.object_wxyz, dtype=float),
            start,
            c.position[order],
            c.force_world[order],
        )

    @property
    def start(self) -> float:
        return float(self.t[0])

    @property
    def end(self) -> float:
        return float(self.t[-1])

    def newtons_per_cm(self, hand_size: float) -> float | None:
        """One arrow scale for the whole run (N per cm; None: no force to draw), `hand_size` m: the settled
        grasp's forces (the last sample's) drawn as the live analysis draws a plan's — an impact's peak
        would shrink them to nothing; the run's largest force sets it only when the last sample has none."""
        last = self.contact_force[int(self.contact_start[-2]) :]
        return arrow_scale(last if len(last) else self.contact_force, hand_size)


@dataclass(frozen=True, eq=False)
class Frame:
    """The scene at one simulated time."""

    t: float  # s
    sample: int  # the sample whose contacts are shown (nearest to t)
    q: np.ndarray  # (n_act,) rad
    q_joints: np.ndarray  # (n_joints,) rad
    object_position: np.ndarray  # (3,) m
    object_wxyz: np.ndarray  # (4,) unit
    contact_position: np.ndarray  # (k, 3) m
    contact_force: np.ndarray  # (k, 3) N


def frame_at(track: Track, t: float) -> Frame:
    """The scene at `t` s (clamped to the run): see the module docstring."""
    ts = track.t
    t = float(np.clip(t, ts[0], ts[-1]))
    if len(ts) == 1:
        i, w = 0, 0.0
    else:
        i = int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 2))
        w = (t - ts[i]) / (ts[i + 1] - ts[i])
    j = min(i + 1, len(ts) - 1)

    def lerp(a: np.ndarray) -> np.ndarray:
        return np.asarray((1.0 - w) * a[i] + w * a[j])

    q0, q1 = track.object_wxyz[i], track.object_wxyz[j]
    if float(q0 @ q1) < 0.0:
        q1 = -q1  # the same rotation the short way round
    wxyz = (1.0 - w) * q0 + w * q1
    nearest = i if w < 0.5 else j
    rows = slice(int(track.contact_start[nearest]), int(track.contact_start[nearest + 1]))
    return Frame(
        t,
        nearest,
        lerp(track.q),
        lerp(track.q_joints),
        lerp(track.object_position),
        wxyz / np.linalg.norm(wxyz),
        track.contact_position[rows],
        track.contact_force[rows],
    )


@dataclass
class Clock:
    """Simulated time (s) from wall time (s, any monotonic clock), between `start` and `end`."""

    start: float
    end: float
    speed: float = 1.0
    playing: bool = False
    _t: float = field(default=0.0, repr=False)  # s simulated at the anchor
    _wall: float = field(default=0.0, repr=False)  # wall time of the anchor

    def __post_init__(self) -> None:
        self._t = self.start

    def time(self, wall: float) -> float:
        if not self.playing:
            return self._t
        return min(self.end, self._t + (wall - self._wall) * self.speed)

    def at_end(self, wall: float) -> bool:
        return self.time(wall) >= self.end

    def play(self, wall: float) -> None:
        """Run from where it is (from the start again once at the end)."""
        self._t = self.start if self.at_end(wall) else self.time(wall)
        self._wall, self.playing = wall, True

    def pause(self, wall: float) -> None:
        self._t, self.playing = self.time(wall), False

    def seek(self, t: float, wall: float) -> None:
        self._t, self._wall = float(np.clip(t, self.start, self.end)), wall

    def set_speed(self, speed: float, wall: float) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be positive, got {speed}")
        self._t, self._wall, self.speed = self.time(wall), wall, float(speed)


class HandPoser:
    """Link poses of the drawn links (`drawing.visual_links` order) from every joint's coordinate."""

    def __init__(self, hand: HandModel):
        self.hand = hand
        self._ids = [hand.frame_id(name) for name in visual_links(hand)]
        self._data = hand.create_data()

    def __call__(self, q_joints: np.ndarray) -> np.ndarray:
        model, data = self.hand.model, self._data
        pin.forwardKinematics(model, data, np.asarray(q_joints, dtype=float))
        return np.array([pin.updateFramePlacement(model, data, i).homogeneous for i in self._ids]).reshape(-1, 4, 4)


Draw = Callable[[Frame], None]


class Playback:
    """One tab's player. `draw(frame)` moves the scene (called under `lock`); `enter()` / `leave(redraw)` run when
    the scene starts / stops showing the run (redraw: put the live analysis back too); `tick(t, playing)` tells
    the panel where it is."""

    def __init__(
        self,
        lock: Any,
        draw: Draw,
        enter: Callable[[], None],
        leave: Callable[[bool], None],
        tick: Callable[[float, bool], None],
    ):
        self._lock = lock  # the view's drawing lock (re-entrant)
        self._draw, self._enter, self._leave, self._tick = draw, enter, leave, tick
        self._cond = threading.Condition(threading.RLock())
        self.track: Track | None = None
        self.clock = Clock(0.0, 0.0)
        self.active = False  # the scene shows the run (playing or paused), not the live analysis
        self.frame: Frame | None = None  # the last frame drawn
        self.frames = 0  # frames drawn since the last load
        self.cpu_s: list[float] = []  # CPU time of the last frames (s each, at most 300 kept)
        self._ticks: list[float] = []  # wall times of the frames the clock drew since play was last pressed
        self._closed = False
        self._thread: threading.Thread | None = None
        self._generation = 0  # bumped by leave and load: a frame computed before either is not drawn

    # ---- the panel's controls ----------------------------------------------------------------------
    def load(self, track: Track | None) -> None:
        """A new run (None: none); the scene goes back to live first."""
        self.leave(redraw=False)
        with self._cond:
            self.track = track
            self.clock = Clock(track.start, track.end) if track is not None else Clock(0.0, 0.0)
            self.frames, self.cpu_s, self.frame = 0, [], None

    def play(self) -> None:
        with self._cond:
            if self.track is None:
                return
            now = time.monotonic()
            self.clock.play(now)
            self._ticks = []
            self._ensure_thread()
            self._cond.notify_all()
        self._show_now()

    def pause(self) -> None:
        with self._cond:
            self.clock.pause(time.monotonic())
        self._show_now()

    def seek(self, t: float) -> None:
        """Show simulated time `t` s (playing on from there if it was playing)."""
        with self._cond:
            if self.track is None:
                return
            self.clock.seek(t, time.monotonic())
        self._show_now()

    def set_speed(self, speed: float) -> None:
        with self._cond:
            self.clock.set_speed(speed, time.monotonic())

    def leave(self, *, redraw: bool = True) -> None:
        """Back to the live analysis: stop, and let `leave` restore what playback changed (idempotent); without
        `redraw` the caller draws the live analysis itself."""
        with self._lock:
            with self._cond:
                was = self.active
                self.active = False
                self._generation += 1
                self.clock.pause(time.monotonic())
            if was:
                self._leave(redraw)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self.clock.playing = False
            self._cond.notify_all()

    @property
    def fps(self) -> float:
        """Frames a second the clock drew since play was last pressed (seeks not counted; 0 before two)."""
        with self._cond:
            ticks = self._ticks
            return (len(ticks) - 1) / (ticks[-1] - ticks[0]) if len(ticks) > 1 and ticks[-1] > ticks[0] else 0.0

    # ---- drawing -----------------------------------------------------------------------------------
    def _show_now(self) -> None:
        """Draw the clock's time at once (a seek, a pause, the first frame of a play)."""
        with self._cond:
            if self.track is None:
                return
            t, playing, generation = self.clock.time(time.monotonic()), self.clock.playing, self._generation
        self._render(t, playing, generation)

    def _render(self, t: float, playing: bool, generation: int, *, tick: bool = False) -> None:
        cpu = time.thread_time()
        with self._lock:
            with self._cond:
                track = self.track
                if track is None or self._closed or generation != self._generation:
                    return
                entering = not self.active
                self.active = True
            if entering:
                self._enter()
            frame = frame_at(track, t)
            self._draw(frame)
            self._tick(frame.t, playing)
            with self._cond:
                self.frame = frame
                self.frames += 1
                if tick:
                    self._ticks = [*self._ticks[-299:], time.monotonic()]
                self.cpu_s = [*self.cpu_s[-299:], time.thread_time() - cpu]

    def _ensure_thread(self) -> None:
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._loop, name="playback", daemon=True)
            self._thread.start()

    def _loop(self) -> None:
        period = 1.0 / FPS
        next_at = time.monotonic()
        while True:
            with self._cond:
                if self._closed or not self.clock.playing:  # paused, at the end, left: the thread ends (play
                    self._thread = None  # starts another), so a closed tab keeps no idle thread
                    return
                now = time.monotonic()
                t = self.clock.time(now)
                done = self.clock.at_end(now)
                if done:
                    self.clock.pause(now)
                generation = self._generation
            self._render(t, not done, generation, tick=True)
            next_at += period
            time.sleep(max(0.0, next_at - time.monotonic()))
            if time.monotonic() - next_at > period:
                next_at = time.monotonic()  # fell behind (a slow machine): no burst of catch-up frames
