"""The Design tab's session side (issue 16; document 003, `003_c04659a870a4ef1f.txt`): Run is a job of the
tab's own design thread (never a viser callback thread) with progress per generation, Cancel stops it, the run
equals `app.design` run in-process with the same seed, picking a design rebuilds the tab's hand (its
transmission is the core's rebuild) which the tab then closes and plans like any other, the exports are the
REST writers' output; and with a real viser client the panel shows the front, the rows and the analysis."""

from __future__ import annotations

import json
import math
import threading
import time

import numpy as np
import pytest

from app.core import library
from app.core.hand.redesign import redesigned
from app.design.evaluation import DesignCase
from app.design.export import result_csv, result_json
from app.design.nsga import Settings, optimise
from app.workbench import design_study as study
from app.workbench.design_study import DesignInputs
from app.workbench.session import Session
from tests.workbench.fakeview import FakeView
from tests.workbench.headless import headless_tab

SMALL = DesignInputs(20, 5, 2, (5.0, 175.0))  # relaxed band: a front exists (003's own band has none)
SMALL_CASE = DesignCase(transmission=(math.radians(5.0), math.radians(175.0)))


def linkage3_tab(view) -> Session:
    session = Session(1, library, view)
    session.request_update()
    assert session.worker.wait_idle(60.0)
    return session


def finished(view: FakeView):
    runs = [run for run, _, _ in view.designs if run is not None]
    return runs[-1] if runs else None


def test_run_is_a_job_of_the_design_thread_with_progress_and_equals_app_design() -> None:
    view = FakeView("linkage3")
    view.design_inputs = SMALL
    threads: list[str] = []
    shown = view.show_design_progress

    def progress(fraction):
        threads.append(threading.current_thread().name)
        shown(fraction)

    view.show_design_progress = progress  # type: ignore[method-assign]
    session = linkage3_tab(view)
    try:
        session.request_action("run_design")
        assert "design" not in session.worker.busy and "design" not in session.sim_worker.busy
        assert session.design_worker.wait_idle(60.0)
        run = finished(view)
        assert run is not None and session.design_run is run and run.base_id == "linkage3"
        fractions = [f for f in view.design_progress if f is not None]
        assert fractions[0] == 0.0 and fractions[-1] == 1.0 and len(fractions) >= 6  # 0, then one per generation
        assert all(b >= a for a, b in zip(fractions, fractions[1:], strict=False)), fractions
        assert view.design_progress[-1] is None, "the bar goes when the run ends"
        assert set(threads[1:]) == {"session-1-design"}, threads  # the first: the action, which only shows 0
        labels = [label for label, slot in zip(view.progress, view.progress_slots, strict=True) if slot == "design"]
        assert "Optimising linkage3's linkages: generation 5 of 5" in labels and labels[-1] == ""
        reference = optimise(Settings(20, 5, seed=2), SMALL_CASE)
        assert len(run.points) == len(reference.pareto) > 0
        for a, b in zip(run.points, reference.pareto, strict=True):
            assert np.array_equal(a.variables, b.variables) and np.array_equal(a.objectives, b.objectives)
    finally:
        session.close()


def test_cancel_stops_the_run_and_drops_it() -> None:
    view = FakeView("linkage3")
    view.design_inputs = DesignInputs(200, 200, 1)  # 003's size: seconds of work
    session = linkage3_tab(view)
    try:
        session.request_action("run_design")
        deadline = time.monotonic() + 30
        while not any(f for f in view.design_progress if f):  # a generation has run
            assert time.monotonic() < deadline
            time.sleep(0.02)
        session.request_action("cancel_design")
        assert session.design_worker.wait_idle(5.0)
        assert view.designs[-1] == (None, None, "run cancelled")
        assert session.design_run is None and finished(view) is None, "no result shown"
        assert max(f for f in view.design_progress if f is not None) < 1.0
        session.request_action("cancel_design")
        assert view.designs[-1][2] == "no run to cancel"
    finally:
        session.close()


