"""`/api/v1/grasp-searches`: the grasp search (app.synthesis) as jobs — POST answers 202 {id, status}, GET gives
status, progress, the candidates checked and the ranked grasps so far (each with the plan `POST /grasp-plans`
answers), DELETE cancels.

The request is checked (hand, object, fingers, caps) on the compute pool before the 202, so a bad request is a
4xx at once; the search itself goes to the registry's own thread (`app.api.jobs`), never to the pool that
answers plans.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import APIRouter, Path
from fastapi.responses import Response

from app.api.body import JsonBodyRoute, body_cap
from app.api.convert import json_response
from app.api.deps import ApiDep
from app.api.errors import responses as errors
from app.api.grasp_search_schemas import GraspSearchCreated, GraspSearchRequest, GraspSearchState
from app.api.objects import grasp_object
from app.core import defaults
from app.core.budget import Budget, checkpoint, current
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.plan_json import num
from app.sim.hold import GRIP, HOLD_DURATION, hold_test
from app.storage import HandCatalogue, Store
from app.synthesis import Conditions, SearchProgress, SearchSettings, search_grasps
from app.synthesis.checks import request as grasp_request
from app.synthesis.grasp_json import GraspList
from app.synthesis.search import FoundGrasp, check_settings

HOLD_MODE = "servo"  # physics_check: servos at the plan's pose, preloaded with its torques × GRIP (app.sim.hold)

router = APIRouter(tags=["grasp searches"], route_class=JsonBodyRoute)
SearchId = Annotated[str, Path(min_length=1, max_length=100, description="search id (POST /grasp-searches)")]


@dataclass(frozen=True, eq=False)
class _Search:
    """A checked request, ready to search."""

    hand: HandModel
    obj: GraspObject
    settings: SearchSettings
    mu: float  # the friction coefficient the plans use (the request's, else the object's)
    physics_check: int = 0  # the best grasps held in simulation afterwards


@router.post(
    "/grasp-searches", status_code=202, response_model=GraspSearchCreated, responses=errors(404, 413, 422, 503)
)
@body_cap("max_plan_body_bytes")
async def create_grasp_search(body: GraspSearchRequest, api: ApiDep) -> Response:
    """Start a search (202 with its id); poll GET /grasp-searches/{id}."""
    search = await api.run(prepare, api.hands, api.store, body)
    job = api.searches.submit(lambda progress: execute(search, progress), candidates_checked=0, grasps=[])
    return json_response({"id": job.id, "status": job.status}, status_code=202)


@router.get("/grasp-searches/{search_id}", response_model=GraspSearchState, responses=errors(404, 422))
async def get_grasp_search(api: ApiDep, search_id: SearchId) -> Response:
    """A search's status (queued | running | done | failed), progress (0–1), candidates checked and the ranked
    grasps so far."""
    return json_response(api.searches.get(search_id).state())


@router.delete("/grasp-searches/{search_id}", status_code=204, responses=errors(404, 422))
async def delete_grasp_search(api: ApiDep, search_id: SearchId) -> Response:
    """Cancel a search (it stops after its current candidate) and forget it."""
    api.searches.cancel(search_id)
    return Response(status_code=204)


def prepare(hands: HandCatalogue, store: Store, body: GraspSearchRequest) -> _Search:
    """Check everything a search needs (on the compute pool); InvalidInputError naming the field otherwise."""
    hand = hands.get_hand(body.hand_id)
    obj = grasp_object(body.object, store)
    if body.friction.mu is not None:
        obj = dataclasses.replace(obj, mu=body.friction.mu)
    gx, gy, gz = body.gravity
    region = None
    if body.region is not None:
        (lx, ly, lz), (ux, uy, uz) = body.region.lower, body.region.upper
        region = ((lx, ly, lz), (ux, uy, uz))
    settings = SearchSettings(
        metric=body.metric,
        max_grasps=body.max_grasps,
        max_candidates=body.max_candidates,
        time_limit=body.time_limit,
        seed=body.seed,
        fingers=None if body.fingers is None else tuple(body.fingers),
        conditions=Conditions(mu=body.friction.mu, gravity=(gx, gy, gz), margin=body.friction.margin),
        region=region,
    )
    check_settings(hand, settings)
    return _Search(hand, obj, settings, defaults.mu_for(body.friction.mu, obj.mu), body.physics_check)


def execute(search: _Search, progress: Any) -> tuple[dict[str, Any], None, str]:
    """The search on the job's thread: the grasps so far reported with every candidate; the summary at the end."""
    serialize = GraspList(search.hand, search.mu)
    shown: list[tuple[int, ...]] = [()]
    job = current()  # the job's budget: DELETE cancels it
    budget = Budget(search.settings.time_limit, what="the grasp search")  # the search's own time limit

    def report(p: SearchProgress) -> None:
        if job is not None and job.expired():
            budget.cancel()  # the search stops at its next candidate
        ids = tuple(map(id, p.grasps))
        fields: dict[str, Any] = {"candidates_checked": p.candidates_checked}
        if ids != shown[0]:  # serialized only when the list changed
            shown[0] = ids
            fields["grasps"] = serialize(p.grasps)
        progress(p.fraction, **fields)

    result = search_grasps(search.hand, search.obj, search.settings, progress=report, budget=budget)
    if result.stopped == "cancelled" and job is not None:
        job.check()  # raises: DELETE (cancelled) or the job's own timeout, queueing included; the registry says which
    progress(1.0, candidates_checked=result.candidates_checked, grasps=serialize(result.grasps))
    reason = "" if result.grasps else no_grasp_reason(result.stages, result.candidates_checked)
    physics = physics_check(search, result.grasps[: search.physics_check]) if search.physics_check else None
    summary = {
        "stopped": result.stopped,
        "elapsed": result.elapsed,
        "candidates_checked": result.candidates_checked,
        "stages": dict(result.stages),
        "time_to_first": result.time_to_first,
        "reason": reason,
        "physics": physics,
    }
    return summary, None, ""


def physics_check(search: _Search, grasps: Sequence[FoundGrasp]) -> dict[str, Any] | None:
    """Each grasp held in MuJoCo (`hold_test`: servos preloaded with its plan's torques × GRIP, the object let go
    once they have closed, then HOLD_DURATION s)."""
    if not grasps:
        return None
    held = []
    for rank, g in enumerate(grasps):
        checkpoint()
        request = grasp_request(search.hand, search.obj, g.T_world_hand, g.q, search.settings.conditions)
        h = hold_test(request, g.plan, mode=HOLD_MODE, duration=HOLD_DURATION, grip=GRIP)
        held.append({"rank": rank, "verdict": h.verdict, "slip": num(h.slip)})
    share = sum(h["verdict"] == "held" for h in held) / len(held)
    return {"duration": HOLD_DURATION, "grip": GRIP, "grasps": held, "held_fraction": share}


def no_grasp_reason(stages: dict[str, int], checked: int) -> str:
    """Why a search found nothing, from where its candidates stopped."""
    if checked == 0:
        return "no candidate was checked within the time limit: give it more time"
    counts = sorted(((n, k) for k, n in stages.items() if n and k != "passed"), reverse=True)
    where = ", ".join(f"{k} {n}" for n, k in counts)
    return (
        f"none of {checked} candidates passed every check (stopped at: {where}): raise max_candidates or "
        "time_limit, or change the load (gravity, friction, mass), the object's pose or the fingers"
    )
