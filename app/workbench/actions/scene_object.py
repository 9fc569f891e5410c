"""Buttons of the object: a new object picked, its preset pose again, a mesh uploaded."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from app.core import defaults
from app.core.hand import HandModel
from app.workbench import objects
from app.workbench.jobs import Job
from app.workbench.objects import ObjectInputs, Upload
from app.workbench.pipeline import error_message

if TYPE_CHECKING:
    from app.workbench.session import Session


def object_picked(session: Session, hand: HandModel, _: Any) -> None:
    """A new object (the panel filled its fields): its preset pose; a document preset also brings its
    load case and opens the hand to its own open pose (a pinch's pre-grasp, say)."""
    inputs = session.view.read_inputs()
    if inputs.obj is not None:
        load = objects.load_case(hand, inputs.obj.choice, inputs.obj.case)
        if load is not None:
            session.view.set_load_case(load)
            session.set_q(hand, objects.open_pose(hand, inputs.obj.choice), update=False)
    reset_pose(session, hand, None)  # one pass for all of it


def load_case_picked(session: Session, hand: HandModel, _: Any) -> None:
    """Another load case of the document's object: its margin and gravity in the Forces tab."""
    inputs = session.view.read_inputs()
    if inputs.obj is not None:
        load = objects.load_case(hand, inputs.obj.choice, inputs.obj.case)
        if load is not None:
            session.view.set_load_case(load)
    session.request_update()


def reset_pose(session: Session, hand: HandModel, _: Any) -> None:
    """Put the gizmo back at the object's preset pose."""
    inputs = session.view.read_inputs()
    if inputs.obj is not None:
        with session.state.lock:
            upload = session.state.upload
        session.view.set_object(hand, None, None, objects.preset_pose(hand, inputs.obj.choice, inputs.obj, upload))
    session.request_update()


def upload_mesh(session: Session, hand: HandModel, payload: Any) -> None:
    """Read an uploaded mesh (name, bytes, units) on the worker; then it becomes the object."""
    name, data, units = payload

    def apply(upload: Upload) -> None:
        with session.state.lock:
            session.state.upload = upload
        choice = objects.upload_choice(upload)
        volume = objects.mesh_volumes(hand, upload).get(choice)
        mass_g = objects.DEFAULT_DENSITY * volume * 1e3 if volume is not None else 100.0
        inputs = ObjectInputs(choice, (), mass_g, defaults.MU, units)
        session.say("object", "")
        session.view.set_volumes(objects.mesh_volumes(hand, upload))
        session.view.set_object(
            hand, objects.choices(hand, upload), inputs, objects.preset_pose(hand, choice, inputs, upload)
        )
        session.request_update()

    session.worker.submit(
        Job(
            "upload",
            run=lambda: objects.read_upload(name, data, units),
            apply=apply,
            fail=lambda exc: session.say("object", f"upload of {name!r} failed: {error_message(exc)}"),
            is_current=lambda: session.state.hand is hand,
            label=f"Reading {name}…",
        )
    )
