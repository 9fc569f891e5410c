"""Dynamics with couplings: gravity torques vs the potential energy gradient, FD(ID) round trip."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from app.core.dynamics import forward_dynamics, gravity_torques, inverse_dynamics, step
from tests.core.hands_under_test import hand_by_id, hand_ids

GRAVITY = (0.3, -2.0, -9.5)


def potential_energy(hand, q, gravity):
    model = pin.Model(hand.model)
    model.gravity = pin.Motion(np.array(gravity), np.zeros(3))
    return pin.computePotentialEnergy(model, model.createData(), hand.q_joints(q))


@pytest.mark.parametrize("hand_id", hand_ids())
def test_gravity_torques_are_the_potential_gradient(hand_id, rng):
    hand = hand_by_id(hand_id)
    q = rng.uniform(hand.lower, hand.upper)
    tau = gravity_torques(hand, q, GRAVITY)
    eps = 1e-6
    grad = np.array(
        [
            (potential_energy(hand, q + eps * e, GRAVITY) - potential_energy(hand, q - eps * e, GRAVITY)) / (2 * eps)
            for e in np.eye(hand.n_act)
        ]
    )
    assert np.allclose(tau, grad, atol=1e-8)


@pytest.mark.parametrize("hand_id", hand_ids())
def test_forward_dynamics_inverts_inverse_dynamics(hand_id, rng):
    hand = hand_by_id(hand_id)
    q = rng.uniform(hand.lower, hand.upper)
    v, a = rng.normal(size=hand.n_act), rng.normal(size=hand.n_act) * 10
    tau = inverse_dynamics(hand, [q], [v], [a], GRAVITY)[0]
    assert np.allclose(forward_dynamics(hand, q, v, tau, GRAVITY), a, atol=1e-6 * (1 + np.abs(a).max()))


def test_step_profile_matches_finite_differences():
    t = np.linspace(-0.5, 3.5, 4001)
    value, rate, accel = step(t, 0.0, 0.2, 3.0, 1.1)
    assert value[0] == pytest.approx(0.2) and value[-1] == pytest.approx(1.1)
    assert np.allclose(np.gradient(value, t)[5:-5], rate[5:-5], atol=2e-3)
    smooth = (np.abs(t - 0.0) > 0.01) & (np.abs(t - 3.0) > 0.01)  # STEP's acceleration jumps at t0 and t1
    assert np.allclose(np.gradient(rate, t)[smooth], accel[smooth], atol=2e-3)