def test_picking_a_design_rebuilds_the_tabs_hand_as_the_core_does() -> None:
    view = FakeView("linkage3")
    view.design_inputs = SMALL
    session = linkage3_tab(view)
    try:
        session.request_action("run_design")
        assert session.design_worker.wait_idle(60.0)
        run = session.design_run
        assert run is not None
        session.request_action("pick_design", 1)
        assert session.design_worker.wait_idle(10.0) and session.worker.wait_idle(60.0)
        hand = session.state.hand
        assert hand is not None and hand.id == "linkage3-run1-2" == view.hand_id == view.hands_shown[-1]
        assert view.designs[-1][1] == 1 and "linkage3-run1-2" in view.designs[-1][2]
        core = redesigned(library.get_hand("linkage3"), study.variables(run.points[1]))
        original = library.get_hand("linkage3")
        rng = np.random.default_rng(4)
        for q in rng.uniform(hand.lower, hand.upper, size=(5, hand.n_act)):
            assert np.max(np.abs(hand.transmission.motor_angles(q) - core.transmission.motor_angles(q))) < 1e-12
            assert np.max(np.abs(hand.transmission.motor_jacobian(q) - core.transmission.motor_jacobian(q))) < 1e-12
            assert np.max(np.abs(hand.transmission.motor_angles(q) - original.transmission.motor_angles(q))) > 1e-3
        session.request_action("close")  # closed and planned like any other hand
        assert session.worker.wait_idle(60.0)
        last = view.last
        assert last.hand_id == "linkage3-run1-2" and last.plan is not None and last.plan.forces is not None
        forces = study.phalanx_forces(hand, last.plan)
        assert set(forces) == {"thumb", "left", "right"} and all(f.sum() > 0 for f in forces.values())

        session.request_action("pick_design", None)  # 003's averaged design: linkage3's transmission
        assert session.design_worker.wait_idle(10.0) and session.worker.wait_idle(60.0)
        doc_hand = session.state.hand
        assert doc_hand is not None and doc_hand.id == "linkage3-run1-003"
        q = original.q_neutral
        assert np.max(np.abs(doc_hand.transmission.motor_angles(q) - original.transmission.motor_angles(q))) < 1e-9

        view.design_inputs = DesignInputs(20, 5, 3, (5.0, 175.0))  # another run: its designs get their own ids
        session.request_action("run_design")
        assert session.design_worker.wait_idle(60.0)
        second = session.design_run
        assert second is not None and second is not run
        session.request_action("pick_design", 1)
        assert session.design_worker.wait_idle(10.0) and session.worker.wait_idle(60.0)
        again = session.state.hand
        assert again is not None and again.id == "linkage3-run2-2" == view.hands_shown[-1]
        core2 = redesigned(original, study.variables(second.points[1]))
        assert np.max(np.abs(again.transmission.motor_angles(q) - core2.transmission.motor_angles(q))) < 1e-12

        session.request_action("pick_design", 99)
        assert view.designs[-1][2] == f"design #100 unknown; valid: #1 … #{len(second.points)}"
    finally:
        session.close()


def test_exports_are_the_rest_writers_output_and_other_hands_get_a_note() -> None:
    view = FakeView("linkage3")
    view.design_inputs = SMALL
    session = linkage3_tab(view)
    try:
        session.request_action("export_design", "json")
        assert view.designs[-1][2] == "nothing to export: run the optimisation first"
        session.request_action("run_design")
        assert session.design_worker.wait_idle(60.0)
        run = session.design_run
        session.request_action("export_design", "json")
        session.request_action("export_design", "csv")
        assert json.loads(view.files["linkage3-design-s2.json"]) == json.loads(json.dumps(result_json(run.result)))
        assert view.files["linkage3-design-s2.csv"].decode() == result_csv(run.result)

        view.design_inputs = DesignInputs(500, 500, 1)
        session.request_action("run_design")
        assert view.designs[-1][2] == "population × generations = 250,000 is past the cap of 80,000"
        view.design_inputs = DesignInputs(20, 5, 1, (130.0, 40.0))
        session.request_action("run_design")
        assert "0 ≤ low < high ≤ 180°" in view.designs[-1][2]

        view.set_inputs("quad4")
        session.request_update()
        session.request_action("run_design")
        assert view.designs[-1] == (None, None, "quad4 has no four-bar linkages to optimise")
    finally:
        session.close()


@pytest.fixture
def tab():
    with headless_tab(library, ["linkage3", "quad4"], "linkage3", wait_s=60.0) as (session, view):
        yield session, view


def test_the_panel_shows_the_front_the_rows_and_the_analysis(tab) -> None:
    session, view = tab
    panel = view.panels.design
    assert panel.controls.visible and panel.note.content == ""
    assert "a1, b1, c1, a2, b2, c2 = 32.92, 40.57, 17.82, 30.14, 36.81, 13.14 mm" in panel.design.content
    panel.population.value, panel.generations.value, panel.seed.value = 20, 5, 2
    panel.band.value = (5.0, 175.0)
    session.request_action("run_design")
    assert session.design_worker.wait_idle(60.0)
    run = session.design_run
    assert run is not None
    visible = [b for b in panel.rows if b.visible]
    assert len(visible) == min(len(run.points), len(panel.rows))
    assert visible[0].label == study.point_label(1, run.points[0], False)
    assert f"Σf {-run.points[0].objectives[0]:.2f} N" in visible[0].label
    assert "feasible non-dominated designs" in panel.summary.content
    session.request_action("pick_design", 0)
    assert session.design_worker.wait_idle(10.0) and session.worker.wait_idle(60.0)
    assert view.panels.hand.picker.value == "linkage3-run1-1"
    assert panel.rows[0].label.startswith("▶ #1"), "the picked design stays marked on the rebuilt hand"
    mm = ", ".join(f"{v * 1e3:.2f}" for v in run.points[0].variables[:6])
    assert f"a1, b1, c1, a2, b2, c2 = {mm} mm" in panel.design.content
    session.request_action("close")
    assert session.worker.wait_idle(60.0)
    assert "| thumb |" in panel.forces.content and "isotropy" in panel.forces.content
    view.panels.hand.picker.value = "quad4"
    session.request_update()
    assert session.worker.wait_idle(60.0)
    assert not panel.controls.visible and "no four-bar linkages" in panel.note.content


