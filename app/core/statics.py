"""Statics: tau = J^T F, and its inverse F = (J^T)^+ tau with singular configurations reported."""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from app.core.defaults import STANDARD_G
from app.core.errors import InvalidInputError, SingularConfigurationError
from app.core.hand import HandModel
from app.core.kinematics import finger_actuated, kinematics

SINGULAR_RCOND = 1e-6  # sigma_min / sigma_max below which a Jacobian is reported singular


@dataclass(frozen=True)
class TipForce:
    """The force a fingertip exerts for given joint torques (document 000 eq. 5 generalised)."""

    force: np.ndarray  # (3,) N, base frame: F = (J^T)^+ tau
    residual: np.ndarray  # (n,) N·m, J^T F - tau: nonzero when tau has a part no tip force balances
    sigma_min: float  # smallest singular value of J, m
    condition: float  # sigma_max / sigma_min (inf when singular)
    singular: bool  # sigma_min / sigma_max < SINGULAR_RCOND


def joint_torques(J: np.ndarray, force: np.ndarray) -> np.ndarray:
    """tau = J^T F: torques (N·m) that hold a force F (N) applied by the point whose Jacobian is J."""
    J, F = np.asarray(J, dtype=float), np.asarray(force, dtype=float).reshape(-1)
    if F.size != J.shape[0] or not np.all(np.isfinite(F)):
        raise InvalidInputError(f"force must be {J.shape[0]} finite numbers (N), got {F.size}", field="force")
    return cast(np.ndarray, J.T @ F)


def tip_force(J: np.ndarray, tau: np.ndarray, *, strict: bool = False) -> TipForce:
    """F = (J^T)^+ tau (minimum-norm), with singularity detection; `strict` raises when singular."""
    J, t = np.asarray(J, dtype=float), np.asarray(tau, dtype=float).reshape(-1)
    if t.size != J.shape[1] or not np.all(np.isfinite(t)):
        raise InvalidInputError(f"torques must be {J.shape[1]} finite numbers (N·m), got {t.size}", field="tau")
    U, s, Vt = np.linalg.svd(J.T, full_matrices=False)
    smax = float(s.max()) if s.size else 0.0
    rank_needed = min(J.shape)
    smin = float(s[rank_needed - 1]) if s.size >= rank_needed else 0.0
    singular = smax == 0.0 or smin / smax < SINGULAR_RCOND
    if singular and strict:
        raise SingularConfigurationError(
            f"the Jacobian is singular (sigma_min/sigma_max = {smin / max(smax, 1e-300):.2e});"
            " the tip force is not determined by the joint torques"
        )
    keep = s > SINGULAR_RCOND * max(smax, 1e-300)
    F = Vt[keep].T @ ((U[:, keep].T @ t) / s[keep])
    return TipForce(F, J.T @ F - t, smin, smax / smin if smin > 0 else np.inf, singular)


def finger_jacobian(hand: HandModel, q: np.ndarray, finger: str) -> tuple[np.ndarray, list[int]]:
    """(3, k) tip Jacobian of a finger over the k actuated joints that move it, and their indices."""
    cols = finger_actuated(hand, finger)
    return kinematics(hand, q).point_jacobian(f"{finger}/tip")[:, cols], cols


def fingertip_force_map(
    hand: HandModel,
    finger: str,
    tau: np.ndarray,
    grid: dict[str, np.ndarray],
    q_base: np.ndarray | None = None,
) -> np.ndarray:
    """|F| (N) over a grid of two joints' angles for fixed motor torques (document 000's static analysis).

    `tau`: torques (N·m) of the finger's actuated joints in actuated order; `grid`: two joint names ->
    1-D angle arrays (rad). Returns an array of shape (len(grid[first]), len(grid[second])); NaN where singular.
    """
    if len(grid) != 2:
        raise InvalidInputError("the force map needs exactly two joints to sweep", field="grid")
    (name_a, values_a), (name_b, values_b) = grid.items()
    q = np.array(hand.q_neutral if q_base is None else q_base, dtype=float)
    ia, ib = hand.actuated_names.index(name_a), hand.actuated_names.index(name_b)
    out = np.empty((len(values_a), len(values_b)))
    for i, a in enumerate(values_a):
        for j, b in enumerate(values_b):
            q[ia], q[ib] = a, b
            J, _ = finger_jacobian(hand, q, finger)
            result = tip_force(J, tau)
            out[i, j] = np.nan if result.singular else np.linalg.norm(result.force)
    return out


def required_normal_force(mass: float, mu: float, g: float = STANDARD_G) -> float:
    """Total normal force (N) whose friction lifts a weight: F_q = G / f (document 004), G = m g."""
    if not (mass > 0 and mu > 0 and g > 0) or not all(map(np.isfinite, (mass, mu, g))):
        raise InvalidInputError("mass, friction coefficient and g must be positive finite numbers", field="mass")
    return mass * g / mu
