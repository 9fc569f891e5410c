"""The grasp search: propose → back off → close → check (cheap first) → plan → rank, bounded and cancellable.

`search_grasps(hand, obj, settings)` draws candidates (`app.synthesis.candidates`, one generator seeded by
`settings.seed`, so a seed gives the same grasps when the candidate budget, not the clock, ends the search),
checks each (`app.synthesis.checks`), keeps the passing ones ranked by `settings.metric` with near-duplicates
merged (`app.synthesis.ranking`), and refines the best (`app.synthesis.refine`). It stops at the first of:
`max_candidates` candidates checked, `time_limit` s (the core's `Budget`: every long loop of the core stops at
its next checkpoint), or `budget.cancel()` from another thread. What was found until then is returned, with
`stopped` saying why (refinement runs after the sampling, within the same budgets; each step it keeps is
applied at once, so a search stopped mid-refinement keeps what it gained). `budget`, when given, replaces
the `time_limit` deadline (the caller keeps it to cancel). `progress` is called after every candidate and
every refined grasp with a `SearchProgress` (the ranked grasps so far included); it runs on the searching
thread, so it must be quick. Candidates are planned without the maximum payload (unless the metric is
`payload`): the top `max_grasps` get it (`checks.full_plan`) before each progress report, and at the end
(after the budgets: at most `max_grasps` plans), so every grasp shown or returned has it. `region`, when
given, is a world box the hand base origin must lie in: candidates whose backed-off pose lies outside are
skipped (stage "region"), refinement steps out of it are refused.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from app.core.budget import Budget, within
from app.core.errors import InvalidInputError, WorkCancelledError
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.plan import GraspPlan
from app.synthesis.candidates import Candidate, back_off, sample_candidates
from app.synthesis.checks import STAGES, Conditions, Outcome, evaluate, full_plan
from app.synthesis.preshapes import preshapes
from app.synthesis.ranking import check_metric, improves, metric_value, near_duplicate, significant
from app.synthesis.refine import refine

MAX_CANDIDATES = 100_000  # the largest candidate budget a search accepts
MAX_TIME = 600.0  # s, the largest time budget
MAX_GRASPS = 1_000
STOPS = ("candidates", "time", "cancelled")


@dataclass(frozen=True)
class SearchSettings:
    """What to look for and how long (SI units, world frame)."""

    metric: str = "epsilon"  # ranking.METRICS
    max_grasps: int = 10  # top-k returned
    max_candidates: int = 200  # candidates checked at most (refinement steps not counted)
    time_limit: float = 5.0  # s, wall time of the whole search, refinement included
    seed: int = 0
    fingers: tuple[str, ...] | None = None  # close only these (a pinch); None: each preshape's own
    conditions: Conditions = field(default_factory=Conditions)  # friction, gravity, margin, tolerance
    merge_distance: float = 0.005  # m, near-duplicate hand base origins
    merge_angle: float = math.radians(10.0)  # rad, near-duplicate hand rotations
    merge_joints: float = 0.2  # rad, near-duplicate closed joints (largest difference)
    refine_top: int = 3  # grasps refined after the sampling
    refine_steps: int = 6  # perturbations tried per refined grasp
    region: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None  # (lower, upper) m, world

    def in_region(self, T_world_hand: np.ndarray) -> bool:
        """Whether the hand base origin lies in `region` (always, without one)."""
        if self.region is None:
            return True
        p = T_world_hand[:3, 3]
        return bool(np.all(p >= np.asarray(self.region[0])) and np.all(p <= np.asarray(self.region[1])))


@dataclass(frozen=True, eq=False)
class FoundGrasp:
    """A grasp that passed every check, with its full plan."""

    T_world_hand: np.ndarray  # (4, 4) hand base pose
    q: np.ndarray  # (n_act,) closed configuration, rad
    q_open: np.ndarray  # (n_act,) the open configuration it closed from
    fingers: tuple[str, ...]  # the fingers closed
    preshape: str  # its preshape's name
    metric: float  # value under the search's metric (higher is better)
    plan: GraspPlan  # the one pipeline's plan at (T_world_hand, q)
    candidate: int  # the candidate's index in the sampler's order
    refined: int = 0  # refinement steps kept (0: as sampled)
    source: Candidate | None = field(default=None, repr=False)  # the backed-off open pose it closed from
    partial: bool = field(default=False, repr=False)  # plan made without the payload (ranked low: never returned)

    @property
    def force_closure(self) -> bool:
        return self.plan.closure is not None and self.plan.closure.closed

    @property
    def pinch(self) -> bool:
        """Closed with two fingers."""
        return len(self.fingers) == 2


@dataclass(frozen=True)
class SearchProgress:
    """How far a running search is."""

    candidates_checked: int
    max_candidates: int
    elapsed: float  # s
    time_limit: float  # s
    passed: int  # candidates that passed every check so far
    best: float | None  # the best metric so far
    grasps: tuple[FoundGrasp, ...] = ()  # the ranked grasps so far, best first, at most max_grasps

    @property
    def fraction(self) -> float:
        """In [0, 1]: the larger of the candidate and the time budget used."""
        return min(1.0, max(self.candidates_checked / self.max_candidates, self.elapsed / self.time_limit))


@dataclass(frozen=True, eq=False)
class SearchResult:
    """The ranked grasps and how the search went."""

    grasps: tuple[FoundGrasp, ...]  # best first, near-duplicates merged, at most max_grasps
    candidates_checked: int
    stages: dict[str, int]  # candidates stopped at each check (checks.STAGES), "passed" included
    elapsed: float  # s
    stopped: str  # STOPS: candidate budget used, time budget used, or cancelled
    time_to_first: float | None  # s from the start to the first passing candidate (None: none passed)
    settings: SearchSettings


def check_settings(hand: HandModel, s: SearchSettings) -> None:
    """InvalidInputError naming the field for settings out of range."""
    check_metric(s.metric)
    bounds = (("max_grasps", s.max_grasps, MAX_GRASPS), ("max_candidates", s.max_candidates, MAX_CANDIDATES))
    for name, value, cap in bounds:
        if not (isinstance(value, int) and 1 <= value <= cap):
            raise InvalidInputError(f"{name} must be an integer from 1 to {cap}, got {value!r}", field=name)
    if not (math.isfinite(s.time_limit) and 0 < s.time_limit <= MAX_TIME):
        raise InvalidInputError(f"time_limit must be in (0, {MAX_TIME:g}] s, got {s.time_limit}", field="time_limit")
    if s.fingers is not None:
        if not s.fingers:
            raise InvalidInputError("fingers names no finger (leave it out to close each preshape's)", field="fingers")
        known = [f.name for f in hand.fingers]
        for name in s.fingers:
            if name not in known:
                raise InvalidInputError(
                    f"finger {name!r} not found; available: {', '.join(known)}", field=f"fingers.{name}"
                )
    mu = s.conditions.mu
    if mu is not None and not (isinstance(mu, int | float) and math.isfinite(mu) and mu >= 0):
        raise InvalidInputError(f"friction coefficient mu must be a finite number >= 0, got {mu!r}", field="mu")
    g = np.asarray(s.conditions.gravity, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InvalidInputError("gravity must be 3 finite numbers (m/s^2)", field="gravity")
    if s.region is not None:
        box = np.asarray(s.region, dtype=float)
        if box.shape != (2, 3) or not np.all(np.isfinite(box)) or np.any(box[0] > box[1]):
            raise InvalidInputError(
                "region must be (lower, upper) corners, 3 finite numbers each (m), lower <= upper", field="region"
            )


class _Ranked:
    """The passing grasps so far, best first, near-duplicates merged."""

    def __init__(self, s: SearchSettings):
        self.s, self.items = s, list[FoundGrasp]()

    def add(self, g: FoundGrasp) -> None:
        s = self.s
        for i, other in enumerate(self.items):
            if near_duplicate(
                g.T_world_hand, g.q, other.T_world_hand, other.q, s.merge_distance, s.merge_angle, s.merge_joints
            ):
                if improves(g.metric, other.metric):
                    self.items[i] = g
                    self.items.sort(key=_rank)
                return
        self.items.append(g)
        self.items.sort(key=_rank)

    def replace(self, old: FoundGrasp, new: FoundGrasp) -> None:
        self.items = [x for x in self.items if x is not old]
        self.add(new)

    def fill(self, full: Callable[[FoundGrasp], FoundGrasp]) -> None:
        """Give every grasp of the top max_grasps its full plan (`full`), until the top has none without."""
        while partial := [i for i, g in enumerate(self.items[: self.s.max_grasps]) if g.partial]:
            for i in partial:
                self.items[i] = full(self.items[i])
            self.items.sort(key=_rank)


def _rank(g: FoundGrasp) -> tuple[float, int]:
    """Best first; metrics equal to TIE_DIGITS significant digits in the sampler's order."""
    return (-significant(g.metric), g.candidate)


