"""The one pipeline: (hand, configuration, object or contacts, friction, wrench) -> GraspPlan.

kinematics -> contacts -> hand Jacobian -> grasp forces -> quality. The REST API and the workbench
both call `plan_grasp`; neither orchestrates these steps itself.

A plan's status is one of `STATUSES`, decided in this order:
- `penetrating`: a hand link is deeper inside the object than `GraspRequest.penetration_tolerance`
  (default `defaults.PENETRATION_TOLERANCE`, 1 mm). The geometry is impossible, so whatever the forces
  say, the plan is not feasible. The forces are still solved (the workbench draws them), but the quality
  step is skipped: closure, ε and payload would describe contacts no real hand makes. Only contacts the
  geometry found have a depth; explicit contacts are never penetrating.
- `infeasible`: no forces within the friction, torque and force limits hold the load (or no contact).
- `feasible`: otherwise.
`GraspPlan.warnings` lists what the user must read beside a result (e.g. a feasible plan without force
closure); every warning is built in `_WARNINGS`, the one place to add one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, cast

import numpy as np

from app.core import defaults
from app.core.budget import checkpoint
from app.core.contact import close_until_contact, detect_contacts
from app.core.dynamics import gravity_torques
from app.core.errors import InvalidInputError
from app.core.gfo import METHODS, ForceProblem, ForceSolution, force_problem, object_wrench, solve
from app.core.grasp import Contact, check_margin, hand_jacobian
from app.core.hand import HandModel
from app.core.kinematics import Kinematics, kinematics, scratch_data
from app.core.objects import GraspObject
from app.core.quality import (
    ClosureResult,
    EpsilonResult,
    PayloadResult,
    closure_from_epsilon,
    epsilon_of_wrenches,
    max_payload,
    primitive_wrenches,
    wrench_rank,
)


@dataclass(frozen=True, eq=False)
class GraspRequest:
    """What to plan. Give `obj` (contacts found by geometry) or `contacts` (explicit), or both."""

    hand: HandModel | None = None
    q: np.ndarray | None = None  # (n_act,) rad; None = the hand's neutral configuration
    close: bool = False  # close the fingers until contact first (from `q`)
    close_fingers: tuple[str, ...] | None = None  # the fingers `close` flexes (None: all; e.g. a preset's pinch)
    T_world_hand: np.ndarray = field(default_factory=lambda: np.eye(4))  # (4, 4) hand base pose
    obj: GraspObject | None = None
    contacts: tuple[Contact, ...] | None = None  # explicit contacts (links optional)
    # what the caller has just computed at (q, T_world_hand) on `obj`, taken instead of computing it again (the
    # grasp search's checks; not with `close`): the contacts `detect_contacts` finds within `band`, and the
    # (closure, ε) of their primitive wrenches at this request's μ and the object's centre of mass
    detected: tuple[Contact, ...] | None = None
    wrench_quality: tuple[ClosureResult, EpsilonResult] | None = None
    object_center: np.ndarray | None = None  # (3,) m, wrench reference without an object (default centroid)
    mass: float = 0.0  # kg, weight of an object given only through explicit contacts
    mu: float | None = None  # friction coefficient; default the object's, else defaults.MU (defaults.mu_for)
    margin: float = defaults.MARGIN  # lambda >= 1 (document 000's 1.2)
    gravity: np.ndarray = field(default_factory=lambda: np.array(defaults.GRAVITY))  # (3,) m/s^2, world
    external_wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))  # (6,) N, N·m on the object
    method: str = defaults.METHOD  # socp | iterative
    objective: str = defaults.OBJECTIVE
    alpha0: float = defaults.ALPHA0  # N, iterative method (document 000): weight of every contact normal
    beta: float = defaults.BETA  # iterative method: growth factor of alpha per scaling
    torque_limits: np.ndarray | None = None  # (n_act,) N·m overriding the hand's; NaN = unknown
    force_cap: float | None = None  # N, maximum normal force per contact
    hand_gravity: bool = False  # add the hand's own gravity torques to the motor torques
    band: float = defaults.CONTACT_BAND  # m, contact band
    quality: bool = True  # compute force closure, epsilon and maximum payload
    payload: bool = True  # with quality: also the maximum payload (False: closure and epsilon only, payload None)
    diagnose: bool = True  # socp: name the cause of an infeasible result (False: skip the relaxed re-solves)
    penetration_tolerance: float = defaults.PENETRATION_TOLERANCE  # m >= 0: a deeper link is penetrating


STATUSES = ("feasible", "infeasible", "penetrating")
REPORTED_DEPTH = 1e-6  # m: a link less deep than this inside the object is touching it, not worth a warning


@dataclass(frozen=True, eq=False)
class Penetration:
    """A hand link inside the object (the deepest of the link's collision shapes)."""

    link: str  # the hand link
    finger: str | None  # its finger, if it belongs to one
    depth: float  # m, > 0: how far the link reaches inside the object (coal's signed distance, negated)
    p_world: np.ndarray  # (3,) m, world: the link's point deepest inside the object


@dataclass(frozen=True, eq=False)
class GraspPlan:
    """Where the hand touches, which forces hold the object, whether the motors can, how good it is."""

    status: str  # feasible | infeasible | penetrating (`STATUSES`; see the module docstring for the order)
    reason: str  # empty when feasible; else why not, in words (penetrating: the deepest link and its depth)
    q: np.ndarray | None  # (n_act,) rad, the configuration planned at (after closing)
    contacts: tuple[Contact, ...]
    forces: ForceSolution | None  # None when there is no contact
    closure: ClosureResult | None
    epsilon: EpsilonResult | None
    payload: PayloadResult | None
    p_world_ref: np.ndarray  # (3,) m, the point wrenches are taken about
    timings: dict[str, float]  # s: kinematics, contacts, forces, quality, total
    warnings: tuple[str, ...] = ()  # what the user must read beside the result, in words (see `_WARNINGS`)
    max_penetration: float = 0.0  # m >= 0: deepest hand link inside the object (0: none inside)
    penetrations: tuple[Penetration, ...] = ()  # links deeper than the request's tolerance, deepest first


def _check(request: GraspRequest) -> None:
    if request.method not in METHODS:
        raise InvalidInputError(f"unknown method {request.method!r}; valid: {', '.join(METHODS)}", field="method")
    if request.obj is None and not request.contacts:
        raise InvalidInputError("give an object or explicit contacts", field="object")
    if request.close and (request.hand is None or request.obj is None):
        raise InvalidInputError("closing the hand needs a hand and an object", field="close")
    if request.close_fingers is not None:
        if not request.close:
            raise InvalidInputError("close_fingers is for closing the hand: set close as well", field="close_fingers")
        if not request.close_fingers:
            raise InvalidInputError("close_fingers names no finger (leave it out to close all)", field="close_fingers")
        if request.hand is not None:
            for name in request.close_fingers:
                request.hand.finger(name)  # InvalidInputError listing the hand's fingers
    if request.detected is not None and (request.close or request.obj is None or request.hand is None):
        raise InvalidInputError("detected contacts need a hand and an object, without closing", field="detected")
    if request.wrench_quality is not None and request.detected is None:
        raise InvalidInputError("a known closure and ε go with the detected contacts", field="wrench_quality")
    check_margin(request.margin)
    tol = request.penetration_tolerance
    if not (math.isfinite(tol) and tol >= 0.0):
        raise InvalidInputError(
            f"penetration tolerance must be a finite distance >= 0 m, got {tol}", field="penetration_tolerance"
        )


def plan_grasp(request: GraspRequest) -> GraspPlan:
    """Run the pipeline once."""
    _check(request)
    t0 = time.perf_counter()
    timings: dict[str, float] = {}
    hand, T = request.hand, np.asarray(request.T_world_hand, dtype=float)
    kin = q = None
    if hand is not None:
        q = hand.q_neutral if request.q is None else hand.check_q(request.q)
        if request.close:
            assert request.obj is not None  # _check: closing the hand needs an object
            fingers = list(request.close_fingers) if request.close_fingers is not None else None
            q = close_until_contact(hand, q, request.obj, T_world_hand=T, band=request.band, fingers=fingers)
        kin = kinematics(hand, q, scratch_data(hand.model))
    checkpoint()
    timings["kinematics"] = time.perf_counter() - t0
    t = time.perf_counter()
    contacts = list(request.contacts or ())
    found: list[Contact] = []
    if request.obj is not None and kin is not None:
        if request.detected is not None:
            found = list(request.detected)
        else:
            found = detect_contacts(kin, request.obj, T_world_hand=T, band=request.band)
        contacts += found
    timings["contacts"] = time.perf_counter() - t
    ref = _reference_point(request, contacts)
    depths = _link_depths(found)
    deepest = max((d.depth for d in depths), default=0.0)
    penetrations = tuple(d for d in depths if d.depth > request.penetration_tolerance)
    if not contacts:
        timings["total"] = time.perf_counter() - t0
        reason = "no contacts: the hand does not touch the object (close the hand or move the object)"
        return GraspPlan("infeasible", reason, q, (), None, None, None, None, ref, timings)
    checkpoint()  # between the stages: each is short, their sum is what a budget bounds
    t = time.perf_counter()
    problem = _problem(request, kin, T, contacts, ref)
    forces = solve(
        problem, request.method, request.objective, alpha0=request.alpha0, beta=request.beta, diagnose=request.diagnose
    )
    timings["forces"] = time.perf_counter() - t
    checkpoint()
    t = time.perf_counter()
    closure = eps = payload = None
    if request.quality and not penetrations:  # a hand inside the object: no closure, ε or payload to claim
        if request.wrench_quality is not None and not request.contacts:  # the caller's, of these very contacts
            closure, eps = request.wrench_quality
        else:
            mu = problem.mu
            length = request.obj.characteristic_length if request.obj is not None else None
            R_obj = request.obj.T_world_object[:3, :3] if request.obj is not None else None  # pyramids fixed on it
            W, length = primitive_wrenches(contacts, mu, ref, length=length, R_world_ref=R_obj)  # one set for both
            rank = wrench_rank(W)  # shared by both measures
            eps = epsilon_of_wrenches(W, length, rank=rank)
            closure = closure_from_epsilon(eps, rank)  # exact ε decides closure: no LP
        if request.payload and np.linalg.norm(request.gravity) > 0:  # a weight: undefined without gravity
            disturbance_only = replace(problem, w_ext=np.asarray(request.external_wrench, dtype=float).reshape(6))
            payload = max_payload(disturbance_only, _com(request, ref), request.gravity)
    timings["quality"] = time.perf_counter() - t
    status, reason = forces.status, forces.reason
    if penetrations:
        status, reason = "penetrating", penetration_reason(penetrations, request.penetration_tolerance)
    plan = GraspPlan(
        status,
        reason,
        q,
        tuple(contacts),
        forces,
        closure,
        eps,
        payload,
        ref,
        timings,
        max_penetration=deepest,
        penetrations=penetrations,
    )
    plan = replace(plan, warnings=_warnings(request, plan, depths))
    timings["total"] = time.perf_counter() - t0
    return plan


def _link_depths(found: list[Contact]) -> list[Penetration]:
    """Every link of the found contacts that is inside the object, with its deepest shape's depth, deepest first.

    A contact's point is the object's witness point (the object's point deepest inside the link); the
    link's point deepest inside the object lies `depth` further along the inward normal."""
    deepest: dict[str, Contact] = {}
    for c in found:
        if c.link is not None and c.gap < 0.0 and (c.link not in deepest or c.gap < deepest[c.link].gap):
            deepest[c.link] = c
    out = [Penetration(link, c.finger, -c.gap, c.p_world - c.gap * c.normal) for link, c in deepest.items()]
    return sorted(out, key=lambda d: -d.depth)


def penetration_reason(penetrations: tuple[Penetration, ...], tolerance: float) -> str:
    """Why a plan is penetrating: the deepest link, its depth, the tolerance, how many other links are too deep."""
    first = penetrations[0]
    reason = f"link '{first.link}' is {first.depth * 1e3:.1f} mm inside the object (tolerance {tolerance * 1e3:.1f} mm)"
    others = len(penetrations) - 1
    if others:
        reason += f", and {others} other link{'s' if others > 1 else ''} deeper than the tolerance"
    return reason


# ---- warnings: each function returns the warnings it finds (none: empty); add new ones to _WARNINGS -----


def _no_force_closure(request: GraspRequest, plan: GraspPlan, depths: list[Penetration]) -> list[str]:
    """A feasible plan whose contacts cannot resist every wrench: it holds this load, nothing else."""
    if plan.status != "feasible" or plan.closure is None or plan.closure.closed:
        return []
    eps = plan.epsilon.value if plan.epsilon is not None else 0.0
    return [f"holds this load only: no force closure (ε = {eps:.3g})"]


def _shallow_penetration(request: GraspRequest, plan: GraspPlan, depths: list[Penetration]) -> list[str]:
    """Links inside the object, but no deeper than the tolerance (the plan may still be feasible)."""
    tol = request.penetration_tolerance
    return [
        f"link '{d.link}' is {d.depth * 1e3:.2f} mm inside the object (within the {tol * 1e3:.1f} mm tolerance)"
        for d in depths
        if REPORTED_DEPTH < d.depth <= tol
    ]


def _placeholder_limits(request: GraspRequest, plan: GraspPlan, depths: list[Penetration]) -> list[str]:
    """Results that rest on a torque limit the hand file's plausibility check flagged (`HandModel.flags`):
    the payload it bounds, the infeasibility it causes, or the joints of the touching fingers it limits."""
    hand = request.hand
    if hand is None or request.torque_limits is not None or plan.forces is None:
        return []  # no hand limits in play: explicit contacts, or the request's own limits
    flagged = hand.flagged_joints("effort") & set(hand.actuated_names)
    if not flagged:
        return []

    def names(joints: set[str]) -> str:
        return ", ".join(j for j in hand.actuated_names if j in joints)

    binding = flagged & set(plan.payload.limiting_joints if plan.payload is not None else ())
    if binding:
        return [
            f"maximum payload bounded by a placeholder torque limit on {names(binding)} "
            "(see the hand's flags): with the real limit it may be far smaller"
        ]
    binding = flagged & set(plan.forces.limiting_joints)
    if plan.status == "infeasible" and binding:
        return [f"infeasible at a placeholder torque limit on {names(binding)} (see the hand's flags)"]
    touching = {c.finger for c in plan.contacts if c.finger is not None}
    in_use = {j for f in hand.fingers if f.name in touching for j in f.joints} & flagged
    if in_use:
        return [
            f"rests on torque limits that look like placeholders: {names(in_use)} (see the hand's flags); "
            "feasibility and payload may change with the real limits"
        ]
    return []


_WARNINGS: tuple[Callable[[GraspRequest, GraspPlan, list[Penetration]], list[str]], ...] = (
    _no_force_closure,
    _shallow_penetration,
    _placeholder_limits,
)


def _warnings(request: GraspRequest, plan: GraspPlan, depths: list[Penetration]) -> tuple[str, ...]:
    """Every warning of a finished plan, in `_WARNINGS` order."""
    return tuple(w for check in _WARNINGS for w in check(request, plan, depths))


def _reference_point(request: GraspRequest, contacts: Sequence[Contact]) -> np.ndarray:
    if request.obj is not None:
        return request.obj.com_world
    if request.object_center is not None:
        return np.asarray(request.object_center, dtype=float).reshape(3)
    return np.mean([c.p_world for c in contacts], axis=0) if contacts else np.zeros(3)


def _com(request: GraspRequest, ref: np.ndarray) -> np.ndarray:
    return request.obj.com_world if request.obj is not None else ref


def _mass(request: GraspRequest) -> float:
    return request.obj.mass if request.obj is not None else float(request.mass)


def _problem(
    request: GraspRequest, kin: Kinematics | None, T: np.ndarray, contacts: Sequence[Contact], ref: np.ndarray
) -> ForceProblem:
    mu = defaults.mu_for(request.mu, request.obj.mu if request.obj is not None else None)
    w_ext = object_wrench(_mass(request), _com(request, ref), ref, request.gravity, request.external_wrench)
    joint: dict[str, Any] = {}  # force_problem's hand arguments
    if kin is not None and all(c.link is not None for c in contacts):
        hand = kin.hand
        T_hand_world = np.linalg.inv(T)
        R = T[:3, :3]
        p_hand = np.stack([c.p_world for c in contacts]) @ T_hand_world[:3, :3].T + T_hand_world[:3, 3]
        links = [cast(str, c.link) for c in contacts]  # every link is set (checked above)
        J_points = R @ kin.point_jacobians(links, p_hand)  # (m, 3, n_act), world axes
        tau_max = hand.torque_limits if request.torque_limits is None else request.torque_limits
        tau_offset = None
        if request.hand_gravity:
            tau_offset = gravity_torques(hand, kin.q, R.T @ np.asarray(request.gravity, dtype=float))
        joint = hand.transmission.force_terms(kin.q, hand_jacobian(contacts, J_points), tau_offset, tau_max)
    return force_problem(
        contacts, w_ext, p_world_ref=ref, mu=mu, margin=request.margin, f_max=request.force_cap, **joint
    )
