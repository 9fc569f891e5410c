"""Request and response bodies of `/api/v1/grasp-searches` (issue 15): SI units, quaternions (w, x, y, z).

A search request has the grasp-plan request's hand id, object (primitive, preset or uploaded mesh, with its
pose), friction and gravity, plus what to look for (`metric`, `fingers`), how many grasps to keep and the
budgets that bound it. Past a cap a request is a 422 before any work starts.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from app.api.errors import ErrorDetail
from app.api.schemas import MAX_FINGERS, Friction, GraspPlanResponse, In, Name, ObjectSpec, Out, Pose, Vec3
from app.core import defaults
from app.synthesis import METRICS

MAX_TIME_LIMIT = 60.0  # s of wall time per search over REST (the core accepts up to app.synthesis.search.MAX_TIME)
MAX_GRASPS = 100  # grasps returned per search
MAX_PHYSICS_CHECKS = 10  # grasps held in simulation after a search (each ~1.5 s of simulated time)
MAX_CANDIDATES = 10_000  # candidates checked per search

Metric = Literal["epsilon", "payload", "min_normal", "torque_margin"]
assert set(METRICS) == set(Metric.__args__)  # type: ignore[attr-defined]  # the core's names, one list


class Region(In):
    """An axis-aligned box of the world the hand base origin must lie in."""

    lower: Vec3 = Field(description="m, world: the box's lowest corner [x, y, z]")
    upper: Vec3 = Field(description="m, world: its highest corner (each coordinate >= lower's)")

    @model_validator(mode="after")
    def _ordered(self) -> Region:
        if any(lo > hi for lo, hi in zip(self.lower, self.upper, strict=True)):
            raise ValueError("region.upper must be >= region.lower in every coordinate")
        return self


class GraspSearchRequest(In):
    """Find grasps of `object` (at its pose) for hand `hand_id`, ranked by `metric`."""

    model_config = {
        "json_schema_extra": {
            "examples": [
                {
                    "hand_id": "tri8",
                    "object": {"kind": "sphere", "size": [0.03], "mass": 0.04, "mu": 0.3},
                    "gravity": [0.0, 0.0, -9.81],
                    "metric": "epsilon",
                    "max_grasps": 5,
                    "max_candidates": 48,
                    "time_limit": 10.0,
                    "seed": 1,
                }
            ]
        }
    }

    hand_id: Name = Field(description="hand id (GET /hands)")
    object: ObjectSpec = Field(description="primitive, preset or uploaded mesh, with pose and mass")
    region: Region | None = Field(None, description="where the hand base may be (world box); null: anywhere")
    friction: Friction = Field(default_factory=Friction, description="μ (default the object's) and the plan's λ")
    gravity: Vec3 = Field(default=list(defaults.GRAVITY), description="m/s², world frame: the load case")
    metric: Metric = Field("epsilon", description=f"ranking, higher is better: {', '.join(METRICS)}")
    fingers: list[Name] | None = Field(
        None,
        min_length=1,
        max_length=MAX_FINGERS,
        description="close only these fingers (a pinch); null: each preshape's own",
    )
    max_grasps: int = Field(10, ge=1, le=MAX_GRASPS, description=f"grasps returned, at most {MAX_GRASPS}")
    physics_check: int = Field(
        0,
        ge=0,
        le=MAX_PHYSICS_CHECKS,
        description="hold the best N grasps in simulation for 1 s under gravity (servos at each plan's pose, "
        "crossing its contact gaps, preloaded with its torques × the grip factor; app.sim.hold_test) and report "
        f"the share held; 0: none, at most {MAX_PHYSICS_CHECKS}",
    )
    time_limit: float = Field(
        5.0, gt=0, le=MAX_TIME_LIMIT, allow_inf_nan=False, description=f"s of wall time, at most {MAX_TIME_LIMIT:g}"
    )
    max_candidates: int = Field(
        200, ge=1, le=MAX_CANDIDATES, description=f"candidates checked at most, at most {MAX_CANDIDATES}"
    )
    seed: int = Field(
        0,
        ge=0,
        le=2**32 - 1,
        description="the sampler's seed: the same seed and candidate budget "
        "give the same grasps (when the candidate budget, not the clock, ends the search)",
    )


class GraspSearchCreated(Out):
    """A search was accepted."""

    id: str = Field(description="the search's id: GET /grasp-searches/{id}")
    status: Literal["queued", "running", "done", "failed"] = Field(description="queued, or already running / done")


class FoundGraspOut(Out):
    """One grasp that passed every check: under 1 mm of penetration, force closure (three fingers or more),
    forces within friction and the motors' torque limits."""

    T_world_hand: list[list[float]] = Field(description="4 × 4 hand base pose in the world (m)")
    hand_pose: Pose = Field(description="the same pose as position (m) and quaternion (w, x, y, z)")
    q: dict[str, float] = Field(description="rad (m) by actuated joint: the closed configuration")
    q_open: dict[str, float] = Field(description="rad (m) by actuated joint: the preshape it closed from")
    fingers: list[str] = Field(description="the fingers closed")
    preshape: str = Field(description="the preshape's name")
    metric: float | None = Field(description="its value under the search's metric (null: unbounded payload)")
    force_closure: bool = Field(description="the contacts have force closure (two-finger pinches do not)")
    candidate: int = Field(description="its candidate's index in the sampler's order")
    refined: int = Field(description="refinement steps kept (0: as sampled)")
    plan: GraspPlanResponse = Field(description="the plan at this pose, as POST /grasp-plans answers it")


