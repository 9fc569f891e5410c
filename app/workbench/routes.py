"""`GET /api/v1/workbench/sessions`: a read-only look at the open workbench sessions (one per tab).

For debugging and for the browser tests, which check through it that a slider moved the server-side
state of exactly one tab. It shows joint values only, nothing a tab's user could not see.
"""

from __future__ import annotations

from dataclasses import asdict

from fastapi import APIRouter, HTTPException, Request
from pydantic import BaseModel

router = APIRouter(prefix="/workbench", tags=["workbench"])


class SessionInfo(BaseModel):
    """One open tab."""

    session_id: int
    hand_id: str | None
    q: dict[str, float]  # actuated joint name -> rad
    passes: int
    requests: int
    error: str | None


class SessionList(BaseModel):
    sessions: list[SessionInfo]


@router.get("/sessions", response_model=SessionList)
def list_sessions(request: Request) -> SessionList:
    """The open workbench sessions, by session id."""
    workbench = getattr(request.app.state, "workbench", None)
    if workbench is None or not workbench.running:
        raise HTTPException(status_code=503, detail="workbench not running")
    return SessionList(sessions=[SessionInfo(**asdict(snapshot)) for snapshot in workbench.sessions()])
