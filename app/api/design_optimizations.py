"""`/api/v1/design-optimizations`: document 003's NSGA-II dimensional synthesis of a linkage finger (`app.design`,
pymoo) as a job — POST answers 202 {id, status}, GET gives status, progress per generation and the result (the
Pareto front, or the nearest designs when none is feasible, beside 003's own design), GET …/pareto.csv the designs
as CSV, DELETE cancels (the run checks its budget every generation and every evaluation).

The request is checked (hand, bounds, objectives, the size cap) before the 202, so a bad request is a 4xx at once.
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Path
from fastapi.responses import Response

from app.api.body import JsonBodyRoute
from app.api.convert import json_response
from app.api.deps import ApiDep
from app.api.design_schemas import (
    DEFAULT_BOUNDS,
    DesignOptimizationCreated,
    DesignOptimizationRequest,
    DesignOptimizationState,
)
from app.api.errors import responses as errors
from app.core.errors import InvalidInputError
from app.core.linkage.document003 import BOUNDS, TRANSMISSION_BOUNDS, VARIABLES
from app.design.evaluation import CONSTRAINTS, DesignCase
from app.design.export import result_csv, result_json
from app.design.nsga import DesignResult, Settings, optimise
from app.storage import HandCatalogue

router = APIRouter(tags=["design optimizations"], route_class=JsonBodyRoute)
DesignId = Annotated[str, Path(min_length=1, max_length=100, description="run id (POST /design-optimizations)")]
LINKAGE_MARK = "four_bar_003"  # the hand.toml [extra] table of a hand built on 003's linkage finger


@router.post(
    "/design-optimizations",
    status_code=202,
    response_model=DesignOptimizationCreated,
    responses=errors(404, 413, 422, 503),
)
async def create_design_optimization(body: DesignOptimizationRequest, api: ApiDep) -> Response:
    """Start an NSGA-II run (202 with its id); poll GET /design-optimizations/{id}."""
    settings, case = await api.run(prepare, api.hands, body, api.settings.max_design_evaluations)
    hand_id = body.hand_id
    job = api.designs.submit(lambda progress: execute(hand_id, settings, case, progress))
    return json_response({"id": job.id, "status": job.status}, status_code=202)


@router.get("/design-optimizations/{design_id}", response_model=DesignOptimizationState, responses=errors(404, 422))
async def get_design_optimization(api: ApiDep, design_id: DesignId) -> Response:
    """A run's status (queued | running | done | failed), progress (0–1, per generation) and, when done, its
    result."""
    return json_response({"generation": None, **api.designs.get(design_id).state()})


@router.get(
    "/design-optimizations/{design_id}/pareto.csv",
    responses={**errors(404, 409, 422), 200: {"content": {"text/csv": {}}, "description": "one row per design"}},
)
async def get_pareto_csv(api: ApiDep, design_id: DesignId) -> Response:
    """A finished run's designs as CSV: set (pareto / nearest / document), variables, objectives, constraints."""
    return Response(api.designs.csv_of(design_id, "result"), media_type="text/csv")


@router.delete("/design-optimizations/{design_id}", status_code=204, responses=errors(404, 422))
async def delete_design_optimization(api: ApiDep, design_id: DesignId) -> Response:
    """Cancel a run (it stops within one generation) and forget it."""
    api.designs.cancel(design_id)
    return Response(status_code=204)


# ---- the request -> a run ---------------------------------------------------------------------------------


def linkage_hands(hands: HandCatalogue) -> list[str]:
    """Ids of the hands built on 003's linkage finger (their hand.toml has `[extra.four_bar_003]`)."""
    return [e.id for e in hands.list_hands() if LINKAGE_MARK in (e.metadata.get("extra") or {})]


