"""Every library hand holds its document's object under the document's load case.

Each hand.toml `[[grasp_presets]]` entry places the document's object in the open hand and states its
load case (μ, cone margin λ, gravity in the hand base frame). Closing the hand from the open pose and
planning the forces must give a plan the motors can deliver — checked on the plan's own invariants
(equilibrium, cones, torque limits), not on its status flag alone. The one preset built to fail,
quad4's `cylinder3kg_friction` (001's claim that friction alone holds 3 kg), must fail for the
torque limits, naming the saturated joints.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.core.contact import close_until_contact
from app.core.errors import InvalidInputError
from app.core.library import get_hand
from app.core.plan import GraspRequest, plan_grasp
from app.core.presets import GraspPreset, grasp_preset, grasp_presets, read_preset
from app.core.quality import min_friction

HANDS = ("tri8", "quad4", "tri9", "linkage3", "dhmn5")
# preset -> a joint (or motor) it names as over its limit. linkage3's sphere35 floats 3 mm above the palm: the
# passive joints' springs and linkages fix the phalanx forces, whose squeeze pushes the sphere down (the medial
# and distal contacts are above its equator), so the motors would need ~3.7 N·m of their 1 N·m (its
# sphere35_on_palm, resting on the palm, is held)
EXPECTED_INFEASIBLE = {("quad4", "cylinder3kg_friction"): "index_mcp", ("linkage3", "sphere35"): "thumb_motor"}


def presets():
    for hand_id in HANDS:
        for p in grasp_presets(get_hand(hand_id)):
            yield pytest.param(hand_id, p, id=f"{hand_id}-{p.name}")


def plan_preset(hand_id: str, p: GraspPreset, **overrides):
    hand = get_hand(hand_id)
    obj = p.grasp_object()
    q = close_until_contact(hand, p.q_open(hand), obj, fingers=list(p.fingers))  # the preset's fingers
    request = GraspRequest(hand=hand, q=q, obj=obj, margin=p.margin, gravity=np.array(p.gravity), **overrides)
    return hand, plan_grasp(request)


@pytest.mark.parametrize(("hand_id", "p"), list(presets()))
def test_the_document_object_is_held_under_its_load_case(hand_id: str, p: GraspPreset) -> None:
    assert p.mu > 0 and p.margin >= 1.0 and np.linalg.norm(p.gravity) == pytest.approx(9.81)
    hand, plan = plan_preset(hand_id, p)
    f = plan.forces
    assert plan.contacts, "closing touches the object"
    assert {c.finger for c in plan.contacts if c.finger} == set(p.fingers), "every finger of the grasp touches"
    if (hand_id, p.name) in EXPECTED_INFEASIBLE:
        assert plan.status == "infeasible" and "torque" in f.causes, plan.reason
        joint = EXPECTED_INFEASIBLE[hand_id, p.name]
        assert joint in f.limiting_joints and joint in plan.reason
        return
    assert plan.status == "feasible", plan.reason
    weight = p.mass * 9.81
    # invariants of the plan, independent of its status flag
    assert f.equilibrium_residual <= 1e-6 * max(1.0, weight)
    assert np.all(f.cone_margin >= -1e-9 * max(1.0, weight)), "every force inside its cone (solver tolerance, N)"
    finite = np.isfinite(f.torque_limit)
    assert np.all(np.abs(f.joint_torque[finite]) <= f.torque_limit[finite] * (1 + 1e-6))
    # a second method: the smallest μ that holds the weight with these normal forces is within the
    # tightened cone μ / λ the plan was made for
    mu_needed = min_friction(plan.contacts, np.maximum(f.normal_force, 0.0), object_weight(p), plan.p_world_ref)
    assert mu_needed <= p.mu / p.margin + 1e-6
    # and the payload is at least the object's own mass
    assert plan.payload is not None and plan.payload.mass >= p.mass * (1 - 1e-6)


def object_weight(p: GraspPreset) -> np.ndarray:
    """The object's weight as a wrench about its own centre (N, N·m)."""
    return np.concatenate([p.mass * np.asarray(p.gravity), np.zeros(3)])


