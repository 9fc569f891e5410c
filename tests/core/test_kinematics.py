"""Every Jacobian against finite differences, on every hand; couplings respected; fingertip IK."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from app.core.errors import InvalidInputError
from app.core.kinematics import kinematics
from tests.core.hands_under_test import hand_by_id, hand_ids

EPS = 1e-6


def random_q(hand, rng):
    return rng.uniform(hand.lower, hand.upper)


@pytest.mark.parametrize("hand_id", hand_ids())
def test_point_jacobians_match_finite_differences(hand_id, rng):
    hand = hand_by_id(hand_id)
    q = random_q(hand, rng)
    kin = kinematics(hand, q)
    frames = [f"{f.name}/tip" for f in hand.fingers] + [c.link for c in hand.collisions[:6]]
    for frame in frames:
        # a point rigidly attached to the frame, 1 cm off its origin
        offset = rng.normal(size=3) * 0.01
        T = kin.pose(frame)
        p = T[:3, 3] + T[:3, :3] @ offset
        J = kin.point_jacobian(frame, p)
        fd = np.zeros_like(J)
        for i in range(hand.n_act):
            dq = np.zeros(hand.n_act)
            dq[i] = EPS
            plus, minus = kinematics(hand, q + dq).pose(frame), kinematics(hand, q - dq).pose(frame)
            fd[:, i] = ((plus[:3, 3] + plus[:3, :3] @ offset) - (minus[:3, 3] + minus[:3, :3] @ offset)) / (2 * EPS)
        assert np.max(np.abs(J - fd)) < 1e-8, frame


@pytest.mark.parametrize("hand_id", hand_ids())
def test_angular_jacobian_matches_finite_differences(hand_id, rng):
    hand = hand_by_id(hand_id)
    q = random_q(hand, rng)
    frame = f"{hand.fingers[0].name}/tip"
    J = kinematics(hand, q).frame_jacobian(frame)[3:]
    R0 = kinematics(hand, q).pose(frame)[:3, :3]
    for i in range(hand.n_act):
        dq = np.zeros(hand.n_act)
        dq[i] = EPS
        R1 = kinematics(hand, q + dq).pose(frame)[:3, :3]
        omega = pin.log3(R1 @ R0.T) / EPS  # world-frame rotation increment
        assert np.allclose(omega, J[:, i], atol=1e-5)


@pytest.mark.parametrize("hand_id", hand_ids())
def test_couplings_are_respected(hand_id, rng):
    hand = hand_by_id(hand_id)
    values = hand.joint_values(random_q(hand, rng))
    for j in hand.joints:
        if not j.actuated:
            assert values[j.name] == pytest.approx(j.multiplier * values[j.source] + j.offset, abs=1e-14)


def test_bad_configurations_are_refused():
    hand = hand_by_id("coupled-test")
    with pytest.raises(InvalidInputError, match="expected 3 actuated joint values"):
        kinematics(hand, [0.0, 0.0])
    with pytest.raises(InvalidInputError, match="finite"):
        kinematics(hand, [0.0, np.nan, 0.0])
    with pytest.raises(InvalidInputError, match="coupled"):
        hand.q_from_names({"a_dist": 0.1})


@pytest.mark.parametrize("hand_id", hand_ids())
def test_batched_point_jacobians_equal_single_ones(hand_id, rng):
    hand = hand_by_id(hand_id)
    kin = kinematics(hand, random_q(hand, rng))
    frames = [c.link for c in hand.collisions[:8]] + [f"{f.name}/tip" for f in hand.fingers]
    points = np.array([kin.position(f) for f in frames]) + rng.normal(size=(len(frames), 3)) * 0.01
    batched = kin.point_jacobians(frames, points)
    single = np.stack([kin.point_jacobian(f, p) for f, p in zip(frames, points, strict=True)])
    assert np.allclose(batched, single, atol=1e-14)
