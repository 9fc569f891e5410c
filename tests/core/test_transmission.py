"""The hand's transmission (app/core/hand/transmission.py) and what rests on it: linkage3's four-bar fingers
(document 003, `003_c04659a870a4ef1f.txt`), their grasp forces and their underactuated closing.

References independent of the code under test: finite differences of the loop closure (velocity map), the
virtual-work balance computed with `app.core.linkage`'s own transmission matrix and Pinocchio's contact
Jacobians, `app.core.linkage.statics` (planar, closed form) for the phalanx forces, the contact gaps recomputed
by coal, and for linear hands the identity (one motor per coordinate, today's numbers).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from app.core.contact import CLOSE_STEP, _scene, detect_contacts
from app.core.defaults import CONTACT_BAND
from app.core.enveloping import close_linkage_finger
from app.core.errors import UrdfError
from app.core.hand import load_hand
from app.core.kinematics import kinematics
from app.core.library import get_hand, list_hands, read_metadata
from app.core.linkage import finger as linkage
from app.core.linkage import statics as linkage_statics
from app.core.plan import plan_grasp
from app.core.presets import grasp_preset
from tests.plans import preset_request

HANDS_DIR = Path(__file__).resolve().parents[2] / "hands"
FINGERS = ("thumb", "left", "right")


@pytest.fixture(scope="module")
def hand():
    return get_hand("linkage3")


def random_q(hand, rng) -> np.ndarray:
    return rng.uniform(hand.lower, hand.upper)


@pytest.mark.parametrize("hand_id", [e.id for e in list_hands() if e.id != "linkage3"])
def test_linear_hands_have_one_motor_per_coordinate(hand_id):
    """A hand without [[linkages]]: θ = q, A = I, no springs, and the force terms are today's arrays."""
    h = get_hand(hand_id)
    t = h.transmission
    assert t.kind == "linear" and t.motors == h.actuated_names and not t.passive
    q = random_q(h, np.random.default_rng(1))
    assert np.array_equal(t.motor_angles(q), q)
    assert np.array_equal(t.motor_jacobian(q), np.eye(h.n_act))
    assert not t.spring_torques(q).any()
    assert np.array_equal(t.joints(q), h.S @ q + h.offset)
    J = np.random.default_rng(2).normal(size=(9, h.n_act))
    terms = t.force_terms(q, J, None, h.torque_limits)
    assert terms["J_h"] is J and terms["joint_names"] == h.actuated_names and "J_p" not in terms


def test_linkage3_motors_and_passive_joints(hand):
    t = hand.transmission
    assert t.kind == "linkage"
    assert t.motors == ("palm_left", "thumb_motor", "left_motor", "right_motor")
    assert t.passive_names() == tuple(f"{f}_theta{k}" for f in ("thumb", "left", "right") for k in (2, 3))
    assert hand.motor_limits.tolist() == [0.5, 1.0, 1.0, 1.0]  # palm 0.5 (assumed), 003's T_o1p1 = 1000 N·mm
    for d in t.linkages:  # the hand.toml finger is document 003's averaged design with its stops
        assert d.finger.linkage1.crank == 0.03292 and d.finger.linkage2.rocker == 0.01314
        assert d.finger.lower == pytest.approx((math.radians(70), 0.0, 0.0))
        assert d.finger.upper == pytest.approx((math.radians(120), math.radians(90), math.radians(90)))


def test_motor_jacobian_is_the_finite_difference_of_the_loop_closure(hand):
    t, rng, h = hand.transmission, np.random.default_rng(7), 1e-6
    for _ in range(20):
        q = random_q(hand, rng)
        A = t.motor_jacobian(q)
        fd = np.stack(
            [(t.motor_angles(q + h * e) - t.motor_angles(q - h * e)) / (2 * h) for e in np.eye(hand.n_act)], 1
        )
        assert np.abs(A - fd).max() < 1e-7
        # free motion: a linkage finger turns as one body, dθa = dθ1 (θ2, θ3 on their stops)
        B = t.free_jacobian(q)
        assert np.allclose(B[:, 1:].sum(axis=0), 1.0) and np.allclose(B[t.drivers, np.arange(t.n_motors)], 1.0)


