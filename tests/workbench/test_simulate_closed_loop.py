"""The Simulate tab's closed loop (issue 17, "In the workbench"): the controller choice reaches `simulate` with the
settings REST builds for the same request (REST over real HTTP, its body parsed by the schema); document 004's
setpoints for dhmn5's bottle and pencil; a hand without sensor sites offers no closed loop; the pads are drawn on
MuJoCo's pad sites; and with a real viser client, during playback the pads' colours are the run's scale applied
to `series.sensors` at the frame's sample, the bar panel's numbers are that sample's readings, and the status names
the phase `events.phases` gives for it."""

from __future__ import annotations

import dataclasses
import re
import time

import httpx
import mujoco
import numpy as np
import pytest
from plotly.colors import sample_colorscale, unlabel_rgb

import app.api.simulations as rest
from app.core import library
from app.core.errors import InvalidInputError
from app.core.rotations import wxyz_from_matrices
from app.main import create_app
from app.settings import Settings
from app.sim import closed_loop
from app.sim.model import build_model
from app.sim.sensors import SensorSettings
from app.workbench import objects, simulation
from app.workbench.pad_readings import COLORSCALE
from app.workbench.session import Session
from app.workbench.simulation import SimInputs
from app.workbench.sites import PAD_LIFT, PAD_THICKNESS, SITE_COLOR
from tests.api.conftest import API
from tests.api.test_live_server import serve_in_thread
from tests.api.test_simulations import wait as rest_wait
from tests.workbench.fakeview import FakeView
from tests.workbench.headless import headless_tab

DURATION, LIFT = 0.6, 0.4  # s


class Spy:
    """Records each call of `simulate` (arguments as passed) and runs the real one."""

    def __init__(self, real):
        self.real, self.calls = real, []

    def __call__(self, *args, **kwargs):
        self.calls.append((args, kwargs))
        return self.real(*args, **kwargs)


def dhmn5_tab(view) -> Session:
    session = Session(1, library, view)
    session.request_update()
    assert session.worker.wait_idle(60.0)
    return session


def rest_body(session: Session, preset: str, inputs: SimInputs, target: float) -> dict:
    """The REST request for the tab's scene: its joints, its object where the tab holds it, the preset's fingers."""
    hand, obj = session.state.hand, session.result.obj
    T = obj.T_world_object
    p = objects.document_preset(hand, preset + objects.DOCUMENT_SUFFIX)
    return {
        "hand_id": "dhmn5",
        "q": dict(zip(hand.actuated_names, map(float, session.result.q), strict=True)),
        "close_fingers": list(p.fingers),
        "object": {
            "kind": obj.kind,
            "size": list(obj.size),
            "mass": obj.mass,
            "mu": obj.mu,
            "pose": {"position": T[:3, 3].tolist(), "quaternion": wxyz_from_matrices(T[:3, :3])[0].tolist()},
        },
        "gravity": list(session.result.settings.gravity),
        "duration": inputs.duration,
        "dt": 0.001,
        # the closed-loop physics the tab uses (app.sim.closed_loop.closed_loop_physics), as a REST user sets it
        "physics": {"contact_condim": 4, "torsional_friction": 0.0004, "gravity_compensation": True},
        "controller": {"kind": inputs.controller, "target": target},
        "lift_at": inputs.lift_at,
    }


