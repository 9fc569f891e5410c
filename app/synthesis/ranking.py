"""Ranking found grasps by a metric, and merging near-duplicates.

Metrics, each "higher is better" (`metric_value`):
- `epsilon`: the Ferrari-Canny ε of the plan (the wrench-space ball radius, torques over the object's length);
- `payload`: the largest weight (N) along the stated gravity within friction and torque limits (inf: unlimited);
- `min_normal`: −Σ fn (N), the least total squeeze that holds the load (a lighter grip ranks higher);
- `torque_margin`: 1 − the largest motor's |τ| / τ_max at the plan's forces (1 when no limit is known).
Two grasps are near-duplicates when their hand poses are within `merge_distance` (m, the base origins) and
`merge_angle` (rad, the relative rotation) and their closed joints within `merge_joints` (rad, largest
difference): the better one is kept.

Metrics are compared to `TIE_DIGITS` significant digits (`significant`): two values closer than that are a
tie, broken by the candidate's index (the sampler's order). A symmetric object gives symmetric grasps whose
metrics agree to the last bits, and the last bits differ between processes (vectorised sums in Eigen and coal
depend on memory alignment, ~1e-16 relative): compared exactly, such a pair would swap ranks (and which one is
refined first) from one process to the next, and one seed would not give the same grasps everywhere.
"""

from __future__ import annotations

import math

import numpy as np

from app.core.errors import InvalidInputError
from app.core.plan import GraspPlan

METRICS = ("epsilon", "payload", "min_normal", "torque_margin")
TIE_DIGITS = 9  # significant digits a metric is compared to (differences below: floating-point noise, a tie)


def significant(value: float) -> float:
    """`value` rounded to TIE_DIGITS significant digits (±inf and NaN unchanged): the value ranks compare."""
    return float(f"{value:.{TIE_DIGITS}g}")


def improves(new: float, old: float) -> bool:
    """Whether metric `new` is better than `old` beyond a tie."""
    return significant(new) > significant(old)


def check_metric(metric: str) -> str:
    if metric not in METRICS:
        raise InvalidInputError(f"unknown metric {metric!r}; valid: {', '.join(METRICS)}", field="metric")
    return metric


def metric_value(plan: GraspPlan, metric: str) -> float:
    """The plan's value under `metric` (higher is better; −inf when the plan lacks it)."""
    if metric == "epsilon":
        return plan.epsilon.value if plan.epsilon is not None else -math.inf
    if metric == "payload":
        weight = plan.payload.weight if plan.payload is not None else math.nan
        return weight if not math.isnan(weight) else -math.inf
    if plan.forces is None:
        return -math.inf
    if metric == "min_normal":
        return -plan.forces.total_normal_force
    util = plan.forces.torque_utilisation
    known = util[np.isfinite(util)]
    return 1.0 - float(known.max()) if known.size else 1.0


def pose_distance(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(m between the origins, rad of the relative rotation) of two poses."""
    d = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    c = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1.0) / 2.0
    return d, float(math.acos(min(1.0, max(-1.0, c))))


def near_duplicate(
    T_a: np.ndarray, q_a: np.ndarray, T_b: np.ndarray, q_b: np.ndarray, distance: float, angle: float, joints: float
) -> bool:
    d, a = pose_distance(T_a, T_b)
    return d <= distance and a <= angle and float(np.max(np.abs(q_a - q_b), initial=0.0)) <= joints