def test_free_configuration_inverts_the_motor_angles(hand):
    t, rng = hand.transmission, np.random.default_rng(3)
    for _ in range(10):
        q = random_q(hand, rng)
        q[list(t.passive)] = 0.0  # on their lower stops
        again = t.free_configuration(t.motor_angles(q), hand.q_neutral)
        assert np.abs(again - q).max() < 1e-9


def test_the_springs_hold_the_free_finger_on_its_stops(hand):
    """With nothing touching, the motor holds θ1's spring and the linkage sends R1 t, R1 R2 t to θ2, θ3: their
    preloads must keep them on their stops over θ1's whole range (so the finger swings as one body, 003)."""
    t = hand.transmission
    for theta1 in np.radians(np.linspace(70, 120, 26)):
        q = hand.q_from_names({f"{f}_theta1": theta1 for f in FINGERS})
        terms = t.force_terms(q, np.zeros((3, hand.n_act)), None, hand.torque_limits)
        assert np.all(terms["stops"] == 1.0)
        assert np.all(terms["tau_p"] >= 0.0)  # the lower stops push: reactions >= 0, the joints stay


def test_statics_map_is_the_linkage_transmission(hand):
    """τ = Aᵀt − τ_s on a finger's coordinates equals app.core.linkage's Tᵀ[t, 0, 0] − τ_s."""
    t, rng = hand.transmission, np.random.default_rng(11)
    for _ in range(10):
        q = random_q(hand, rng)
        torques = rng.uniform(-1, 1, t.n_motors)
        tau = t.coordinate_torques(q, torques)
        for k, d in enumerate(t.linkages):
            expected = linkage_statics.joint_torques(d.finger, q[list(d.index)], torques[1 + k])
            assert np.abs(tau[list(d.index)] - expected).max() < 1e-12
        assert tau[0] == torques[0]  # the palm motor drives palm_left directly


@pytest.fixture(scope="module")
def plan(hand):
    return plan_grasp(preset_request(hand, grasp_preset(hand, "sphere35_on_palm")))


def test_the_grasp_forces_obey_the_virtual_work_of_the_linkages(hand, plan):
    """For every virtual motion θ̇ of the coordinates: the motors' work t·θ̇a (θ̇a from app.core.linkage's
    transmission matrix, not the Transmission under test) minus the springs' work plus the stops' equals
    the work of the contact forces Σ f·v (v from Pinocchio's Jacobians), within 1e-9."""
    assert plan.status == "feasible", plan.reason
    f = plan.forces
    kin = kinematics(hand, plan.q)
    rng = np.random.default_rng(5)
    reactions = np.zeros(hand.n_act)
    reactions[[hand.actuated_names.index(n) for n in f.passive_names]] = f.passive_reaction
    for _ in range(10):
        qdot = rng.normal(size=hand.n_act)
        motor_rates = [qdot[0]]  # the palm motor is palm_left itself
        for d in hand.transmission.linkages:
            T = linkage.transmission_matrix(linkage.checked(d.finger, plan.q[list(d.index)]))
            motor_rates.append(float(T[0] @ qdot[list(d.index)]))
        motors = float(np.dot(f.joint_torque, motor_rates))
        springs = float(hand.transmission.spring_torques(plan.q) @ qdot)
        contacts = sum(
            float((c.R_world_contact @ fc[:3]) @ (kin.point_jacobian(c.link, c.p_world) @ qdot))
            for c, fc in zip(plan.contacts, f.f_contact, strict=True)
        )
        assert motors - springs + reactions @ qdot == pytest.approx(contacts, abs=1e-9)
    assert np.all(np.abs(f.passive_reaction) < 1e-9)  # θ2, θ3 off their stops: spring + linkage balance them
    assert np.all(np.abs(f.joint_torque) <= f.torque_limit * (1 + 1e-6))  # only the motors are bounded