def prepare(hands: HandCatalogue, body: DesignOptimizationRequest, max_evaluations: int) -> tuple[Settings, DesignCase]:
    """The run's settings and case (at most `max_evaluations` = population × generations designs, the setting
    `HANDBENCH_MAX_DESIGN_EVALUATIONS`); HandNotFoundError or InvalidInputError naming the field otherwise."""
    hands.origin(body.hand_id)  # 404 listing the hands if there is none
    linkage = linkage_hands(hands)
    if body.hand_id not in linkage:
        raise InvalidInputError(
            f"hand {body.hand_id!r} has no linkage fingers to optimise (its fingers are open chains, driven joint "
            f"by joint; design optimisation is document 003's four-bar finger synthesis); hands with linkage "
            f"fingers: {', '.join(linkage) or 'none'}",
            field="hand_id",
        )
    evaluations = body.population * body.generations
    if evaluations > max_evaluations:
        raise InvalidInputError(
            f"population × generations = {body.population} × {body.generations} = {evaluations} designs, over the "
            f"cap of {max_evaluations} per run (003's run is 200 × 200 = 40000); make one of them smaller",
            field="population",
        )
    bounds: dict[str, list[float]] = {**DEFAULT_BOUNDS, **dict(body.bounds.items())}
    for name, (lo, hi) in bounds.items():
        if not lo < hi:
            raise InvalidInputError(f"bounds of {name} must increase (m), got [{lo}, {hi}]", field=f"bounds.{name}")
    lo_mu, hi_mu = body.transmission_deg
    if not lo_mu < hi_mu:
        raise InvalidInputError(
            f"transmission_deg must increase, got [{lo_mu}, {hi_mu}] degrees", field="transmission_deg"
        )
    case = DesignCase(
        transmission=(float(np.radians(lo_mu)), float(np.radians(hi_mu))),
        lower=np.array([bounds[n][0] for n in VARIABLES]),
        upper=np.array([bounds[n][1] for n in VARIABLES]),
        free_angles=body.free_angles,
        objectives=tuple(body.objectives),
    )
    case.objective_columns()  # distinct names, else a 422
    settings = Settings(body.population, body.generations, body.crossover, body.mutation, body.seed)
    return settings, case


def execute(hand_id: str, settings: Settings, case: DesignCase, progress: Any) -> tuple[dict[str, Any], str, str]:
    """The run on the job's thread: progress per generation, then the result as JSON and CSV."""
    result = optimise(
        settings, case, lambda fraction: progress(fraction, generation=round(fraction * settings.generations))
    )
    return answer(hand_id, result), result_csv(result), ""


def answer(hand_id: str, r: DesignResult) -> dict[str, Any]:
    """`app.design.export.result_json` with the hand and a statement of what the run shows about feasibility."""
    return {"hand_id": hand_id, **result_json(r), "feasibility": feasibility(r)}


def feasibility(r: DesignResult) -> str:
    """In words: a front, or that nothing was feasible (which constraint is the most violated), and 003's design."""
    doc = r.document
    doc_words = (
        "003's averaged design is feasible here"
        if doc.feasible
        else f"003's averaged design is not (violation {doc.violation:.3g}: {_worst(doc.constraints)})"
    )
    if r.feasible:
        return f"{len(r.pareto)} feasible non-dominated designs; {doc_words}."
    best = r.nearest[0]
    document_set = np.allclose(r.case.transmission, TRANSMISSION_BOUNDS) and np.allclose(
        np.r_[r.case.lower, r.case.upper], np.r_[BOUNDS[:, 0], BOUNDS[:, 1]]
    )
    why = (
        "003's constraint set is infeasible under this model (its 40°–130° transmission bound cannot hold over the "
        "finger's 90° joint range; README, 'Linkage fingers and design optimisation')"
        if document_set
        else "this constraint set may be infeasible under this model (a larger run may still find a design)"
    )
    return (
        f"no design of this run meets every constraint: {why}. The {len(r.nearest)} least-violating designs are "
        f"in `nearest`, best first; the best one still violates {_worst(best.constraints)} (total "
        f"{best.violation:.3g}); {doc_words}."
    )


def _worst(g: np.ndarray) -> str:
    i = int(np.argmax(g))
    unit = "°" if CONSTRAINTS[i].startswith("mu") else (" N" if CONSTRAINTS[i].startswith("f") else "")
    value = float(np.degrees(g[i])) if unit == "°" else float(g[i])
    return f"{CONSTRAINTS[i]} by {value:.3g}{unit}"
