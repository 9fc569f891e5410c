"""Local refinement: small pose and joint perturbations of a found grasp, kept only when they raise the metric.

A seeded hill climb: each step moves the hand base by a random translation (σ `STEP_M` per axis) and turns it
about the palm origin by a random rotation (σ `STEP_RAD` per axis), perturbs the preshape's open joints
(σ `STEP_Q`, clipped into the limits), backs the open hand off the object again, and runs the candidate
through every check (`app.synthesis.checks.evaluate`). A step is kept when it passes and its metric is
higher beyond a tie (`ranking.improves`: to 9 significant digits); so refinement never lowers the metric.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pinocchio as pin

from app.synthesis.candidates import Candidate
from app.synthesis.checks import Outcome
from app.synthesis.preshapes import Preshape
from app.synthesis.ranking import improves

STEP_M = 0.002  # m
STEP_RAD = np.radians(3.0)  # rad
STEP_Q = 0.05  # rad


def perturb(
    candidate: Candidate, pivot: np.ndarray, rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray
) -> Candidate:
    """The candidate's open pose moved a small random step (rotation about `pivot`, world, m)."""
    R = pin.exp3(rng.normal(0.0, STEP_RAD, 3))
    T = np.array(candidate.T_world_hand, dtype=float)
    T[:3, :3] = R @ T[:3, :3]
    T[:3, 3] = R @ (T[:3, 3] - pivot) + pivot + rng.normal(0.0, STEP_M, 3)
    shape = candidate.preshape
    q = np.clip(shape.q + rng.normal(0.0, STEP_Q, shape.q.shape), lower, upper)
    approach = R @ candidate.approach
    return replace(candidate, T_world_hand=T, preshape=Preshape(shape.name, q, shape.fingers), approach=approach)


def refine(
    start: Outcome,
    value: float,
    steps: int,
    rng: np.random.Generator,
    attempt: Callable[[Candidate], tuple[Outcome, float] | None],
    pivot: np.ndarray,
    limits: tuple[np.ndarray, np.ndarray],
    on_better: Callable[[Outcome, float], None] | None = None,
) -> tuple[Outcome, float, int]:
    """(best outcome, its metric, steps kept) after `steps` perturbations of `start` (metric `value`).

    `attempt` backs a perturbed candidate off and checks it: (outcome, metric) when it passes, else None.
    `on_better` hears of every kept step at once, so a search stopped mid-refinement keeps what it gained."""
    best, best_value, kept = start, value, 0
    for _ in range(steps):
        result = attempt(perturb(best.candidate, pivot, rng, *limits))
        if result is not None and improves(result[1], best_value):
            best, best_value, kept = result[0], result[1], kept + 1
            if on_better is not None:
                on_better(best, best_value)
    return best, best_value, kept