def test_phalanx_forces_match_the_planar_enveloping_model(hand, plan):
    """Second method: one frictionless normal force per phalanx from the hand's 3-D Jacobians and the
    Transmission, against app.core.linkage.statics.phalanx_forces (document 003's f = J⁻ᵀ T⁻ᵀ t with the
    springs) at the closed configuration and the contact locations k_i on the phalanx axes, 1e-9."""
    kin = kinematics(hand, plan.q)
    t = hand.transmission
    for k, d in enumerate(t.linkages):
        name = d.joints[0].removesuffix("_theta1")
        contacts = [next(c for c in plan.contacts if c.link == f"{name}_{p}") for p in ("proximal", "medial", "distal")]
        cols = list(d.index)
        J_n = np.stack([c.normal @ kin.point_jacobian(c.link, c.p_world)[:, cols] for c in contacts])
        motor = np.zeros(t.n_motors)
        motor[1 + k] = 0.6  # N·m
        f = np.linalg.solve(J_n.T, t.coordinate_torques(plan.q, motor)[cols])
        ks = [float((np.linalg.inv(kin.pose(c.link)) @ np.r_[c.p_world, 1.0])[0]) for c in contacts]
        expected = linkage_statics.phalanx_forces(d.finger, plan.q[cols], ks, 0.6)
        assert np.abs(f - expected).max() < 1e-9
        assert np.all(expected > 0)  # outside the ejection region: every phalanx pushes


def test_enveloping_closing_on_the_sphere(hand):
    """linkage3 on its sphere: the proximal phalanx stops on contact, the distal ones keep turning through
    the linkage and springs until the distal phalanx touches; no shape penetrates (contacts within 1 mm)."""
    preset = grasp_preset(hand, "sphere35")
    obj, q0 = preset.grasp_object(), preset.q_open(hand)
    scene = _scene(hand, obj, None)
    for d in hand.transmission.linkages:
        q, env = close_linkage_finger(
            hand, q0, d, obj, T_world_hand=np.eye(4), band=CONTACT_BAND, scene=scene, step=CLOSE_STEP
        )
        assert env.ended == "enveloped" and [t.phalanx for t in env.touches] == [0, 1, 2]
        assert not any(t.stop for t in env.touches)
        first = env.touches[0]
        assert first.theta[1:] == (0.0, 0.0)  # it swung as one body until the proximal phalanx touched
        assert env.theta[0] == first.theta[0]  # the proximal phalanx stopped there
        assert env.theta[1] > 0.5 and env.theta[2] > 0.2  # the medial and distal kept wrapping (rad)
        assert env.touches[1].theta[1] == env.theta[1]  # the medial stopped when it touched
        assert [t.motor for t in env.touches] == sorted(t.motor for t in env.touches)
        assert hand.transmission.motor_angles(q)[1 + hand.transmission.linkages.index(d)] == pytest.approx(env.motor)
        kin = kinematics(hand, q)
        name = d.motor.removesuffix("_motor")
        own = [c for c in detect_contacts(kin, obj, band=CONTACT_BAND) if c.finger == name]
        assert {c.link for c in own} == {f"{name}_{p}" for p in ("proximal", "medial", "distal")}
        assert all(0.0 <= c.gap <= CONTACT_BAND for c in own)


def test_close_until_contact_uses_the_motor_for_linkage_fingers(hand):
    """The plan's closing (close=True) is the enveloping one: equal to closing each finger by its motor."""
    preset = grasp_preset(hand, "sphere35")
    plan = plan_grasp(preset_request(hand, preset, quality=False))
    obj, q = preset.grasp_object(), preset.q_open(hand)
    scene = _scene(hand, obj, None)
    for d in hand.transmission.linkages:
        q, _ = close_linkage_finger(
            hand, q, d, obj, T_world_hand=np.eye(4), band=CONTACT_BAND, scene=scene, step=CLOSE_STEP
        )
    assert np.array_equal(plan.q, q)
    assert plan.status == "infeasible" and "torque" in plan.forces.causes  # see tests/core/test_presets.py