@pytest.mark.parametrize("kind", ["cffca", "pi"])
def test_the_controller_choice_reaches_simulate_as_rest_builds_it(kind, monkeypatch, tmp_path) -> None:
    view = FakeView("dhmn5")
    session = dhmn5_tab(view)
    tab_spy, rest_spy = Spy(simulation.simulate), Spy(simulation.simulate)
    monkeypatch.setattr(simulation, "simulate", tab_spy)
    monkeypatch.setattr(rest, "simulate", rest_spy)
    try:
        view.sim_inputs = SimInputs("document", DURATION, "on", kind, lift_at=LIFT)
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(120.0)
        run = view.simulations[-1][0]
        assert run is not None and run.result.status == "done", view.simulations[-1]
        assert run.setpoint.target == 1.6366, "the bottle's F_q as document 004 prints it (hand.toml)"
        body = rest_body(session, "bottle", view.sim_inputs, run.setpoint.target)
        server = serve_in_thread(create_app(Settings(data_dir=tmp_path)))
        try:
            with httpx.Client(base_url=next(server), timeout=60) as http:
                r = http.post(f"{API}/simulations", json=body)
                assert r.status_code == 202, r.text
                state = rest_wait(http, r.json()["id"], timeout=120)
        finally:
            server.close()
        assert state["status"] == "done", state["error"]
        (t_args, t_kw), (r_args, r_kw) = tab_spy.calls[-1], rest_spy.calls[-1]
        assert t_args[0].id == r_args[0].id and t_args[0].urdf_path == r_args[0].urdf_path, "the same hand"
        t_obj, r_obj = t_args[1], r_args[1]
        assert (t_obj.kind, t_obj.mass, t_obj.mu) == (r_obj.kind, r_obj.mass, r_obj.mu)
        np.testing.assert_allclose(t_obj.size, r_obj.size, rtol=1e-12)
        np.testing.assert_allclose(t_obj.T_world_object, r_obj.T_world_object, atol=1e-12)
        assert t_args[3] == r_args[3] == DURATION
        assert tuple(t_args[2].servo) == tuple(r_args[2].servo), "servos on the same joints"
        np.testing.assert_array_equal(t_args[2].kp, r_args[2].kp)
        np.testing.assert_array_equal(t_args[2].kv, r_args[2].kv)
        t_c, r_c = t_kw["controller"], r_kw["controller"]
        assert type(t_c) is type(r_c) and t_c.task == r_c.task and t_c.rate == r_c.rate
        assert t_c.params == r_c.params
        assert t_c.task.fingers == ("thumb", "index", "middle", "ring", "little") and t_c.task.strategy == "power"
        assert t_kw["phases"] == r_kw["phases"] and t_kw["sensors"] == r_kw["sensors"]
        assert dataclasses.replace(t_kw["settings"], max_steps=0) == dataclasses.replace(r_kw["settings"], max_steps=0)
        assert t_kw["settings"].timestep == 0.001
        assert t_kw["fixed_until"] == r_kw["fixed_until"] == LIFT
        assert t_kw["gravity_ramp"] == r_kw["gravity_ramp"] == (LIFT, LIFT + closed_loop.LIFT_RAMP)
        np.testing.assert_allclose(t_kw["q0"], r_kw["q0"], atol=1e-12)
        np.testing.assert_allclose(t_kw["gravity"], r_kw["gravity"], atol=0)
        # the same run: the tab's readings are REST's to the CSV's 9 digits
        readings = np.array(state["result"]["series"]["sensors"])
        np.testing.assert_allclose(run.result.series.sensors, readings, atol=1e-6)
        assert [(p.phase, p.t) for p in run.result.events.phases] == [
            (p["phase"], p["t"]) for p in state["result"]["events"]["phases"]
        ]
    finally:
        session.close()


def test_document_objects_pick_004_s_setpoints_and_other_objects_g_over_f() -> None:
    hand = library.get_hand("dhmn5")
    for name, printed, band in (("bottle", 1.6366, 0.2), ("pencil", 0.21217, 0.03)):
        p = objects.document_preset(hand, name + objects.DOCUMENT_SUFFIX)
        obj, g = p.grasp_object(), np.asarray(p.gravity)
        sp = simulation.setpoint(hand, SimInputs(controller="cffca"), obj, g, p)
        assert (sp.target, sp.band) == (printed, band) and "document 004" in sp.source
        heavier = dataclasses.replace(obj, mass=2 * obj.mass)
        sp = simulation.setpoint(hand, SimInputs(controller="cffca"), heavier, g, p)
        assert sp.target == pytest.approx(2 * obj.mass * 9.81 / 0.2, rel=1e-12) and sp.band is None
        assert "not document 004's" in sp.source, "it says why the printed value is not used"
        typed = simulation.setpoint(hand, SimInputs(controller="pi", setpoint="typed", target=0.5), obj, g, p)
        assert typed.target == 0.5
    bad = SimInputs(controller="cffca", setpoint="typed", target=2000.0)
    with pytest.raises(InvalidInputError, match=r"target force must be in \(0, 1000\] N, got 2000") as error:
        simulation.force_controller(hand, bad, simulation.setpoint(hand, bad, obj, g, p), obj, g, p.fingers)
    assert error.value.field == "controller.target", "REST's check and field name"


