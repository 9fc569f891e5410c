"""Dynamics in actuated coordinates: gravity torques, inverse dynamics (RNEA), forward dynamics.

With q_joints = S q + offset (constant S), the actuated equations of motion are
M_a = S^T M S, tau_a = S^T rnea(q, S v, S a): the virtual-work projection of Pinocchio's joint-space
quantities. Forward dynamics uses crba + nonLinearEffects (aba refuses couplings).
"""

from __future__ import annotations

from typing import cast

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from app.core.defaults import GRAVITY
from app.core.errors import InvalidInputError, SingularConfigurationError
from app.core.hand import HandModel
from app.core.kinematics import scratch_data as _data
from app.core.memo import Bounded, PerHand

GRAVITY_MODELS_PER_HAND = 8  # distinct gravity vectors kept per hand (a REST client may send any)
_gravity_models: PerHand[Bounded[pin.Model]] = PerHand(lambda hand: Bounded(GRAVITY_MODELS_PER_HAND))


def _model(hand: HandModel, gravity: npt.ArrayLike) -> pin.Model:
    """A copy of the hand's model with this gravity vector (kept for the last few vectors of each hand)."""
    g = tuple(float(x) for x in np.asarray(gravity, dtype=float).reshape(-1))
    if len(g) != 3 or not all(np.isfinite(g)):
        raise InvalidInputError("gravity must be 3 finite numbers (m/s^2)", field="gravity")
    return _gravity_models(hand).get(g, lambda: _with_gravity(hand.model, g))


def gravity_model(hand: HandModel, gravity: npt.ArrayLike) -> pin.Model:
    """The hand's model with gravity `gravity` (3,) m/s², hand frame (kept for the last few vectors); read-only."""
    return _model(hand, gravity)


def _with_gravity(model: pin.Model, g: tuple[float, ...]) -> pin.Model:
    copy = pin.Model(model)
    copy.gravity = pin.Motion(np.array(g), np.zeros(3))
    return copy


def _vec(hand: HandModel, x: npt.ArrayLike, what: str) -> np.ndarray:
    v = np.asarray(x, dtype=float).reshape(-1)
    if v.size != hand.n_act or not np.all(np.isfinite(v)):
        raise InvalidInputError(f"{what} must be {hand.n_act} finite numbers", field=what)
    return v


def gravity_torques(hand: HandModel, q: np.ndarray, gravity: npt.ArrayLike = GRAVITY) -> np.ndarray:
    """(n_act,) N·m on the actuated coordinates that hold the hand still against gravity: the motors' torques
    for a linear transmission (a linkage hand's motors: `hand.transmission.force_terms`)."""
    model = _model(hand, gravity)
    return cast(
        np.ndarray,
        hand.transmission.S.T @ pin.computeGeneralizedGravity(model, _data(model), hand.q_joints(hand.check_q(q))),
    )


def inverse_dynamics(
    hand: HandModel, Q: npt.ArrayLike, V: npt.ArrayLike, A: npt.ArrayLike, gravity: npt.ArrayLike = GRAVITY
) -> np.ndarray:
    """(T, n_act) motor torques along a sampled trajectory (each argument (T, n_act): rad, rad/s, rad/s^2)."""
    Q, V, A = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (Q, V, A))
    if not (Q.shape == V.shape == A.shape) or Q.shape[1] != hand.n_act:
        raise InvalidInputError(
            f"trajectory arrays must all be (T, {hand.n_act}); got {Q.shape}, {V.shape}, {A.shape}", field="trajectory"
        )
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(V)) and np.all(np.isfinite(A))):
        raise InvalidInputError("trajectory contains NaN or inf", field="trajectory")
    model = _model(hand, gravity)
    data = _data(model)
    S = hand.transmission.S
    return np.array(
        [S.T @ pin.rnea(model, data, hand.q_joints(q), S @ v, S @ a) for q, v, a in zip(Q, V, A, strict=True)]
    )


def mass_matrix(hand: HandModel, q: np.ndarray) -> np.ndarray:
    """(n_act, n_act) kg·m^2, M_a = S^T M S."""
    M = pin.crba(hand.model, _data(hand.model), hand.q_joints(hand.check_q(q)))
    M = np.triu(M) + np.triu(M, 1).T
    return cast(np.ndarray, hand.transmission.S.T @ M @ hand.transmission.S)


def forward_dynamics(
    hand: HandModel, q: npt.ArrayLike, v: npt.ArrayLike, tau: npt.ArrayLike, gravity: npt.ArrayLike = GRAVITY
) -> np.ndarray:
    """(n_act,) accelerations rad/s^2 for motor torques tau, couplings respected."""
    q, v, tau = _vec(hand, q, "q"), _vec(hand, v, "v"), _vec(hand, tau, "tau")
    model = _model(hand, gravity)
    nle = pin.nonLinearEffects(model, _data(model), hand.q_joints(q), hand.transmission.S @ v)
    M = mass_matrix(hand, q)
    try:
        L = np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise SingularConfigurationError("the mass matrix is singular: some actuated joint moves no mass") from None
    return np.linalg.solve(L.T, np.linalg.solve(L, tau - hand.transmission.S.T @ nle))


def step(
    t: npt.ArrayLike, t0: float, h0: npt.ArrayLike, t1: float, h1: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ADAMS STEP(t, t0, h0, t1, h1): cubic blend; returns value, first and second time derivative."""
    t = np.asarray(t, dtype=float)
    h0, h1 = np.asarray(h0, dtype=float), np.asarray(h1, dtype=float)
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)[..., None] if h0.ndim else np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    inside = (s > 0.0) & (s < 1.0)
    dh = h1 - h0
    value = h0 + dh * s * s * (3.0 - 2.0 * s)
    rate = dh * 6.0 * s * (1.0 - s) / (t1 - t0) * inside
    accel = dh * (6.0 - 12.0 * s) / (t1 - t0) ** 2 * inside
    return value, rate, accel