# ---- hand.toml [[linkages]]: checked on load, errors naming the key -----------------------------------------


def linkage3_with(edit) -> None:
    meta = read_metadata(HANDS_DIR / "linkage3")
    meta["linkages"] = [dict(x) for x in meta["linkages"]]
    edit(meta["linkages"][0])
    load_hand(HANDS_DIR / "linkage3" / "linkage3.urdf", metadata=meta)


@pytest.mark.parametrize(
    ("edit", "field", "words"),
    [
        (lambda t: t.pop("motor"), "linkages[0].motor", "missing motor"),
        (lambda t: t.update(mode="grip"), "linkages[0].mode", "valid: enveloping, pinch"),
        (lambda t: t.update(joints=["thumb_theta1", "thumb_theta2"]), "linkages[0].joints", "3 joints"),
        (lambda t: t.update(joints=["thumb_theta1", "thumb_theta2", "palm_right"]), "linkages[0].joints", "actuated"),
        (lambda t: t.update(finger="pinky"), "linkages[0].finger", "fingers: left, right, thumb"),
        (lambda t: t.update(phalanges=[0.05, 0.03, 0.024]), "linkages[0].phalanges", "0.045"),
        (
            lambda t: t.update(linkage1={"crank": -1, "coupler": 0.04, "rocker": 0.018}),
            "linkages[0].linkage1.crank",
            "> 0",
        ),
        (lambda t: t.update(linkage2={"crank": 0.03, "coupler": 0.0368}), "linkages[0].linkage2.rocker", "missing"),
        (lambda t: t.update(spring=[]), "linkages[0].spring", "valid:"),
        (lambda t: t.update(motor="left_motor"), "linkages", "used twice"),
        (lambda t: t.update(linkage1={"crank": 0.001, "coupler": 0.1, "rocker": 0.018}), "theta", "cannot close"),
    ],
)
def test_a_bad_linkage_table_names_its_key(edit, field, words):
    with pytest.raises(UrdfError) as err:
        linkage3_with(edit)
    assert err.value.field == field and words in err.value.message


def test_pinch_mode_locks_the_distal_phalanges(hand):
    """003's parallel four-bar mode: the finger is one body about θ1, no passive rows, A's row = [1, 0, 0]."""
    meta = read_metadata(HANDS_DIR / "linkage3")
    meta["linkages"] = [dict(x, mode="pinch") for x in meta["linkages"]]
    pinch = load_hand(HANDS_DIR / "linkage3" / "linkage3.urdf", metadata=meta).transmission
    q = hand.q_from_names({"thumb_theta1": 1.5, "thumb_theta2": 0.4, "thumb_theta3": 0.3})
    A = pinch.motor_jacobian(q)
    assert A[1, list(pinch.linkages[0].index)].tolist() == [1.0, 0.0, 0.0]
    terms = pinch.force_terms(q, np.ones((3, hand.n_act)), None, hand.torque_limits)
    assert terms["J_p"].shape == (3, 0) and terms["J_h"][:, 1] == pytest.approx(np.ones(3))
    assert not pinch.spring_torques(q).any()


def test_an_upload_may_carry_linkages():
    """The sandbox reads hand.toml's [[linkages]] like the library (app/storage/handfiles.py)."""
    from app.storage.handfiles import HAND_TABLES, read_tables

    assert "linkages" in HAND_TABLES
    tables = read_tables(HANDS_DIR / "linkage3" / "hand.toml")
    h = load_hand(HANDS_DIR / "linkage3" / "linkage3.urdf", metadata=tables)
    assert h.transmission.kind == "linkage" and len(h.transmission.linkages) == 3


