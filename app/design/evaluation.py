"""003's objectives and constraints for a population of finger designs, vectorised (designs × configurations).

A design is the six four-bar lengths X = (a1, b1, c1, a2, b2, c2), m. For each:
- objectives (both minimised, 003's): F1 = −(f1 + f2 + f3) (N) and F2 = Σ (f̄ − f_i)² (N²), the enveloping
  forces at 003's analysis case (θ2 = 45°, θ3 = 40°, k = 22.5 / 15 / 12 mm, T = 1000 N·mm);
- constraints, each g ≤ 0 when satisfied (its value is the violation when positive, the slack when negative):
  the transmission angle μ of each four-bar stays within 40°–130° over the finger's whole θ2 × θ3 range
  (four values, rad), the three phalanx forces at the analysis case are positive (−f_i, N), and both loops
  close everywhere on that range (the largest closure margin, dimensionless).

003's own constraint formulas (γmin, γmax from l, c and b ∓ a) cannot be evaluated at its designs (their
cosines leave [−1, 1]); we constrain the transmission angle itself, sampled on the range grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.core.errors import InvalidInputError
from app.core.linkage import document003 as doc
from app.core.linkage import statics
from app.core.linkage.finger import LinkageFinger, closure
from app.core.linkage.fourbar import Array

CONSTRAINTS = ("mu1_min", "mu1_max", "mu2_min", "mu2_max", "f1_positive", "f2_positive", "f3_positive", "assembly")
OBJECTIVES = ("F1_neg_total_force_N", "F2_force_spread_N2")
PENALTY = 1e3  # objective value of a design whose analysis case cannot be solved (never on a front)


@dataclass(frozen=True)
class DesignCase:
    """The analysis case and the range a design is judged on (SI; defaults are 003's)."""

    theta: tuple[float, float, float] = tuple(doc.ANALYSIS_THETA)  # type: ignore[assignment]  # rad
    contacts: tuple[float, float, float] = tuple(doc.CONTACTS)  # type: ignore[assignment]  # k1, k2, k3, m
    motor_torque: float = doc.MOTOR_TORQUE  # N·m
    transmission: tuple[float, float] = tuple(doc.TRANSMISSION_BOUNDS)  # type: ignore[assignment]  # rad
    grid: int = 10  # samples per joint over θ2 × θ3 for the transmission and assembly constraints
    springs: bool = False  # 003's force model has none
    lower: Array = field(default_factory=lambda: doc.BOUNDS[:, 0].copy())  # (6,) m
    upper: Array = field(default_factory=lambda: doc.BOUNDS[:, 1].copy())  # (6,) m
    free_angles: bool = False  # also optimise δ, ψ3 (rad, in −π … π), which 003 leaves undefined
    objectives: tuple[str, ...] = OBJECTIVES  # the objectives minimised (both reported either way)

    def bounds(self) -> tuple[Array, Array]:
        """(lower, upper) of every design variable: the six lengths (m), then δ, ψ3 (rad) when free."""
        if not self.free_angles:
            return self.lower, self.upper
        return np.r_[self.lower, -np.pi, -np.pi], np.r_[self.upper, np.pi, np.pi]

    def objective_columns(self) -> list[int]:
        """Columns of `Evaluation.objectives` minimised; InvalidInputError naming the valid ones otherwise."""
        unknown = [o for o in self.objectives if o not in OBJECTIVES]
        if unknown or not self.objectives or len(set(self.objectives)) != len(self.objectives):
            raise InvalidInputError(
                f"objectives {list(self.objectives)} must be distinct names from: {', '.join(OBJECTIVES)}",
                field="objectives",
            )
        return [OBJECTIVES.index(o) for o in self.objectives]

    def names(self) -> tuple[str, ...]:
        return doc.VARIABLES + (doc.ANGLES if self.free_angles else ())

    def document(self) -> Array:
        """003's averaged design (Table 2) in these variables (with our δ, ψ3 when they are free), (1, n)."""
        extra = [doc.TERNARY, doc.DISTAL_OFFSET] if self.free_angles else []
        return np.r_[doc.AVERAGE, extra][None]


@dataclass(frozen=True)
class Evaluation:
    """Objectives, constraints and the forces behind them for N designs."""

    objectives: Array  # (N, 2): F1 (N), F2 (N²)
    constraints: Array  # (N, 8): g ≤ 0 satisfied, in the order of CONSTRAINTS (rad, N, -)
    forces: Array  # (N, 3) f1, f2, f3 at the analysis case, N (NaN: not solvable)
    transmission: Array  # (N, 2, 2) [linkage][min, max] of μ over the range, rad

    @property
    def feasible(self) -> Array:
        return np.asarray(np.all(self.constraints <= 0.0, axis=1))


def finger(variables: Array, case: DesignCase) -> LinkageFinger:
    """The finger for designs (N, 6) m (or (N, 8) with δ, ψ3 in rad), its parameters shaped (N, 1) to broadcast
    over configurations."""
    return doc.finger_003(np.asarray(variables, dtype=float)[:, None, :], springs=case.springs)


def evaluate(variables: Array, case: DesignCase) -> Evaluation:
    """Objectives and constraints of designs (N, 6) m (or (N, 8) with δ, ψ3), in one vectorised pass."""
    x = np.atleast_2d(np.asarray(variables, dtype=float))
    f = finger(x, case)
    grid = statics.range_grid(f, case.grid).reshape(1, -1, 3)  # (1, G, 3)
    state = closure(f, grid)
    mu = statics.transmission_angles(f, grid, state)  # (N, G, 2)
    ok = state.assembled[..., None]
    mu_min = np.min(np.where(ok, mu, 0.0), axis=1)  # an unassembled sample counts as a 0° / 180° angle
    mu_max = np.max(np.where(ok, mu, np.pi), axis=1)
    lo, hi = case.transmission
    assembly = np.nanmax(np.nan_to_num(state.margins, nan=1.0), axis=(1, 2))
    forces = statics.force_map(f, np.broadcast_to(case.theta, (1, 1, 3)), case.contacts, case.motor_torque)[:, 0]
    total = forces.sum(axis=1)
    spread = np.sum((forces - forces.mean(axis=1, keepdims=True)) ** 2, axis=1)
    bad = ~np.isfinite(total)
    objectives = np.stack([np.where(bad, PENALTY, -total), np.where(bad, PENALTY, spread)], axis=1)
    constraints = np.column_stack(
        [
            lo - mu_min[:, 0],
            mu_max[:, 0] - hi,
            lo - mu_min[:, 1],
            mu_max[:, 1] - hi,
            -np.nan_to_num(forces, nan=-PENALTY),
            assembly,
        ]
    )
    return Evaluation(objectives, constraints, forces, np.stack([mu_min, mu_max], axis=-1))
