"""Document 003's NSGA-II dimensional synthesis, run with pymoo's NSGA-II (not a home-made one).

003's settings (MATLAB `gamultiobj`): population 200, 200 generations, crossover probability 0.8, mutation
probability 0.01, Pareto fraction 0.35, ten runs. Here: SBX crossover with probability 0.8 per mating,
polynomial mutation with probability 0.01 per variable; pymoo's NSGA-II has no Pareto fraction (its survival
keeps whole fronts by rank and crowding), so that setting has no counterpart. Constraints are handled by
pymoo's constraint domination (a feasible design beats an infeasible one; two infeasible ones compare by
their summed violation). Duplicates are not eliminated (neither does MATLAB's `gamultiobj`): once a
population has converged, pymoo's duplicate elimination re-mates until offspring differ, which tripled the
200 × 200 run's time on 003's (infeasible) constraint set; the front and the nearest designs are de-duplicated
when the result is read. Each run is bounded and cancellable (`app.core.budget`: checked every generation and
every evaluation) and reports its progress.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.callback import Callback
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.optimize import minimize
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from app.core import budget
from app.core.errors import InvalidInputError
from app.core.linkage.fourbar import Array
from app.design.evaluation import CONSTRAINTS, DesignCase, Evaluation, evaluate

MAX_POPULATION = 1000
MAX_GENERATIONS = 1000
NEAREST = 10  # designs shown when no design is feasible: the least-violating ones


@dataclass(frozen=True)
class Settings:
    """003's NSGA-II settings (see the module docstring for what they map to in pymoo)."""

    population: int = 200
    generations: int = 200
    crossover: float = 0.8  # probability per mating (SBX)
    mutation: float = 0.01  # probability per variable (polynomial mutation)
    seed: int = 1

    def __post_init__(self) -> None:
        for name, value, cap in (
            ("population", self.population, MAX_POPULATION),
            ("generations", self.generations, MAX_GENERATIONS),
        ):
            if not 2 <= value <= cap:
                raise InvalidInputError(f"{name} {value} out of range; valid: 2 … {cap}", field=name)
        for name, p in (("crossover", self.crossover), ("mutation", self.mutation)):
            if not 0.0 <= p <= 1.0:
                raise InvalidInputError(f"{name} probability {p} out of range; valid: 0 … 1", field=name)


@dataclass(frozen=True)
class DesignPoint:
    """One design with its objectives and constraint values."""

    variables: Array  # (6,) a1, b1, c1, a2, b2, c2, m; then δ, ψ3 (rad) when the case frees them
    objectives: Array  # (2,) F1 (N), F2 (N²)
    constraints: Array  # (8,) g ≤ 0 satisfied (order of evaluation.CONSTRAINTS)
    forces: Array  # (3,) f1, f2, f3 at the analysis case, N
    transmission: Array  # (2, 2) [linkage][min, max] of μ over the range, rad

    @property
    def feasible(self) -> bool:
        return bool(np.all(self.constraints <= 0.0))

    @property
    def violation(self) -> float:
        """Σ max(g, 0): 0 for a feasible design (mixed units: rad, N, -; pymoo's own measure)."""
        return float(np.sum(np.maximum(self.constraints, 0.0)))


@dataclass(frozen=True)
class DesignResult:
    """One NSGA-II run: its front (if any design is feasible) or the nearest designs, and 003's own design."""

    settings: Settings
    case: DesignCase
    pareto: tuple[DesignPoint, ...]  # the feasible non-dominated designs of the final population (may be empty)
    nearest: tuple[DesignPoint, ...]  # when nothing is feasible: the least-violating designs, best first
    document: DesignPoint  # 003's averaged design (Table 2), evaluated the same way
    evaluations: int

    @property
    def feasible(self) -> bool:
        return bool(self.pareto)


def points(x: Array, ev: Evaluation) -> tuple[DesignPoint, ...]:
    return tuple(
        DesignPoint(x[i].copy(), ev.objectives[i], ev.constraints[i], ev.forces[i], ev.transmission[i])
        for i in range(len(x))
    )


class _Finger(Problem):  # type: ignore[misc]  # pymoo is untyped
    def __init__(self, case: DesignCase):
        lower, upper = case.bounds()
        self.columns = case.objective_columns()
        super().__init__(n_var=len(lower), n_obj=len(self.columns), n_ieq_constr=len(CONSTRAINTS), xl=lower, xu=upper)
        self.case = case

    def _evaluate(self, x: Array, out: dict[str, Array], *args: object, **kwargs: object) -> None:
        budget.checkpoint()
        ev = evaluate(x, self.case)
        out["F"], out["G"] = ev.objectives[:, self.columns], ev.constraints


class _Progress(Callback):  # type: ignore[misc]
    def __init__(self, generations: int, report: Callable[[float], None] | None):
        super().__init__()
        self.generations, self.report = generations, report

    def notify(self, algorithm: object) -> None:
        budget.checkpoint()
        if self.report is not None:
            self.report(min(1.0, getattr(algorithm, "n_gen", 0) / self.generations))


def optimise(
    settings: Settings = Settings(), case: DesignCase | None = None, progress: Callable[[float], None] | None = None
) -> DesignResult:
    """One NSGA-II run (pymoo), reproducible for a seed; `progress` gets the fraction done each generation."""
    case = case or DesignCase()
    columns = case.objective_columns()
    if np.any(case.lower >= case.upper) or case.lower.shape != (6,):
        raise InvalidInputError(
            f"bounds must be 6 increasing pairs (m), got {case.lower} … {case.upper}", field="bounds"
        )
    algorithm = NSGA2(
        pop_size=settings.population,
        crossover=SBX(prob=settings.crossover),
        mutation=PM(prob=1.0, prob_var=settings.mutation),
        eliminate_duplicates=False,
    )
    res = minimize(
        _Finger(case),
        algorithm,
        ("n_gen", settings.generations),
        seed=settings.seed,
        callback=_Progress(settings.generations, progress),
        verbose=False,
    )
    x = np.asarray(res.pop.get("X"), dtype=float)
    ev = evaluate(x, case)
    ok = np.flatnonzero(ev.feasible)
    pareto: tuple[DesignPoint, ...] = ()
    nearest: tuple[DesignPoint, ...] = ()
    if ok.size:
        _, first = np.unique(np.round(x[ok], 12), axis=0, return_index=True)
        ok = ok[first]
        chosen = ev.objectives[ok][:, columns]
        front = NonDominatedSorting().do(chosen, only_non_dominated_front=True)
        idx = ok[front][np.argsort(chosen[front, 0], kind="stable")]
        pareto = points(x[idx], _take(ev, idx))
    else:
        _, first = np.unique(np.round(x, 12), axis=0, return_index=True)  # one of each distinct design
        idx = first[np.argsort(np.sum(np.maximum(ev.constraints[first], 0.0), axis=1))][:NEAREST]
        nearest = points(x[idx], _take(ev, idx))
    document = points(case.document(), evaluate(case.document(), case))[0]
    return DesignResult(settings, case, pareto, nearest, document, int(res.algorithm.evaluator.n_eval))


def _take(ev: Evaluation, idx: NDArray[np.intp]) -> Evaluation:
    return Evaluation(ev.objectives[idx], ev.constraints[idx], ev.forces[idx], ev.transmission[idx])
