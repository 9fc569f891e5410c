"""Every library hand holds its document's object under the document's load case.

Each hand.toml `[[grasp_presets]]` entry places the document's object in the open hand and states its
load case (μ, cone margin λ, gravity in the hand base frame). Closing the hand from the open pose and
planning the forces must give a plan the motors can deliver — checked on the plan's own invariants
(equilibrium, cones, torque limits), not on its status flag alone. The one preset built to fail,
quad4's `cylinder3kg_friction` (001's claim that friction alone holds 3 kg), must fail for the
torque limits, naming the saturated joints.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.core.contact import close_until_contact
from app.core.library import get_hand
from app.core.objects import pose_from, primitive
from app.core.plan import GraspRequest, plan_grasp
from app.core.quality import min_friction

HANDS = ("tri8", "quad4", "tri9", "linkage3", "dhmn5")
EXPECTED_INFEASIBLE = {("quad4", "cylinder3kg_friction")}


def presets():
    for hand_id in HANDS:
        for gp in get_hand(hand_id).metadata["grasp_presets"]:
            yield pytest.param(hand_id, gp, id=f"{hand_id}-{gp['name']}")


def plan_preset(hand_id: str, gp: dict, **overrides):
    hand = get_hand(hand_id)
    obj = primitive(gp["object"], gp["size"], mass=gp["mass"], mu=gp["mu"],
                    pose=pose_from(gp["xyz"], gp["quat_wxyz"]))
    q = close_until_contact(hand, hand.q_from_names(gp["open_q"]), obj, fingers=gp["fingers"])  # the preset's fingers
    request = GraspRequest(hand=hand, q=q, obj=obj, margin=gp["margin"], gravity=np.array(gp["gravity"], dtype=float),
                           **overrides)
    return hand, plan_grasp(request)


@pytest.mark.parametrize(("hand_id", "gp"), list(presets()))
def test_the_document_object_is_held_under_its_load_case(hand_id: str, gp: dict) -> None:
    assert gp["mu"] > 0 and gp["margin"] >= 1.0 and np.linalg.norm(gp["gravity"]) == pytest.approx(9.81)
    hand, plan = plan_preset(hand_id, gp)
    f = plan.forces
    assert plan.contacts, "closing touches the object"
    assert {c.finger for c in plan.contacts if c.finger} == set(gp["fingers"]), "every finger of the grasp touches"
    if (hand_id, gp["name"]) in EXPECTED_INFEASIBLE:
        assert plan.status == "infeasible" and "torque" in f.causes, plan.reason
        assert "index_mcp" in f.limiting_joints and "index_mcp" in plan.reason
        return
    assert plan.status == "feasible", plan.reason
    weight = gp["mass"] * 9.81
    # invariants of the plan, independent of its status flag
    assert f.equilibrium_residual <= 1e-6 * max(1.0, weight)
    assert np.all(f.cone_margin >= -1e-9), "every force inside its cone"
    finite = np.isfinite(f.torque_limit)
    assert np.all(np.abs(f.joint_torque[finite]) <= f.torque_limit[finite] * (1 + 1e-6))
    # a second method: the smallest μ that holds the weight with these normal forces is within the
    # tightened cone μ / λ the plan was made for
    assert min_friction(plan.contacts, np.maximum(f.normal_force, 0.0), object_weight(gp), plan.p_world_ref) <= gp["mu"] / gp["margin"] + 1e-6
    # and the payload is at least the object's own mass
    assert plan.payload is not None and plan.payload.mass >= gp["mass"] * (1 - 1e-6)


def object_weight(gp: dict) -> np.ndarray:
    """The object's weight as a wrench about its own centre (N, N·m)."""
    return np.concatenate([gp["mass"] * np.asarray(gp["gravity"], dtype=float), np.zeros(3)])


def test_quad4_holds_3kg_on_its_palm_but_not_by_friction_alone() -> None:
    """001 claims the four fingers hold 3 kg by friction (weight along the cylinder axis). With the
    assumed motor limits (which cover 001's STEP torques) our model finds that infeasible while the
    same hand, palm up, holds it — the torque limits, not the friction, decide."""
    hand = get_hand("quad4")
    by_name = {gp["name"]: gp for gp in hand.metadata["grasp_presets"]}
    _, axial = plan_preset("quad4", by_name["cylinder3kg_friction"])
    assert axial.payload is not None and 0 < axial.payload.mass < 3.0
    _, relaxed = plan_preset("quad4", by_name["cylinder3kg_friction"],
                             torque_limits=np.full(len(hand.actuated_names), 50.0))
    assert relaxed.status == "feasible", "with strong motors the same contacts hold the cylinder by friction"
