"""Document 000's iterative method on every library hand's document grasp, against the SOCP.

Each hand.toml grasp preset is closed with `close=True` through `plan_grasp` and planned with method
"iterative". Its answer is checked on invariants recomputed here (equilibrium |G f + w|, the cones
tightened by the preset's margin), and compared with the second method: the SOCP on the same contacts
without torque limits. The iterative method only scales one direction, the null-space projection of equal
normal weights; where that direction leaves some tightened cone, no scaling can succeed although other
internal forces (the SOCP's) exist — then the plan must say so, naming the contacts.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.core.errors import InvalidInputError
from app.core.gfo import object_wrench
from app.core.grasp import grasp_matrix
from app.core.library import get_hand, list_hands
from app.core.plan import GraspRequest, plan_grasp
from app.core.presets import GraspPreset, grasp_preset, grasp_presets


def document_grasps():
    for entry in list_hands():
        for p in grasp_presets(get_hand(entry.id)):
            yield pytest.param(entry.id, p, id=f"{entry.id}-{p.name}")


def iterative_plan(hand_id: str, p: GraspPreset):
    hand = get_hand(hand_id)
    request = GraspRequest(
        hand=hand,
        q=p.q_open(hand),
        close=True,
        close_fingers=p.fingers,
        obj=p.grasp_object(),
        mu=p.mu,
        margin=p.margin,
        gravity=np.array(p.gravity),
        method="iterative",
        quality=False,
    )
    return request, plan_grasp(request)


def equilibrium_residual(plan, request) -> float:
    G = grasp_matrix(plan.contacts, plan.p_world_ref)
    w = object_wrench(request.obj.mass, request.obj.com_world, plan.p_world_ref, request.gravity)
    return float(np.linalg.norm(G @ plan.forces.f_contact.reshape(-1) + w))


def tightened_margins(f_contact: np.ndarray, mu: float, margin: float) -> np.ndarray:
    """N, (mu / lambda) f_n - |f_t| per contact, recomputed from the forces."""
    return mu / margin * f_contact[:, 2] - np.hypot(f_contact[:, 0], f_contact[:, 1])


def scaled_direction(contacts, ref) -> np.ndarray:
    """(m, 3) the internal forces the method scales: equal normal weights projected onto G's null space,
    with the null space from an SVD basis (not the pseudo-inverse the method uses)."""
    G = grasp_matrix(contacts, ref)
    _, sv, Vt = np.linalg.svd(G)
    basis = Vt[int(np.sum(sv > 1e-10 * sv[0])) :].T  # (3m, 3m - rank)
    weights = np.zeros(G.shape[1])
    weights[2::3] = 1.0
    return (basis @ (basis.T @ weights)).reshape(-1, 3)


def socp_without_torque_limits(plan, request, p: GraspPreset):
    """The same contacts, load and cones, planned by the SOCP with no hand (hence no torque limits)."""
    free = GraspRequest(
        contacts=plan.contacts,
        mass=request.obj.mass,
        object_center=request.obj.com_world,
        mu=p.mu,
        margin=p.margin,
        gravity=request.gravity,
        method="socp",
        quality=False,
    )
    return plan_grasp(free)


def test_tri8_document_sphere_is_solved_by_the_iterative_method():
    p = grasp_preset(get_hand("tri8"), "sphere60")
    request, plan = iterative_plan("tri8", p)
    assert len(plan.contacts) >= 3
    assert plan.status == "feasible", plan.reason
    assert plan.forces.method == "iterative" and plan.forces.iterations <= 3
    assert equilibrium_residual(plan, request) < 1e-9
    f = plan.forces.f_contact
    assert np.all(f[:, 2] > 0) and np.all(tightened_margins(f, p.mu, p.margin) >= 0)


@pytest.mark.parametrize(("hand_id", "p"), list(document_grasps()))
def test_every_document_grasp_is_solved_or_the_iterative_method_says_why_not(hand_id: str, p: GraspPreset):
    hand = get_hand(hand_id)
    if hand.transmission.passive:  # document 000's method has no passive-joint rows: refused, naming them
        with pytest.raises(InvalidInputError, match="passive-joint") as err:
            iterative_plan(hand_id, p)
        assert all(name in err.value.message for name in hand.transmission.passive_names())
        return
    request, plan = iterative_plan(hand_id, p)
    assert plan.contacts, "closing touches the object"
    free = socp_without_torque_limits(plan, request, p)
    f = plan.forces.f_contact
    if plan.status == "feasible":
        assert equilibrium_residual(plan, request) < 1e-9
        assert np.all(f[:, 2] >= 0) and np.all(tightened_margins(f, p.mu, p.margin) >= 0)
        assert free.status == "feasible"  # the SOCP searches a superset of the iterative method's forces
        return
    assert plan.reason and plan.forces.causes
    if plan.forces.causes != ("friction",):  # the forces met the cones; a hand limit failed
        assert set(plan.forces.causes) <= {"torque", "force_cap"}
        assert np.all(tightened_margins(f, p.mu, p.margin) >= 0)
        return
    # friction: the direction the method scales leaves a tightened cone at the contacts it names, so large
    # alphas cannot succeed; the SOCP, free to choose other internal forces, holds the same load
    d = scaled_direction(plan.contacts, plan.p_world_ref)
    outside = np.minimum(tightened_margins(d, p.mu, p.margin), d[:, 2]) < 0
    assert outside.any()
    assert "document 000's iterative method cannot reach" in plan.reason
    named = plan.reason.split("contact(s) ")[1].split(" further")[0].split(", ")
    assert set(named) <= {str(i) for i in np.flatnonzero(outside)}
    assert free.status == "feasible", free.reason
