"""The Grasps tab's buttons: find grasps (the grasp search on the tab's worker), show one, step through the
list, export it.

The workbench draws the hand base as the world frame, so a grasp found with the hand at `T_world_hand` is shown
by moving the *object* to `T_world_hand⁻¹ · T_world_object` and turning the Forces tab's gravity into the hand
frame (`R_world_handᵀ g`): the same relative pose and load, hence the same contacts, forces and quality as the
search's plan (and as `POST /grasp-plans` at `T_world_hand`). The joints go to the grasp's q and the live pass
draws its arrows, cones and torque bars.
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from app.core.budget import Budget, current
from app.core.errors import HandbenchError
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.rotations import wxyz_from_matrices
from app.sim.hold import GRIP, HoldResult, hold_test
from app.synthesis import Conditions, FoundGrasp, SearchProgress, SearchResult, SearchSettings, search_grasps
from app.synthesis.checks import request as grasp_request
from app.synthesis.grasp_json import GraspList
from app.synthesis.palm import palm_frames
from app.workbench.jobs import Job
from app.workbench.panel_grasps import METRIC_LABELS, GraspRow, GraspSearchInputs
from app.workbench.panels import kilograms
from app.workbench.pipeline import error_message

if TYPE_CHECKING:
    from app.workbench.contract import PlanSettings
    from app.workbench.session import Session

KIND = "grasps"


@dataclass
class Found:
    """A tab's last search: what it searched with and the ranked grasps (guarded by `lock`)."""

    hand: HandModel | None = None
    obj: GraspObject | None = None  # the object at the pose the search saw (hand base = world)
    settings: PlanSettings | None = None
    grasps: tuple[FoundGrasp, ...] = ()
    selected: int | None = None
    serialize: GraspList | None = None
    metric: str = "epsilon"  # the search's metric
    lock: threading.Lock = field(default_factory=threading.Lock)


_found: weakref.WeakKeyDictionary[Session, Found] = weakref.WeakKeyDictionary()
_found_lock = threading.Lock()


def found(session: Session) -> Found:
    """The tab's last search (empty before the first)."""
    with _found_lock:
        return _found.setdefault(session, Found())


def row(g: FoundGrasp, metric: str, held: HoldResult | None = None) -> GraspRow:
    """What the list shows of `g` (with its physics check's verdict, if one ran)."""
    plan = g.plan
    payload = "–"
    if plan.payload is not None:
        status = plan.payload.status
        payload = kilograms(plan.payload.mass) if status == "bounded" else "unlimited" if status == "unbounded" else "–"
    util = plan.forces.torque_utilisation if plan.forces is not None else np.array([])
    known = util[np.isfinite(util)]
    margin = 1.0 - float(known.max()) if known.size else math.nan
    value = f"{METRIC_LABELS[metric]} {g.metric:.3g}" if math.isfinite(g.metric) else f"{METRIC_LABELS[metric]} ∞"
    if metric == "min_normal":
        value = f"ΣFn {-g.metric:.3g} N"
    elif metric == "payload" and math.isfinite(g.metric):
        value = f"payload {g.metric:.3g} N"
    physics = "" if held is None else held.verdict
    if held is not None and math.isfinite(held.slip):
        physics += f" {held.slip * 1e3:.1f} mm"
    return GraspRow(value, len(plan.contacts), payload, margin, physics)


def find_grasps(session: Session, hand: HandModel, _: Any) -> None:
    """Search grasps of the tab's object at its pose for the tab's hand, with the Forces tab's friction margin
    and gravity; the list fills while it runs."""
    try:
        asked: GraspSearchInputs = session.view.read_grasp_inputs()
    except HandbenchError as exc:
        session.view.show_grasps([], None, f"**⚠ {exc.message}**")
        return
    q, obj, settings, _requests = session.current(hand)
    why = _cannot_search(hand, q, obj, settings)
    if why:
        session.view.show_grasps([], None, f"**⚠ {why}**")
        return
    assert obj is not None  # _cannot_search says so otherwise
    s = SearchSettings(
        metric=asked.metric,
        max_grasps=asked.max_grasps,
        max_candidates=100_000,  # the budget (s) bounds the tab's search
        time_limit=asked.budget,
        fingers=asked.fingers,
        conditions=Conditions(mu=None, gravity=settings.gravity, margin=settings.margin),
    )
    state = found(session)
    with state.lock:
        state.hand, state.obj, state.settings, state.grasps, state.selected = hand, obj, settings, (), None
        state.serialize = GraspList(hand, obj.mu)
        state.metric = asked.metric
    session.view.show_grasps([], None, "Searching…")
    session.view.show_grasp_progress(0.0)

    def run() -> tuple[SearchResult, list[HoldResult]]:
        job = current()  # the worker's budget: Stop, a newer search or a closed tab cancels it
        budget = Budget(s.time_limit, what="the grasp search")
        shown: list[tuple[int, ...]] = [()]

        def progress(p: SearchProgress) -> None:
            if (job is not None and job.expired()) or session.state.hand is not hand:  # stopped, or another hand
                budget.cancel()
                return
            session.view.show_grasp_progress(p.fraction)
            ids = tuple(map(id, p.grasps))
            if ids != shown[0]:
                shown[0] = ids
                with state.lock:
                    state.grasps = p.grasps
                rows = [row(g, s.metric) for g in p.grasps]
                session.view.show_grasps(rows, None, f"Searching… {p.candidates_checked} candidates checked")

        result = search_grasps(hand, obj, s, progress=progress, budget=budget)
        held = []
        for k, g in enumerate(result.grasps[: asked.physics_check]):
            session.view.show_grasps(
                [row(x, s.metric) for x in result.grasps], None, f"Holding grasp {k + 1} in MuJoCo for 1 s…"
            )
            request = grasp_request(hand, obj, g.T_world_hand, g.q, s.conditions)
            held.append(hold_test(request, g.plan, mode="servo", grip=GRIP))
        return result, held

    def apply(found_held: tuple[SearchResult, list[HoldResult]]) -> None:
        result, held = found_held
        with state.lock:
            state.grasps = result.grasps
        session.view.show_grasp_progress(None)
        rows = [row(g, s.metric, held[i] if i < len(held) else None) for i, g in enumerate(result.grasps)]
        session.view.show_grasps(rows, None, summary(result))

    def fail(exc: Exception) -> None:
        session.view.show_grasp_progress(None)
        session.view.show_grasps([], None, f"**⚠ {error_message(exc)}**")

    session.worker.submit(
        Job(
            KIND,
            run=run,
            apply=apply,
            fail=fail,
            is_current=lambda: session.state.hand is hand,
            label="Finding grasps…",
        )
    )


