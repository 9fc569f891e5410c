"""Document 000's analyses on an underactuated hand (app.core.analyses with linkage3's transmission): only the
motors are inputs, the passive joints' torques come from their springs and the linkage. Checked against the
virtual-work balance of the linkage (1e-9) and finite differences of the loop closure (the motor angle)."""

from __future__ import annotations

import numpy as np
import pytest

from app.core import analyses
from app.core.contact import close_until_contact
from app.core.dynamics import inverse_dynamics, step
from app.core.kinematics import finger_actuated
from app.core.library import get_hand
from app.core.presets import grasp_preset
from app.core.statics import finger_jacobian


@pytest.fixture(scope="module")
def hand():
    return get_hand("linkage3")


@pytest.fixture(scope="module")
def poses(hand):
    p = grasp_preset(hand, "sphere35")
    q_open = p.q_open(hand)
    return q_open, close_until_contact(hand, q_open, p.grasp_object())


def _fd_motor_row(hand, q, motor, h=1e-6):
    """dθ_motor/dq by central differences of the loop closure (transmission.motor_angles)."""
    tr = hand.transmission
    row = np.zeros(hand.n_act)
    for i in range(hand.n_act):
        e = np.zeros(hand.n_act)
        e[i] = h
        row[i] = (tr.motor_angles(q + e)[motor] - tr.motor_angles(q - e)[motor]) / (2 * h)
    return row


def test_step_torques_drive_only_the_motor(hand, poses):
    """Thumb from open to its enveloping grasp: one motor (thumb_motor) and two passive joints. At every sample
    the coordinate torques inverse dynamics requires equal Aᵀ t − τ_s + the passive joints' outside torques
    (1e-9), and the motor's power t·θ̇a equals the coordinates' power minus the springs' and the outside
    torques' (virtual work), with θ̇a from finite differences of the loop closure."""
    q_open, q_closed = poses
    res = analyses.step_torques(hand, "thumb", q_open, q_closed, (0.0, 0.0, -9.81))
    tr = hand.transmission
    assert res.joints == ("thumb_motor",) and res.passive == ("thumb_theta2", "thumb_theta3")
    assert res.limits[0] == pytest.approx(1.0)
    cols = finger_actuated(hand, "thumb")
    T = res.t.size
    Q = np.tile(q_closed, (T, 1))
    V, A = np.zeros_like(Q), np.zeros_like(Q)
    for i in cols:
        Q[:, i], V[:, i], A[:, i] = step(res.t, 0.0, float(q_open[i]), res.t[-1], float(q_closed[i]))
    tau_req = inverse_dynamics(hand, Q, V, A, (0.0, 0.0, -9.81))
    m = tr.motors.index("thumb_motor")
    d = tr.linkages[[x.motor for x in tr.linkages].index("thumb_motor")]
    worst_power = 0.0
    for k in range(0, T, 10):
        q, v = Q[k], V[k]
        A_row = tr.motor_jacobian(q)[m]
        outside = np.zeros(hand.n_act)
        outside[list(d.index[1:])] = res.passive_tau[k]
        rebuilt = A_row * res.tau[k, 0] - tr.spring_torques(q) + outside
        np.testing.assert_allclose(rebuilt[list(d.index)], tau_req[k, list(d.index)], atol=1e-9)
        np.testing.assert_allclose(res.q[k, 0], tr.motor_angles(q)[m], atol=1e-12)
        fd = _fd_motor_row(hand, q, m)
        np.testing.assert_allclose(fd, A_row, atol=1e-6)
        power = res.tau[k, 0] * (fd @ v) - tr.spring_torques(q) @ v + outside @ v
        worst_power = max(worst_power, abs(power - tau_req[k, list(d.index)] @ v[list(d.index)]))
    assert worst_power < 1e-6  # W: finite differences of θa (1e-6 rad/rad) times rates ~0.5 rad/s
    assert np.abs(res.passive_tau).max() > 1e-3  # the wrap needs the object: the motor alone cannot do it


def test_free_swing_needs_only_the_stops(hand):
    """Swinging the open finger (θ2, θ3 on their stops, the free motion q(θ)): the passive joints' outside
    torques are their stops pushing (≥ 0 on the lower stops, 003's springs hold them there)."""
    tr = hand.transmission
    q0 = hand.q_neutral.copy()
    q1 = tr.free_configuration(tr.motor_angles(q0) + np.r_[0.0, 0.5, 0.0, 0.0], q0)
    res = analyses.step_torques(hand, "thumb", q0, q1, (0.0, 0.0, 0.0))
    assert np.all(res.passive_tau >= -1e-12)
    np.testing.assert_allclose(res.q[-1, 0], tr.motor_angles(q1)[tr.motors.index("thumb_motor")], atol=1e-12)


def test_force_map_takes_the_motors_and_balances_through_the_linkage(hand, poses):
    """The fingertip force map of the thumb takes one torque (its motor) and at every grid point its tip force
    F satisfies Jᵀ F = Aᵀ t − τ_s in the least-squares sense, with A from finite differences of the closure."""
    q = poses[1]
    with pytest.raises(Exception, match="give 1 motor torques"):
        analyses.force_map(hand, "thumb", (0.1, 0.1, 0.1), q, grid=3)
    fmap = analyses.force_map(hand, "thumb", (0.5,), q, grid=4)
    assert fmap.joints == ("thumb_motor",)
    tr = hand.transmission
    m = tr.motors.index("thumb_motor")
    ia, ib = hand.actuated_names.index(fmap.joint_a), hand.actuated_names.index(fmap.joint_b)
    checked = 0
    for i, a in enumerate(fmap.a):
        for j, b in enumerate(fmap.b):
            qq = q.copy()
            qq[ia], qq[ib] = a, b
            if np.isnan(fmap.force[i, j]):
                continue
            J, cols = finger_jacobian(hand, qq, "thumb")
            tau = 0.5 * _fd_motor_row(hand, qq, m) - tr.spring_torques(qq)
            F, *_ = np.linalg.lstsq(J.T, tau[cols], rcond=None)
            assert fmap.force[i, j] == pytest.approx(np.linalg.norm(F), rel=1e-5)
            checked += 1
    assert checked >= 8


def test_linear_hands_keep_their_answers():
    """quad4 (linear couplings): the motors are the actuated joints and the torques are inverse dynamics'."""
    hand = get_hand("quad4")
    finger = hand.fingers[0].name
    cols = finger_actuated(hand, finger)
    q_open, q_closed = hand.lower.copy(), 0.5 * (hand.lower + hand.upper)
    res = analyses.step_torques(hand, finger, q_open, q_closed, (0.0, 0.0, -9.81), samples=11)
    assert res.joints == tuple(hand.actuated_names[i] for i in cols) and res.passive == ()
    Q = np.tile(q_closed, (11, 1))
    V, A = np.zeros_like(Q), np.zeros_like(Q)
    for i in cols:
        Q[:, i], V[:, i], A[:, i] = step(res.t, 0.0, float(q_open[i]), res.t[-1], float(q_closed[i]))
    np.testing.assert_allclose(res.tau, inverse_dynamics(hand, Q, V, A, (0.0, 0.0, -9.81))[:, cols], atol=1e-12)
