"""One live workbench update, server side: new joint values or object pose -> kinematics -> contacts ->
forces -> redraw, for each library hand holding its document's object, and for the 20-DOF hand
(dhmn5) holding a 2,000-face mesh.

A real viser server and a real `Session` + `ClientView`; the client is a headless websocket
(tests/workbench/headless.py) that receives everything a browser would, so every drawing call is
serialised and sent. Each update first changes an input the way viser's message handlers do when
the browser sends one (a slider's value, the gizmo's position: the handle's server-side state), then
times `Session.request_update()`, i.e. one pass: read inputs, `plan_grasp(quality=False,
diagnose=False)`, redraw. Each hand holds its first document preset under that preset's load case
(μ, λ, gravity); quad4's `cylinder3kg_friction` is the infeasible case (the fast path does not
re-solve for the cause: its pass draws no arrows, grey cones). Updates alternate a flexion joint
(±0.2°) and the object (±0.1 mm) about the closed grasp, so the contacts stay. Quality and the cause
of an infeasible plan are not in the pass (they wait, on the worker, for the updates to pause).

Run: python -m tests.benchmarks.bench_update
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np
import trimesh
import yourdfpy

from app.core import library
from app.core.contact import flexion_joints
from app.workbench.objects import UPLOAD_SUFFIX
from app.workbench.session import Session
from app.workbench.view import ClientView
from tests.benchmarks.common import print_table
from tests.workbench.headless import headless_client

UPDATES = 600
WARMUP = 30
BUDGET_MEDIAN_MS, BUDGET_P99_MS = 3.0, 10.0


def settle(session: Session) -> None:
    for _ in range(3):
        session.worker.wait_idle(30.0)
        time.sleep(0.05)


def open_tab(client, hand_id: str) -> tuple[Session, ClientView]:
    view = ClientView(client, [e.id for e in library.list_hands()], hand_id)
    session = Session(client.client_id, library, view)
    session.request_update()
    return session, view


def use_mesh(session: Session, view: ClientView, mesh: trimesh.Trimesh) -> None:
    """Upload `mesh` (m) as the tab's object, the way the panel's upload button does."""
    session.request_action("upload", ("capsule2000.stl", mesh.export(file_type="stl"), "m"))
    settle(session)
    assert view.panels.object.picker.value == "capsule2000.stl" + UPLOAD_SUFFIX, view.panels.object.notice.content


def use_case(session: Session, view: ClientView, case: str) -> None:
    """Pick a document object's load case the way its picker does (its margin and gravity come with it)."""
    view.panels.object.case.value = case  # runs the panel's callback, as a click does
    settle(session)


