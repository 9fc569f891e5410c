"""A plan's status never contradicts itself: a hand inside the object is `penetrating`, never feasible
(issue 10, defect 3), and a feasible plan without force closure says so in its warnings (defect 5).

The depths are checked against closed forms: tri8's fingertip is a sphere, and so is the document's
object, so a fingertip inside the object is r + R - |c_tip - c_object| deep.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.core.contact import shape_distances
from app.core.defaults import PENETRATION_TOLERANCE
from app.core.errors import InvalidInputError
from app.core.grasp import Contact, contact_from_normal
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.objects import pose_from
from app.core.plan import STATUSES, GraspRequest, plan_grasp
from app.core.presets import grasp_preset
from tests.plans import preset_request

FINGER_LINK = "middle_distal"
FLEX_JOINT = "middle_ip"  # flexing it past contact pushes the middle fingertip into the sphere


@pytest.fixture(scope="module")
def tri8():
    """tri8 closed on its document sphere (feasible, every gap within [0, band])."""
    hand = get_hand("tri8")
    preset = grasp_preset(hand, "sphere60")
    obj = preset.grasp_object()
    closed = plan_grasp(preset_request(hand, preset, obj=obj))
    assert closed.status == "feasible" and closed.max_penetration == 0.0 and closed.warnings == ()
    return hand, preset, obj, closed


def request_at(tri8, q, obj=None, **overrides) -> GraspRequest:
    hand, preset, default_obj, _ = tri8
    return GraspRequest(
        hand=hand,
        q=q,
        obj=default_obj if obj is None else obj,
        margin=preset.margin,
        gravity=np.array(preset.gravity),
        **overrides,
    )


def flexed(tri8, dq: float) -> np.ndarray:
    hand, _, _, closed = tri8
    q = closed.q.copy()
    q[hand.actuated_names.index(FLEX_JOINT)] += dq
    return q


def fingertip_depth(hand, q, obj) -> float:
    """r + R - |c_tip - c_object|: how deep the middle fingertip sphere is inside the spherical object (m)."""
    kin = kinematics(hand, q)
    tip = next(s for s in hand.collisions if s.link == FINGER_LINK and s.kind == "sphere")
    c_tip = (kin.pose(FINGER_LINK) @ tip.T_link_shape)[:3, 3]
    return tip.geometry.radius + obj.size[0] - float(np.linalg.norm(c_tip - obj.com_world))


@pytest.mark.parametrize("fast", [False, True], ids=["full", "fast path"])
def test_a_finger_flexed_through_the_sphere_is_penetrating_by_its_fingertip_depth(tri8, fast) -> None:
    """Today's code called this feasible with force closure: 4.6 mm of fingertip inside the sphere."""
    hand, _, obj, _ = tri8
    q = flexed(tri8, 0.2)
    depth = fingertip_depth(hand, q, obj)
    assert depth > 4e-3, "the reference geometry: the fingertip is well inside"
    options = dict(quality=False, diagnose=False) if fast else {}
    plan = plan_grasp(request_at(tri8, q, **options))
    assert plan.status == "penetrating" and plan.status in STATUSES
    assert plan.max_penetration == pytest.approx(depth, abs=1e-6)
    assert [d.link for d in plan.penetrations] == [FINGER_LINK]
    assert plan.reason == (
        f"link '{FINGER_LINK}' is {depth * 1e3:.1f} mm inside the object "
        f"(tolerance {PENETRATION_TOLERANCE * 1e3:.1f} mm)"
    )
    deepest = plan.penetrations[0].p_world
    assert np.linalg.norm(deepest - obj.com_world) == pytest.approx(obj.size[0] - depth, abs=1e-6), (
        "the marked point is the fingertip's point deepest inside the sphere"
    )
    assert plan.forces is not None, "forces are still solved, for display"
    assert plan.closure is None and plan.epsilon is None and plan.payload is None, "no quality claimed"


def test_within_the_tolerance_the_plan_is_feasible_again_with_a_warning(tri8) -> None:
    hand, _, obj, _ = tri8
    q = flexed(tri8, 0.03)
    depth = fingertip_depth(hand, q, obj)
    assert 1e-4 < depth < PENETRATION_TOLERANCE
    plan = plan_grasp(request_at(tri8, q))
    assert plan.status == "feasible" and plan.reason == ""
    assert plan.max_penetration == pytest.approx(depth, abs=1e-6) and plan.penetrations == ()
    assert plan.closure is not None and plan.closure.closed
    assert plan.warnings == (
        f"link '{FINGER_LINK}' is {depth * 1e3:.2f} mm inside the object "
        f"(within the {PENETRATION_TOLERANCE * 1e3:.1f} mm tolerance)",
    )


def test_the_tolerance_is_set_per_request(tri8) -> None:
    hand, _, obj, _ = tri8
    q = flexed(tri8, 0.2)
    depth = fingertip_depth(hand, q, obj)
    loose = plan_grasp(request_at(tri8, q, penetration_tolerance=depth + 1e-4))
    tight = plan_grasp(request_at(tri8, q, penetration_tolerance=depth - 1e-4))
    assert loose.status == "feasible" and tight.status == "penetrating"
    assert loose.max_penetration == tight.max_penetration == pytest.approx(depth, abs=1e-6)


