"""Hold tests: a plan the SOCP calls infeasible by a wide margin fails in physics, one well inside holds."""

from __future__ import annotations

from app.core.library import get_hand
from app.core.plan import plan_grasp
from app.core.presets import grasp_preset
from app.sim.hold import hold_test
from tests.plans import preset_request


def test_infeasible_plan_drops():
    """quad4's cylinder3kg_friction: the SOCP needs 3.7 N·m on thumb_mcp (limit 1) and holds 0.35 kg of 3 kg."""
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
