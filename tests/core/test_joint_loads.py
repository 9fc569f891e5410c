"""Joint reactions and pin stresses (`app.core.joint_loads`; document 001's strength check, `001_a67787d8d38f55fc.txt`).

References independent of Pinocchio's RNEA: a free-body sum over the links beyond each joint (contact forces and
the links' weight at their centres of mass from the URDF), the plan's own motor torques J_hᵀ f + g(q), and pin
stresses worked by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.core.errors import InvalidInputError
from app.core.grasp import contact_from_normal
from app.core.hand import load_hand
from app.core.joint_loads import LY12, Material, Pin, joint_loads, pin_stress, plan_joint_loads
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.plan import GraspRequest, plan_grasp
from app.core.presets import grasp_preset
from app.core.rotations import matrices_from_wxyz
from tests.core.urdf_builders import planar_finger
from tests.plans import preset_request

LENGTHS, MASSES = (0.05, 0.03, 0.02), (0.03, 0.02, 0.01)


@pytest.fixture(scope="module")
def chain():
    return load_hand(planar_finger(LENGTHS, MASSES))


def pose(rng) -> np.ndarray:
    q = rng.normal(size=4)
    T = np.eye(4)
    T[:3, :3] = matrices_from_wxyz((q / np.linalg.norm(q))[None])[0]
    T[:3, 3] = rng.normal(scale=0.1, size=3)
    return T


def test_reactions_equal_the_free_body_sums_beyond_each_joint(chain):
    rng = np.random.default_rng(16)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, size=3)
        T = pose(rng)
        g = rng.normal(scale=9.81, size=3)
        kin = kinematics(chain, q)
        world = [T @ kin.pose(f"l{i}") for i in range(3)]  # link frame = its joint frame (URDF)
        contacts, forces, torsion, owner = [], [], [], []
        for i in (0, 1, 2, 2):  # two contacts on the last link
            p_link = np.array([rng.uniform(0, LENGTHS[i]), rng.uniform(-0.005, 0.005), rng.uniform(-0.005, 0.005)])
            p = world[i][:3, :3] @ p_link + world[i][:3, 3]
            contacts.append(contact_from_normal(p, rng.normal(size=3), link=f"l{i}"))
            forces.append(rng.normal(scale=5.0, size=3))
            torsion.append(rng.normal(scale=0.01))
            owner.append(i)
        forces_a, torsion_a = np.array(forces), np.array(torsion)
        loads = joint_loads(chain, q, contacts, forces_a, torsion=torsion_a, T_world_hand=T, gravity=g)
        assert [x.joint for x in loads] == ["j0", "j1", "j2"]
        for j, load in enumerate(loads):
            o = world[j][:3, 3]
            F = np.zeros(3)
            M = np.zeros(3)
            for c, f, t, i in zip(contacts, forces_a, torsion_a, owner, strict=True):
                if i >= j:  # the object pushes the hand with −f (and −t n); the parent balances it
                    F += f
                    M += np.cross(c.p_world - o, f) + t * c.normal
            for k in range(j, 3):
                com = world[k][:3, :3] @ np.array([LENGTHS[k] / 2, 0, 0]) + world[k][:3, 3]
                F -= MASSES[k] * g
                M -= np.cross(com - o, MASSES[k] * g)
            assert np.allclose(load.force_world, F, atol=1e-12)
            assert np.allclose(load.moment_world, M, atol=1e-12)
            # the split along the joint axis (z of the joint frame, world axes via the link pose)
            axis = world[j][:3, :3] @ np.array([0.0, 0.0, 1.0])
            assert load.drive_torque == pytest.approx(axis @ M, abs=1e-12)
            assert load.axial_force == pytest.approx(axis @ F, abs=1e-12)
            assert load.radial_force == pytest.approx(np.linalg.norm(np.cross(axis, F)), abs=1e-12)
            assert load.bending_moment == pytest.approx(np.linalg.norm(np.cross(axis, M)), abs=1e-12)


def test_drive_torques_equal_the_plans_motor_torques_with_hand_gravity():
    hand = get_hand("quad4")
    request = preset_request(hand, grasp_preset(hand, "cylinder3kg"), hand_gravity=True)
    plan = plan_grasp(request)
    assert plan.forces is not None and np.all(np.isfinite(plan.forces.f_world))
    loads = plan_joint_loads(plan, request).loads
    tau = np.array([x.drive_torque for x in loads])  # joint order = the model's = hand.joints
    assert [x.joint for x in loads] == list(hand.joint_names)
    assert np.allclose(hand.S.T @ tau, plan.forces.joint_torque, atol=1e-9)  # J_hᵀ f + g(q), the plan's


def test_pin_stresses_worked_by_hand(chain):
    """One link, no gravity: 10 N at the rod's end (5 cm out along x, joint axis z), pin 3 × 8 mm of LY12."""
    q = np.zeros(3)
    tip = np.array([LENGTHS[0], 0.0, 0.0])
    pin = Pin(0.003, 0.008)
    across = joint_loads(chain, q, [contact_from_normal(tip, [0, 1, 0], link="l0")], np.array([[0, 10.0, 0]]), pin_=pin)
    x = across[0]  # across the axis: radial 10 N, drive 0.5 N·m, no bending
    assert (x.radial_force, x.axial_force, x.drive_torque, x.bending_moment) == pytest.approx((10, 0, 0.5, 0))
    assert x.pin is not None
    assert x.pin.shear == pytest.approx(707_355.3, rel=1e-6)  # 10 / (2 π 1.5² mm²)
    assert x.pin.shear_equivalent == pytest.approx(1_225_175.0, rel=1e-6)  # √3 τ
    assert x.pin.bearing == pytest.approx(416_666.7, rel=1e-6)  # 10 / (3 × 8 mm²)
    assert x.pin.allowable == pytest.approx(173.333e6, rel=1e-5)  # 001: 260 MPa / 1.5
    assert x.pin.utilisation == pytest.approx(1_225_175.0 / 173.333e6, rel=1e-5)
    assert across[1].radial_force == 0.0 and across[1].pin is not None and across[1].pin.utilisation == 0.0

    along = joint_loads(chain, q, [contact_from_normal(tip, [0, 0, 1], link="l0")], np.array([[0, 0, 10.0]]), pin_=pin)
    y = along[0]  # along the axis: axial 10 N, bending 0.5 N·m carried by the pin as a couple
    assert (y.radial_force, y.axial_force, y.drive_torque, y.bending_moment) == pytest.approx((0, 10, 0, 0.5))
    assert y.pin is not None and y.pin.shear == 0.0
    assert y.pin.bearing == pytest.approx(15.625e6, rel=1e-9)  # 6 × 0.5 N·m / (3 mm × 8² mm²)

    single = pin_stress(10.0, 0.0, Pin(0.003, 0.008, shear_planes=1))
    assert single.shear == pytest.approx(2 * x.pin.shear, rel=1e-12)  # single shear: one section carries it all
    steel = pin_stress(10.0, 0.0, Pin(0.003, 0.008, material=Material("steel", 355e6, 2.0)))
    assert steel.allowable == pytest.approx(177.5e6)


