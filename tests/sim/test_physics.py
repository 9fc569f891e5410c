"""The engine against closed forms and invariants: free fall, a resting object's weight, limits, budgets, errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.core.budget import Budget, within
from app.core.errors import InvalidInputError, WorkCancelledError
from app.core.library import get_hand
from app.core.objects import pose_from, primitive
from app.sim.drives import Step, servo_drive, table_drive, torque_drive
from app.sim.run import simulate
from app.sim.settings import SimSettings

G = 9.81


@pytest.fixture(scope="module")
def quad4():
    return get_hand("quad4")


def test_free_fall_follows_g_t2_over_2(quad4):
    """A sphere 1 m above the hand: z(t) = z0 - g t²/2, up to the integrator's O(dt) term g t dt / 2."""
    ball = primitive("sphere", (0.02,), mass=0.1, pose=pose_from((0.0, 0.0, 1.0)))
    settings = SimSettings(sample_rate=500.0)
    r = simulate(quad4, ball, servo_drive(quad4, quad4.q_neutral), 0.3, settings=settings, gravity=(0, 0, -G))
    assert r.status == "done"
    t, z = r.series.t, r.series.object_position[:, 2]
    dt = settings.timestep
    n = np.round(t / dt)
    np.testing.assert_allclose(z, 1.0 - G * dt * dt * n * (n + 1) / 2, atol=1e-9)  # semi-implicit Euler, exactly
    err = np.abs((1.0 - z) - G * t**2 / 2)
    assert np.all(err <= G * t * dt / 2 + 1e-9)
    assert abs((1.0 - z[-1]) / (G * t[-1] ** 2 / 2) - 1) < 0.01
    assert not r.events.first_touch and r.summary.forces_per_link == {}


def test_box_resting_on_the_palm_carries_m_g(quad4):
    """quad4 palm up (gravity -x): a 0.5 kg box set on the palm, fingers open; contact forces sum to m g (1 %)."""
    box = primitive("box", (0.02, 0.04, 0.04), mass=0.5, pose=pose_from((0.012 + 0.0102, 0.0, 0.1)))
    r = simulate(quad4, box, servo_drive(quad4, quad4.q_neutral), 1.0, gravity=(-G, 0, 0))
    assert r.status == "done" and r.summary.held
    steady = r.series.t > 0.8
    total = r.series.link_force_world[steady].sum(axis=1)  # (T, 3) N on the box
    np.testing.assert_allclose(total.mean(axis=0), [0.5 * G, 0, 0], atol=0.01 * 0.5 * G)
    assert set(r.summary.forces_per_link) == {"palm"}
    rows = r.series.contacts
    last = rows.sample == rows.sample.max()
    np.testing.assert_allclose(rows.normal[last] @ [1.0, 0, 0], 1.0, atol=1e-6)  # from the palm into the box: +x
    assert r.summary.max_penetration < 1e-3


def test_motor_torque_is_clipped_to_its_limit(quad4):
    drive = torque_drive(quad4, {"index_mcp": 10.0}, hold=quad4.q_neutral)
    r = simulate(quad4, None, drive, 0.1)
    i = quad4.actuated_names.index("index_mcp")
    np.testing.assert_allclose(r.series.tau[:, i], quad4.joint("index_mcp").effort_limit, rtol=1e-12)


def test_unknown_torque_limit_uses_the_default_and_says_so(quad4):
    joints = tuple(dataclasses.replace(j, effort_limit=None) if j.name == "ring_mcp" else j for j in quad4.joints)
    hand = dataclasses.replace(quad4, joints=joints)
    r = simulate(
        hand, None, torque_drive(hand, {"ring_mcp": 5.0}), 0.05, settings=SimSettings(default_torque_limit=0.25)
    )
    assert any("ring_mcp" in w and "0.25 N·m" in w for w in r.warnings)
    np.testing.assert_allclose(r.series.tau[:, hand.actuated_names.index("ring_mcp")], 0.25)


def test_step_and_table_inputs():
    hand = get_hand("quad4")
    s = Step(0.5, 0.1, 1.5, 0.3)
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(s(t), [0.1, 0.1, 0.2, 0.3, 0.3])  # cubic blend: halfway at the midpoint
    values = np.outer([0.0, 1.0], np.ones(hand.n_act))
    drive = table_drive(hand, [0.0, 2.0], values)
    np.testing.assert_allclose(drive.controls(np.array([0.0, 0.5, 3.0]))[:, 0], [0.0, 0.25, 1.0])
    with pytest.raises(InvalidInputError, match="t1 > t0"):
        Step(1.0, 0.0, 1.0, 1.0)
    with pytest.raises(InvalidInputError, match="shape"):
        table_drive(hand, [0.0, 1.0], np.zeros((2, 3)))
    with pytest.raises(InvalidInputError, match="actuated: index_mcp"):
        torque_drive(hand, {"index_dip": 0.1})


def test_bounds_divergence_and_budget(quad4):
    drive = servo_drive(quad4, quad4.q_neutral)
    with pytest.raises(InvalidInputError, match="exceed the cap"):
        simulate(quad4, None, drive, 1000.0)
    with pytest.raises(InvalidInputError, match="duration"):
        simulate(quad4, None, drive, -1.0)
    ball = primitive("sphere", (0.02,), mass=0.1, pose=pose_from((0.0, 0.0, 1.0)))
    r = simulate(quad4, ball, drive, 0.5, object_wrench=[1e6, 0, 0, 0, 0, 0])
    assert r.status == "failed" and "diverged" in r.reason and "timestep" in r.reason
    seen: list[float] = []
    r = simulate(quad4, None, drive, 0.5, progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == 1.0
    budget = Budget()
    budget.cancel()
    with within(budget), pytest.raises(WorkCancelledError, match="cancelled"):
        simulate(quad4, None, drive, 0.5)
