"""The Simulate tab's side of a `ClientView`: a finished run shown in the panel, played back in the tab's scene
with the live analysis's own nodes, and downloaded.

A frame moves the hand's batched visuals (`HandDrawing.show_pose`, link poses from the run's joint coordinates),
the object (its gizmo: the mesh is the gizmo's child), the finger labels and sensor sites, and the contact
overlay (markers and force arrows of the nearest sample, one arrow scale for the whole run; no friction cones:
they belong to the static plan) — all in one `client.atomic()` message batch. Entering playback keeps the
object's live pose and hides the gizmo's handles (a drag would be read as the user's new pose); leaving puts
both back, and the live analysis redraws.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

from app.sim.export import result_json, series_csv
from app.workbench.layers import marker_radius
from app.workbench.overlay import ContactArrays, Instances, arrow_points, point_instances, scale_from_newtons_per_cm
from app.workbench.playback import Frame, HandPoser, Playback
from app.workbench.simulation import SimRun

if TYPE_CHECKING:
    from app.workbench.view import ClientView

PLAYBACK_STATUS = (
    "▶ **showing the simulated run** (Simulate tab) — the live pose's plan returns with *Back to live analysis* "
    "or any edit"
)
_NO_CONES = Instances(np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 3)), np.zeros((0, 3), np.uint8))


class SimulationView:
    def __init__(self, view: ClientView):
        self._view = view
        self.run: SimRun | None = None
        self._poser: HandPoser | None = None
        self._live_pose: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self._newtons_per_cm: float | None = None
        self.playback = Playback(view._lock, self._draw, self._enter, self._leave, self._tick)
        view.panels.simulate.bind(
            play=self.playback.play,
            pause=self.playback.pause,
            seek=self.playback.seek,
            speed=self.playback.set_speed,
            live=self.back_to_live,
            download=self.download,
        )

    def show(self, run: SimRun | None, message: str) -> None:
        """A finished run: into the panel, loaded and played from its start; or a message."""
        panel = self._view.panels.simulate
        if run is None:
            panel.show_message(message)
            return
        self.playback.load(None)
        self.run = run
        panel.show_run(run)
        if run.track is None:
            return
        self._poser = HandPoser(run.hand)
        self._newtons_per_cm = run.track.newtons_per_cm(self._view.drawing.size)
        self.playback.load(run.track)
        self.playback.play()

    def forget(self) -> None:
        """A new hand: the run is not this hand's."""
        self.playback.load(None)  # no redraw: the new hand is drawn next
        self.run = None

    def back_to_live(self) -> None:
        """Leave playback and redraw the last live pass."""
        self.playback.leave()

    def download(self, kind: str) -> None:
        """The run as JSON (REST's `result`) or CSV (REST's series.csv)."""
        run = self.run
        if run is None or run.result.status != "done":
            self._view.panels.simulate.show_message("no finished run to download")
            return
        name = f"{run.hand.id}-simulation"
        if kind == "json":
            text = json.dumps(result_json(run.hand, run.result), ensure_ascii=False, allow_nan=False)
            self._view.send_file(f"{name}.json", (text + "\n").encode())
        else:
            self._view.send_file(f"{name}.csv", series_csv(run.hand, run.result).encode())

    def state(self) -> dict[str, Any] | None:
        """What playback draws now (None: the live analysis), for `SceneState.playback`."""
        p, view = self.playback, self._view
        frame, run = p.frame, self.run
        if not p.active or frame is None or run is None:
            return None
        pose = view.object.pose()
        cpu = sorted(p.cpu_s)
        return {
            "t": frame.t,
            "sample": frame.sample,
            "playing": p.clock.playing,
            "speed": p.clock.speed,
            "q": dict(zip(run.hand.actuated_names, map(float, frame.q), strict=True)),
            "q_joints": dict(zip(run.hand.joint_names, map(float, frame.q_joints), strict=True)),
            "object_position": None if pose is None else list(pose[0]),
            "object_wxyz": None if pose is None else list(pose[1]),
            "contacts": view.overlay.drawn.contacts,
            "arrows": view.overlay.drawn.arrows,
            "frames": p.frames,
            "fps": p.fps,
            "cpu_ms": 1e3 * cpu[len(cpu) // 2] if cpu else None,
        }

    # ---- the player's hooks (under the view's lock) ------------------------------------------------------
    def _enter(self) -> None:
        view = self._view
        self._live_pose = view.object.pose()
        view.object.set_gizmo_shown(False)
        with view.panels.batch():  # the status block describes the live pose: say it is not what is drawn
            view.panels.show_status(view._hand, PLAYBACK_STATUS)
            view.panels.show_quality("")
            view.panels.show_torques(view._hand)

    def _leave(self, redraw: bool) -> None:
        view = self._view
        if self._live_pose is not None:
            view.object.set_pose(*self._live_pose)
        view.object.set_gizmo_shown(view.layers.gizmo)
        if redraw and view._hand is not None and view._result is not None:
            view.show_result(0, view._hand, view._result)  # the live pass's hand, forces and status again

    def _draw(self, frame: Frame) -> None:
        view, poser = self._view, self._poser
        assert poser is not None
        poses = poser(frame.q_joints)
        n = len(frame.contact_position)
        contacts = ContactArrays(frame.contact_position, np.broadcast_to(np.eye(3), (n, 3, 3)))
        npc = self._newtons_per_cm
        arrows = arrow_points(contacts, frame.contact_force, scale_from_newtons_per_cm(npc)) if npc else None
        with view.client.atomic():
            view.drawing.show_pose(poses)
            view.names.move(view.drawing.link_origins(poses))
            view.sites.move(poses)
            view.object.set_pose(frame.object_position, frame.object_wxyz)
            view.overlay.show(
                point_instances(contacts, radius=marker_radius(view.drawing.size)),
                _NO_CONES,
                np.zeros((0, 2, 3)) if arrows is None else arrows,
                npc,
            )

    def _tick(self, t: float, playing: bool) -> None:
        self._view.panels.simulate.show_time(t)