def test_001_load_case_on_the_quad4_thumb():
    """001's FEA load (21 N on the proximal, 30 N on the medial phalanx of the thumb; the README's comparison with
    its von Mises 4.86 MPa): flexing forces at the phalanges' middles, at quad4's closed 3 kg power grasp pose."""
    hand = get_hand("quad4")
    request = preset_request(hand, grasp_preset(hand, "cylinder3kg"))
    q = plan_grasp(request).q
    kin = kinematics(hand, q)
    contacts, forces = [], []
    for link, joint, x, f in (
        ("thumb_proximal", "thumb_mcp", 0.0225, 21.0),
        ("thumb_medial", "thumb_pip", 0.0175, 30.0),
    ):
        T = kin.pose(link)
        p = T[:3, :3] @ np.array([x, 0, 0]) + T[:3, 3]
        v = kin.point_jacobian(link, p)[:, hand.actuated_names.index(joint)]  # the way the phalanx flexes
        contacts.append(contact_from_normal(p, v, link=link))
        forces.append(f * v / np.linalg.norm(v))
    loads = {x.joint: x for x in joint_loads(hand, q, contacts, np.array(forces), pin_=Pin(0.003, 0.008))}
    mcp = loads["thumb_mcp"]
    assert mcp.radial_force == pytest.approx(51.0, abs=1e-9)  # both forces beyond it, parallel (θ_pip = 0)
    assert mcp.pin is not None
    assert mcp.pin.shear_equivalent == pytest.approx(math.sqrt(3) * 51.0 / (2 * math.pi * 0.0015**2), rel=1e-9)
    assert mcp.pin.shear_equivalent / 1e6 == pytest.approx(6.25, abs=0.01)  # vs 001's 4.86 MPa (README)
    assert loads["thumb_pip"].radial_force == pytest.approx(30.0, abs=1e-9)
    abd = loads["thumb_abd"].pin  # the flexion moment crosses the abduction axis: a bending couple on its pin
    assert abd is not None and abd.bearing / 1e6 == pytest.approx(73.7, abs=0.1)
    assert abd.utilisation == pytest.approx(0.42, abs=0.005)
    assert loads["thumb_abd"].bending_moment == pytest.approx(2.35, abs=0.005)
    assert mcp.drive_torque == pytest.approx(2.35, abs=0.005)
    assert mcp.drive_torque > (hand.joint("thumb_mcp").effort_limit or 0.0)  # quad4's assumed 1 N·m
    assert max(x.pin.utilisation for n, x in loads.items() if n != "thumb_abd" and x.pin) < 0.04
    # the README's diameter at which the formula gives 001's 4.86 MPa (double and single shear)
    for planes, d in ((2, 3.40e-3), (1, 4.81e-3)):
        vm = pin_stress(mcp.radial_force, 0.0, Pin(d, 0.008, shear_planes=planes)).shear_equivalent
        assert vm / 1e6 == pytest.approx(4.86, abs=0.01)