def test_check_reports_the_transmission(capsys):
    """`handbench check hands/linkage3` (a hand's folder) lists the motors, the passive joints and the springs."""
    from app.cli import main

    assert main(["check", str(HANDS_DIR / "linkage3")]) == 0
    out = capsys.readouterr().out
    assert "transmission: linkage (4 motors, 6 passive joints)" in out
    for f in FINGERS:
        assert re.search(rf"^  {f}_motor\s+1 N·m  {f}_theta1, {f}_theta2, {f}_theta3 \(enveloping mode\)$", out, re.M)
        assert re.search(rf"^    {f}_theta2\s+passive  spring 0.0175 N·m/rad, preload 0.007 N·m", out, re.M)
    assert "linkage1 crank/coupler/rocker 32.92/40.57/17.82 mm on 45.0 mm" in out  # 003's Table 2 average
    assert main(["check", str(HANDS_DIR / "tri8" / "tri8.urdf")]) == 0
    assert "transmission: linear" in capsys.readouterr().out


@pytest.mark.parametrize("preset", ["sphere35", "sphere35_on_palm"])
def test_at_first_touch_the_stops_carry_what_the_springs_do_not(hand, preset):
    """Each finger at the motor angle where its proximal phalanx first touches (θ2, θ3 on their lower stops):
    only the proximal phalanges press, so each stop's reaction is what the linkage sends that joint minus its
    spring, r2 = τ_s2 − T[0, 1] t and r3 = τ_s3 − T[0, 2] t (T from app.core.linkage), and must be ≥ 0 (a stop
    only pushes): the motors are bounded by the stops' preloads, t ≤ preload2 / R1."""
    p = grasp_preset(hand, preset)
    obj = p.grasp_object()
    scene = _scene(hand, obj, None)
    q = p.q_open(hand).copy()
    for d in hand.transmission.linkages:
        _, env = close_linkage_finger(
            hand, p.q_open(hand), d, obj, T_world_hand=np.eye(4), band=CONTACT_BAND, scene=scene, step=CLOSE_STEP
        )
        q[list(d.index)] = env.touches[0].theta
    plan = plan_grasp(preset_request(hand, p, q=q, close=False, close_fingers=None))
    assert plan.status == "feasible", plan.reason
    assert {c.link.split("_")[1] for c in plan.contacts if c.finger} == {"proximal"}
    f = plan.forces
    reactions = dict(zip(f.passive_names, f.passive_reaction, strict=True))
    for k, d in enumerate(hand.transmission.linkages):
        theta = q[list(d.index)]
        T = linkage.transmission_matrix(linkage.checked(d.finger, theta))
        t = f.joint_torque[1 + k]
        springs = linkage_statics.spring_torques(d.finger, theta)
        assert reactions[d.joints[1]] == pytest.approx(springs[1] - T[0, 1] * t, abs=1e-9)
        assert reactions[d.joints[2]] == pytest.approx(springs[2] - T[0, 2] * t, abs=1e-9)
        assert min(reactions[d.joints[1]], reactions[d.joints[2]]) >= -1e-9
        assert 0.0 < t <= d.finger.springs[1].preload / T[0, 1] + 1e-9


def test_with_nothing_to_touch_each_joint_ends_on_its_upper_stop(hand):
    """An object out of reach: θ1 swings to its stop, then θ2, then θ3 (each a stop event, no contact)."""
    far = dataclasses.replace(grasp_preset(hand, "sphere35"), position=(0.0, 0.0, 1.0)).grasp_object()
    d = hand.transmission.linkages[0]
    q, env = close_linkage_finger(
        hand,
        hand.q_neutral,
        d,
        far,
        T_world_hand=np.eye(4),
        band=CONTACT_BAND,
        scene=_scene(hand, far, None),
        step=CLOSE_STEP,
    )
    assert env.ended == "enveloped" and [(t.phalanx, t.stop) for t in env.touches] == [(0, True), (1, True), (2, True)]
    assert env.theta == pytest.approx(d.finger.upper, abs=1e-12)
    assert q[list(d.index)] == pytest.approx(d.finger.upper, abs=1e-12)
