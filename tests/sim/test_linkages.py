"""linkage3 in MuJoCo: document 003's four-bars as loop bodies and `connect` equalities (app.sim.linkages),
checked against the core's transmission (app.core.hand.transmission, app.core.linkage): the loops close where the
core's closure says, a free swing follows the core's free motion q(θ), a finger blocked at its proximal phalanx
keeps wrapping (proximal → medial → distal, like app.core.enveloping), and at static equilibrium against the
object the motor torque balances the contact torques through A(q)ᵀ (virtual work)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from app.core.contact import CLOSE_STEP, _scene
from app.core.enveloping import close_linkage_finger
from app.core.library import get_hand
from app.core.linkage.finger import motor_angle, solve_joint
from app.core.presets import grasp_preset
from app.sim.documents import document_drive, preset_scene
from app.sim.drives import Step, servo_drive, torque_drive
from app.sim.linkages import motor_inputs, set_loops
from app.sim.model import actuation_for, build_model
from app.sim.run import simulate
from app.sim.settings import SimSettings

FREE_TOLERANCE = np.radians(0.1)  # rad: passive joints vs q(θ) in a free swing (measured 0.043°: θ3 sinks into
# its soft lower stop under its spring's preload)
STATIC_TOLERANCE = 5e-4  # N·m: virtual-work residual per coordinate at equilibrium (measured 7.4e-5 with the
# motor at 1 N·m and contact torques 0.06–0.99 N·m: the soft loops and the 6 mrad/s left of the settling)
SETTLE = 0.05  # s: at the start the springs' preloads press θ2, θ3 into their soft stops (θ3 1.2° in for 10 ms,
# 0.04° from 40 ms on); the free motion is compared from then on
CLOSE_TOLERANCE = np.radians(1.5)  # rad: the simulated enveloping grasp vs app.core.enveloping's with a 10 µm
# contact band (measured ≤ 1.1°: the soft holder lets the sphere move 0.4 mm; with the default 1 mm band the core
# stops each phalanx up to 1 mm early, 2.4° on θ1)
CORE_BAND = 1e-5  # m
STIFF_HOLDER = SimSettings(fixture_solref=(0.004, 1.0))  # the object held as firmly as a contact


@pytest.fixture(scope="module")
def hand():
    return get_hand("linkage3")


def _sites(model, data, name):
    return data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)]


def test_loops_close_at_the_cores_angles(hand):
    """At random coordinates the loop hinges from the core's closure put each connect's two sites on top of each
    other (the MJCF mechanism is the core's four-bars), and the motor hinge reads θa = motor_angles(q)."""
    sim = build_model(hand)
    model, data = sim.model, mujoco.MjData(sim.model)
    assert len(sim.loops) == 3 and sim.model.neq == 1 + 3 * 2  # palm mimic + two connects per finger
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = rng.uniform(hand.lower, hand.upper)
        data.qpos[sim.qpos_joint] = hand.q_joints(q)
        set_loops(sim.loops, data.qpos, q)
        mujoco.mj_kinematics(model, data)
        for loop in sim.loops:
            m = loop.drive.motor
            for a, b in ((f"{m}/coupler1/p2", f"{m}/ternary/p2"), (f"{m}/coupler2/p4", f"{m}/p4")):
                assert np.linalg.norm(_sites(model, data, a) - _sites(model, data, b)) < 1e-12
        motors = [data.qpos[loop.qpos[0]] for loop in sim.loops]
        np.testing.assert_allclose(motors, hand.transmission.motor_angles(q)[-3:], atol=1e-12)
        data.qpos[sim.loops[0].qpos[0]] += 0.01  # another motor angle: the loop no longer closes
        mujoco.mj_kinematics(model, data)
        m = sim.loops[0].drive.motor
        assert np.linalg.norm(_sites(model, data, f"{m}/coupler1/p2") - _sites(model, data, f"{m}/ternary/p2")) > 1e-4


def test_only_motors_are_actuated(hand):
    """θ1's actuator drives the motor hinge; θ2, θ3 keep inert slots; the springs are the linkage's."""
    sim = build_model(hand)
    model = sim.model
    for d in hand.transmission.linkages:
        a1, a2, a3 = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in d.joints)
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[a1, 0]) == d.motor
        assert model.actuator_gainprm[a2, 0] == 0.0 and model.actuator_gainprm[a3, 0] == 0.0
        for k, name in enumerate(d.joints):
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            s, lower = d.finger.springs[k], d.finger.lower[k]
            # MuJoCo's spring torque at the lower stop = the preload, its slope the stiffness
            assert model.jnt_stiffness[j] * (lower - model.qpos_spring[model.jnt_qposadr[j]]) == pytest.approx(
                s.preload, rel=1e-12
            )
            assert model.jnt_stiffness[j] == pytest.approx(s.stiffness, rel=1e-12)