class HeldGrasp(Out):
    """One grasp held in simulation (app.sim.hold_test: servos preloaded with its plan's torques × the grip factor,
    the object in a holder until they have closed, then let go)."""

    rank: int = Field(description="the grasp's index in `grasps` (0: the best)")
    verdict: Literal["held", "slipped", "dropped", "failed"] = Field(
        description="held: moved < 2 mm relative to the palm; failed: the simulation did not finish"
    )
    slip: float | None = Field(description="m, the object's largest displacement relative to the palm")


class PhysicsCheck(Out):
    """The best grasps each held in MuJoCo for `duration` s under the search's gravity."""

    duration: float = Field(description="s the object is watched after the holder lets it go")
    grip: float = Field(description="the grip factor: the plans' contact torques × this (a safety factor >= 1)")
    grasps: list[HeldGrasp] = Field(description="one per checked grasp, best first")
    held_fraction: float = Field(description="share of the checked grasps that were held (0-1)")


class SearchSummary(Out):
    """How a finished search went."""

    stopped: Literal["candidates", "time", "cancelled"] = Field(description="which budget ended it")
    elapsed: float = Field(description="s of wall time")
    candidates_checked: int = Field(description="candidates checked")
    stages: dict[str, int] = Field(
        description="candidates stopped at each check (region, clearance, contacts, penetration, closure, "
        "forces) and passed"
    )
    time_to_first: float | None = Field(description="s to the first passing candidate; null: none passed")
    reason: str = Field(description="why no grasp was found (empty when some were)")
    physics: PhysicsCheck | None = Field(None, description="the hold test of the best grasps (physics_check > 0)")


class GraspSearchState(Out):
    """A search's state: the grasps found so far while it runs."""

    id: str = Field(description="the search's id")
    status: Literal["queued", "running", "done", "failed"] = Field(description="queued | running | done | failed")
    progress: float = Field(ge=0, le=1, description="the larger of the candidate and the time budget used")
    candidates_checked: int = Field(0, description="candidates checked so far")
    grasps: list[FoundGraspOut] = Field(default_factory=list, description="ranked so far, best first")
    result: SearchSummary | None = Field(description="when done")
    error: ErrorDetail | None = Field(description="when failed: what happened and what to change")