def measure(session: Session, view: ClientView, updates: int = UPDATES) -> dict:
    """Close the hand on the object, then time `updates` passes about the closed grasp."""
    session.request_action("close")
    settle(session)
    snap = session.snapshot()
    hand = session.state.hand
    joint = hand.actuated_names[flexion_joints(hand, hand.fingers[0].name, session.state.q)[0]]
    slider = view.panels.hand.sliders[joint]
    gizmo = view.object.gizmo
    base_deg, base_pos = float(slider.value), np.array(gizmo.position, dtype=float)
    total, compute, cpu = [], [], []
    for i in range(updates + WARMUP):
        sign = 1.0 if (i // 2) % 2 == 0 else -1.0
        if i % 2 == 0:  # what viser's handler does with the browser's slider message
            slider._impl.value = base_deg + sign * 0.2
        else:  # ... and with the browser's gizmo message
            gizmo._impl.position = base_pos + sign * np.array([1e-4, 0.0, 0.0])
        t0, c0 = time.perf_counter(), time.thread_time()
        session.request_update()
        elapsed, busy = time.perf_counter() - t0, time.thread_time() - c0
        if i >= WARMUP:
            total.append(elapsed)
            cpu.append(busy)
            compute.append(session.result.elapsed_s)
    total.sort()
    last = session.snapshot()
    return dict(
        contacts=snap.contacts,
        status=snap.status,
        drawn=(last.arrows, last.cones),
        median=statistics.median(total),
        p99=total[min(len(total) - 1, round(0.99 * (len(total) - 1)))],
        compute=statistics.median(compute),
        cpu=statistics.median(cpu),
    )


def redraw_cost(client, session: Session, view: ClientView, repeats: int = 300) -> tuple[float, float]:
    """Median s of the redraw alone (the pass's `show_result`, inputs alternating), and of the hand pose
    alone (our batched nodes), on the closed grasp."""
    result = session.result
    moved = replace(result, link_poses=result.link_poses + 1e-4)
    hand = session.state.hand
    redraw, pose = [], []
    for i in range(repeats):
        r = result if i % 2 else moved
        t0 = time.perf_counter()
        view.show_result(session.session_id, hand, r)
        t1 = time.perf_counter()
        view.drawing.show_pose(moved.link_poses if i % 2 else result.link_poses)
        t2 = time.perf_counter()
        redraw.append(t1 - t0)
        pose.append(t2 - t1)
    return statistics.median(redraw), statistics.median(pose)


def load_urdf(path: Path) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(
        path,
        build_scene_graph=True,
        load_meshes=True,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
        filename_handler=partial(yourdfpy.filename_handler_magic, dir=Path(path).parent),
    )


def viser_urdf_pose_cost(client, hand_id: str, repeats: int = 300) -> float:
    """Median s of one ViserUrdf.update_cfg (2 messages per link), for comparison with our batched nodes."""
    import warnings

    from viser.extras import ViserUrdf

    entry = next(e for e in library.list_hands() if e.id == hand_id)
    urdf = ViserUrdf(client, load_urdf(entry.urdf_path), root_node_name="/viser_urdf")
    names = urdf.get_actuated_joint_names()
    samples = []
    for i in range(repeats):
        cfg = np.full(len(names), 0.2 + 0.01 * (i % 2))
        t0 = time.perf_counter()
        urdf.update_cfg(cfg)
        samples.append(time.perf_counter() - t0)
    with warnings.catch_warnings():  # ViserUrdf.remove() warns about children already gone with their parent
        warnings.simplefilter("ignore")
        urdf.remove()
    return statistics.median(samples)


def row(hand_id: str, obj: str, dof: int, r: dict) -> list[object]:
    ms = lambda x: f"{x * 1e3:.2f}"  # noqa: E731
    arrows, cones = r["drawn"]
    return [
        hand_id,
        obj,
        dof,
        r["contacts"],
        r["status"],
        f"{arrows}/{cones}",
        ms(r["compute"]),
        ms(r["cpu"]),
        ms(r["median"]),
        ms(r["p99"]),
    ]


def main() -> None:
    rows = []
    with headless_client() as (_, client):
        for entry in library.list_hands():
            if entry.origin != "library" or not entry.metadata.get("grasp_presets"):
                continue
            session, view = open_tab(client, entry.id)
            hand = session.state.hand
            rows.append(row(entry.id, view.panels.object.picker.value, hand.n_act, measure(session, view)))
            if entry.id == "quad4":  # the cylinder's second load case (axis vertical: friction holds it)
                use_case(session, view, view.panels.object.case.options[1])
                label = f"{view.panels.object.picker.value}, {view.panels.object.case.value}"
                rows.append(row(entry.id, label, hand.n_act, measure(session, view)))
            if entry.id == "dhmn5":
                mesh = trimesh.creation.capsule(height=0.15, radius=0.032, count=[32, 32])
                use_mesh(session, view, mesh)
                rows.append(row(entry.id, f"mesh, {len(mesh.faces)} faces", hand.n_act, measure(session, view)))
                redraw_s, pose_s = redraw_cost(client, session, view)
            session.close()
            view.drawing.remove()
            view.overlay.remove()
        urdf_ms = viser_urdf_pose_cost(client, "dhmn5") * 1e3
    print_table(
        [
            "hand",
            "object",
            "DOF",
            "contacts",
            "status",
            "arrows/cones",
            "compute ms",
            "pass cpu ms",
            "median ms",
            "p99 ms",
        ],
        rows,
        title=f"one live update (pass = read inputs + plan_grasp(quality=False, diagnose=False) + redraw), "
        f"{UPDATES} updates "
        f"each; wall clock median / p99 (budget {BUDGET_MEDIAN_MS:g} / {BUDGET_P99_MS:g} ms); "
        "compute = the pass's plan_grasp + link poses; cpu = the pass thread's CPU time",
    )
    print(
        f"\ndhmn5 + mesh, redraw alone (show_result: hand, object, 16 contacts, arrows, cones, torque bars, "
        f"status): {redraw_s * 1e3:.2f} ms median; hand pose alone (3 batched nodes): {pose_s * 1e3:.2f} ms; "
        f"ViserUrdf.update_cfg on dhmn5 (2 messages per link), same machine, same moment: {urdf_ms:.2f} ms"
    )


if __name__ == "__main__":
    main()