def _found(outcome: Outcome, value: float, refined: int = 0, partial: bool = False) -> FoundGrasp:
    c = outcome.candidate
    assert outcome.plan is not None and outcome.q is not None  # a passing outcome has its plan
    return FoundGrasp(
        c.T_world_hand,
        outcome.q,
        c.preshape.q,
        c.preshape.fingers,
        c.preshape.name,
        value,
        outcome.plan,
        c.index,
        refined,
        c,
        partial,
    )


def search_grasps(
    hand: HandModel,
    obj: GraspObject,
    settings: SearchSettings | None = None,
    *,
    progress: Callable[[SearchProgress], None] | None = None,
    budget: Budget | None = None,
) -> SearchResult:
    """Search grasps of `obj` (at its world pose) for `hand` (see the module docstring)."""
    s = settings or SearchSettings()
    check_settings(hand, s)
    budget = budget or Budget(s.time_limit, what="the grasp search")
    t0 = time.perf_counter()
    rng = np.random.default_rng(s.seed)
    ranked = _Ranked(s)
    stages = dict.fromkeys(STAGES, 0)
    checked, first, stopped = 0, None, "candidates"
    shapes = preshapes(hand, s.fingers)
    max_travel = 2.0 * obj.characteristic_length + 0.3  # m: farther than any finger reaches round the object
    lazy = s.metric != "payload"  # the payload only for the grasps ranked in the top (checks.full_plan)

    def full(g: FoundGrasp) -> FoundGrasp:
        plan = full_plan(hand, obj, g.T_world_hand, g.q, s.conditions, known=g.plan)
        return dataclasses.replace(g, plan=plan, metric=metric_value(plan, s.metric), partial=False)

    def attempt(candidate: Candidate) -> tuple[Outcome, float] | None:
        backed = back_off(hand, obj, candidate, max_travel)
        if backed is None or not s.in_region(backed.T_world_hand):
            return None
        outcome = evaluate(hand, obj, backed, s.conditions, payload=not lazy)
        if not outcome.passed:
            return None
        assert outcome.plan is not None
        return outcome, metric_value(outcome.plan, s.metric)

    def report() -> None:
        if progress is not None:
            ranked.fill(full)  # the grasps shown have their payload
            best = ranked.items[0].metric if ranked.items else None
            elapsed = time.perf_counter() - t0
            top = tuple(ranked.items[: s.max_grasps])
            progress(SearchProgress(checked, s.max_candidates, elapsed, s.time_limit, stages["passed"], best, top))

    try:
        with within(budget):
            sampler = sample_candidates(hand, obj, shapes, rng, np.asarray(s.conditions.gravity, dtype=float))
            for candidate in sampler:
                if checked >= s.max_candidates:
                    break
                budget.check()
                backed = back_off(hand, obj, candidate, max_travel)
                inside = backed is None or s.in_region(backed.T_world_hand)
                outcome = None
                if backed is not None and inside:
                    outcome = evaluate(hand, obj, backed, s.conditions, payload=not lazy)
                checked += 1
                stage = outcome.stage if outcome is not None else ("clearance" if inside else "region")
                stages[stage] += 1
                sampler.tell(candidate, stage)
                if outcome is not None and outcome.passed:
                    assert outcome.plan is not None
                    first = first if first is not None else time.perf_counter() - t0
                    ranked.add(_found(outcome, metric_value(outcome.plan, s.metric), partial=lazy))
                report()
            limits = (hand.lower, hand.upper)
            for g in list(ranked.items[: s.refine_top]):
                assert g.source is not None  # every found grasp keeps its candidate
                start = Outcome("passed", g.source, g.q, len(g.plan.contacts), g.force_closure, g.plan)
                current = [g]

                def better(outcome: Outcome, value: float, current: list[FoundGrasp] = current) -> None:
                    new = _found(outcome, value, current[0].refined + 1, partial=lazy)
                    ranked.replace(current[0], new)
                    current[0] = next((x for x in ranked.items if x.source is new.source), new)

                refine(start, g.metric, s.refine_steps, rng, attempt, obj.com_world, limits, better)
                report()
    except WorkCancelledError:
        stopped = "cancelled" if budget.cancelled else "time"
    with within(Budget(what="the payloads of the grasps found")):  # past the budget of the search and of any
        ranked.fill(full)  # caller: at most max_grasps plans (with progress reports: those not filled yet)
    return SearchResult(
        tuple(ranked.items[: s.max_grasps]), checked, stages, time.perf_counter() - t0, stopped, first, s
    )
