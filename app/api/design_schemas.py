"""Request and response bodies of `/api/v1/design-optimizations` (issue 16 part 3): document 003's NSGA-II
dimensional synthesis (`app.design`) as a job. SI units (m, rad, N); transmission-angle bounds in degrees, as
003 writes them.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from app.api.errors import ErrorDetail
from app.api.schemas import In, Name, Out
from app.core.linkage.document003 import BOUNDS, VARIABLES
from app.design.evaluation import OBJECTIVES
from app.design.nsga import MAX_GENERATIONS, MAX_POPULATION

DEFAULT_BOUNDS = {name: [float(lo), float(hi)] for name, (lo, hi) in zip(VARIABLES, BOUNDS, strict=True)}

Length = Annotated[float, Field(allow_inf_nan=False, gt=0.0, le=1.0)]
Interval = Annotated[list[Length], Field(min_length=2, max_length=2)]
Objective = Literal["F1_neg_total_force_N", "F2_force_spread_N2"]
assert set(Objective.__args__) == set(OBJECTIVES)  # type: ignore[attr-defined]


def _all_objectives() -> list[Objective]:
    return ["F1_neg_total_force_N", "F2_force_spread_N2"]


class DesignOptimizationRequest(In):
    """One NSGA-II run (pymoo) over a linkage hand's finger design; defaults are document 003's."""

    hand_id: Name = Field("linkage3", description="a hand whose fingers are 003's linkage fingers (GET /hands)")
    bounds: dict[Literal["a1", "b1", "c1", "a2", "b2", "c2"], Interval] = Field(
        default_factory=dict,
        description="m, [lower, upper] per four-bar length; unnamed ones keep 003's Table 1 bounds "
        f"({', '.join(f'{k} {v[0]:g}–{v[1]:g}' for k, v in DEFAULT_BOUNDS.items())})",
        examples=[{"a1": [0.030, 0.035]}],
    )
    free_angles: bool = Field(False, description="also optimise δ and ψ3 (rad, −π … π), which 003 leaves undefined")
    objectives: Annotated[list[Objective], Field(min_length=1, max_length=2)] = Field(
        default_factory=_all_objectives,
        description="objectives minimised: F1 = −(f1 + f2 + f3) N, F2 = Σ (f̄ − f_i)² N² (both reported either way)",
    )
    transmission_deg: Annotated[list[Annotated[float, Field(ge=0.0, le=180.0)]], Field(min_length=2, max_length=2)] = (
        Field([40.0, 130.0], description="degrees, [lower, upper] bound of both four-bars' transmission angle (003)")
    )
    population: int = Field(200, ge=2, le=MAX_POPULATION, description="designs per generation (003: 200)")
    generations: int = Field(200, ge=2, le=MAX_GENERATIONS, description="generations (003: 200)")
    seed: int = Field(1, ge=0, le=2**31 - 1, description="random seed: the same seed gives the same run")
    crossover: float = Field(0.8, ge=0.0, le=1.0, description="SBX crossover probability per mating (003: 0.8)")
    mutation: float = Field(
        0.01, ge=0.0, le=1.0, description="polynomial mutation probability per variable (003: 0.01)"
    )


class DesignOptimizationCreated(Out):
    """The run's id, to poll."""

    id: str = Field(description="the run's id")
    status: Literal["queued", "running", "done", "failed"] = Field(description="queued | running | done | failed")


class TransmissionOut(Out):
    """Part of a design."""

    mu1: list[float] = Field(description="rad, [min, max] of linkage 1's transmission angle over the range")
    mu2: list[float] = Field(description="rad, [min, max] of linkage 2's transmission angle over the range")


class DesignPointOut(Out):
    """One design with its objectives and constraint values."""

    variables: dict[str, float] = Field(description="a1 … c2 in m; delta, psi3 in rad when free")
    objectives: dict[str, float] = Field(description="F1 (N) and F2 (N²), minimised")
    constraints: dict[str, float] = Field(description="g ≤ 0 satisfied (rad, N, -): the value is the violation if > 0")
    feasible: bool = Field(description="every constraint satisfied")
    violation: float = Field(description="Σ max(g, 0), mixed units (pymoo's measure); 0 when feasible")
    forces_N: list[float | None] = Field(description="N, f1, f2, f3 at 003's analysis case (null: not solvable)")
    transmission_rad: TransmissionOut = Field(description="transmission angles over the finger's range")


class DesignSettingsOut(Out):
    """Part of a design result."""

    population: int = Field(description="designs per generation")
    generations: int = Field(description="generations")
    crossover: float = Field(description="SBX probability per mating")
    mutation: float = Field(description="mutation probability per variable")
    seed: int = Field(description="random seed")


class DesignOptimizationResult(Out):
    """A finished run: the front (or the nearest designs when none is feasible) and 003's own design."""

    hand_id: str = Field(description="the hand whose finger was optimised")
    settings: DesignSettingsOut = Field(description="the NSGA-II settings")
    objectives_minimised: list[str] = Field(description="the objectives the run minimised")
    transmission_bounds_rad: list[float] = Field(description="rad, the transmission-angle bound")
    bounds: dict[str, list[float]] = Field(description="m (rad for delta, psi3), [lower, upper] per variable")
    evaluations: int = Field(description="designs evaluated")
    feasible: bool = Field(description="some design met every constraint")
    feasibility: str = Field(description="what the run shows about the constraint set, in words")
    pareto: list[DesignPointOut] = Field(description="the feasible non-dominated designs, by the first objective")
    nearest: list[DesignPointOut] = Field(
        description="when nothing is feasible: the least-violating designs, best first (empty otherwise)"
    )
    document: DesignPointOut = Field(description="003's averaged design (Table 2), evaluated the same way")


class DesignOptimizationState(Out):
    """A run's state."""

    id: str = Field(description="the run's id")
    status: Literal["queued", "running", "done", "failed"] = Field(description="queued | running | done | failed")
    progress: float = Field(ge=0, le=1, description="fraction of the generations done")
    generation: int | None = Field(None, description="generations done so far (null before the first)")
    result: DesignOptimizationResult | None = Field(description="when done")
    error: ErrorDetail | None = Field(description="when failed: what happened and what to change")