def test_bad_closed_loop_inputs_say_what_is_wrong() -> None:
    view = FakeView("dhmn5")
    session = dhmn5_tab(view)
    try:
        view.sim_inputs = SimInputs("document", 1.0, "after closing", "cffca")
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(60.0)
        assert "with a controller, choose a lift" in view.simulations[-1][1], view.simulations[-1]
        view.sim_inputs = SimInputs("document", 1.0, "on", "cffca", lift_at=1.5)
        session.request_action("simulate")
        assert "the lift must come before the end of the run" in view.simulations[-1][1]
    finally:
        session.close()
    view = FakeView("quad4")
    session = dhmn5_tab(view)
    try:
        view.sim_inputs = SimInputs("document", 1.0, "on", "pi")
        session.request_action("simulate")
        assert "declares no sensor sites" in view.simulations[-1][1]
    finally:
        session.close()


@pytest.fixture
def tab():
    with headless_tab(library, ["quad4", "dhmn5"], "dhmn5", wait_s=60.0) as (session, view):
        yield session, view


def reference_colors(values: np.ndarray, vmax: float) -> np.ndarray:
    """plotly's own interpolation of the scale (an independent reference for app.workbench.pad_readings)."""
    return np.array([unlabel_rgb(c) for c in sample_colorscale(COLORSCALE, list(np.clip(values / vmax, 0, 1)))])


def test_pads_bars_and_phase_during_playback_are_the_series_at_the_frame_s_sample(tab) -> None:
    session, view = tab
    panel = view.panels.simulate
    assert not panel.controller.disabled and len(panel.controller.options) == 3
    assert panel.drive.visible and "document drive" in panel.drive_note.content
    panel.controller.value = "CFFCA (document 004)"
    assert not panel.drive.visible and not panel.drive_note.visible, "the controller drives: the drive is unused"
    panel.duration.value = 2.0
    panel.lift.value = True
    panel.lift_at.value = 1.8
    session.request_action("simulate")
    assert session.sim_worker.wait_idle(120.0)
    run = view.simulation.run
    assert run is not None and run.result.status == "done", panel.message.content
    s = run.result.series
    deadline = time.monotonic() + 30
    while view.simulation.playback.clock.playing:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    vmax = float(s.sensors.max())
    assert vmax > 0.1, "the fingers pressed the pads"
    assert f"{vmax:.3f} N dark red" in panel.pads_legend.content
    phases = run.result.events.phases
    assert [p.phase for p in phases][:3] == ["approach", "contact", "loading"]
    column = [s.sensor_sites.index(name) for name in view.sites.names]
    for t in (0.3, phases[-1].t + 0.05, 1.2, 1.99):
        view.simulation.playback.seek(t)
        state = view.scene_state().playback
        k = state["sample"]
        assert k == int(np.argmin(np.abs(s.t - t)))
        pads = state["pads"]
        assert pads["shown"] and pads["sites"] == list(view.sites.names)
        sent = np.array(view.sites._node.batched_colors, dtype=float)  # the node's props as sent to the browser
        np.testing.assert_allclose(sent, reference_colors(s.sensors[k, column], vmax), atol=1.0)
        html = panel.pads.content
        values = [float(v) for v in re.findall(r'data-hb-value="([^"]+)"', html)]
        np.testing.assert_array_equal(values, s.sensors[k])  # exact: repr round-trips
        shown = [float(v) for v in re.findall(r"([0-9.]+) N</span></div>", html)]
        np.testing.assert_allclose(shown, s.sensors[k], atol=5e-4)  # 3 decimals
        expected = [p for p in phases if p.t <= s.t[k] + 1e-9][-1]
        assert pads["phase"] == expected.phase
        assert f"phase **{expected.phase}** (from {expected.t:.2f} s" in view.panels.status_text
    assert {"total", "phases", "pads"} <= set(run.figures)
    total = run.figures["total"].data[-1]
    np.testing.assert_allclose(total.y, np.where(s.sensors > 0.02, s.sensors, 0.0).sum(axis=1), atol=1e-12)
    bars = [d for d in run.figures["phases"].data]
    assert [b.y[0] for b in bars] == [p.phase for p in phases]
    assert [b.base[0] for b in bars] == [p.t for p in phases]

    view.simulation.back_to_live()
    assert not view.sites.visible, "the layer is off: the pads go with playback"
    np.testing.assert_array_equal(view.sites.colors, np.tile(SITE_COLOR, (len(view.sites.names), 1)))


