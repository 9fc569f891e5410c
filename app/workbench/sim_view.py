"""The Simulate tab's side of a `ClientView`: a finished run shown in the panel, played back in the tab's scene
with the live analysis's own nodes, and downloaded.

A frame moves the hand's batched visuals (`HandDrawing.show_pose`, link poses from the run's joint coordinates),
the object (its gizmo: the mesh is the gizmo's child), the finger labels and sensor sites, and the contact
overlay (markers and force arrows of the nearest sample, one arrow scale for the whole run; no friction cones:
they belong to the static plan) — all in one `client.atomic()` message batch. A run with pad readings also
colours the sensor pads by the readings of the frame's sample (`pad_readings.PadScale`, shown whatever the View
tab's layer says), writes them into the Simulate tab's bar panel, and names the grasp phase of that sample in the
status block. Entering playback keeps the object's live pose and hides the gizmo's handles (a drag would be read
as the user's new pose); leaving puts both back (the pads cyan again, as the layer says), and the live analysis
redraws.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

from app.sim.export import result_json, series_csv
from app.workbench.layers import marker_radius
from app.workbench.overlay import ContactArrays, Instances, arrow_points, point_instances, scale_from_newtons_per_cm
from app.workbench.pad_readings import PadScale, pad_bars_html, phase_at, site_labels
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
        self.pads: PadScale | None = None  # the run's pad colours (None: no readings)
        self._pad_order = np.zeros(0, dtype=int)  # drawn site k shows series column _pad_order[k]
        self._labels: tuple[str, ...] = ()  # the bar panel's rows (series column order)
        self._phase: str | None = None  # the phase the status block names now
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
        self._load_pads(run)
        panel.show_pads("", self.pads.legend() if self.pads is not None else "")
        self.playback.load(run.track)
        self.playback.play()

    def _load_pads(self, run: SimRun) -> None:
        s = run.result.series
        self.pads = None
        if s is None or not s.sensor_sites or not s.sensors.size:
            return
        column = {name: k for k, name in enumerate(s.sensor_sites)}
        drawn = self._view.sites.names
        if any(name not in column for name in drawn):
            return  # the drawing is not of this run's hand
        self._pad_order = np.array([column[name] for name in drawn], dtype=int)
        self._labels = site_labels(run.hand, s.sensor_sites)
        self.pads = PadScale.of(s, run.sensor_range)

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
            "pads": self._pads_state(frame.sample),
            "fps": p.fps,
            "cpu_ms": 1e3 * cpu[len(cpu) // 2] if cpu else None,
        }

    def _pads_state(self, sample: int) -> dict[str, Any] | None:
        """The pads as drawn: their sites, the colours sent, the phase named (None: no readings)."""
        run, sites = self.run, self._view.sites
        if self.pads is None or run is None or run.result.series is None:
            return None
        return {
            "sample": sample,
            "sites": list(sites.names),
            "colors": sites.colors.tolist(),
            "shown": sites.visible,
            "vmax": self.pads.vmax,
            "phase": self._phase,
        }

    # ---- the player's hooks (under the view's lock) ------------------------------------------------------
    def _enter(self) -> None:
        view = self._view
        self._live_pose = view.object.pose()
        view.object.set_gizmo_shown(False)
        self._phase = None
        if self.pads is not None:
            view.sites.force_shown(True)
        with view.panels.batch():  # the status block describes the live pose: say it is not what is drawn
            view.panels.show_status(view._hand, PLAYBACK_STATUS)
            view.panels.show_quality("")
            view.panels.show_torques(view._hand)

    def _leave(self, redraw: bool) -> None:
        view = self._view
        if self._live_pose is not None:
            view.object.set_pose(*self._live_pose)
        view.object.set_gizmo_shown(view.layers.gizmo)
        view.sites.set_colors(None)
        view.sites.force_shown(False)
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
            if self.pads is not None:
                self._draw_pads(frame)

    def _draw_pads(self, frame: Frame) -> None:
        """The pads' colours, the bar panel and the phase of the frame's sample."""
        view, pads, run = self._view, self.pads, self.run
        assert pads is not None and run is not None and run.result.series is not None
        s, k = run.result.series, frame.sample
        view.sites.set_colors(pads.colors[k][self._pad_order])
        target = run.setpoint.target if run.setpoint is not None else None
        t = float(s.t[k])
        view.panels.simulate.show_pads(pad_bars_html(self._labels, s.sensors[k], pads.colors[k], pads.vmax, t, target))
        phases = run.result.events.phases if run.result.events is not None else ()
        p = phase_at(phases, t)
        if p is not None and p.phase != self._phase:
            self._phase = p.phase
            line = f"{PLAYBACK_STATUS}  \nphase **{p.phase}** (from {p.t:.2f} s; {len(phases)} phases logged)"
            view.panels.show_status(view._hand, line)

    def _tick(self, t: float, playing: bool) -> None:
        self._view.panels.simulate.show_time(t)
