"""The one pipeline on real hands: close on the document's object, forces, torques, quality.

Every number is checked against an independent recomputation: equilibrium G f + w = 0, joint torques
recomputed from the kinematics (tau = sum_i J_i^T R_i f_i), cones, limits, and relaxations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.core.defaults import CONTACT_BAND
from app.core.errors import InvalidInputError
from app.core.gfo import object_wrench
from app.core.grasp import contact_from_normal, grasp_matrix
from app.core.kinematics import kinematics
from app.core.library import get_hand, list_hands
from app.core.objects import pose_from, primitive
from app.core.plan import GraspRequest, plan_grasp

POWER_PRESETS = [
    (e.id, gp["name"])
    for e in list_hands()
    for gp in e.metadata.get("grasp_presets", [])
    if gp.get("mode", "power") == "power"
]


def preset_request(hand_id: str, name: str, **overrides) -> GraspRequest:
    entry = next(e for e in list_hands() if e.id == hand_id)
    gp = next(g for g in entry.metadata["grasp_presets"] if g["name"] == name)
    hand = get_hand(hand_id)
    obj = primitive(
        gp["object"],
        tuple(gp["size"]),
        mass=gp["mass"],
        mu=gp.get("mu", 0.5),
        pose=pose_from(gp["xyz"], gp["quat_wxyz"]),
    )
    return GraspRequest(hand=hand, q=hand.q_from_names(gp.get("open_q", {})), close=True, obj=obj, **overrides)


def recomputed_torques(plan, hand) -> np.ndarray:
    kin = kinematics(hand, plan.q)
    tau = np.zeros(hand.n_act)
    for c, f in zip(plan.contacts, plan.forces.f_contact, strict=True):
        tau += kin.point_jacobian(c.link, c.p_world).T @ (c.R_world_contact @ f[:3])
    return tau


@pytest.mark.parametrize(("hand_id", "name"), POWER_PRESETS)
def test_closing_on_the_documents_object_gives_a_checked_plan(hand_id, name):
    request = preset_request(hand_id, name)
    plan = plan_grasp(request)
    hand = request.hand
    assert len(plan.contacts) >= 3, "closing the hand must touch the object with several phalanges"
    assert min(c.gap for c in plan.contacts) >= -1e-9 and max(c.gap for c in plan.contacts) <= CONTACT_BAND
    f = plan.forces
    G = grasp_matrix(plan.contacts, plan.p_world_ref)
    w = object_wrench(request.obj.mass, request.obj.com_world, plan.p_world_ref, request.gravity)
    if plan.status == "feasible":
        assert np.linalg.norm(G @ f.f_contact.reshape(-1) + w) < 1e-6
        assert f.cone_margin.min() >= -1e-7
        limited = np.isfinite(f.torque_limit)
        assert np.all(np.abs(f.joint_torque[limited]) <= f.torque_limit[limited] * (1 + 1e-6) + 1e-9)
        assert plan.closure.closed == (plan.epsilon.value > 0)
    else:
        assert plan.reason  # an infeasible plan says why
    # the motors' torques through the transmission, the springs and any stop reactions balance J^T f on every
    # coordinate (linear hands: the motor torques are J^T f itself)
    transmission = hand.transmission
    reactions = np.zeros(hand.n_act)
    reactions[[hand.actuated_names.index(n) for n in f.passive_names]] = f.passive_reaction
    balance = transmission.coordinate_torques(plan.q, f.joint_torque) + reactions
    assert np.allclose(recomputed_torques(plan, hand), balance, atol=1e-9)
    if plan.status == "feasible":  # off its stops, a passive joint is balanced by its spring and linkage alone
        _, _, stops, _ = transmission.statics(plan.q)
        assert np.all(np.abs(f.passive_reaction[stops == 0]) < 1e-9)
    world = np.einsum("mij,mj->mi", np.stack([c.R_world_contact for c in plan.contacts]), f.f_contact[:, :3])
    assert np.allclose(world, f.f_world, atol=1e-12)


def test_quad4_holds_or_names_the_limiting_joint_for_the_3kg_cylinder():
    """Document 001's design case. If the torque limits cannot hold 3 kg, relaxing them must make it feasible,
    and each named joint must really need more than its limit."""
    plan = plan_grasp(preset_request("quad4", "cylinder3kg"))
    if plan.status == "infeasible" and "torque" in plan.forces.causes:
        relaxed = plan_grasp(
            preset_request("quad4", "cylinder3kg", torque_limits=np.full(get_hand("quad4").n_act, np.inf))
        )
        assert relaxed.status == "feasible"
        names = get_hand("quad4").actuated_names
        for joint in plan.forces.limiting_joints:
            i = names.index(joint)
            assert abs(relaxed.forces.joint_torque[i]) > plan.forces.torque_limit[i] * (1 - 1e-6)
    else:
        assert plan.status == "feasible"


def document_000_contacts():
    out = []
    for deg in (30.0, 150.0, 270.0):
        p = 0.03 * np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg)), 0.0])
        out.append(contact_from_normal(p, -p / np.linalg.norm(p), tangent_hint=[0.0, 0.0, 1.0]))
    return tuple(out)


@pytest.mark.parametrize("method", ["iterative", "socp"])
def test_document_000_example_through_the_pipeline(method):
    F0 = np.array([0.15, 0.173, 0.3, 0.0, 0.0, 0.0])
    plan = plan_grasp(
        GraspRequest(
            contacts=document_000_contacts(), mu=0.3, margin=1.2, gravity=np.zeros(3), external_wrench=F0, method=method
        )
    )
    assert plan.status == "feasible"
    G = grasp_matrix(plan.contacts, np.zeros(3))
    assert np.linalg.norm(G @ plan.forces.f_contact.reshape(-1) + F0) < (1e-9 if method == "iterative" else 1e-6)
    assert plan.forces.cone_margin.min() >= (-1e-12 if method == "iterative" else -1e-7)
    assert plan.closure.closed and plan.epsilon.value > 0
    assert plan.payload is None  # no gravity: no weight to carry


def test_explicit_contacts_on_hand_links_get_torque_limits():
    request = preset_request("tri8", "sphere60")
    closed = plan_grasp(request)
    tiny = np.full(request.hand.n_act, 1e-4)  # N·m: far too weak
    plan = plan_grasp(
        GraspRequest(
            hand=request.hand,
            q=closed.q,
            contacts=closed.contacts,
            obj=None,
            mass=request.obj.mass,
            object_center=request.obj.com_world,
            torque_limits=tiny,
        )
    )
    assert plan.status == "infeasible" and "torque" in plan.forces.causes


def test_no_contact_is_a_normal_infeasible_plan():
    hand = get_hand("tri8")
    far = primitive("sphere", (0.03,), mass=0.05, pose=pose_from((0.0, 0.0, 1.0)))
    plan = plan_grasp(GraspRequest(hand=hand, obj=far))
    assert plan.status == "infeasible" and "no contacts" in plan.reason and plan.forces is None


@pytest.mark.parametrize(
    ("kwargs", "field"), [({"method": "newton"}, "method"), ({"margin": 0.5}, "margin"), ({}, "object")]
)
def test_bad_requests_name_the_field(kwargs, field):
    with pytest.raises(InvalidInputError) as info:
        plan_grasp(
            GraspRequest(hand=get_hand("tri8"), **kwargs)
            if field == "object"
            else GraspRequest(contacts=document_000_contacts(), **kwargs)
        )
    assert info.value.field == field


def test_without_diagnosis_the_plan_has_the_same_status_and_skips_the_cause():
    request = preset_request("tri8", "sphere60")
    closed = plan_grasp(request)
    common = dict(
        hand=request.hand,
        q=closed.q,
        contacts=closed.contacts,
        mass=request.obj.mass,
        object_center=request.obj.com_world,
        quality=False,
    )
    for limits, status in ((np.full(request.hand.n_act, 1e-4), "infeasible"), (None, "feasible")):
        diagnosed = plan_grasp(GraspRequest(torque_limits=limits, **common))
        quick = plan_grasp(GraspRequest(torque_limits=limits, diagnose=False, **common))
        assert quick.status == diagnosed.status == status
        if status == "infeasible":
            assert "torque" in diagnosed.forces.causes
            assert quick.forces.causes == () and "not diagnosed" in quick.reason
        else:
            np.testing.assert_array_equal(quick.forces.f_contact, diagnosed.forces.f_contact)


@pytest.mark.parametrize(("hand_id", "name"), [("dhmn5", "bottle"), ("tri9", "cylinder_envelope")])
def test_contacts_closure_and_epsilon_given_by_the_caller_give_the_same_plan(hand_id, name):
    """`detected` and `wrench_quality` (what the grasp search has just computed) are taken as given: with the
    values the plan itself computes, the plan is the same to the last bit; without contacts to go with them, or
    with closing, the request is refused naming the field."""
    import dataclasses

    from app.core import defaults
    from app.core.quality import closure_from_epsilon, epsilon_of_wrenches, primitive_wrenches, wrench_rank

    request = preset_request(hand_id, name)
    closed = plan_grasp(request)
    own = plan_grasp(dataclasses.replace(request, q=closed.q, close=False))
    obj = request.obj
    W, length = primitive_wrenches(
        own.contacts,
        defaults.mu_for(request.mu, obj.mu),
        obj.com_world,
        length=obj.characteristic_length,
        R_world_ref=obj.T_world_object[:3, :3],
    )
    rank = wrench_rank(W)
    eps = epsilon_of_wrenches(W, length, rank=rank)
    assert eps.value == own.epsilon.value, "the test's wrenches are the plan's"
    given = dataclasses.replace(
        request,
        q=closed.q,
        close=False,
        detected=own.contacts,
        wrench_quality=(closure_from_epsilon(eps, rank), eps),
    )
    plan = plan_grasp(given)
    assert plan.status == own.status and plan.reason == own.reason and plan.warnings == own.warnings
    np.testing.assert_array_equal(plan.forces.f_contact, own.forces.f_contact)
    assert plan.epsilon.value == own.epsilon.value and plan.closure.closed == own.closure.closed
    np.testing.assert_equal(plan.payload.mass, own.payload.mass)
    marked = dataclasses.replace(eps, value=123.0)  # taken as given, not recomputed: the plan reports it
    assert plan_grasp(dataclasses.replace(given, wrench_quality=(given.wrench_quality[0], marked))).epsilon.value == 123
    fewer = own.contacts[:-1]  # and the given contacts are the plan's, not detected again
    assert len(plan_grasp(dataclasses.replace(given, detected=fewer, wrench_quality=None)).contacts) == len(fewer)
    for bad, field in (({"close": True}, "detected"), ({"detected": None}, "wrench_quality")):
        with pytest.raises(InvalidInputError) as info:
            plan_grasp(dataclasses.replace(given, **bad))
        assert info.value.field == field
