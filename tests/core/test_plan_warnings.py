"""A plan that rests on a torque limit the hand file's plausibility check flags says so in its warnings
(issue: "payload bounded by a placeholder limit on thumb_mcp"). The reference is the same hand with its
real limits: same grasp, no such warning, and a payload the placeholder limits inflate."""

from __future__ import annotations

import copy

from app.core.hand import load_hand
from app.core.library import get_hand
from app.core.plan import plan_grasp
from app.core.presets import grasp_preset
from tests.plans import preset_request

PLACEHOLDER = 100.0  # N·m on every finger joint: the kind of number a CAD export leaves behind


def placeholder_tri8():
    tri8 = get_hand("tri8")
    meta = copy.deepcopy(tri8.metadata)
    for joint in meta["joints"]:
        if "torque_limit" in joint:
            joint["torque_limit"] = PLACEHOLDER
    return tri8, load_hand(tri8.urdf_path, metadata=meta, hand_id="tri8_placeholder")


def closed_plan(hand, **overrides):
    return plan_grasp(preset_request(hand, grasp_preset(hand, "sphere60"), **overrides))


def test_the_placeholder_limits_are_flagged_and_the_real_ones_not() -> None:
    tri8, fake = placeholder_tri8()
    assert not tri8.flagged_joints("effort")
    assert fake.flagged_joints("effort") >= {j.name for j in fake.joints if j.effort_limit == PLACEHOLDER}


def test_a_payload_bounded_by_a_placeholder_limit_says_so() -> None:
    tri8, fake = placeholder_tri8()
    real, inflated = closed_plan(tri8), closed_plan(fake)
    assert real.status == inflated.status == "feasible"
    assert not any("placeholder" in w for w in real.warnings), real.warnings
    assert inflated.payload is not None and real.payload is not None
    assert inflated.payload.mass > 10 * real.payload.mass, "what the warning is for: the limit inflates the payload"
    (warning,) = [w for w in inflated.warnings if "placeholder" in w]
    named = set(inflated.payload.limiting_joints) & fake.flagged_joints("effort")
    assert named, "the MCPs bind the payload at the optimum"
    assert warning.startswith("maximum payload bounded by a placeholder torque limit on")
    assert all(j in warning for j in named)


def test_a_feasible_plan_whose_payload_no_flagged_limit_binds_names_the_touching_fingers_flagged_joints() -> None:
    tri8, fake = placeholder_tri8()
    plan = closed_plan(fake, quality=False)  # no payload computed: only the feasibility rests on the limits
    (warning,) = [w for w in plan.warnings if "placeholder" in w]
    touching = {c.finger for c in plan.contacts}
    expected = {j for f in fake.fingers if f.name in touching for j in f.joints} & fake.flagged_joints("effort")
    assert warning.startswith("rests on torque limits that look like placeholders") and expected
    assert all(j in warning for j in expected)


def test_limits_given_with_the_request_are_the_user_s_and_not_flagged() -> None:
    _, fake = placeholder_tri8()
    plan = closed_plan(fake, torque_limits=fake.torque_limits)
    assert not any("placeholder" in w for w in plan.warnings)


def test_a_plan_infeasible_at_small_unflagged_limits_has_no_placeholder_warning() -> None:
    """Small limits cannot inflate anything and are not flagged: the infeasibility is the limits', no warning."""
    limit = 0.0005  # N·m
    tri8 = get_hand("tri8")
    meta = copy.deepcopy(tri8.metadata)
    for joint in meta["joints"]:
        if "torque_limit" in joint:
            joint["torque_limit"] = limit
    weak = load_hand(tri8.urdf_path, metadata=meta, hand_id="tri8_weak")
    plan = closed_plan(weak)
    assert plan.status == "infeasible" and not any("placeholder" in w for w in plan.warnings)
