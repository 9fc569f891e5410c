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
from app.api.convert import json_response, transform
from app.api.deps import ApiDep
from app.api.errors import responses as errors
from app.api.objects import grasp_object
from app.api.schemas import ExplicitContact, GraspPlanRequest, GraspPlanResponse, JointLoadsSpec
from app.core import defaults
from app.core.errors import HandbenchError, InvalidInputError
from app.core.grasp import Contact, contact_from_normal
from app.core.hand import HandModel
from app.core.joint_loads import MATERIALS, Material, Pin, loads_json, plan_joint_loads
from app.core.plan import GraspRequest, plan_grasp
from app.core.plan_json import plan_answer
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
    return json_response(await api.run_plan(plan, api.hands, api.store, body))


def plan(hands: HandCatalogue, store: Store, body: GraspPlanRequest) -> dict:
    """Build the core request, plan, and answer as plain data (runs on the compute pool)."""
    t0 = time.perf_counter()
    request = grasp_request(hands, store, body)
    pin = pin_spec(body.joint_loads) if body.joint_loads is not None else None
    mu = defaults.mu_for(request.mu, request.obj.mu if request.obj is not None else None)
    result = plan_grasp(request)
    answer = plan_answer(result, request.hand, mu)
    if body.joint_loads is not None:
        answer["joint_loads"] = loads_json(plan_joint_loads(result, request, pin))
    answer["timings"]["request"] = time.perf_counter() - t0
    return answer


def pin_spec(spec: JointLoadsSpec) -> Pin | None:
    """The pin of a `joint_loads` block (None without a size); InvalidInputError naming the field otherwise."""
    if (spec.pin_diameter is None) != (spec.pin_length is None):
        missing = "pin_length" if spec.pin_length is None else "pin_diameter"
        raise InvalidInputError("give both pin_diameter and pin_length (m), or neither", field=f"joint_loads.{missing}")
    if spec.pin_diameter is None or spec.pin_length is None:
        return None
    m = spec.material
    material = MATERIALS[m] if isinstance(m, str) else Material(m.name, m.yield_strength, m.safety_factor)
    return Pin(spec.pin_diameter, spec.pin_length, spec.shear_planes, material)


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
                ("joint_loads", body.joint_loads),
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
