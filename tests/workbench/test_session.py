"""Session pipeline without a browser: a fake view stands in for the tab's GUI and scene."""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

from app.core.gfo import UNDIAGNOSED
from app.workbench import objects
from app.workbench.objects import UPLOAD_SUFFIX, LoadCase
from app.workbench.panels import plan_line
from app.workbench.session import Session
from tests.workbench.fakeview import FakeView
from tests.workbench.tinyhands import DISTAL_RATIO, OPEN_PROX, TinyLibrary


@pytest.fixture(scope="module")
def library(tmp_path_factory: pytest.TempPathFactory) -> TinyLibrary:
    return TinyLibrary(Path(tmp_path_factory.mktemp("hands")))


@pytest.fixture
def session(library: TinyLibrary):
    sessions: list[Session] = []

    def make(hand_id: str = "tiny3", **view_args) -> tuple[Session, FakeView]:
        view = FakeView(hand_id, **view_args)
        sessions.append(Session(len(sessions) + 1, library, view))
        return sessions[-1], view

    yield make
    for s in sessions:
        s.close()


def settle(session: Session) -> None:
    """Wait for the worker (close, quality, plots) and the passes it triggers."""
    assert session.worker.wait_idle(20.0)
    time.sleep(0.05)
    assert session.worker.wait_idle(20.0)


def test_first_pass_loads_the_picked_hand_at_its_open_pose_with_its_object(session, library) -> None:
    s, view = session("tiny3")
    assert view.on_change == s.request_update and view.on_action == s.request_action

    s.request_update()

    snap = s.snapshot()
    hand = library.get_hand("tiny3")
    assert view.hands_shown == ["tiny3"]
    assert snap.hand_id == "tiny3" and snap.object == "ball"
    assert list(snap.q) == list(hand.actuated_names)
    assert snap.q["f0_prox"] == pytest.approx(OPEN_PROX)
    assert snap.passes == 1 and snap.requests == 1 and snap.error is None
    assert view.choices[0] == "ball (document)"
    assert view.last.plan is not None and view.last.plan.contacts == (), "open: the fingers do not touch yet"
    assert view.last.link_poses.shape[1:] == (4, 4)


def test_slider_values_drive_q_and_coupled_joints(session) -> None:
    s, view = session("tiny2")
    s.request_update()

    view.set_inputs(f0_prox=60.0, f1_base=-5.0)
    s.request_update()

    snap = s.snapshot()
    assert snap.q["f0_prox"] == pytest.approx(math.radians(60.0))
    assert snap.q["f1_base"] == pytest.approx(math.radians(-5.0))
    assert view.last.joint_values["f0_dist"] == pytest.approx(DISTAL_RATIO * math.radians(60.0))
    assert view.hands_shown == ["tiny2"], "same hand: no rebuild"


def test_values_outside_the_limits_are_clipped(session, library) -> None:
    s, view = session("tiny2")
    s.request_update()
    view.set_inputs(f0_prox=500.0)
    s.request_update()
    assert s.snapshot().q["f0_prox"] == pytest.approx(library.get_hand("tiny2").upper[1])


def test_picking_another_hand_rebuilds_at_its_open_pose(session, library) -> None:
    s, view = session("tiny2")
    s.request_update()
    view.set_inputs("tiny3")
    s.request_update()
    snap = s.snapshot()
    assert view.hands_shown == ["tiny2", "tiny3"]
    assert snap.hand_id == "tiny3"
    assert len(snap.q) == len(library.get_hand("tiny3").actuated_names)


def test_unknown_hand_keeps_the_current_one_and_says_why(session) -> None:
    s, view = session("tiny2")
    s.request_update()
    view.set_inputs("nope")
    s.request_update()
    snap = s.snapshot()
    assert snap.hand_id == "tiny2"
    assert snap.error is not None and "available: tiny2, tiny3" in snap.error
    assert view.errors[-1][1] == "tiny2", "the picker goes back to the current hand"


def test_a_failed_rebuild_redraws_the_previous_hand(session) -> None:
    s, view = session("tiny2")
    s.request_update()
    view.fail_show_hand.add("tiny3")
    view.set_inputs("tiny3")
    s.request_update()
    snap = s.snapshot()
    assert "cannot draw tiny3" in view.errors[-1][0]
    assert view.hands_shown == ["tiny2", "tiny2"], "redrawn once, since the view showed neither fully"
    assert snap.hand_id == "tiny2" and snap.error is None