def _cannot_search(hand: HandModel, q: np.ndarray, obj: GraspObject | None, settings: PlanSettings) -> str:
    """Why the tab cannot search now (empty: it can)."""
    if obj is None:
        return "no object to grasp: pick one in the Object tab"
    if any(settings.wrench):
        return "the search holds the object against gravity only: set the Forces tab's extra wrench to 0"
    if settings.method != "socp":
        return "the search plans with the SOCP: pick method socp in the Forces tab"
    if not hand.fingers:
        return f"{hand.id} has no fingers (hand.toml or a chain to a tip), so it has no palm frame to search from"
    try:
        palm_frames(hand, np.clip(q, hand.lower, hand.upper))
    except HandbenchError as exc:
        return f"{hand.id} has no palm frame to search from: {exc.message}"
    return ""


def summary(result: SearchResult) -> str:
    """The finished search in words: how many, how long, why it stopped; why none when none."""
    stopped = {"candidates": "candidate budget used", "time": "budget used", "cancelled": "stopped"}[result.stopped]
    head = (
        f"{len(result.grasps)} grasps from {result.candidates_checked} candidates in {result.elapsed:.1f} s ({stopped})"
    )
    if result.grasps:
        return head + ": press one to show it."
    if result.candidates_checked == 0:
        return "**⚠ no grasp found:** no candidate was checked within the budget; give it more seconds."
    return f"**⚠ no grasp found** in {result.candidates_checked} candidates: {stopped_at(result.stages)}. " + (
        "Give it more seconds, another object pose, other fingers or a lighter load."
    )


def stopped_at(stages: dict[str, int]) -> str:
    """Where the candidates stopped, most first: "closure 47, forces 27, contacts 10"."""
    counts = sorted(((n, k) for k, n in stages.items() if n and k != "passed"), reverse=True)
    return "stopped at the check of " + ", ".join(f"{k} {n}" for n, k in counts)


def stop_grasps(session: Session, hand: HandModel, _: Any) -> None:
    """Stop the running search; what it found so far stays listed."""
    session.worker.cancel(KIND)
    state = found(session)
    with state.lock:
        grasps = state.grasps
        metric = state.metric
    session.view.show_grasp_progress(None)
    session.view.show_grasps([row(g, metric) for g in grasps], None, f"Stopped: {len(grasps)} grasps so far.")


def show_grasp(session: Session, hand: HandModel, index: Any) -> None:
    """Put the tab at grasp `index` of the list: object pose, gravity in the hand frame, joints."""
    state = found(session)
    with state.lock:
        if state.hand is not hand or state.obj is None or state.settings is None:
            return
        if not (isinstance(index, int) and 0 <= index < len(state.grasps)):
            return
        g, obj, settings = state.grasps[index], state.obj, state.settings
        state.selected = index
        grasps, metric = state.grasps, state.metric
    T_hand_object = np.linalg.inv(g.T_world_hand) @ obj.T_world_object
    wxyz = wxyz_from_matrices(T_hand_object[None, :3, :3])[0]
    pose = (tuple(map(float, T_hand_object[:3, 3])), tuple(map(float, wxyz)))
    gravity = g.T_world_hand[:3, :3].T @ np.asarray(settings.gravity, dtype=float)
    gx, gy, gz = map(float, gravity)
    now = session.current(hand)[2]  # the Forces tab as it is, its gravity turned into the hand frame
    session.view.set_settings(dataclasses.replace(now, gravity=(gx, gy, gz)))
    session.view.set_object(hand, None, None, pose)
    message = f"Grasp #{index + 1} of {len(grasps)}: {g.preshape}, fingers {', '.join(g.fingers)}."
    session.view.show_grasps([row(x, metric) for x in grasps], index, message)
    session.set_q(hand, g.q)


def step_grasp(session: Session, hand: HandModel, step: Any) -> None:
    """The next (+1) or previous (−1) grasp of the list, wrapping round."""
    state = found(session)
    with state.lock:
        n, selected = len(state.grasps), state.selected
    if n == 0:
        return
    show_grasp(session, hand, ((selected if selected is not None else -1 if step > 0 else 0) + int(step)) % n)


def export_grasps(session: Session, hand: HandModel, _: Any) -> None:
    """The list as JSON, in the REST `grasps` shape (one serializer, `app.synthesis.grasp_json`)."""
    state = found(session)
    with state.lock:
        grasps, serialize = state.grasps, state.serialize
    if not grasps or serialize is None or state.hand is not hand:
        session.view.show_grasps([], None, "**⚠ no grasps to export: press Find grasps first**")
        return
    data = json.dumps({"hand_id": hand.id, "grasps": serialize(grasps)}, indent=1).encode()
    session.view.send_file(f"{hand.id}-grasps.json", data)
