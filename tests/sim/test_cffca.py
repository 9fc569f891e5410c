"""Document 004's CFFCA as we read it (app.sim.cffca), its phases (app.sim.phases) and F_q = G / f: against 004's
printed rules and numbers, and continuity / bounds by a dense sweep."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.errors import InvalidInputError
from app.core.library import get_hand
from app.core.presets import grasp_preset
from app.sim.cffca import (
    CffcaParams,
    GraspTask,
    PiParams,
    cffca_speed,
    cffca_speed_scalar,
    memberships,
    pi_speed,
    preset_task,
    target_force,
)
from app.sim.phases import PhaseRules, PhaseTracker

SWEEP = np.linspace(-3.0, 3.0, 600_001)  # e = ΔF / F_q, steps of 1e-5


def test_memberships_partition_unity_and_are_the_printed_sets_away_from_the_edges():
    mu = memberships(SWEEP)
    assert np.all(mu >= 0) and np.allclose(mu.sum(axis=1), 1.0, atol=1e-12)
    w = CffcaParams().blend / 2
    # 004's crisp sets, where no ramp reaches: FAR e < −0.5, NEAR −0.5 ≤ e < 0, DONE 0 < e < 0.1, OVER e > 0.1
    crisp = np.select(
        [-0.5 - w > SWEEP, (-0.5 + w < SWEEP) & (-w > SWEEP), (w < SWEEP) & (0.1 - w > SWEEP), 0.1 + w < SWEEP],
        [0, 1, 2, 3],
        default=-1,
    )
    inside = crisp >= 0
    assert np.all(mu[inside, crisp[inside]] == 1.0)


def test_output_follows_004s_rules_inside_each_zone():
    p = CffcaParams()
    for e, expected in ((-2.0, 1.0), (-0.6, 1.0), (-0.3, p.slow), (-0.05, p.slow), (0.05, 0.0), (0.5, -p.reverse)):
        assert cffca_speed(e, 0.0, p) == pytest.approx(expected)


@pytest.mark.parametrize("params", [CffcaParams(), CffcaParams(slow=0.3, reverse=0.5, blend=0.01, ec_gain=0.5)])
def test_output_is_continuous_and_bounded_over_a_dense_sweep(params):
    u = cffca_speed(SWEEP, 0.0, params)
    assert u.min() >= -params.reverse - 1e-12 and u.max() <= 1.0 + 1e-12
    # Lipschitz: the steepest ramp changes the output by at most max|Δrule output| / blend per unit e
    outputs = np.array([1.0, params.slow, 0.0, -params.reverse])
    lipschitz = np.abs(np.diff(outputs)).max() / params.blend
    assert np.abs(np.diff(u)).max() <= lipschitz * (SWEEP[1] - SWEEP[0]) * (1 + 1e-9)
    # 2-D: e and ec on a grid, continuity along ec as well (ec enters through e + ec_gain · ec)
    ee, cc = np.meshgrid(np.linspace(-1, 1, 801), np.linspace(-5, 5, 801))
    v = cffca_speed(ee, cc, params)
    assert v.min() >= -params.reverse - 1e-12 and v.max() <= 1.0 + 1e-12
    de, dc = 2 / 800, 10 / 800
    assert np.abs(np.diff(v, axis=1)).max() <= lipschitz * de * (1 + 1e-9)
    assert np.abs(np.diff(v, axis=0)).max() <= lipschitz * params.ec_gain * dc * (1 + 1e-9) + 1e-15


def test_the_controllers_scalar_path_equals_the_vector_one():
    p = CffcaParams(slow=0.2, reverse=0.3, blend=0.02, ec_gain=0.1)
    e, ec = SWEEP[::997], np.linspace(-2.0, 2.0, SWEEP[::997].size)
    np.testing.assert_allclose([cffca_speed_scalar(a, b, p) for a, b in zip(e, ec, strict=True)], cffca_speed(e, ec, p))


def test_the_printed_gaps_are_closed_in_between_their_neighbours():
    """004 has no rule at ΔF = 0 and ΔF = 0.1 F_q: the blend gives the mean of the two neighbouring rules there."""
    p = CffcaParams()
    assert cffca_speed(0.0, 0.0, p) == pytest.approx(p.slow / 2)
    assert cffca_speed(0.1, 0.0, p) == pytest.approx(-p.reverse / 2)
    assert cffca_speed(-0.5, 0.0, p) == pytest.approx((1 + p.slow) / 2)


def test_pi_speed_is_its_clipped_integral_law():
    p = PiParams()
    np.testing.assert_allclose(pi_speed(SWEEP, p), np.clip(-p.ki * SWEEP, -1, 1))


def test_target_force_is_004s_g_over_f():
    # 004 prints F_q = 1.6366 N (bottle, 33.4 g) and 0.21217 N (pencil, 4.33 g) at f = 0.2: g = 9.8 m/s² reproduces both
    assert target_force(0.0334, 0.2, (0, -9.8, 0)) == pytest.approx(1.6366, abs=5e-5)
    assert target_force(0.00433, 0.2, (0, -9.8, 0)) == pytest.approx(0.21217, abs=5e-6)
    hand = get_hand("dhmn5")
    bottle, pencil = (preset_task(grasp_preset(hand, n)) for n in ("bottle", "pencil"))
    assert bottle.target == pytest.approx(0.0334 * 9.81 / 0.2) and bottle.strategy == "power"
    assert pencil.fingers == ("thumb", "index") and pencil.strategy == "precision"
    with pytest.raises(InvalidInputError, match="friction"):
        target_force(0.03, 0.0, (0, -9.81, 0))


def test_phases_enter_in_order_on_their_conditions():
    rules = PhaseRules(target=1.0, fingers=("a", "b"), dwell=0.05, release_at=1.0)
    tracker = PhaseTracker(rules, ("a", "a", "b", None))
    seq = [
        (0.00, [0, 0, 0, 0]),  # approach
        (0.01, [0.01, 0, 0, 0]),  # below the touch threshold (0.02 N)
        (0.02, [0.3, 0, 0, 0]),  # contact
        (0.03, [0.3, 0, 0, 0]),  # still one finger, ΣF < 0.5 F_q
        (0.04, [0.3, 0, 0.1, 0]),  # finger b touches: loading
        (0.05, [0.6, 0, 0.45, 0]),  # ΔF = +0.05: in 004's completion zone (0 < ΔF < 0.1 F_q)
        (0.08, [0.6, 0, 0.6, 0]),  # ΔF = +0.2: out again, the dwell restarts
        (0.09, [0.55, 0, 0.5, 0]),
        (0.13, [0.55, 0, 0.5, 0]),  # 40 ms in the zone: not yet
        (0.14, [0.55, 0, 0.5, 0]),  # 50 ms: holding
        (1.00, [0.55, 0, 0.5, 0]),  # release
    ]
    for t, r in seq:
        tracker.update(t, np.array(r, dtype=float))
    assert [(e.phase, e.t) for e in tracker.log] == [
        ("approach", 0.0),
        ("contact", 0.02),
        ("loading", 0.04),
        ("holding", 0.14),
        ("release", 1.0),
    ]


def test_loading_also_starts_at_half_the_target_without_every_finger():
    tracker = PhaseTracker(PhaseRules(target=1.0, fingers=("a", "b")), ("a", "b"))
    for t, r in ((0.0, [0.3, 0]), (0.1, [0.5, 0])):
        tracker.update(t, np.array(r))
    assert [e.phase for e in tracker.log] == ["approach", "contact", "loading"]


def test_parameters_are_checked():
    for make, field in (
        (lambda: CffcaParams(speed=0.0), "controller.speed"),
        (lambda: CffcaParams(blend=0.5), "controller.blend"),
        (lambda: CffcaParams(ec_gain=-1.0), "controller.ec_gain"),
        (lambda: PiParams(ki=0.0), "controller.ki"),
        (lambda: GraspTask(1.0, ("thumb",), "grip"), "controller.strategy"),
    ):
        with pytest.raises(InvalidInputError) as err:
            make()
        assert err.value.field == field