def test_a_hand_without_sensor_sites_offers_no_closed_loop(tab) -> None:
    session, view = tab
    view.panels.hand.picker.value = "quad4"
    session.request_update()
    assert session.worker.wait_idle(60.0)
    panel = view.panels.simulate
    assert panel.controller.disabled and panel.controller.options == ("open loop (the drive)",)
    assert "quad4 declares no sensor sites" in panel.controller_note.content


def test_the_drawn_pads_are_mujoco_s_pad_sites(tab) -> None:
    """Each drawn pad (app.workbench.sites) sits on MuJoCo's pad site of the same name (its centre PAD_LIFT out
    along the site's normal), turned as it is, with its footprint: the simulator's model at the tab's pose is the
    independent reference."""
    session, view = tab
    hand, q = session.state.hand, session.result.q
    sim = build_model(hand, None, sensors=SensorSettings())
    data = mujoco.MjData(sim.model)
    data.qpos[sim.qpos_joint] = hand.q_joints(q)
    mujoco.mj_forward(sim.model, data)
    node = view.sites._node
    positions, wxyzs = np.asarray(node.batched_positions), np.asarray(node.batched_wxyzs)
    scales = np.asarray(node.batched_scales)
    assert len(view.sites.names) == 20
    for k, name in enumerate(view.sites.names):
        i = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, f"pad/{name}")
        R = data.site_xmat[i].reshape(3, 3)
        np.testing.assert_allclose(positions[k], data.site_xpos[i] + R[:, 2] * PAD_LIFT, atol=1e-6)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[i])
        assert abs(float(np.dot(quat, wxyzs[k]))) == pytest.approx(1.0, abs=1e-6)
        np.testing.assert_allclose(scales[k], [*(2 * sim.model.site_size[i][:2]), PAD_THICKNESS], atol=1e-9)


def test_the_pencil_pinch_closes_thumb_and_index_only_toward_004_s_setpoint(monkeypatch) -> None:
    """Picked in the tab, the pencil brings its preset's fingers (thumb, index: a precision grasp) and 004's
    0.21217 N; the summary's F_q and phases are the run's."""
    view = FakeView("dhmn5")
    session = dhmn5_tab(view)
    spy = Spy(simulation.simulate)
    monkeypatch.setattr(simulation, "simulate", spy)
    try:
        hand = library.get_hand("dhmn5")
        view.set_object(inputs=objects.default_inputs(hand, "pencil (document)"))
        session.request_action("object_picked")
        assert session.worker.wait_idle(60.0)
        view.sim_inputs = SimInputs("document", 1.5, "on", "cffca", lift_at=1.3)
        session.request_action("simulate")
        assert session.sim_worker.wait_idle(120.0)
        run = view.simulations[-1][0]
        assert run is not None and run.result.status == "done", view.simulations[-1]
        task = spy.calls[-1][1]["controller"].task
        assert (task.target, task.fingers, task.strategy) == (0.21217, ("thumb", "index"), "precision")
        assert "F_q = **0.21217 N** ± 0.03 N (document 004's for the pencil" in run.summary
        phases = ", ".join(f"{p.phase} {p.t:.2f} s" for p in run.result.events.phases)
        assert f"phases: {phases}" in run.summary and "contact" in phases
    finally:
        session.close()
