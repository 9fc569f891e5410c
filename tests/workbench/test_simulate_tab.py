"""The Simulate tab's session side (issue 14, "In the workbench"): Run is a job on the tab's own simulation
thread with progress, Cancel stops it, a diverging run and a drive that cannot start say why, another tab's
(and the same tab's) live updates are answered during a run; and with a real viser client, playback draws the
series' samples into the scene's own nodes, leaves them for the live analysis, and the downloads are the
REST writers' output for the run."""

from __future__ import annotations

import csv
import io
import json
import time

import numpy as np
import pytest

from app.core import library
from app.sim.export import result_json
from app.workbench.pipeline import link_poses
from app.workbench.session import Session
from app.workbench.simulation import SimInputs, SimRun
from tests.workbench.fakeview import FakeView
from tests.workbench.headless import headless_tab


def quad4_tab(view) -> Session:
    session = Session(1, library, view)
    session.request_update()
    assert session.worker.wait_idle(60.0)
    return session


def last_run(view: FakeView) -> SimRun | None:
    return view.simulations[-1][0] if view.simulations else None


def test_run_is_a_job_of_the_tab_s_simulation_thread_with_progress() -> None:
    view = FakeView("quad4")
    view.sim_inputs = SimInputs("document", 0.4, "on")
    session = quad4_tab(view)
    try:
        session.request_action("simulate")
        assert "simulate" in session.sim_worker.busy and "simulate" not in session.worker.busy
        assert session.sim_worker.wait_idle(60.0)
        run = last_run(view)
        assert run is not None and run.result.status == "done" and run.track is not None
        sim = [label for label, slot in zip(view.progress, view.progress_slots, strict=True) if slot == "sim"]
        assert sim[0] == "Simulating quad4, 0.4 s…" and any(label.endswith("100%") for label in sim), sim
        assert sim[-1] == "", "the bar goes when the run ends"
        assert run.result.duration == 0.4 and len(run.result.series.t) == 40  # 100 Hz
        assert np.allclose(run.result.series.q[0], view.last.q), "it starts from the tab's pose"
        assert set(run.figures) == {"forces", "displacement", "torques"}
        assert "held" in run.summary and "Neither is 'the' contact force" in run.summary
    finally:
        session.close()


def test_cancel_stops_the_run_and_drops_it() -> None:
    view = FakeView("quad4")
    view.sim_inputs = SimInputs("document", 10.0, "on")
    session = quad4_tab(view)
    try:
        session.request_action("simulate")
        time.sleep(0.1)
        session.request_action("cancel_simulation")
        assert session.sim_worker.wait_idle(5.0)
        assert view.simulations[-1] == (None, "run cancelled")
        assert all(run is None for run, _ in view.simulations), "no result shown"
        session.request_action("cancel_simulation")
        assert view.simulations[-1] == (None, "no run to cancel")
    finally:
        session.close()


def test_a_diverging_run_says_what_to_change_and_bad_inputs_say_what_is_wrong() -> None:
    view = FakeView("quad4")
    session = quad4_tab(view)
    try:
        view.set_settings(wrench=(1e7, 0.0, 0.0, 0.0, 0.0, 0.0))  # 10 MN on a 3 kg cylinder
        view.sim_inputs = SimInputs("document", 0.5, "on")
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(60.0)
        run = last_run(view)
        assert run is not None and run.result.status == "failed" and run.track is None
        assert "diverged" in run.summary and "smaller timestep" in run.summary, run.summary

        view.sim_inputs = SimInputs("document", 60.0, "on")
        session.request_action("simulate")
        assert view.simulations[-1] == (None, "duration must be in (0, 10] s, got 60")

        view.set_settings(live=False, wrench=(0.0,) * 6)
        session.request_update()  # no plan shown now
        view.sim_inputs = SimInputs("plan", 0.5, "on")
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(60.0)
        assert "no plan with contacts" in view.simulations[-1][1]
    finally:
        session.close()


def test_live_updates_of_another_tab_and_of_the_same_tab_are_answered_during_a_run() -> None:
    a_view, b_view = FakeView("quad4"), FakeView("quad4")
    a, b = quad4_tab(a_view), quad4_tab(b_view)
    try:
        a_view.sim_inputs = SimInputs("document", 10.0, "on")
        a.request_action("simulate")
        b_before, a_before = b.snapshot().passes, a.snapshot().passes
        b_view.set_inputs(thumb_pip=20.0)
        b.request_update()
        a_view.set_inputs(thumb_pip=20.0)
        a.request_update()
        assert "simulate" in a.sim_worker.busy, "the run is still going"
        assert b.snapshot().passes == b_before + 1 and a.snapshot().passes == a_before + 1
    finally:
        a.close()
        b.close()


