"""Hold tests: a plan the SOCP calls infeasible by a wide margin fails in physics, one well inside holds, and the
grasp search's best grasps hold once the servos cross the plan's contact gaps and squeeze at the grip factor."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.contact import detect_contacts
from app.core.errors import InvalidInputError
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.plan import plan_grasp
from app.core.presets import grasp_preset
from app.sim.drives import gap_closure, plan_drive
from app.sim.hold import GRIP, hold_test
from app.sim.settings import SimSettings
from app.synthesis import Conditions, SearchSettings, search_grasps
from app.synthesis.checks import request as grasp_request
from tests.plans import preset_request


def test_infeasible_plan_drops():
    """quad4's cylinder3kg_friction: the SOCP needs 3.7 N·m on thumb_mcp (limit 1) and holds 0.35 kg of 3 kg; the
    grip factor cannot help, the servos clip at the motors' limits."""
    hand = get_hand("quad4")
    request = preset_request(hand, grasp_preset(hand, "cylinder3kg_friction"))
    plan = plan_grasp(request)
    assert plan.status == "infeasible" and plan.payload.mass < 0.2 * 3.0
    for mode in ("torques", "servo"):
        result = hold_test(request, plan, mode=mode)
        assert result.verdict in ("dropped", "slipped") and result.slip > 0.01, (mode, result.verdict, result.slip)


def test_feasible_plan_holds():
    """tri8's sphere60 pinch (document 000): feasible, maximum payload 2.5 times the sphere's mass."""
    hand = get_hand("tri8")
    request = preset_request(hand, grasp_preset(hand, "sphere60"))
    plan = plan_grasp(request)
    assert plan.status == "feasible" and plan.payload.mass > 2 * request.obj.mass
    result = hold_test(request, plan)
    assert result.verdict == "held" and result.slip < 1e-3


def test_gap_closure_brings_the_loaded_contacts_onto_the_object():
    """The joint motion of `gap_closure` closes the loaded contacts' gaps: to first order nᵀ J Δq leaves less than
    10 % of Σ gap² (two contacts on one link with different gaps cannot both close exactly), and coal's distances
    at the moved pose put every loaded link within 0.15 mm of touching (from up to ~1 mm)."""
    hand = get_hand("tri8")
    request = preset_request(hand, grasp_preset(hand, "sphere60"))
    plan = plan_grasp(request)
    T = np.asarray(request.T_world_hand, dtype=float)
    loaded = [c for c, fn in zip(plan.contacts, plan.forces.normal_force, strict=True) if fn > 0]
    assert max(c.gap for c in loaded) > 2e-4  # there is a gap to close
    dq = gap_closure(hand, plan, T)
    kin = kinematics(hand, plan.q)
    residual, gaps0 = [], []
    for c in loaded:
        J = kin.point_jacobian(c.link, T[:3, :3].T @ (c.p_world - T[:3, 3]))
        residual.append((T[:3, :3].T @ c.R_world_contact[:, 2]) @ J @ dq - max(c.gap, 0.0))
        gaps0.append(max(c.gap, 0.0))
    assert np.sum(np.square(residual)) < 0.1 * np.sum(np.square(gaps0))
    after = detect_contacts(kinematics(hand, plan.q + dq), request.obj, T_world_hand=T)
    gaps = {c.link: c.gap for c in sorted(after, key=lambda c: -c.gap)}  # the nearest per link
    for c in loaded:
        assert abs(gaps[c.link]) < 1.5e-4, (c.link, c.gap, gaps[c.link])


def test_grip_must_be_a_factor_of_at_least_one():
    hand = get_hand("tri8")
    plan = plan_grasp(preset_request(hand, grasp_preset(hand, "sphere60")))
    with pytest.raises(InvalidInputError, match="grip"):
        plan_drive(hand, plan, (0.0, 0.0, -9.81), servo=True, grip=0.5)
    request = preset_request(hand, grasp_preset(hand, "sphere60"))
    with pytest.raises(InvalidInputError, match="servo mode only"):
        hold_test(request, plan, mode="torques", grip=2.0)


@pytest.fixture(scope="module")
def tri8_best():
    """The grasp search's best three grasps of tri8's 60 mm sphere (minimum-force plans at λ = 1.2)."""
    hand = get_hand("tri8")
    p = grasp_preset(hand, "sphere60")
    obj = p.grasp_object()
    conditions = Conditions(mu=p.mu, gravity=p.gravity, margin=p.margin)
    found = search_grasps(hand, obj, SearchSettings(max_candidates=40, time_limit=60.0, seed=1, conditions=conditions))
    assert len(found.grasps) >= 3
    return [grasp_request(hand, obj, g.T_world_hand, g.q, conditions) for g in found.grasps[:3]]


def test_the_search_s_best_grasps_are_carried_by_the_hand_after_the_holder_lets_go(tri8_best):
    """Servos at the grip factor (the physics check's drive): each is held — the sphere moves less than the slip
    threshold after the release — and at the end the hand's contact forces carry its weight (Σ f_contact = −m g
    within 3 %: the holder is off)."""
    for request in tri8_best:
        plan = plan_grasp(request)
        result = hold_test(request, plan, mode="servo")
        assert result.verdict == "held" and result.slip < SimSettings().slip_threshold, (result.verdict, result.slip)
        series = result.result.series
        carried = series.link_force_world[-1].sum(axis=0)
        weight = request.obj.mass * np.asarray(request.gravity)
        assert np.linalg.norm(carried + weight) < 0.03 * np.linalg.norm(weight), (carried, weight)


def test_without_the_grip_factor_the_minimum_force_plans_are_weaker(tri8_best):
    """The plans' least forces (grip 1) leave the sphere moving more than at GRIP on every grasp (the factor's
    effect is measured, not assumed)."""
    for request in tri8_best:
        plan = plan_grasp(request)
        firm = hold_test(request, plan, mode="servo", grip=GRIP)
        bare = hold_test(request, plan, mode="servo", grip=1.0)
        assert bare.slip > firm.slip, (bare.slip, firm.slip)
