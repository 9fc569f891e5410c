"""`GET /api/v1/workbench/sessions`: a read-only look at the open workbench sessions (one per tab); and
`POST /api/v1/workbench/tabs/<tab key>/keys`, a shortcut key pressed in a tab (app.workbench.shortcuts), and
`POST …/tabs/<tab key>/highlight`, a torque bar clicked (its joint highlighted).

For debugging and for the browser tests, which check through it that a slider moved the server-side
state of exactly one tab. It shows what the tab's own panel shows (joint values, the object, the
plan's status, contact count, and how many force arrows and friction cones are drawn) and where its
object and camera are, nothing more.

Only for loopback clients or with the token (the security middleware, app.api.security, refuses
everyone else): a tab's state is its user's. The view is per worker: with `handbench serve --workers N`
each process has its own workbench, and the answer lists only the tabs whose websocket the answering
worker took.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict
from typing import Any

from fastapi import APIRouter, HTTPException, Path, Request
from pydantic import BaseModel, Field

router = APIRouter(prefix="/workbench", tags=["workbench"])


class SceneInfo(BaseModel):
    """The tab's camera (OpenCV convention: +z forward, +y down) and object gizmo."""

    camera_position: tuple[float, float, float]  # m, world
    camera_wxyz: tuple[float, float, float, float]  # R_world_camera
    fov: float  # rad, vertical
    image_size: tuple[int, int]  # px, canvas width and height
    gizmo_position: tuple[float, float, float]  # m, world
    gizmo_wxyz: tuple[float, float, float, float]
    gizmo_scale: float  # m, arrow length
    object_in_gizmo: tuple[float, float, float]  # m, gizmo frame: where the object's origin is (the offset)
    visible: dict[str, bool]  # layer -> whether its nodes are drawn now (View tab)
    xray: str  # the hand's see-through mode: auto | solid | x-ray
    see_through: int  # hand visuals drawn see-through now
    finger_labels: list[str]  # finger names drawn in the scene
    joint_highlight: str  # the joint drawn highlighted ("none")
    inspect: str  # what the View tab says about the clicked contact
    markers: list[tuple[float, float, float]]  # m, world: the contact markers drawn
    framed: list[tuple[float, float, float]]  # m, world: hand and object points the last fit kept in view
    playback: dict[str, Any] | None = None  # Simulate tab: t, sample, playing, q and object pose drawn, fps, cpu_ms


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
    status: str | None  # feasible | infeasible | penetrating | None (no plan shown)
    reason: str
    warnings: list[str]  # the plan's warnings, as the status line shows them
    max_penetration: float  # m, deepest hand link inside the object (0: none)
    penetrating_links: list[str]  # links deeper than the tolerance, deepest first
    penetration_markers: int  # red markers drawn at the penetrating links
    total_normal_force: float | None  # N
    epsilon: float | None  # grasp quality, once computed
    payload_kg: float | None  # maximum payload, once computed
    arrows: int  # force arrows drawn
    cones: int  # friction cones drawn
    message: str  # the input problem the panel shows, if any
    busy: list[str]  # background jobs running or waiting
    upload: str | None  # uploaded mesh kept by the session
    object_position: tuple[float, float, float] | None  # m, world: where the last pass placed the object
    object_wxyz: tuple[float, float, float, float] | None
    scene: SceneInfo | None  # camera and gizmo, to aim a mouse at the gizmo
    hand_load_s: float | None = None  # s, the last picked hand: from the pick to its first frame sent


class SessionList(BaseModel):
    sessions: list[SessionInfo]


class KeyPress(BaseModel):
    """A shortcut key pressed in a workbench tab (app.workbench.shortcuts)."""

    key: str = Field(max_length=32, description='KeyboardEvent.key, "ctrl+" in front when Ctrl or ⌘ is held')


class KeyDone(BaseModel):
    key: str = Field(description="the key, as sent")
    done: str = Field(description='what the shortcut did, e.g. "Contacts: off"')


@router.post("/tabs/{tab}/keys", response_model=KeyDone)
def press_key(
    request: Request, key: KeyPress, tab: str = Path(pattern=r"^[A-Za-z0-9_-]{8,64}$", description="the tab's key")
) -> KeyDone:
    """A keyboard shortcut from the workbench page of tab `tab` (the key its script made,
    app/workbench/page.py): done on that tab as its control would do it. 404 when no open tab of this worker
    has the key, 422 for a key that is no shortcut (the message lists them)."""
    return KeyDone(key=key.key, done=_on_tab(request, lambda bench: bench.press(tab, key.key)))


class JointPick(BaseModel):
    """A torque bar clicked in a workbench tab."""

    joint: str = Field(max_length=256, description="the joint's name")


class JointShown(BaseModel):
    highlighted: str = Field(description='the joint highlighted now ("none" after a second click)')


@router.post("/tabs/{tab}/highlight", response_model=JointShown)
def highlight_joint(
    request: Request, pick: JointPick, tab: str = Path(pattern=r"^[A-Za-z0-9_-]{8,64}$", description="the tab's key")
) -> JointShown:
    """A torque bar clicked in the workbench page of tab `tab`: its joint highlighted in that tab's scene, as the
    View tab's joint picker does. 404: no open tab of this worker has the key; 422: no joint of its hand."""
    return JointShown(highlighted=_on_tab(request, lambda bench: bench.highlight(tab, pick.joint)))


def _on_tab(request: Request, act: Callable[[Any], str]) -> str:
    workbench = getattr(request.app.state, "workbench", None)
    if workbench is None or not workbench.running:
        raise HTTPException(status_code=503, detail="workbench not running")
    try:
        return act(workbench)
    except LookupError as exc:
        raise HTTPException(status_code=404, detail=str(exc)) from exc
    except ValueError as exc:
        raise HTTPException(status_code=422, detail=str(exc)) from exc


@router.get("/sessions", response_model=SessionList)
def list_sessions(request: Request) -> SessionList:
    """The open workbench sessions of this worker, by session id: for loopback clients or with the token
    (app.api.security refuses everyone else before this runs).

    Per worker: each server process has its own workbench, so with several workers this lists only the
    tabs connected to the worker that answers."""
    workbench = getattr(request.app.state, "workbench", None)
    if workbench is None or not workbench.running:
        raise HTTPException(status_code=503, detail="workbench not running")
    return SessionList(sessions=[SessionInfo(**asdict(snapshot)) for snapshot in workbench.sessions()])