def test_the_object_moved_into_a_finger_is_penetrating(tri8) -> None:
    """The sphere pushed 5 mm towards the middle finger: today 'infeasible: friction', really penetrating."""
    hand, preset, obj, closed = tri8
    c = next(c for c in closed.contacts if c.link == FINGER_LINK)
    moved = obj.with_pose(pose_from(np.asarray(preset.position) - 0.005 * c.normal, preset.wxyz))
    plan = plan_grasp(request_at(tri8, closed.q, obj=moved))
    kin = kinematics(hand, closed.q)
    by_link: dict[str, float] = {}
    for d in shape_distances(kin, moved):  # coal's signed distances, shape by shape, as the reference
        by_link[d.shape.link] = min(by_link.get(d.shape.link, np.inf), d.distance)
    deepest_link = min(by_link, key=by_link.__getitem__)
    assert plan.status == "penetrating" and deepest_link == FINGER_LINK
    assert plan.max_penetration == pytest.approx(-by_link[FINGER_LINK], abs=1e-4)
    assert plan.max_penetration == pytest.approx(fingertip_depth(hand, closed.q, moved), abs=1e-4)
    assert f"link '{FINGER_LINK}' is {plan.max_penetration * 1e3:.1f} mm inside" in plan.reason
    too_deep = sorted(link for link, d in by_link.items() if -d > PENETRATION_TOLERANCE)
    assert sorted(d.link for d in plan.penetrations) == too_deep


def test_several_penetrating_links_name_the_deepest_and_count_the_others(tri8) -> None:
    """All three fingertips flexed 0.2 rad into the sphere: the reason names the deepest, counts the others."""
    hand, preset, obj, closed = tri8
    q = closed.q.copy()
    for joint in ("left_ip", "middle_ip", "right_ip"):
        q[hand.actuated_names.index(joint)] += 0.2
    plan = plan_grasp(request_at(tri8, q))
    depths = [d.depth for d in plan.penetrations]
    assert plan.status == "penetrating" and len(depths) == 3 and depths == sorted(depths, reverse=True)
    assert f"link '{plan.penetrations[0].link}'" in plan.reason and "and 2 other links deeper" in plan.reason


def test_explicit_contacts_have_no_depth_and_never_penetrate() -> None:
    """Document 000's three contacts, one given with a negative gap: no geometry, so no penetration."""
    contacts = []
    for k, deg in enumerate((30.0, 150.0, 270.0)):
        a = math.radians(deg)
        p = np.array([0.03 * math.cos(a), 0.03 * math.sin(a), 0.0])
        c = contact_from_normal(p, -p / 0.03)
        contacts.append(Contact(c.p_world, c.R_world_contact, gap=-0.01) if k == 0 else c)
    plan = plan_grasp(
        GraspRequest(
            contacts=tuple(contacts),
            object_center=np.zeros(3),
            mu=0.3,
            margin=1.2,
            gravity=np.zeros(3),
            external_wrench=np.array([0.15, 0.173, 0.3, 0, 0, 0]),
        )
    )
    assert plan.status != "penetrating" and plan.max_penetration == 0.0 and plan.penetrations == ()


@pytest.mark.parametrize("tolerance", [-1e-3, math.nan, math.inf])
def test_a_bad_tolerance_is_refused(tri8, tolerance) -> None:
    with pytest.raises(InvalidInputError) as err:
        plan_grasp(request_at(tri8, tri8[3].q, penetration_tolerance=tolerance))
    assert err.value.field == "penetration_tolerance" and "finite distance >= 0" in err.value.message


def test_a_feasible_plan_without_force_closure_warns_that_it_holds_this_load_only() -> None:
    """Two opposed point contacts on a sphere, no load: forces exist (zero), but nothing resists a
    torque about the line through them, so there is no force closure (ε = 0)."""
    contacts = (contact_from_normal([0.03, 0, 0], [-1, 0, 0]), contact_from_normal([-0.03, 0, 0], [1, 0, 0]))
    plan = plan_grasp(GraspRequest(contacts=contacts, object_center=np.zeros(3), mu=0.5, gravity=np.zeros(3)))
    assert plan.status == "feasible"
    assert plan.closure is not None and not plan.closure.closed and plan.epsilon.value == 0.0
    assert plan.warnings == ("holds this load only: no force closure (ε = 0)",)
    with_closure = plan_grasp(
        GraspRequest(
            contacts=contacts
            + (contact_from_normal([0, 0.03, 0], [0, -1, 0]), contact_from_normal([0, -0.03, 0], [0, 1, 0])),
            object_center=np.zeros(3),
            mu=0.5,
            gravity=np.zeros(3),
        )
    )
    assert with_closure.status == "feasible" and with_closure.closure.closed and with_closure.warnings == ()
