"""The Scene tab's buttons: undo / redo, download and load a scene file, share a link, export, screenshot.

Undo and redo show a scene of the tab's history (`app.workbench.history`); loading reads and checks the
file on the worker (the hand it names may have to be built) and shows it only if it checks out, else
the panel names the problem and the tab stays as it was. Exports are the plan the tab shows now.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from app.core.hand import HandModel
from app.core.plan_json import plan_answer
from app.workbench import export, objects, scene_file
from app.workbench.jobs import Job
from app.workbench.objects import Upload
from app.workbench.pipeline import error_message

if TYPE_CHECKING:
    from app.workbench.scene_file import Scene
    from app.workbench.session import Session


def undo(session: Session, hand: HandModel, _: Any) -> None:
    _show_step(session, session.history.undo(), "undo")


def redo(session: Session, hand: HandModel, _: Any) -> None:
    _show_step(session, session.history.redo(), "redo")


def _show_step(session: Session, scene: Scene | None, what: str) -> None:
    """Open a history step's scene, or say there is nothing to `what`."""
    if scene is None:
        session.say("scene", f"nothing to {what}")
        return
    session.say("scene", "")
    session.open_scene(scene)


def save_scene(session: Session, hand: HandModel, _: Any) -> None:
    """Download the scene the tab shows as `<hand>-scene.json`."""
    scene = session.history.current
    if scene is None:
        session.say("scene", "nothing to save yet: the tab has not shown a scene")
        return
    mesh = None
    if _uploaded(scene):
        with session.state.lock:
            upload = session.state.upload
        if upload is not None and scene.obj is not None and scene.obj.choice == objects.upload_choice(upload):
            mesh = scene_file.MeshFile(upload.name, upload.units, upload.data)
    lost = _uploaded(scene) and mesh is None
    session.say("scene", "saved (its object is a mesh this tab no longer has: not in the file)" if lost else "")
    session.view.send_file(f"{scene.hand_id}-scene.json", scene_file.dumps(scene, mesh))


def load_scene(session: Session, hand: HandModel, payload: Any) -> None:
    """Read an uploaded scene file (name, bytes) on the worker; show it if it checks out."""
    name, data = payload

    def run() -> tuple[scene_file.Scene, Upload | None]:
        scene, mesh = scene_file.loads_with_mesh(data)
        upload = None if mesh is None else objects.read_upload(mesh.name, mesh.data, mesh.units)
        return session.check_scene(scene, upload), upload

    def apply(loaded: tuple[scene_file.Scene, Upload | None]) -> None:
        scene, upload = loaded
        if upload is not None:  # the file's mesh becomes the tab's upload, as if uploaded in the Object tab
            with session.state.lock:
                session.state.upload = upload
            session.view.set_volumes(objects.mesh_volumes(session.library.get_hand(scene.hand_id), upload))
        session.say("scene", "")
        session.open_scene(scene)

    session.worker.submit(
        Job(
            "load_scene",
            run=run,
            apply=apply,
            fail=lambda exc: session.say("scene", f"{name}: {error_message(exc)}"),
            label=f"Reading {name}…",
        )
    )


def share_scene(session: Session, hand: HandModel, _: Any) -> None:
    """Store the scene server side; the panel shows the link that opens it."""
    scene = session.history.current
    if scene is None or session.shared is None:
        session.say("scene", "nothing to share yet" if scene is None else "sharing is not available here")
        return
    scene_id = session.shared.put(scene)
    session.say("scene", "the link leaves out the tab's uploaded mesh" if _uploaded(scene) else "")
    session.view.show_link(f"/workbench/?scene={scene_id}")


def export_json(session: Session, hand: HandModel, _: Any) -> None:
    """The plan shown, in the REST answer's shape, with its scene: `<hand>-plan.json`."""
    body = _shown_body(session, hand)
    if body is not None:
        session.view.send_file(f"{hand.id}-plan.json", export.plan_json(body, session.history.current))


def export_contacts(session: Session, hand: HandModel, _: Any) -> None:
    """The plan shown's contacts and forces as a table: `<hand>-contacts.csv` (one file a click: browsers hold
    back a second download started without a click)."""
    body = _shown_body(session, hand)
    if body is not None:
        session.view.send_file(f"{hand.id}-contacts.csv", export.contacts_csv(body))


def export_torques(session: Session, hand: HandModel, _: Any) -> None:
    """The plan shown's joint torques as a table: `<hand>-torques.csv`."""
    body = _shown_body(session, hand)
    if body is not None:
        session.view.send_file(f"{hand.id}-torques.csv", export.torques_csv(body))


def screenshot(session: Session, hand: HandModel, _: Any) -> None:
    """A PNG of the scene as the tab's camera sees it (rendered by the browser), `<hand>.png`."""
    session.worker.submit(
        Job(
            "screenshot",
            run=session.view.render_png,
            apply=lambda png: session.view.send_file(f"{hand.id}.png", png),
            fail=lambda exc: session.say("scene", f"screenshot failed: {error_message(exc)}"),
            label="Rendering a screenshot…",
        )
    )


def _shown_body(session: Session, hand: HandModel) -> dict[str, Any] | None:
    with session.state.lock:
        plan, result = session.state.shown, session.state.result
    if plan is None or result is None or result.obj is None:
        session.say("scene", "no plan to export: give the hand an object (with Live off, press Plan grasp forces)")
        return None
    session.say("scene", "")
    return plan_answer(plan, hand, result.obj.mu)


def _uploaded(scene: scene_file.Scene) -> bool:
    return scene.obj is not None and scene.obj.kind == "upload"