def test_quad4_power_grasp_the_palm_carries_the_weight():
    """quad4's 3 kg power grasp (palm up, the README's first case): the least-force split leaves the pins nearly
    unloaded; what they carry is little more than the links' own weight."""
    hand = get_hand("quad4")
    request = preset_request(hand, grasp_preset(hand, "cylinder3kg"))
    plan = plan_grasp(request)
    assert plan.status == "feasible" and plan.forces is not None
    fingers = [fn for c, fn in zip(plan.contacts, plan.forces.normal_force, strict=True) if c.link != "palm"]
    assert max(fingers) <= 0.1
    loads = plan_joint_loads(plan, request, Pin(0.003, 0.008)).loads
    worst = max(loads, key=lambda x: x.radial_force)
    assert worst.joint == "thumb_abd" and worst.radial_force == pytest.approx(0.9, abs=0.05)
    assert worst.pin is not None and worst.pin.shear_equivalent / 1e6 == pytest.approx(0.11, abs=0.01)
    weight = sum(hand.masses.values()) * 9.81
    assert worst.radial_force < weight + sum(fingers)


def test_contacts_off_the_joints_and_bad_pins():
    hand = get_hand("quad4")
    on_palm = contact_from_normal([0.03, 0.0, 0.05], [1, 0, 0], link="palm")
    loads = joint_loads(hand, hand.q_neutral, [on_palm], np.array([[100.0, 0, 0]]))
    assert all(np.all(x.force == 0) and np.all(x.moment == 0) for x in loads)  # the palm is the base: no joint
    explicit = GraspRequest(
        hand=hand, contacts=(contact_from_normal([0, 0, 0.1], [0, 0, 1]), contact_from_normal([0, 0, 0.2], [0, 0, -1]))
    )
    report = plan_joint_loads(plan_grasp(explicit), explicit)
    assert any("2 contact(s) name no hand link" in w for w in report.warnings)
    with pytest.raises(InvalidInputError, match="pin_diameter") as info:
        Pin(0.0, 0.008)
    assert info.value.field == "pin_diameter"
    with pytest.raises(InvalidInputError, match="shear_planes"):
        Pin(0.003, 0.008, shear_planes=3)
    with pytest.raises(InvalidInputError, match="safety factor"):
        Material("x", 1e8, 0.5)
    assert LY12.allowable == pytest.approx(260e6 / 1.5)
    with pytest.raises(InvalidInputError, match="finite contact forces"):
        joint_loads(hand, hand.q_neutral, [on_palm], np.array([[np.nan, 0, 0]]))