def test_the_analysis_figures_and_forces_against_second_methods() -> None:
    """The transmission curve against μ from the law of cosines in triangle P, Q, G of loops closed by hand; the
    ejection map against `phalanx_forces` (the checked scalar solve) at sample cells; the phalanx forces of a
    plan against its contact forces projected on the contact normals, and the isotropy against 1 − σ/f̄."""
    from app.core.linkage import document003 as doc
    from app.core.linkage import statics
    from app.core.plan import plan_grasp
    from app.core.presets import grasp_preset
    from tests.plans import preset_request

    hand = library.get_hand("linkage3")
    finger = hand.transmission.linkages[0].finger
    fig = study.transmission_figure(hand)
    x, mu1, mu2 = np.radians(fig.data[0].x), np.radians(fig.data[0].y), np.radians(fig.data[1].y)
    path = study.motor_path(finger, finger.upper[0])
    l1, l2 = doc.PHALANGES[:2]
    for i in range(0, len(path), 17):
        t1, t2, t3 = path[i]
        angles = []
        alpha = None
        for ground, bar, phi in ((l2, finger.linkage2, t3 + doc.DISTAL_OFFSET), (l1, finger.linkage1, None)):
            phi = phi if phi is not None else alpha + t2 - doc.TERNARY
            a, b, c = (float(bar.crank), float(bar.coupler), float(bar.rocker))
            q = np.array([ground + c * math.cos(phi), c * math.sin(phi)])
            r = float(np.hypot(*q))
            alpha = math.atan2(q[1], q[0]) + math.acos((a * a + r * r - b * b) / (2 * a * r))
            p = a * np.array([math.cos(alpha), math.sin(alpha)])
            pg = float(np.hypot(*(p - [ground, 0.0])))
            angles.append(math.acos((b * b + c * c - pg * pg) / (2 * b * c)))
        assert mu2[i] == pytest.approx(angles[0], abs=1e-9) and mu1[i] == pytest.approx(angles[1], abs=1e-9)
        assert abs(math.remainder(x[i] - (t1 + alpha), 2 * math.pi)) < 1e-9

    heat = study.ejection_figure(hand).data[0]
    z = np.asarray(heat.z)  # (θ3, θ2)
    for i, j in ((0, 0), (5, 30), (36, 36), (20, 10)):
        theta = [finger.lower[0], math.radians(heat.x[j]), math.radians(heat.y[i])]
        f = statics.phalanx_forces(finger, theta, doc.CONTACTS, doc.MOTOR_TORQUE)
        assert z[i, j] == pytest.approx(f.min(), abs=1e-9)

    plan = plan_grasp(preset_request(hand, grasp_preset(hand, "sphere35_on_palm")))
    forces = study.phalanx_forces(hand, plan)
    for name, f in forces.items():
        for k, link in enumerate(f"{name}_{p}" for p in study.PHALANGES):
            normal = sum(
                float((c.R_world_contact @ fc) @ c.normal)
                for c, fc in zip(plan.contacts, plan.forces.f_contact, strict=True)
                if c.link == link
            )
            assert f[k] == pytest.approx(normal, abs=1e-9)
    text = study.forces_markdown(hand, plan)
    f = forces["thumb"]
    row = f"| thumb | {f[0]:.2f} | {f[1]:.2f} | {f[2]:.2f} | {f.sum():.2f} | {1 - f.std() / f.mean():.3f} |"
    assert row.replace("-0.00", "0.00") in text  # a phalanx that does not touch: 0.00, not -0.00
    assert "θ2 / θ3 (the ejection map's axes): thumb 66.2° / 10.9°" in text
    preset = grasp_preset(hand, "sphere35_on_palm")
    open_plan = plan_grasp(preset_request(hand, preset, close=False, close_fingers=None))
    assert open_plan.forces is not None and not any(f.any() for f in study.phalanx_forces(hand, open_plan).values())
    assert study.forces_markdown(hand, open_plan).startswith("*Phalanx forces: no phalanx pushes")  # the palm only