def test_concurrent_requests_coalesce_to_the_newest_inputs(session) -> None:
    """Many pool threads asking at once: one pass at a time, far fewer passes than requests, and the
    last pass sees the last inputs (as viser's out-of-order callbacks would)."""
    s, view = session("tiny2", delay_s=0.02)
    s.request_update()

    def user_drags(i: int) -> None:
        view.set_inputs(f0_prox=float(i))
        s.request_update()

    threads = []
    for i in range(1, 61):
        threads.append(threading.Thread(target=user_drags, args=(i,)))
        threads[-1].start()
        time.sleep(0.002)
    for thread in threads:
        thread.join()

    snap = s.snapshot()
    assert view.max_active == 1, "passes never overlap"
    assert snap.requests == 61
    assert snap.passes < snap.requests / 2, "requests during a pass collapse into one"
    assert snap.q["f0_prox"] == pytest.approx(math.radians(60.0)), "the newest value wins"


def test_a_closed_session_stops_updating(session) -> None:
    s, view = session("tiny2")
    s.request_update()
    s.close()
    view.set_inputs(f0_prox=50.0)
    s.request_update()
    assert s.closed
    assert len(view.results) == 1
    assert s.snapshot().requests == 1


def test_close_until_contact_sets_the_sliders_and_shows_feasible_forces(session) -> None:
    s, view = session("tiny3")
    s.request_update()

    s.request_action("close")
    settle(s)

    snap = s.snapshot()
    assert snap.q["f0_prox"] > OPEN_PROX + 0.05, "the proximal joints flexed"
    assert view.q["f0_prox"] == pytest.approx(snap.q["f0_prox"], abs=math.radians(0.051)), "sliders follow"
    assert snap.contacts == 3 and snap.status == "feasible"
    assert snap.arrows == 3 and snap.cones == 3
    assert "Closing the hand until contact…" in view.progress and view.progress[-1] == ""
    assert snap.epsilon is not None and snap.epsilon > 0, "quality follows the fast pass"
    assert view.qualities and view.qualities[-1].epsilon is not None
    assert min(c.gap for c in view.last.plan.contacts) >= -1e-4, "the exact closed angles are kept, not rounded"


