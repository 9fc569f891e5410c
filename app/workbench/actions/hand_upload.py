"""Bringing a hand from the browser: upload a URDF or zip, see its check report, then add it and pick it.

Both steps run on the session's worker through the app's `HandUploads` (the catalogue under the API's
caps: the same checks, sandboxed parse and quota as `POST /api/v1/hands`). The check keeps nothing; the
file's bytes wait in the session until the user adds the hand or cancels. Errors are the API's messages,
shown in the Hand tab (a refused upload) or in the report's window (adding failed, e.g. the id is taken).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from app.core.hand import HandModel
from app.workbench.hands import hand_ids
from app.workbench.jobs import Job
from app.workbench.pipeline import error_message

if TYPE_CHECKING:
    from app.workbench.session import Session


def upload_hand(session: Session, hand: HandModel, payload: Any) -> None:
    """Check an uploaded hand (file name, bytes) and show its report, with Add / Cancel."""
    name, data = payload
    uploads = session.uploads
    if uploads is None:
        session.say("hand", "this server does not take hand uploads from the workbench")
        return
    session.say("hand", "")

    def apply(preview: dict) -> None:
        with session.state.lock:
            session.state.hand_upload = (name, data)
        session.say("hand_preview", "")  # a new window: no message of an earlier one
        session.view.show_hand_preview(preview)

    session.worker.submit(
        Job(
            "hand_upload",
            run=lambda: uploads.preview_hand(data, name),
            apply=apply,
            fail=lambda exc: session.say("hand", f"upload of {name!r} refused: {error_message(exc)}"),
            label=f"Checking {name}…",
        )
    )


def add_hand(session: Session, hand: HandModel, payload: Any) -> None:
    """Add the checked upload under the id typed (`payload`; empty: derived from the robot name) and pick it."""
    with session.state.lock:
        pending = session.state.hand_upload
    uploads = session.uploads
    if pending is None or uploads is None:
        session.view.show_hand_preview(None)
        return
    name, data = pending
    hand_id = str(payload or "").strip() or None
    session.say("hand_preview", "")

    def apply(manifest: dict) -> None:
        with session.state.lock:
            session.state.hand_upload = None
        session.view.show_hand_preview(None)
        session.hands_changed(hand_ids(session.library))
        session.view.select_hand(manifest["id"])
        session.request_update()  # the pass loads the picked hand

    session.worker.submit(
        Job(
            "hand_upload",
            run=lambda: uploads.add_hand(data, name, hand_id),
            apply=apply,
            fail=lambda exc: session.say("hand_preview", error_message(exc)),
            label=f"Adding {hand_id or name}…",
        )
    )


def cancel_hand(session: Session, hand: HandModel, _: Any) -> None:
    """Forget the checked upload and close its report."""
    with session.state.lock:
        session.state.hand_upload = None
    session.view.show_hand_preview(None)
