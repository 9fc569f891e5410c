"""Document 000's analyses in the core: the STEP profile's closed form, torques by a second dynamics method,
the force map against (J^T)^+ tau, friction use against hand computations."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from app.core import analyses
from app.core.errors import InvalidInputError
from app.core.kinematics import finger_actuated, kinematics
from app.core.library import get_hand

GRAVITY = (0.4, -1.0, -9.6)  # m/s^2, not axis-aligned, so every gravity term shows


def _model(hand, gravity):
    model = pin.Model(hand.model)
    model.gravity = pin.Motion(np.array(gravity), np.zeros(3))
    return model


def crba_torques(hand, q, v, a, gravity):
    """Actuated torques by the second method: S^T (M(q) S a + nle(q, S v)), crba + nonLinearEffects."""
    model = _model(hand, gravity)
    data = model.createData()
    qj = hand.q_joints(q)
    M = pin.crba(model, data, qj)
    M = np.triu(M) + np.triu(M, 1).T
    return hand.S.T @ (M @ hand.S @ a + pin.nonLinearEffects(model, data, qj, hand.S @ v))


def poses(hand, finger):
    """Open and closed poses that move every actuated joint of `finger` (inside the limits)."""
    lo, hi = hand.lower, hand.upper
    q_open, q_closed = lo + 0.2 * (hi - lo), lo + 0.7 * (hi - lo)
    return q_open, q_closed


@pytest.mark.parametrize(("hand_id", "finger"), [("tri8", "middle"), ("quad4", "index"), ("tri9", "thumb")])
def test_step_torques_follow_the_closed_form_profile_and_a_second_dynamics_method(hand_id, finger):
    hand = get_hand(hand_id)
    q_open, q_closed = poses(hand, finger)
    result = analyses.step_torques(hand, finger, q_open, q_closed, GRAVITY)
    cols = finger_actuated(hand, finger)
    T, dq = analyses.STEP_DURATION_S, q_closed[cols] - q_open[cols]
    assert result.joints == tuple(hand.actuated_names[i] for i in cols)
    assert result.t[0] == 0.0 and result.t[-1] == pytest.approx(3.0) and len(result.t) == analyses.STEP_SAMPLES
    # the cubic STEP: h0 at t = 0, h1 at t = T, the mean at T / 2 (s = 1/2: 3 s^2 - 2 s^3 = 1/2)
    mid = len(result.t) // 2
    assert result.t[mid] == pytest.approx(T / 2)
    assert np.allclose(result.q[0], q_open[cols], atol=1e-15)
    assert np.allclose(result.q[-1], q_closed[cols], atol=1e-15)
    assert np.allclose(result.q[mid], (q_open[cols] + q_closed[cols]) / 2, atol=1e-12)
    # torques: at rest at both ends (gravity only), and at sampled instants from the closed-form v, a
    for k in (0, 17, mid, 120, len(result.t) - 1):
        s = result.t[k] / T
        q = q_closed.copy()
        q[cols] = q_open[cols] + dq * (3 * s**2 - 2 * s**3)
        v, a = np.zeros(hand.n_act), np.zeros(hand.n_act)
        if 0.0 < s < 1.0:
            v[cols], a[cols] = dq * 6 * s * (1 - s) / T, dq * (6 - 12 * s) / T**2
        expected = crba_torques(hand, q, v, a, GRAVITY)[cols]
        assert np.allclose(result.tau[k], expected, atol=1e-9 * max(1.0, np.abs(expected).max())), k
    assert np.array_equal(result.limits, hand.torque_limits[cols], equal_nan=True)


def test_step_torques_at_the_midpoint_equal_rnea_with_the_peak_velocity():
    """At T / 2 the STEP acceleration is 0 and the velocity its peak 1.5 (h1 - h0) / T: tau = S^T rnea(q, S v, 0)."""
    hand = get_hand("quad4")
    q_open, q_closed = poses(hand, "index")
    result = analyses.step_torques(hand, "index", q_open, q_closed, GRAVITY)
    cols = finger_actuated(hand, "index")
    q, v = q_closed.copy(), np.zeros(hand.n_act)
    q[cols] = (q_open[cols] + q_closed[cols]) / 2
    v[cols] = 1.5 * (q_closed[cols] - q_open[cols]) / analyses.STEP_DURATION_S
    model = _model(hand, GRAVITY)
    rnea = hand.S.T @ pin.rnea(model, model.createData(), hand.q_joints(q), hand.S @ v, np.zeros(hand.model.nv))
    assert np.allclose(result.tau[len(result.t) // 2], rnea[cols], atol=1e-12)


def test_step_torques_refuse_a_finger_without_joints_and_bad_lengths():
    hand = get_hand("tri8")
    with pytest.raises(InvalidInputError, match="not found; available"):
        analyses.step_torques(hand, "pinky", hand.q_neutral, hand.q_neutral)
    with pytest.raises(InvalidInputError, match="expected 8 actuated joint values"):
        analyses.step_torques(hand, "middle", np.zeros(3), hand.q_neutral)
    with pytest.raises(InvalidInputError, match="positive duration"):
        analyses.step_torques(hand, "middle", hand.q_neutral, hand.q_neutral, duration=0.0)


def pinv_force(hand, finger, q, tau):
    """|(J^T)^+ tau| with numpy's pseudo-inverse of the tip Jacobian; NaN where J's singular value ratio < 1e-6."""
    J = kinematics(hand, q).point_jacobian(f"{finger}/tip")[:, finger_actuated(hand, finger)]
    s = np.linalg.svd(J, compute_uv=False)
    if s[min(J.shape) - 1] / s[0] < 1e-6:
        return math.nan
    return float(np.linalg.norm(np.linalg.pinv(J.T) @ tau))


def test_force_map_on_the_documents_operating_ranges_is_the_pseudo_inverse_statics():
    hand = get_hand("tri8")
    planar = hand.metadata["extra"]["planar_model"]
    q = np.asarray(hand.q_neutral, dtype=float)
    fmap = analyses.force_map(hand, "middle", None, q)
    assert (fmap.joint_a, fmap.joint_b) == ("middle_mcp", "middle_ip")
    assert fmap.ranges_from == "the document's operating ranges"
    assert (fmap.a[0], fmap.a[-1]) == pytest.approx(planar["A_operational"])
    assert (fmap.b[0], fmap.b[-1]) == pytest.approx(planar["B_operational"])
    assert fmap.force.shape == (analyses.FORCE_MAP_GRID, analyses.FORCE_MAP_GRID)
    assert np.array_equal(fmap.tau, hand.torque_limits[finger_actuated(hand, "middle")])  # default: the limits
    ia, ib = hand.actuated_names.index("middle_mcp"), hand.actuated_names.index("middle_ip")
    for i, j in ((0, 0), (5, 17), (15, 15), (30, 30), (30, 0)):
        qq = q.copy()
        qq[ia], qq[ib] = fmap.a[i], fmap.b[j]
        assert fmap.force[i, j] == pytest.approx(pinv_force(hand, "middle", qq, fmap.tau), rel=1e-10)


def test_force_map_over_the_joint_limits_reports_singular_poses_as_nan():
    """quad4's index (no planar model): mcp and pip over their limits; pip = 0 straightens the finger, a
    singular pose (J's two columns parallel) that the map leaves NaN."""
    hand = get_hand("quad4")
    q = np.asarray(hand.q_neutral, dtype=float)
    tau = (0.03, 0.01)  # N·m
    fmap = analyses.force_map(hand, "index", tau, q, grid=9)
    assert (fmap.joint_a, fmap.joint_b) == ("index_mcp", "index_pip") and fmap.ranges_from == "the joint limits"
    ia, ib = (hand.actuated_names.index(n) for n in (fmap.joint_a, fmap.joint_b))
    assert (fmap.a[0], fmap.a[-1], fmap.b[0], fmap.b[-1]) == (
        hand.lower[ia],
        hand.upper[ia],
        hand.lower[ib],
        hand.upper[ib],
    )
    expected = np.empty((9, 9))
    for i, a in enumerate(fmap.a):
        for j, b in enumerate(fmap.b):
            qq = q.copy()
            qq[ia], qq[ib] = a, b
            expected[i, j] = pinv_force(hand, "index", qq, np.asarray(tau))
    assert np.isnan(expected).any() and not np.isnan(expected).all()
    assert np.array_equal(np.isnan(fmap.force), np.isnan(expected))
    assert np.allclose(fmap.force, expected, rtol=1e-10, equal_nan=True)


def test_force_map_refuses_the_wrong_number_of_torques_and_a_tiny_grid():
    hand = get_hand("quad4")
    with pytest.raises(InvalidInputError, match="give 2 motor torques") as err:
        analyses.force_map(hand, "index", (0.1,), hand.q_neutral)
    assert err.value.field == "torques"
    with pytest.raises(InvalidInputError, match="at least 2 angles"):
        analyses.force_map(hand, "index", None, hand.q_neutral, grid=1)


def test_friction_use_is_the_tangential_over_mu_times_normal_force():
    mu = 0.5
    f = np.array(
        [
            [3.0, 4.0, 10.0],  # |f_t| = 5, mu f_n = 5: on the physical cone
            [0.6, 0.8, 4.0],  # 1 / 2 = 0.5
            [0.0, 0.0, 7.0],  # purely normal
            [0.0, 0.0, -1.0],  # pulls on the object
            [1e-9, 0.0, 0.0],  # noise on an unloaded contact (< 1e-6 of the largest force)
            [np.nan, np.nan, np.nan],  # unknown
        ]
    )
    use = analyses.friction_use(f, mu)
    assert use[:3] == pytest.approx([1.0, 0.5, 0.0], abs=1e-15)
    assert use[3] == np.inf and use[4] == 0.0 and np.isnan(use[5])
    assert analyses.margin_classes(f, mu) == ["near", "inside", "inside", "violated", "inside", "unknown"]
    assert analyses.margin_classes(np.array([[3.0, 4.1, 10.0]]), mu) == ["violated"]  # 5.08 / 5 > 1