def test_free_swing_follows_the_free_motion(hand):
    """Servos take the three motors 0.6 rad closed in 0.5 s with nothing to touch: at every sample θ2, θ3 stay
    where the core's free motion puts them and θ1 follows θa through the loop (free_configuration)."""
    tr = hand.transmission
    q0 = hand.q_neutral.copy()
    theta = tr.motor_angles(q0) + np.r_[0.0, 0.6, 0.6, 0.6]
    q_target = tr.free_configuration(theta, q0)
    drive = servo_drive(hand, {n: Step(0.0, q0[i], 0.5, q_target[i]) for i, n in enumerate(hand.actuated_names)})
    result = simulate(hand, None, drive, 1.0)
    assert result.status == "done", result.reason
    s = result.series
    worst = 0.0
    for q in s.q[s.t >= SETTLE]:
        for d in tr.linkages:  # q(θ) of the motor angle the simulated coordinates imply (free_configuration's
            # formula without its range check: θ3 sinking 0.04° into its stop puts θ1 0.03° below 70° at the start)
            theta = q[list(d.index)]
            lower = d.finger.lower
            free = solve_joint(d.finger, motor_angle(d.finger, theta), [0.0, lower[1], lower[2]], 0)
            worst = max(worst, float(np.abs(theta - free).max()))
    assert worst < FREE_TOLERANCE
    moved = s.q[-1] - s.q[0]
    finger = [d.index[0] for d in tr.linkages]
    assert np.all(moved[finger] > 0.5)  # the fingers did swing (θ1 by ~0.57 rad), the passive joints did not
    np.testing.assert_allclose(s.tau[:, list(tr.passive)], 0.0)  # nothing drives θ2, θ3


def _blocked(hand, duration=1.5, torque=1.0):
    """The three motors step to `torque` N·m in 0.5 s against 003's sphere (R 35 mm) held fixed, no gravity."""
    p = grasp_preset(hand, "sphere35")
    obj, q0 = p.grasp_object(), p.q_open(hand)
    motors = {d.joints[0]: Step(0.0, 0.0, 0.5, torque) for d in hand.transmission.linkages}
    drive = torque_drive(hand, motors, hold=q0)
    return p, obj, q0, drive


def test_blocked_finger_keeps_wrapping_like_the_core(hand):
    """Proximal phalanges touch first, then the medial, then the distal, in every finger (003's enveloping
    sequence, app.core.enveloping), and the settled joint angles are the core's enveloping grasp within 2°."""
    p, obj, q0, drive = _blocked(hand)
    result = simulate(hand, obj, drive, 1.5, q0=q0, gravity=(0, 0, 0), fixed_until=1.5, settings=STIFF_HOLDER)
    assert result.status == "done", result.reason
    first = {t.link: t.t for t in result.events.first_touch}
    scene = _scene(hand, obj, None)
    for f in hand.fingers:
        proximal, medial, distal = f.links[-3:]
        assert first[proximal] < first[medial] < first[distal], (f.name, first)
        d = next(d for d in hand.transmission.linkages if d.joints[0] in f.joints)
        _, env = close_linkage_finger(
            hand, q0, d, obj, T_world_hand=np.eye(4), band=CORE_BAND, scene=scene, step=CLOSE_STEP
        )
        assert [t.phalanx for t in env.touches] == [0, 1, 2]
        np.testing.assert_allclose(result.series.q[-1][list(d.index)], env.theta, atol=CLOSE_TOLERANCE)


def test_below_the_distal_springs_threshold_the_distal_phalanx_stays_open(hand):
    """With θ1, θ2 blocked the distal joint flexes only once R1 R2 t exceeds its spring's torque: at 0.3 N·m
    (R1 R2 ≈ 0.03 at the medial touch, τ_s3 = 0.012 N·m preload) it stays on its stop; the core's kinematic
    closing (app.core.enveloping) wraps it anyway, since it drives the motor angle, not its torque."""
    p, obj, q0, drive = _blocked(hand, torque=0.3)
    result = simulate(hand, obj, drive, 1.0, q0=q0, gravity=(0, 0, 0), fixed_until=1.0, settings=STIFF_HOLDER)
    first = {t.link for t in result.events.first_touch}
    for d in hand.transmission.linkages:
        q = result.series.q[-1]
        assert abs(q[d.index[2]] - d.finger.lower[2]) < np.radians(0.1)
        A = hand.transmission.motor_jacobian(q)[hand.transmission.motors.index(d.motor)]
        assert A[d.index[2]] * 0.3 < hand.transmission.spring_torques(q)[d.index[2]]  # why it stays
    assert not any(link.endswith("_distal") for link in first)