def test_the_fast_pass_skips_quality_and_a_newer_pass_drops_the_old_quality(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("close")
    settle(s)
    assert view.last.request is not None and view.last.request.quality is False
    assert view.last.plan.epsilon is None, "the live path never computes quality"
    shown = len(view.qualities)

    for deg in (10.0, 10.5, 11.0):  # a drag: each pass makes the previous pass's quality stale
        view.set_inputs(f0_base=deg)
        s.request_update()
    settle(s)
    assert len(view.qualities) == shown + 1, "only the newest pass's quality is shown"


def test_an_infeasible_live_plan_is_diagnosed_by_the_quality_job(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("close")
    settle(s)
    view.set_object(mu=0.0)  # frictionless: the contacts cannot hold the ball's weight

    s.request_update()

    live = view.last
    assert live.request is not None and live.request.diagnose is False and live.request.quality is False
    assert live.plan.status == "infeasible" and live.plan.reason == UNDIAGNOSED, "the fast path skips the re-solves"
    assert "finding the cause" in plan_line(live.plan, live=True)
    assert s.snapshot().reason == UNDIAGNOSED
    shown = len(view.results)
    settle(s)
    snap = s.snapshot()
    assert snap.status == "infeasible" and snap.reason and snap.reason != UNDIAGNOSED, "the cause is named"
    assert snap.epsilon is not None, "and quality computed in the same job"
    redrawn = view.results[shown:]
    assert len(redrawn) == 1 and redrawn[0].plan.reason == snap.reason, "the diagnosed plan is drawn"
    assert "finding the cause" not in plan_line(redrawn[0].plan, live=True)
    assert redrawn[0].plan.forces.causes, "with the constraint family at fault"


def test_a_feasible_live_plan_is_not_redrawn_by_the_quality_job(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("close")
    settle(s)
    shown = len(view.results)
    view.set_inputs(f0_base=1.0)
    s.request_update()
    settle(s)
    assert len(view.results) == shown + 1 and view.qualities[-1].epsilon is not None


def test_a_document_preset_brings_its_load_case_other_objects_keep_the_forces_tab(session, library) -> None:
    s, view = session("tiny3")
    s.request_update()
    assert view.loads == [LoadCase(1.2, (0.0, 0.0, -9.81))], "the hand's first preset: the default load case"
    hand = library.get_hand("tiny3")

    view.set_object(inputs=objects.default_inputs(hand, "ball sideways (document)"))  # what the panel does
    s.request_action("object_picked")

    request = view.last.request
    assert view.loads[-1] == LoadCase(1.5, (0.0, -9.81, 0.0))
    assert request.margin == 1.5 and tuple(request.gravity) == (0.0, -9.81, 0.0) and request.mu == 0.8
    view.set_object(inputs=objects.default_inputs(hand, "box"))
    s.request_action("object_picked")
    s.request_action("reset_object_pose")
    assert len(view.loads) == 2 and view.last.request.margin == 1.5, "a primitive keeps the load case"


def test_negative_mass_is_reported_and_the_last_valid_object_is_kept(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    view.set_object(mass_g=-5.0)
    s.request_update()
    assert "mass must be a positive number of grams" in view.messages["fields"]
    assert view.last.obj is not None and view.last.obj.mass == pytest.approx(0.02), "the session keeps working"
    assert "mass" in s.snapshot().message

    view.set_object(mass_g=30.0)
    s.request_update()
    assert view.messages["fields"] == "" and view.last.obj.mass == pytest.approx(0.03)


def test_a_size_the_object_cannot_have_is_reported(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    view.set_object(size_mm=(10.0, 20.0))
    s.request_update()
    assert "sphere size must be 1 positive number(s) in mm" in view.messages["fields"]


def test_a_non_mesh_upload_is_reported_and_the_session_keeps_working(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("upload", ("notes.stl", b"this is not a mesh", "mm"))
    settle(s)
    assert "upload of 'notes.stl' failed" in view.messages["object"]
    assert s.snapshot().upload is None
    view.set_inputs(f0_prox=5.0)
    s.request_update()
    assert s.snapshot().error is None and view.last.obj.name == "ball"


def test_an_uploaded_mesh_becomes_the_object_and_its_bytes_are_kept(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    data = trimesh.creation.icosphere(subdivisions=2, radius=18.0).export(file_type="stl")  # mm
    s.request_action("upload", ("ball.stl", data, "mm"))
    settle(s)
    snap = s.snapshot()
    assert snap.upload == "ball.stl" and "ball.stl" + UPLOAD_SUFFIX in view.choices, "named by its file"
    assert view.last.obj.kind == "mesh" and view.last.obj.size[0] == pytest.approx(0.036, rel=0.01)
    assert s.state.upload is not None and s.state.upload.data == data

    s.request_action("close")
    settle(s)
    assert s.snapshot().contacts == 3, "the mesh is grasped like the ball"


def test_live_off_plans_only_on_demand(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("close")
    settle(s)
    view.set_settings(live=False)
    view.set_inputs(f0_base=3.0)
    s.request_update()
    assert view.last.plan is None and s.snapshot().contacts == 0

    s.request_action("plan")
    settle(s)
    snap = s.snapshot()
    assert snap.status == "feasible" and snap.contacts == 3 and snap.epsilon is not None
    assert "utilisation" in view.plots


def test_iterative_method_and_an_extra_wrench_reach_the_core(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("close")
    settle(s)
    view.set_settings(method="iterative", wrench=(0.0, 0.0, -0.2, 0.0, 0.0, 0.0))
    s.request_update()
    plan = view.last.plan
    assert plan.forces.method == "iterative"
    assert view.last.request.external_wrench[2] == pytest.approx(-0.2)


def test_an_impossible_margin_is_reported_and_the_hand_still_moves(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    view.set_settings(margin=0.5)
    view.set_inputs(f0_prox=5.0)
    s.request_update()
    assert "margin λ must be >= 1" in view.last.plan_error
    assert s.snapshot().q["f0_prox"] == pytest.approx(math.radians(5.0))


def test_open_and_reset_move_the_sliders(session, library) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("reset")
    assert s.snapshot().q["f0_prox"] == pytest.approx(0.0)
    s.request_action("open")
    assert s.snapshot().q["f0_prox"] == pytest.approx(OPEN_PROX)


def test_the_hand_list_can_be_refreshed(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("refresh_hands")
    assert view.hand_ids == ["tiny2", "tiny3"]


def test_plots_are_computed_off_the_callback_thread(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    s.request_action("plot_torques")
    s.request_action("plot_force_map")
    settle(s)
    torques, force_map = view.plots["torques"], view.plots["force_map"]
    assert [t.name for t in torques.data if t.line.dash is None] == ["f0_base", "f0_prox"]  # and their limits
    assert np.asarray(torques.data[0].x)[-1] == pytest.approx(3.0)
    trace = force_map.data[0]  # a heat map over 31 x 31 angles, or a curve over 31 when |F| depends on one
    z = np.asarray(trace.y if trace.type == "scatter" else trace.z, dtype=float)
    assert z.shape in ((31,), (31, 31)) and np.nanmax(z) > 0

    view.plot_inputs = ("f0", (1.0,))  # one torque for a two-joint finger
    s.request_action("plot_force_map")
    settle(s)
    assert "give 2 motor torques" in view.messages["plots"]


def test_a_drawing_failure_does_not_kill_the_session(session) -> None:
    s, view = session("tiny3")
    s.request_update()
    original = view.show_result
    view.show_result = lambda *a: (_ for _ in ()).throw(RuntimeError("tab gone"))  # type: ignore[method-assign]
    view.set_inputs(f0_prox=3.0)
    s.request_update()  # logged, not raised
    view.show_result = original  # type: ignore[method-assign]
    view.set_inputs(f0_prox=4.0)
    s.request_update()
    assert s.snapshot().q["f0_prox"] == pytest.approx(math.radians(4.0)) and s.snapshot().passes == 3


def test_a_failing_quality_job_says_so_in_the_panel_and_the_session_keeps_working(session, monkeypatch) -> None:
    """Fault injection: the quality step raises. The panel names the failure; the next pass still plans."""
    from app.workbench.actions import grasp as session_module  # where the quality job calls plan_grasp

    real = session_module.plan_grasp

    def quality_breaks(request):
        if request.quality:
            raise RuntimeError("qhull exploded")
        return real(request)

    monkeypatch.setattr(session_module, "plan_grasp", quality_breaks)
    s, view = session("tiny3")
    s.request_update()
    s.request_action("close")
    settle(s)
    assert "grasp quality (ε, payload, an infeasible plan's cause) failed" in view.messages["object"]
    assert "qhull exploded" in view.messages["object"]
    passes = s.snapshot().passes
    view.set_inputs(f0_prox=math.degrees(s.snapshot().q["f0_prox"]) + 1.0)
    s.request_update()
    assert s.snapshot().passes > passes and s.snapshot().status is not None, "the session keeps planning"


def test_a_scene_file_carries_the_tabs_uploaded_mesh_to_a_fresh_tab(session) -> None:
    """Save a scene whose object is the tab's mesh upload; a fresh tab loading the file has the same mesh (its
    bytes), mass and pose, and plans the same grasp (issue 13: nothing a user uploaded is lost)."""
    s, view = session("tiny3")
    s.request_update()
    data = trimesh.creation.icosphere(subdivisions=2, radius=18.0).export(file_type="stl")  # mm
    s.request_action("upload", ("ball.stl", data, "mm"))
    settle(s)
    s.request_action("close")
    settle(s)
    before = s.snapshot()
    s.request_action("save_scene")
    settle(s)
    [(name, file)] = view.files.items()
    assert json.loads(file)["workbench"]["mesh"]["file"] == "ball.stl"

    fresh, fresh_view = session("tiny3")
    fresh.request_update()
    settle(fresh)
    assert fresh.state.upload is None
    fresh.request_action("load_scene", (name, file))
    settle(fresh)
    after = fresh.snapshot()
    assert fresh.state.upload is not None and fresh.state.upload.data == data, "the same bytes"
    assert after.upload == "ball.stl" and after.object == before.object
    assert after.object_position == pytest.approx(before.object_position, abs=1e-12)
    assert after.q == pytest.approx(before.q, abs=1e-12)
    assert after.contacts == before.contacts > 0
    assert after.total_normal_force == pytest.approx(before.total_normal_force, rel=1e-9)


def test_a_scene_of_another_hand_never_pairs_the_old_hand_with_the_new_joints(session, monkeypatch) -> None:
    """Loading a tiny3 scene into a tiny2 tab: while the pass applies the scene (new hand's joints, old hand
    still recorded), every snapshot pairs a hand with its own joints. It once raised in `GET
    /workbench/sessions` (zip of tiny2's names with tiny3's q: a 500 seen in a CI run)."""
    from app.workbench import session as session_module

    s, view = session("tiny3")
    s.request_update()
    settle(s)
    s.request_action("save_scene")
    settle(s)
    [(name, file)] = view.files.items()
    other, _ = session("tiny2")
    other.request_update()
    settle(other)
    seen: list[tuple[str | None, int]] = []
    resolve = session_module.scene_file.resolve

    def resolve_and_look(*args, **kwargs):
        scene = resolve(*args, **kwargs)
        snap = other.snapshot()  # taken inside the pass, before and after the joints are set
        seen.append((snap.hand_id, len(snap.q)))
        return scene

    monkeypatch.setattr(session_module.scene_file, "resolve", resolve_and_look)
    apply_scene = other._apply_scene

    def apply_and_look(hand, scene):
        q = apply_scene(hand, scene)
        snap = other.snapshot()
        seen.append((snap.hand_id, len(snap.q)))
        return q

    monkeypatch.setattr(other, "_apply_scene", apply_and_look)
    other.request_action("load_scene", (name, file))
    settle(other)
    after = other.snapshot()
    assert after.hand_id == "tiny3" and after.q == pytest.approx(s.snapshot().q, abs=1e-12)
    sizes = {"tiny2": len(other.library.get_hand("tiny2").actuated_names), "tiny3": len(after.q)}
    assert seen and all(n == sizes[h] for h, n in seen), seen