@pytest.fixture
def tab():
    with headless_tab(library, ["quad4", "tri9"], "quad4", wait_s=60.0) as (session, view):
        yield session, view


def wait(condition, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def test_playback_draws_the_series_into_the_scene_s_nodes_then_gives_them_back(tab) -> None:
    session, view = tab
    live_pose = view.object.pose()
    view.panels.simulate.duration.value = 0.4
    session.request_action("simulate")
    assert session.sim_worker.wait_idle(60.0)
    run = view.simulation.run
    assert run is not None and run.result.series is not None
    s = run.result.series
    wait(lambda: not view.simulation.playback.clock.playing)  # it plays once, to the end, by itself
    state = view.scene_state().playback
    assert state["t"] == pytest.approx(s.t[-1]) and state["sample"] == len(s.t) - 1
    assert state["frames"] >= 10, "about 30 frames a second over 0.4 s"
    np.testing.assert_allclose(list(state["q"].values()), s.q[-1], atol=1e-12)
    np.testing.assert_allclose(state["object_position"], s.object_position[-1], atol=1e-9)  # read from the gizmo
    np.testing.assert_allclose(np.abs(np.dot(state["object_wxyz"], s.object_wxyz[-1])), 1.0, atol=1e-9)
    last = s.contacts.sample == len(s.t) - 1
    assert state["contacts"] == int(last.sum()) and view.overlay.drawn.cones == 0
    drawn = view.drawing._last_poses
    np.testing.assert_allclose(drawn, link_poses(run.hand, s.q[-1]), atol=5e-4)  # couplings as simulated
    assert view.object.gizmo.disable_axes, "no gizmo to drag while the run is shown"
    assert "showing the simulated run" in view.panels.status_text, "the status block does not claim the live plan"
    live_status = "contacts" if session.result.plan is not None and session.result.plan.forces else "contact"

    view.simulation.playback.seek(0.1)
    state = view.scene_state().playback
    i = int(np.argmin(np.abs(s.t - 0.1)))
    assert state["sample"] == i
    np.testing.assert_allclose(state["object_position"], s.object_position[i], atol=1e-9)

    view.simulation.back_to_live()
    assert view.scene_state().playback is None
    np.testing.assert_allclose(view.object.pose()[0], live_pose[0], atol=1e-12)
    assert not view.object.gizmo.disable_axes
    np.testing.assert_allclose(view.drawing._last_poses, session.result.link_poses, atol=1e-12)
    assert "showing the simulated run" not in view.panels.status_text and live_status in view.panels.status_text

    view.panels.simulate.speed.value = "0.25×"
    assert view.simulation.playback.clock.speed == 0.25
    before = view.simulation.playback.frames
    view.simulation.playback.play()
    assert view.scene_state().playback is not None
    wait(lambda: view.simulation.playback.frames > before + 3)  # playing
    inputs = view.read_inputs()  # e.g. a pass starts: playback gives the scene back first
    assert view.scene_state().playback is None and inputs.object_pose[0] == pytest.approx(live_pose[0])
    np.testing.assert_allclose(view.drawing._last_poses, session.result.link_poses, atol=1e-12)
    assert "showing the simulated run" not in view.panels.status_text


def test_downloads_are_the_rest_writers_output(tab, monkeypatch) -> None:
    session, view = tab
    files: dict[str, bytes] = {}
    monkeypatch.setattr(view, "send_file", lambda name, data: files.__setitem__(name, data))
    view.simulation.download("csv")
    assert "no finished run" in view.panels.simulate.message.content
    view.panels.simulate.duration.value = 0.2
    session.request_action("simulate")
    assert session.sim_worker.wait_idle(60.0)
    run = view.simulation.run
    view.simulation.download("json")
    view.simulation.download("csv")
    body = json.loads(files["quad4-simulation.json"])
    assert body == json.loads(json.dumps(result_json(run.hand, run.result)))
    rows = list(csv.reader(io.StringIO(files["quad4-simulation.csv"].decode())))
    assert rows[0][:2] == ["t", f"q:{run.hand.actuated_names[0]}"]
    np.testing.assert_allclose([float(r[0]) for r in rows[1:]], body["series"]["t"], rtol=1e-9)
    np.testing.assert_allclose([[float(x) for x in r[1 : 1 + run.hand.n_act]] for r in rows[1:]], body["series"]["q"])


def test_the_servo_and_plan_drives_start_where_they_say_and_go_where_they_say() -> None:
    """Closed on the cylinder: the servo drive starts at the preset's open pose and ends at the tab's (touching)
    pose; the plan drive starts at the tab's pose and holds the plan's torques."""
    view = FakeView("quad4")
    session = quad4_tab(view)
    try:
        q_open = view.last.q.copy()
        session.request_action("close")
        assert session.worker.wait_idle(60.0)
        q = session.result.q
        assert session.result.plan is not None and session.result.plan.forces is not None
        assert np.abs(q - q_open).max() > 0.1, "closing moved the fingers"

        view.sim_inputs = SimInputs("servo", 1.0, "on")
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(60.0)
        run = last_run(view)
        assert run is not None and run.result.status == "done", view.simulations[-1]
        s = run.result.series
        np.testing.assert_allclose(s.q[0], q_open, atol=1e-9)
        assert np.abs(s.q[-1] - q).max() < 0.05, "the servos reach the touching pose"
        assert "servo from the open to the current pose" in run.summary

        view.sim_inputs = SimInputs("plan", 0.5, "on")
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(60.0)
        run = last_run(view)
        assert run is not None and run.result.status == "done", view.simulations[-1]
        np.testing.assert_allclose(run.result.series.q[0], q, atol=1e-9)
        assert "the static plan's torques" in run.summary
    finally:
        session.close()


def test_gravity_after_closing_lets_the_open_hand_grasp_what_it_does_not_carry() -> None:
    """dhmn5's bottle hangs beside the open hand: with gravity from the start it falls before any touch (and the
    summary says how to start instead); with gravity once the servos settled (0.5 s) the fingers touch it first
    and it is not dropped. quad4's 001 drive settles at 5 s: a shorter run says so."""
    view = FakeView("dhmn5")
    session = quad4_tab(view)
    try:
        view.sim_inputs = SimInputs("document", 1.0, "on")
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(60.0)
        run = last_run(view)
        assert run is not None and run.result.events.drop_t is not None and not run.result.events.first_touch
        assert "fell before the hand touched it" in run.summary

        view.sim_inputs = SimInputs("document", 1.5, "after closing")
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(60.0)
        run = last_run(view)
        assert run is not None and run.result.status == "done", view.simulations[-1]
        assert run.result.events.drop_t is None, run.summary
        assert run.result.events.first_touch[0].t < 0.5, "touched before gravity came on"
    finally:
        session.close()
    view = FakeView("quad4")
    session = quad4_tab(view)
    try:
        view.sim_inputs = SimInputs("document", 2.0, "after closing")
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(60.0)
        assert "run longer than 5.2 s" in view.simulations[-1][1], view.simulations[-1]
    finally:
        session.close()


def test_the_torque_plot_names_a_linkage_finger_s_motor_and_leaves_out_its_passive_joints() -> None:
    """linkage3 (document 003): each linkage finger's motor torque is its θ1 coordinate's column of the series,
    plotted under the motor's name (`Transmission.motors`), and θ2, θ3 (passive: no motor) get no trace; quad4's
    traces are its actuated joints, one each."""
    from types import SimpleNamespace

    from app.sim.settings import SimSettings
    from app.workbench.sim_plots import torque_figure

    for hand_id in ("linkage3", "quad4"):
        hand = library.get_hand(hand_id)
        t = np.linspace(0.0, 1.0, 5)
        tau = np.random.default_rng(0).normal(size=(len(t), hand.n_act))
        fig = torque_figure(hand, SimpleNamespace(series=SimpleNamespace(t=t, tau=tau)), SimSettings())
        shown = {tr.name: np.asarray(tr.y) for tr in fig.data if tr.showlegend is not False}
        assert set(shown) == set(hand.transmission.motors), (hand_id, sorted(shown))
        column = {hand.actuated_names[i]: i for i in hand.transmission.direct}
        column |= {d.motor: d.index[0] for d in hand.transmission.linkages}
        for name, y in shown.items():
            assert np.allclose(y, tau[:, column[name]] * 1e3, rtol=0, atol=1e-12), name
