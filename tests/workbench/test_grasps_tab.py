"""The Grasps tab's actions without a browser (a fake view): the search on the tab's worker fills the list and
the progress, showing a grasp puts the object, gravity and joints at it so that the tab's own plan is the
search's plan (the same relative pose and load), the export is the REST shape, and the tab says why it cannot
search or found nothing.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from app.synthesis.grasp_json import GraspList
from app.workbench.actions import grasps as grasps_actions
from app.workbench.panel_grasps import GraspSearchInputs
from app.workbench.session import Session
from tests.workbench.fakeview import FakeView
from tests.workbench.tinyhands import TinyLibrary


@pytest.fixture(scope="module")
def library(tmp_path_factory: pytest.TempPathFactory) -> TinyLibrary:
    lib = TinyLibrary(Path(tmp_path_factory.mktemp("hands")))
    lib.add_hand("tiny0", 0)  # a palm and no finger
    return lib


@pytest.fixture
def session(library: TinyLibrary):
    made: list[Session] = []

    def make(hand_id: str = "tiny3") -> tuple[Session, FakeView]:
        view = FakeView(hand_id)
        made.append(Session(len(made) + 1, library, view))
        made[-1].request_update()
        return made[-1], view

    yield make
    for s in made:
        s.close()


def settle(s: Session) -> None:
    assert s.worker.wait_idle(60.0)
    time.sleep(0.05)
    assert s.worker.wait_idle(60.0)


def test_find_fills_the_list_and_a_shown_grasp_is_the_searched_plan(session, library) -> None:
    s, view = session("tiny3")
    view.grasp_inputs = GraspSearchInputs("epsilon", 5.0, None)
    s.request_action("find_grasps")
    settle(s)
    rows, selected, message = view.grasp_lists[-1]
    state = grasps_actions.found(s)
    assert len(rows) == len(state.grasps) > 0, message
    assert selected is None and "grasps from" in message
    fractions = [f for f in view.grasp_progress if f is not None]
    assert fractions == sorted(fractions) and view.grasp_progress[-1] is None, "filled, then hidden"
    assert [r.contacts for r in rows] == [len(g.plan.contacts) for g in state.grasps]

    g = state.grasps[-1]
    s.request_action("show_grasp", len(state.grasps) - 1)
    settle(s)
    hand = library.get_hand("tiny3")
    assert s.snapshot().q == pytest.approx(dict(zip(hand.actuated_names, g.q, strict=True)), abs=1e-12)
    # the object sits at the grasp's relative pose; gravity is the searched one in the hand frame
    T_rel = np.linalg.inv(g.T_world_hand) @ state.obj.T_world_object
    assert np.allclose(view.last.obj.T_world_object, T_rel, atol=1e-9)
    R = g.T_world_hand[:3, :3]
    assert np.allclose(R @ np.array(view.settings.gravity), state.settings.gravity, atol=1e-12)
    plan = view.last.plan
    assert plan.status == g.plan.status == "feasible"
    assert len(plan.contacts) == len(g.plan.contacts)
    assert plan.forces.total_normal_force == pytest.approx(g.plan.forces.total_normal_force, abs=1e-6)
    assert view.grasp_lists[-1][1] == len(state.grasps) - 1, "the shown grasp is marked"

    s.request_action("step_grasp", 1)  # wraps round to the first
    settle(s)
    assert view.grasp_lists[-1][1] == 0

    s.request_action("export_grasps")
    exported = json.loads(view.files["tiny3-grasps.json"])
    assert exported == json.loads(json.dumps({"hand_id": "tiny3", "grasps": GraspList(hand, 0.6)(state.grasps)}))


def test_a_hand_without_fingers_says_it_has_no_palm_frame(session) -> None:
    s, view = session("tiny0")
    s.request_action("find_grasps")
    settle(s)
    rows, _, message = view.grasp_lists[-1]
    assert rows == [] and "no palm frame" in message and "tiny0" in message


def test_a_load_no_grasp_holds_is_said_with_the_check_that_stopped_them(session) -> None:
    s, view = session("tiny3")
    view.set_object(mass_g=50_000.0)  # 50 kg in a tiny hand: beyond its motors
    s.request_update()
    view.grasp_inputs = GraspSearchInputs("epsilon", 1.0, None)
    s.request_action("find_grasps")
    settle(s)
    rows, _, message = view.grasp_lists[-1]
    assert rows == [] and "no grasp found" in message and "forces" in message, message


def test_bad_fingers_and_an_extra_wrench_are_refused_with_the_reason(session) -> None:
    s, view = session("tiny3")
    view.grasp_inputs = GraspSearchInputs("epsilon", 1.0, ("f9",))
    s.request_action("find_grasps")
    settle(s)
    assert "f9" in view.grasp_lists[-1][2] and "f0" in view.grasp_lists[-1][2], "the valid fingers listed"
    view.grasp_inputs = GraspSearchInputs("epsilon", 1.0, None)
    view.set_settings(wrench=(1.0, 0, 0, 0, 0, 0))
    s.request_action("find_grasps")
    assert "wrench" in view.grasp_lists[-1][2]


def test_stop_ends_a_running_search_and_keeps_what_it_found(session) -> None:
    s, view = session("tiny3")
    view.grasp_inputs = GraspSearchInputs("epsilon", 30.0, None)  # would run 30 s
    s.request_action("find_grasps")
    deadline = time.monotonic() + 20
    while not any(f is not None and f > 0 for f in view.grasp_progress):
        assert time.monotonic() < deadline, "the search never reported progress"
        time.sleep(0.05)
    t0 = time.monotonic()
    s.request_action("stop_grasps")
    assert s.worker.wait_idle(10.0) and time.monotonic() - t0 < 10.0, "stopped long before its 30 s"
    rows, _, message = view.grasp_lists[-1]
    assert message.startswith("Stopped:") and len(rows) == len(grasps_actions.found(s).grasps)
    assert view.grasp_progress[-1] is None


def test_the_physics_check_labels_the_best_rows_with_hold_test_s_verdict(session, library) -> None:
    """Physics check 2: while it runs the tab says so; then the best two rows carry the verdict and slip of
    `app.sim.hold_test` (servo, the grip factor) on the same grasp, run here, and the other rows carry none."""
    from app.sim.hold import GRIP, hold_test
    from app.synthesis.checks import request as grasp_request

    s, view = session("tiny3")
    view.grasp_inputs = GraspSearchInputs("epsilon", 5.0, None, physics_check=2)
    s.request_action("find_grasps")
    settle(s)
    rows, _, message = view.grasp_lists[-1]
    state = grasps_actions.found(s)
    assert len(rows) >= 3 and "grasps from" in message, message
    assert any("Holding grasp 2 in MuJoCo" in m for _, _, m in view.grasp_lists)
    hand = library.get_hand("tiny3")
    conditions = grasps_actions.Conditions(gravity=state.settings.gravity, margin=state.settings.margin)
    for r, g in zip(rows[:2], state.grasps[:2], strict=True):
        again = hold_test(
            grasp_request(hand, state.obj, g.T_world_hand, g.q, conditions), g.plan, mode="servo", grip=GRIP
        )
        assert r.physics == f"{again.verdict} {again.slip * 1e3:.1f} mm", (r.physics, again.verdict, again.slip)
        assert r.physics in r.label(1, False)
    assert all(r.physics == "" for r in rows[2:])