def test_quad4_holds_3kg_on_its_palm_but_not_by_friction_alone() -> None:
    """001 claims the four fingers hold 3 kg by friction (weight along the cylinder axis). With the
    assumed motor limits (which cover 001's STEP torques) our model finds that infeasible while the
    same hand, palm up, holds it — the torque limits, not the friction, decide."""
    hand = get_hand("quad4")
    _, axial = plan_preset("quad4", grasp_preset(hand, "cylinder3kg_friction"))
    assert axial.payload is not None and 0 < axial.payload.mass < 3.0
    _, relaxed = plan_preset(
        "quad4", grasp_preset(hand, "cylinder3kg_friction"), torque_limits=np.full(len(hand.actuated_names), 50.0)
    )
    assert relaxed.status == "feasible", "with strong motors the same contacts hold the cylinder by friction"


GOOD = {
    "name": "ball",
    "object": "sphere",
    "size": [0.03],
    "mass": 0.1,
    "xyz": [0.0, 0.0, 0.13],
    "open_q": {"middle_mcp": -0.5},
    "fingers": ["middle", "left"],
}


def test_a_preset_reads_back_the_values_of_its_table() -> None:
    hand = get_hand("tri8")
    p = read_preset(hand, GOOD | {"mu": 0.4, "gravity": [0, -9.81, 0]})
    assert (p.mu, p.margin, p.gravity) == (0.4, 1.2, (0.0, -9.81, 0.0)), "given mu and gravity, default margin"
    obj = p.grasp_object()
    assert obj.kind == "sphere" and obj.size == (0.03,) and obj.mass == 0.1
    np.testing.assert_allclose(obj.T_world_object[:3, 3], [0.0, 0.0, 0.13])
    q = p.q_open(hand)
    assert q[hand.actuated_names.index("middle_mcp")] == -0.5
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.0, 0.0]
    np.testing.assert_allclose(p.grasp_object(T).T_world_object[:3, 3], [0.1, 0.0, 0.13])


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"object": "torus"}, "'object' must be one of"),
        ({"size": [0.03, 0.1]}, "sphere size must be"),
        ({"size": [-0.03]}, "size"),
        ({"mass": float("nan")}, "'mass' must be 1 finite numbers"),
        ({"xyz": [0, 0]}, "'xyz' must be 3 finite numbers"),
        ({"quat_wxyz": [1, 1, 0, 0]}, "unit norm"),
        ({"open_q": {"nope": 0.1}}, "'nope' is not an actuated joint"),
        ({"fingers": ["pinky"]}, "'fingers' must name fingers of the hand"),
        ({"margin": 0.5}, "margin λ must be >= 1"),
        ({"name": ""}, "'name' must be a non-empty string"),
    ],
)
def test_a_bad_preset_is_refused_naming_the_preset_and_the_field(change: dict, words: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        read_preset(get_hand("tri8"), GOOD | change)
    assert words in err.value.message
    if change.get("name", "x"):
        assert "grasp preset 'ball'" in err.value.message


def test_close_fingers_closes_only_the_named_fingers_and_names_bad_ones() -> None:
    """plan_grasp's own closing with close_fingers gives the pinch that close_until_contact(fingers=...) gives;
    all fingers closing on the long pencil also touch it with the middle, ring and little fingers."""
    hand = get_hand("dhmn5")
    pencil = grasp_preset(hand, "pencil")
    base = GraspRequest(
        hand=hand,
        q=pencil.q_open(hand),
        close=True,
        obj=pencil.grasp_object(),
        quality=False,
        margin=pencil.margin,
        gravity=np.array(pencil.gravity),
    )
    pinch = plan_grasp(replace(base, close_fingers=pencil.fingers))
    _, reference = plan_preset("dhmn5", pencil, quality=False)
    np.testing.assert_allclose(pinch.q, reference.q, atol=1e-12)
    assert {c.finger for c in pinch.contacts} == {"thumb", "index"} and pinch.status == "feasible"
    assert {c.finger for c in plan_grasp(base).contacts} > {"thumb", "index"}
    with pytest.raises(InvalidInputError, match="finger 'pinky' not found; available: thumb"):
        plan_grasp(replace(base, close_fingers=("thumb", "pinky")))
    with pytest.raises(InvalidInputError, match="set close as well"):
        plan_grasp(replace(base, close=False, close_fingers=("thumb",)))