def test_motor_torque_balances_the_contacts_through_the_transmission(hand):
    """At static equilibrium against the held sphere (1 N·m per motor, no gravity) the torques the contacts put on
    θ1, θ2, θ3 (MuJoCo's contact forces through MuJoCo's Jacobians) balance A(q)ᵀ t − τ_s(q) from the core: the
    loop bodies pass the motor torque exactly as the transmission matrix says (virtual work)."""
    p, obj, q0, drive = _blocked(hand)
    actuation, _ = actuation_for(hand, drive.servo, drive.kp, drive.kv)
    sim = build_model(hand, obj, STIFF_HOLDER, actuation, gravity=(0, 0, 0), fixture=True)
    model, data = sim.model, mujoco.MjData(sim.model)
    data.qpos[sim.qpos_joint] = hand.q_joints(q0)
    set_loops(sim.loops, data.qpos, q0)
    times = np.arange(int(1.5 / model.opt.timestep)) * model.opt.timestep
    for row in motor_inputs(hand, drive.servo, drive.controls(times)):
        data.ctrl[:] = row
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    assert np.abs(data.qvel).max() < 1e-2  # settled (rad/s, m/s)
    tau_contact = np.zeros(model.nv)
    jacp = np.zeros((3, model.nv))
    for i in range(data.ncon):
        c = data.contact[i]
        f6 = np.zeros(6)
        mujoco.mj_contactForce(model, data, i, f6)
        f_on_geom2 = f6[:3] @ c.frame.reshape(3, 3)
        for geom, sign in ((c.geom1, -1.0), (c.geom2, 1.0)):
            body = model.geom_bodyid[geom]
            if sim.geom_link[geom] is None:
                continue
            mujoco.mj_jac(model, data, jacp, None, c.pos, body)
            tau_contact += jacp.T @ (sign * f_on_geom2)
    q = data.qpos[sim.qpos_joint][sim.act_joint]
    tr = hand.transmission
    t = data.actuator_force.copy()[tr.drivers]
    np.testing.assert_allclose(t[-3:], 1.0, atol=1e-9)
    balance = tr.motor_jacobian(q).T @ t - tr.spring_torques(q) + tau_contact[sim.dof_joint][sim.act_joint]
    for d in tr.linkages:
        np.testing.assert_allclose(balance[list(d.index)], 0.0, atol=STATIC_TOLERANCE)
        assert np.all(np.abs(tau_contact[sim.dof_joint][sim.act_joint][list(d.index)]) > 0.05)  # loaded


def test_the_document_drive_closes_linkage3_through_its_motors(hand):
    """The Simulate tab's drive for linkage3 (servos toward the closed pose, app.sim.documents): the motors wrap
    all nine phalanges onto 003's sphere, which stays in the hand; θ2, θ3 carry no actuator force; each motor's
    torque stays within its 1 N·m limit."""
    scene = preset_scene(hand, grasp_preset(hand, "sphere35"))
    result = simulate(hand, scene.obj, document_drive(hand, scene), 1.5, q0=scene.q_open)
    assert result.status == "done", result.reason
    assert result.summary.held
    assert any("assumed loop links" in w for w in result.warnings), "the assumed linkage masses are stated"
    for f in hand.fingers:
        for link in f.links[-3:]:
            assert result.summary.forces_per_link.get(link, 0.0) > 1.0, link  # N: every phalanx presses
    tau = result.series.tau
    np.testing.assert_allclose(tau[:, list(hand.transmission.passive)], 0.0)
    assert np.abs(tau).max() <= 1.0 + 1e-9


def test_servo_targets_become_motor_angles(hand):
    """A servo's coordinate target on a linkage finger's θ1 becomes the motor angle θa(target) of the core; torque
    inputs and the other coordinates pass unchanged."""
    tr = hand.transmission
    rng = np.random.default_rng(5)
    rows = rng.uniform(hand.lower, hand.upper, size=(4, hand.n_act))
    servo = (True,) * hand.n_act
    out = motor_inputs(hand, servo, rows)
    for r in range(4):
        theta = tr.motor_angles(rows[r])
        for d in tr.linkages:
            assert out[r, d.index[0]] == pytest.approx(theta[tr.motors.index(d.motor)], abs=1e-12)
    others = [i for i in range(hand.n_act) if i not in {d.index[0] for d in tr.linkages}]
    np.testing.assert_array_equal(out[:, others], rows[:, others])
    np.testing.assert_array_equal(motor_inputs(hand, (False,) * hand.n_act, rows), rows)


def test_pinch_mode_locks_the_distal_joints(hand):
    """003's pinch mode (the parallel four-bar locks θ2, θ3): the motor drives θ1 directly and θ2, θ3 stay at their
    lower stops while the finger swings under gravity and a motor torque."""
    from dataclasses import replace

    tr = hand.transmission
    pinch = replace(hand, transmission=replace(tr, linkages=tuple(replace(d, mode="pinch") for d in tr.linkages)))
    sim = build_model(pinch)
    assert sim.model.neq == 1 + 3 * 2 and all(loop.geometry is None for loop in sim.loops)  # joint locks, no loops
    motors = {d.joints[0]: 0.05 for d in tr.linkages}
    result = simulate(pinch, None, torque_drive(pinch, motors), 0.5)
    assert result.status == "done", result.reason
    q = result.series.q
    for d in tr.linkages:
        assert q[-1, d.index[0]] - q[0, d.index[0]] > 0.2  # θ1 swung
        np.testing.assert_allclose(q[:, list(d.index[1:])], 0.0, atol=2e-3)  # rad: the soft lock
