"""`POST /api/v1/grasp-plans`: the main call. Builds a `GraspRequest`, runs `plan_grasp`, reports the plan.

An infeasible or penetrating plan is a normal 200 answer (`status: infeasible` or `penetrating`, with the
reason); 4xx are for requests that cannot be planned at all (unknown ids, invalid values).
"""

from __future__ import annotations

import time

import numpy as np
from fastapi import APIRouter
from fastapi.responses import Response

from app.api.body import JsonBodyRoute, body_cap
from app.api.convert import column, json_response, num, quats_wxyz, rows, transform
from app.api.deps import ApiDep
from app.api.errors import responses as errors
from app.api.objects import grasp_object
from app.api.schemas import ExplicitContact, GraspPlanRequest, GraspPlanResponse
from app.core import defaults
from app.core.analyses import friction_use
from app.core.errors import HandbenchError, InvalidInputError
from app.core.grasp import Contact, contact_from_normal
from app.core.hand import HandModel
from app.core.plan import GraspPlan, GraspRequest, plan_grasp
from app.storage import HandCatalogue, Store

router = APIRouter(tags=["grasp plans"], route_class=JsonBodyRoute)  # bodies parsed by app.api.body


@router.post("/grasp-plans", response_model=GraspPlanResponse, responses=errors(404, 413, 422, 503))
@body_cap("max_plan_body_bytes")
async def create_grasp_plan(body: GraspPlanRequest, api: ApiDep) -> Response:
    """Plan a grasp: contacts, forces within friction and torque limits, quality (infeasible is a 200)."""
    if body.contacts is not None and len(body.contacts) > api.settings.max_contacts:
        raise InvalidInputError(
            f"{len(body.contacts)} contacts, more than the cap of {api.settings.max_contacts}", field="contacts"
        )
    return json_response(await api.run(plan, api.hands, api.store, body))


def plan(hands: HandCatalogue, store: Store, body: GraspPlanRequest) -> dict:
    """Build the core request, plan, and answer as plain data (runs on the compute pool)."""
    t0 = time.perf_counter()
    request = grasp_request(hands, store, body)
    mu = defaults.mu_for(request.mu, request.obj.mu if request.obj is not None else None)
    answer = plan_answer(plan_grasp(request), request.hand, mu)
    answer["timings"]["request"] = time.perf_counter() - t0
    return answer


def grasp_request(hands: HandCatalogue, store: Store, body: GraspPlanRequest) -> GraspRequest:
    """The core's GraspRequest for a request body (the hand from `hands`, an uploaded mesh from `store`)."""
    hand = hands.get_hand(body.hand_id) if body.hand_id is not None else None
    if hand is None:
        needs = [
            name
            for name, used in (
                ("q", body.q),
                ("close", body.close),
                ("torque_limits", body.torque_limits),
                ("hand_gravity", body.hand_gravity),
            )
            if used
        ]
        needs += ["contacts.link"] if any(c.link for c in body.contacts or ()) else []
        if needs:
            raise InvalidInputError(f"{', '.join(needs)} need a hand: give hand_id", field=needs[0])
    contacts = None
    if body.contacts is not None:
        contacts = tuple(_contact(c, i, hand) for i, c in enumerate(body.contacts))
    return GraspRequest(
        hand=hand,
        q=hand.q_from_names(body.q) if hand is not None else None,
        close=body.close,
        close_fingers=None if body.close_fingers is None else tuple(body.close_fingers),
        T_world_hand=transform(body.hand_pose),
        obj=grasp_object(body.object, store) if body.object is not None else None,
        contacts=contacts,
        object_center=None if body.object_center is None else np.asarray(body.object_center, dtype=float),
        mass=body.mass,
        mu=body.friction.mu,
        margin=body.friction.margin,
        gravity=np.asarray(body.gravity, dtype=float),
        external_wrench=np.asarray(body.external_wrench, dtype=float),
        method=body.method,
        alpha0=body.iterative.alpha0,
        beta=body.iterative.beta,
        torque_limits=_torque_limits(hand, body.torque_limits),
        force_cap=body.force_cap,
        hand_gravity=body.hand_gravity,
        quality=body.quality,
        penetration_tolerance=body.penetration_tolerance,
    )


def _contact(c: ExplicitContact, i: int, hand: HandModel | None) -> Contact:
    labels = {}
    if c.link is not None:
        assert hand is not None  # grasp_request refuses contacts with a link but no hand
        try:
            hand.frame_id(c.link)
        except HandbenchError as exc:
            raise InvalidInputError(exc.message, field=f"contacts.{i}.link") from None
        labels = _finger_of(hand, c.link)
    try:
        return contact_from_normal(c.position, c.normal, c.tangent, link=c.link, **labels)
    except HandbenchError as exc:
        field = "tangent" if exc.field == "tangent_hint" else exc.field or "normal"
        raise InvalidInputError(exc.message, field=f"contacts.{i}.{field}") from None


