"""linkage3 in real Chromium (issue 16 part 2): dragging a linkage motor's slider moves its finger's read-only
readouts to the core's free motion q(θ) (app.core.hand.transmission.free_configuration), in the session and in
the panel; the readouts cannot be dragged."""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from app.core.library import get_hand
from tests.browser.test_workbench_browser import (
    open_workbench,
    pick,
    press_slider,
    sessions,
    slider_thumb,
    wait_for_hand,
    wait_until,
)

SHOTS = os.environ.get("HANDBENCH_SHOTS")  # a folder: save what the test saw, to look at


def test_dragging_a_motor_moves_the_passive_readouts_to_q_of_theta(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    pick(page, "Hand", "linkage3")
    wait_for_hand(page, "linkage3")
    hand = get_hand("linkage3")
    tr = hand.transmission
    before = dict(sessions(live_server)[session_id]["q"])

    _, root, y = press_slider(page, "left_motor · motor")
    page.mouse.move(root["x"] + 0.3 * root["width"], y)  # in the free swing (it ends at 58 % of the track)
    page.mouse.up()
    wait_until(lambda: sessions(live_server)[session_id]["q"]["left_theta1"] != before["left_theta1"], what="a pass")
    wait_until(lambda: not sessions(live_server)[session_id]["busy"], what="the pass to finish")
    q = hand.q_from_names(sessions(live_server)[session_id]["q"])
    motor = float(slider_thumb(page, "left_motor · motor").get_attribute("aria-valuenow"))
    k = tr.motors.index("left_motor")
    theta = tr.motor_angles(q)
    assert abs(math.degrees(theta[k]) - motor) < 1e-9, "the loop closes at the slider's motor angle"
    np.testing.assert_allclose(q, tr.free_configuration(theta, q), atol=1e-12)  # the core's q(θ)
    d = tr.linkages[k - len(tr.direct)]
    assert q[d.index[0]] > d.finger.lower[0] + 0.1, "θ1 followed the motor"
    for name in d.joints:  # the readouts the page shows: q(θ) to the slider's 0.1°
        shown = float(
            slider_thumb(page, f"{name} · {'follows motor' if name == d.joints[0] else 'passive'}").get_attribute(
                "aria-valuenow"
            )
        )
        assert abs(shown - math.degrees(q[hand.actuated_names.index(name)])) <= 0.051, name
    readout = slider_thumb(page, "left_theta1 · follows motor")
    assert readout.get_attribute("aria-disabled") == "true" or readout.get_attribute("data-disabled") is not None
    if SHOTS:
        page.screenshot(path=os.path.join(SHOTS, "linkage3-motor.png"))

    moved = sessions(live_server)[session_id]["q"]  # the left finger was dragged into the sphere: open first
    page.get_by_role("button", name="Open", exact=True).click()
    wait_until(lambda: sessions(live_server)[session_id]["q"] != moved, what="the open pose")
    moved = sessions(live_server)[session_id]["q"]
    page.get_by_role("button", name="Close until contact").click()  # the enveloping closing, through the motors
    wait_until(lambda: sessions(live_server)[session_id]["q"] != moved, what="the closed pose")
    wait_until(lambda: not sessions(live_server)[session_id]["busy"], what="the pass to finish")
    q = hand.q_from_names(sessions(live_server)[session_id]["q"])
    theta = tr.motor_angles(q)
    for d in tr.linkages:
        assert q[d.index[1]] > 0.1, f"{d.motor}: θ2 wrapped"
        wait_until(
            lambda d=d: (
                abs(
                    float(slider_thumb(page, f"{d.motor} · motor").get_attribute("aria-valuenow"))
                    - math.degrees(theta[tr.motors.index(d.motor)])
                )
                <= 0.051
            ),
            what=f"{d.motor}'s slider at the closed pose's motor angle",
        )
    if SHOTS:
        page.screenshot(path=os.path.join(SHOTS, "linkage3-closed.png"))
        page.get_by_role("tab", name="Forces").click()
        page.get_by_text("Pin check (document 001)").scroll_into_view_if_needed()
        page.wait_for_timeout(1000)
        page.screenshot(path=os.path.join(SHOTS, "linkage3-pins.png"))
    page.close()
