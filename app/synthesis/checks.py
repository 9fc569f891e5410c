"""One candidate through the checks, cheap first: close, contacts, penetration, closure, then the full plan.

1. close the preshape's fingers until contact (`app.core.contact.close_until_contact`, the workbench's closing);
2. contacts (`detect_contacts`): at least `MIN_CONTACTS`, on at least two links;
3. penetration: no link deeper than the tolerance (the contacts' signed gaps; the plan's rule);
4. force closure (a hand with three fingers or more): the wrench rank and the exact ε of the primitive
   wrenches (`app.core.quality`, the plan's own functions: ε > 0 is closure). A two-finger hand's pinch has
   two point contacts, which never close (no torque about the line through them): it skips this check and is
   reported without closure;
5. the one pipeline, `plan_grasp` at the closed configuration, given the contacts step 2 found and the
   closure and ε of step 4 (`GraspRequest.detected`, `wrench_quality`: not computed again): the SOCP within
   friction and the motors' torque limits, ε and the maximum payload under the stated gravity. It must be
   `feasible`. The payload is a report, not a check, and half the plan's time (its SOCP, an LP for
   unboundedness, re-solves naming the limits): the search leaves it out (`payload=False`) unless it ranks by
   it, and adds it (`full_plan`) to every grasp that enters its top `max_grasps`.
Each check runs only on the survivors of the one before; `Outcome.stage` names where a candidate stopped.
`naive_outcome` is the benchmark's baseline: `plan_grasp` (closing included, diagnosis on) on every candidate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core import defaults
from app.core.contact import close_until_contact, detect_contacts
from app.core.grasp import Contact
from app.core.hand import HandModel
from app.core.kinematics import kinematics, scratch_data
from app.core.objects import GraspObject
from app.core.plan import GraspPlan, GraspRequest, plan_grasp
from app.core.quality import (
    ClosureResult,
    EpsilonResult,
    closure_from_epsilon,
    epsilon_of_wrenches,
    primitive_wrenches,
    wrench_rank,
)
from app.synthesis.candidates import Candidate

MIN_CONTACTS = 2
SCRATCH = "search"  # the scratch pin.Data slot of the checks' own forward kinematics (`scratch_data`)
STAGES = ("region", "clearance", "contacts", "penetration", "closure", "forces", "passed")


@dataclass(frozen=True)
class Conditions:
    """The load case every candidate is checked under (world frame)."""

    mu: float | None = None  # friction coefficient; None: the object's (defaults.mu_for)
    gravity: tuple[float, float, float] = defaults.GRAVITY  # m/s^2, world
    margin: float = defaults.MARGIN  # λ >= 1
    penetration_tolerance: float = defaults.PENETRATION_TOLERANCE  # m


@dataclass(frozen=True, eq=False)
class Outcome:
    """Where a candidate stopped and what it reached."""

    stage: str  # one of STAGES: the check it failed, or "passed"
    candidate: Candidate
    q: np.ndarray | None = None  # (n_act,) closed configuration (None: not closed)
    contacts: int = 0
    closure: bool = False  # force closure (exact ε > 0)
    plan: GraspPlan | None = None  # the full plan (survivors of the cheap checks only)

    @property
    def passed(self) -> bool:
        return self.stage == "passed"


def needs_closure(hand: HandModel) -> bool:
    """Whether candidates must reach force closure: every hand with three fingers or more."""
    return len(hand.fingers) >= 3


def request(
    hand: HandModel,
    obj: GraspObject,
    T: np.ndarray,
    q: np.ndarray,
    c: Conditions,
    *,
    close_fingers: tuple[str, ...] | None = None,
    diagnose: bool = True,
    payload: bool = True,
    detected: tuple[Contact, ...] | None = None,
    wrench_quality: tuple[ClosureResult, EpsilonResult] | None = None,
) -> GraspRequest:
    """The pipeline's request for the hand at (T, q) on `obj` under the conditions (`close_fingers`: close
    those fingers first, inside the pipeline)."""
    return GraspRequest(
        hand=hand,
        q=q,
        close=close_fingers is not None,
        close_fingers=close_fingers,
        T_world_hand=T,
        obj=obj,
        mu=c.mu,
        margin=c.margin,
        gravity=np.array(c.gravity, dtype=float),
        penetration_tolerance=c.penetration_tolerance,
        diagnose=diagnose,
        payload=payload,
        detected=detected,
        wrench_quality=wrench_quality,
    )


def evaluate(
    hand: HandModel, obj: GraspObject, candidate: Candidate, c: Conditions, *, payload: bool = True
) -> Outcome:
    """The checks of the module docstring on a backed-off candidate. `payload=False` leaves the maximum
    payload out of the plan (a report, not a check: the search adds it to the grasps it ranks high,
    `full_plan`)."""
    T, shape = candidate.T_world_hand, candidate.preshape
    q = close_until_contact(hand, shape.q, obj, T_world_hand=T, fingers=list(shape.fingers))
    found = detect_contacts(
        kinematics(hand, q, scratch_data(hand.model, SCRATCH), jacobians=False), obj, T_world_hand=T
    )
    n = len(found)
    if n < MIN_CONTACTS or len({x.link for x in found}) < 2:
        return Outcome("contacts", candidate, q, n)
    if max(-x.gap for x in found) > c.penetration_tolerance:
        return Outcome("penetration", candidate, q, n)
    known = None
    if needs_closure(hand):
        mu = defaults.mu_for(c.mu, obj.mu)
        R_obj = obj.T_world_object[:3, :3]  # the pyramids fixed on the object, as plan_grasp orients them
        W, length = primitive_wrenches(found, mu, obj.com_world, length=obj.characteristic_length, R_world_ref=R_obj)
        rank = wrench_rank(W)
        eps = epsilon_of_wrenches(W, length, rank=rank)
        known = (closure_from_epsilon(eps, rank), eps)
        if not known[0].closed:
            return Outcome("closure", candidate, q, n)
    req = request(hand, obj, T, q, c, diagnose=False, payload=payload, detected=tuple(found), wrench_quality=known)
    plan = plan_grasp(req)  # the contacts, closure and ε above, not computed again
    closed = plan.closure is not None and plan.closure.closed
    if plan.status != "feasible":
        return Outcome("forces", candidate, q, n, closed, plan)
    return Outcome("passed", candidate, q, n, closed, plan)


def full_plan(
    hand: HandModel, obj: GraspObject, T: np.ndarray, q: np.ndarray, c: Conditions, known: GraspPlan | None = None
) -> GraspPlan:
    """The plan `evaluate` makes at the closed pose (T, q), the maximum payload included; `known`, the plan made
    there without it, lends its contacts, closure and ε (not computed again)."""
    detected, quality = None, None
    if known is not None and known.closure is not None and known.epsilon is not None:
        detected, quality = known.contacts, (known.closure, known.epsilon)
    return plan_grasp(request(hand, obj, T, q, c, diagnose=False, detected=detected, wrench_quality=quality))


def naive_outcome(hand: HandModel, obj: GraspObject, candidate: Candidate, c: Conditions) -> Outcome:
    """The baseline: the whole pipeline (closing, forces with diagnosis, quality) on the candidate, judged
    by the same rules afterwards."""
    shape = candidate.preshape
    plan = plan_grasp(request(hand, obj, candidate.T_world_hand, shape.q, c, close_fingers=shape.fingers))
    closed = plan.closure is not None and plan.closure.closed
    n = len(plan.contacts)
    if n < MIN_CONTACTS or len({x.link for x in plan.contacts}) < 2:
        return Outcome("contacts", candidate, plan.q, n, closed, plan)
    if plan.status == "penetrating":
        return Outcome("penetration", candidate, plan.q, n, closed, plan)
    if needs_closure(hand) and not closed:
        return Outcome("closure", candidate, plan.q, n, closed, plan)
    stage = "passed" if plan.status == "feasible" else "forces"
    return Outcome(stage, candidate, plan.q, n, closed, plan)