def _finger_of(hand: HandModel, link: str) -> dict:
    for f in hand.fingers:
        if link in f.links:
            return {"finger": f.name, "phalanx": f.links.index(link)}
        if link in (f.tip_link, f"{f.name}/tip"):
            return {"finger": f.name, "phalanx": len(f.links) - 1}
    return {}


def _torque_limits(hand: HandModel | None, overrides: dict[str, float | None]) -> np.ndarray | None:
    if hand is None or not overrides:
        return None
    limits = hand.torque_limits.copy()
    index = {n: i for i, n in enumerate(hand.actuated_names)}
    for name, value in overrides.items():
        if name not in index:
            raise InvalidInputError(
                f"'{name}' is not an actuated joint; actuated: {', '.join(hand.actuated_names)}",
                field=f"torque_limits.{name}",
            )
        limits[index[name]] = np.inf if value is None else value
    return limits


# ---- the answer ----------------------------------------------------------------------------------------


def plan_answer(p: GraspPlan, hand: HandModel | None, mu: float | None = None) -> dict:
    """The response body of a plan, as plain dicts and lists (`mu`: the plan's friction coefficient, for each
    contact's friction use; None: not reported)."""
    f = p.forces
    n = len(p.contacts)
    use = column(friction_use(f.f_contact, mu)) if f is not None and mu is not None else [None] * n
    quats = quats_wxyz(np.stack([c.R_world_contact for c in p.contacts])) if n else []
    if f is not None:
        local, world = rows(f.f_contact), rows(f.f_world)
        normal, margin = column(f.normal_force), column(f.cone_margin)
    else:
        local = world = [[None] * 3] * n
        normal = margin = [None] * n
    contacts = [
        {
            "position": c.p_world.tolist(),
            "normal": c.normal.tolist(),
            "quaternion": quats[i],
            "link": c.link,
            "finger": c.finger,
            "phalanx": c.phalanx,
            "gap": float(c.gap),
            "force_local": local[i],
            "force_world": world[i],
            "normal_force": normal[i],
            "cone_margin": margin[i],
            "friction_use": use[i],
        }
        for i, c in enumerate(p.contacts)
    ]
    torques = {}
    if f is not None:
        for name, tau, limit, use in zip(
            f.joint_names, f.joint_torque, f.torque_limit, f.torque_utilisation, strict=True
        ):
            torques[name] = {"torque": num(tau), "limit": num(limit), "utilisation": num(use)}
    quality = None
    if p.closure is not None and p.epsilon is not None:
        quality = {
            "force_closure": bool(p.closure.closed),
            "epsilon": float(p.epsilon.value),
            "closure_reason": p.closure.reason,
            "epsilon_reason": p.epsilon.reason,
            "length": float(p.epsilon.length),
        }
    payload = None
    if p.payload is not None:
        payload = {
            "status": p.payload.status,
            "weight": num(p.payload.weight),
            "mass": num(p.payload.mass),
            "limiting": list(p.payload.limiting),
            "limiting_joints": list(p.payload.limiting_joints),
            "reason": p.payload.reason,
        }
    q = None if p.q is None or hand is None else dict(zip(hand.actuated_names, p.q.tolist(), strict=True))
    timings = dict.fromkeys(("kinematics", "contacts", "forces", "quality", "total"), 0.0)
    timings.update((k, float(v)) for k, v in p.timings.items())
    causes = list(f.causes) if f is not None else ["geometry"]
    return {
        "status": p.status,
        "reason": p.reason,
        "warnings": list(p.warnings),
        "max_penetration": float(p.max_penetration),
        "penetrating_links": [
            {"link": d.link, "finger": d.finger, "depth": float(d.depth), "position": d.p_world.tolist()}
            for d in p.penetrations
        ],
        "causes": ["penetration", *causes] if p.status == "penetrating" else causes,
        "limiting_joints": list(f.limiting_joints) if f is not None else [],
        "method": f.method if f is not None else "",
        "hand_id": None if hand is None else hand.id,
        "q": q,
        "reference_point": p.p_world_ref.tolist(),
        "contacts": contacts,
        "joint_torques": torques,
        "total_normal_force": num(f.total_normal_force) if f is not None else None,
        "equilibrium_residual": num(f.equilibrium_residual) if f is not None else None,
        "quality": quality,
        "max_payload": payload,
        "timings": timings,
    }
