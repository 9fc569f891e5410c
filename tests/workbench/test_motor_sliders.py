"""Hand tab sliders of an underactuated hand (issue 16 part 2): linkage3's fingers get one slider per motor; their
θ1, θ2, θ3 sliders are read-only readouts that follow the core's free motion q(θ)
(app.core.hand.transmission.free_configuration); closing wraps them through the linkage (app.core.enveloping);
a hand without passive joints keeps one slider per actuated joint. A real viser server and session."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.core import library
from tests.workbench.headless import headless_tab


@pytest.fixture
def tab():
    with headless_tab(library, ["linkage3", "quad4"], "linkage3", wait_s=30.0) as (session, view):
        yield session, view


def test_linkage_fingers_have_motor_sliders_and_readouts(tab) -> None:
    session, view = tab
    panel = view.panels.hand
    hand = library.get_hand("linkage3")
    assert set(panel.motors) == {"thumb_motor", "left_motor", "right_motor"}
    driven = {n for d in hand.transmission.linkages for n in d.joints}
    assert {n for n, s in panel.sliders.items() if s.disabled} == driven
    assert not panel.sliders["palm_left"].disabled, "the palm motor drives its joint directly"
    assert "passive" in panel.sliders["thumb_theta2"].label and "follows motor" in panel.sliders["thumb_theta1"].label


def test_a_motor_moves_its_finger_along_the_free_motion(tab) -> None:
    session, view = tab
    panel = view.panels.hand
    hand = library.get_hand("linkage3")
    tr = hand.transmission
    slider = panel.motors["left_motor"]
    slider.value = round((slider.min + slider.max) / 2, 1)
    panel.motor_moved("left_motor")  # what the slider's callback runs
    assert session.worker.wait_idle(30.0)
    q_panel = hand.q_from_names(panel.read_q())
    motors = tr.motor_angles(q_panel)
    k = tr.motors.index("left_motor")
    assert motors[k] == pytest.approx(math.radians(slider.value), abs=1e-12), "the loop closes at the motor angle"
    expected = tr.free_configuration(motors, q_panel)  # the core's q(θ)
    np.testing.assert_allclose(q_panel, expected, atol=1e-12)
    d = tr.linkages[k - len(tr.direct)]
    assert q_panel[d.index[0]] > d.finger.lower[0] + 0.1, "θ1 moved"
    shown = [math.radians(panel.sliders[n].value) for n in d.joints]
    np.testing.assert_allclose(shown, q_panel[list(d.index)], atol=math.radians(0.05))  # 0.1° slider steps
    session.request_update()
    assert session.worker.wait_idle(30.0)
    np.testing.assert_allclose(session.result.q, expected, atol=1e-12)  # the pass ran at q(θ)


def test_closing_wraps_the_readouts_and_sets_the_motors(tab) -> None:
    session, view = tab
    panel = view.panels.hand
    hand = library.get_hand("linkage3")
    session.request_action("close")
    assert session.worker.wait_idle(60.0)
    q = hand.q_from_names(panel.read_q())
    tr = hand.transmission
    motors = tr.motor_angles(q)
    for d in tr.linkages:
        assert q[d.index[1]] > 0.1, "θ2 wrapped (the proximal phalanx stopped on the sphere)"
        k = tr.motors.index(d.motor)
        assert panel.motors[d.motor].value == pytest.approx(math.degrees(motors[k]), abs=0.051)


def test_a_hand_without_passive_joints_keeps_its_joint_sliders(tab) -> None:
    session, view = tab
    view.panels.hand.picker.value = "quad4"
    session.request_update()
    assert session.worker.wait_idle(60.0)
    panel = view.panels.hand
    hand = library.get_hand("quad4")
    assert panel.motors == {} and set(panel.sliders) == set(hand.actuated_names)
    assert not any(s.disabled for s in panel.sliders.values())


def test_past_the_upper_stop_the_springs_balance_the_wrap(tab) -> None:
    """The motor slider's far end: θ1 on its upper stop, θ2 (and θ3) turned until the springs balance the linkage.
    Checked by the statics of the core's transmission (A = motor_jacobian): the motor torque that balances θ2,
    t = τ_s2 / A2, leaves θ3's stop pushing (≥ 0) or θ3 balanced, and θ1's upper stop holding back (≤ 0)."""
    session, view = tab
    panel = view.panels.hand
    hand = library.get_hand("linkage3")
    tr = hand.transmission
    slider = panel.motors["thumb_motor"]
    slider.value = slider.max
    panel.motor_moved("thumb_motor")
    assert session.worker.wait_idle(30.0)
    q = hand.q_from_names(panel.read_q())
    d = tr.linkages[[x.motor for x in tr.linkages].index("thumb_motor")]
    i1, i2, i3 = d.index
    assert q[i1] == pytest.approx(d.finger.upper[0], abs=1e-12) and q[i2] > 1.0
    A = tr.motor_jacobian(q)[tr.motors.index("thumb_motor")]
    tau_s = tr.spring_torques(q)
    t = tau_s[i2] / A[i2]
    stop3 = tau_s[i3] - A[i3] * t  # θ3's stop reaction
    assert stop3 >= -1e-9 and (q[i3] <= d.finger.lower[2] + 1e-9 or abs(stop3) < 1e-9)
    assert tau_s[i1] - A[i1] * t <= 1e-9, "θ1's upper stop holds the finger back"
    assert tr.motor_angles(q)[tr.motors.index("thumb_motor")] == pytest.approx(math.radians(slider.value), abs=1e-9)
