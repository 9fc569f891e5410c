"""`GET /api/v1/workbench/sessions`: a read-only look at the open workbench sessions (one per tab).

For debugging and for the browser tests, which check through it that a slider moved the server-side
state of exactly one tab. It shows what the tab's own panel shows (joint values, the object, the
plan's status, contact count, and how many force arrows and friction cones are drawn), nothing more.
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
    object: str | None  # name of the object in the hand
    live: bool  # live re-planning on
    contacts: int  # contacts of the plan shown
    status: str | None  # feasible | infeasible | None (no plan shown)
    reason: str
    total_normal_force: float | None  # N
    epsilon: float | None  # grasp quality, once computed
    payload_kg: float | None  # maximum payload, once computed
    arrows: int  # force arrows drawn
    cones: int  # friction cones drawn
    message: str  # the input problem the panel shows, if any
    busy: list[str]  # background jobs running or waiting
    upload: str | None  # uploaded mesh kept by the session


class SessionList(BaseModel):
    sessions: list[SessionInfo]


@router.get("/sessions", response_model=SessionList)
def list_sessions(request: Request) -> SessionList:
    """The open workbench sessions, by session id."""
    workbench = getattr(request.app.state, "workbench", None)
    if workbench is None or not workbench.running:
        raise HTTPException(status_code=503, detail="workbench not running")
    return SessionList(sessions=[SessionInfo(**asdict(snapshot)) for snapshot in workbench.sessions()])
