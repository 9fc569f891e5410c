"""Closed-loop runs (issue 17): document 004's experiments on dhmn5 under the CFFCA and the PI baseline, the
controller interface (a user's controller from the README, torque mode, bad commands), release.

Bands are 004's (±0.03 N pencil, ±0.2 N bottle) and were measured here first (`python -m tests.sim.experiments_004`:
steady amplitude 0.022 N pencil / 0.039 N bottle under the CFFCA, 0.012 / 0.010 N under the PI)."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest

from app.core.errors import InvalidInputError
from app.core.library import get_hand
from app.sim.cffca import CffcaParams
from app.sim.drives import servo_drive
from app.sim.phases import CONTACT_FORCE, PHASES
from app.sim.run import simulate
from tests.sim import experiments_004 as exp


def steady_total(run: exp.GraspRun) -> np.ndarray:
    s = run.result.series
    w = (s.t >= run.metrics.window[0]) & (s.t <= run.metrics.window[1])
    return np.where(s.sensors > CONTACT_FORCE, s.sensors, 0.0)[w].sum(axis=1)


@pytest.fixture(scope="module")
def pencil():
    return exp.run("pencil", "cffca", lift_at=1.5, after=0.3)


@pytest.fixture(scope="module")
def bottle():
    return exp.run("bottle", "cffca", lift_at=4.0, after=0.3)


def assert_phases_in_order(run: exp.GraspRun, last: str) -> None:
    names = [e.phase for e in run.result.events.phases]
    assert names == list(PHASES[: PHASES.index(last) + 1])
    times = [e.t for e in run.result.events.phases]
    assert times == sorted(times)


def assert_commands_bounded(run: exp.GraspRun, speed: float) -> None:
    """Servo targets inside the joint range, moving at most speed × period a call; torques inside the limits."""
    hand, s = get_hand("dhmn5"), run.result.series
    assert np.all(s.ctrl >= hand.lower - 1e-12) and np.all(s.ctrl <= hand.upper + 1e-12)
    period = 1.0 / 100.0
    steps = np.abs(np.diff(s.ctrl, axis=0))  # samples at 100 Hz = one controller call apart
    assert steps.max() <= speed * period * (1 + 1e-9)
    assert np.all(np.abs(s.tau) <= hand.torque_limits + 1e-9)


def test_pencil_precision_grasp_settles_within_004s_band(pencil):
    assert_phases_in_order(pencil, "holding")
    total = steady_total(pencil)
    assert np.abs(total - pencil.task.target).max() <= 0.03  # 004: ±0.03 N
    f11 = pencil.site_force[exp.site_of("F11")]
    f21 = pencil.site_force[exp.site_of("F21")]
    assert min(f11, f21) > CONTACT_FORCE and abs(f11 - f21) <= 0.25 * (f11 + f21) / 2  # 004: F11 ≈ F21
    assert set(pencil.site_force) == {exp.site_of("F11"), exp.site_of("F21")}  # only the fingertips (004)
    assert_commands_bounded(pencil, CffcaParams().speed)


def test_bottle_power_grasp_settles_within_004s_band_and_f14_stays_zero(bottle):
    assert_phases_in_order(bottle, "holding")
    total = steady_total(bottle)
    assert np.abs(total - bottle.task.target).max() <= 0.2  # 004: ±0.2 N
    s = bottle.result.series
    assert s.sensor_force[:, s.sensor_sites.index(exp.site_of("F14"))].max() == 0.0  # 004: F14 = 0
    assert_commands_bounded(bottle, CffcaParams().speed)


def test_power_grasp_moves_mp_then_pip_then_dip(bottle):
    """004's power strategy: a finger's PIP target starts moving only once its proximal pad touched (or its MP
    target reached the joint limit), its DIP only once the medial pad touched (or the PIP target its limit)."""
    hand, s = get_hand("dhmn5"), bottle.result.series
    for finger in ("index", "middle", "ring", "little", "thumb"):
        joints = [hand.actuated_names.index(f"{finger}_{j}") for j in ("mp", "pip", "dip")]
        pads = [s.sensor_sites.index(f"{finger}_{seg}_sensor") for seg in ("proximal", "medial")]
        for stage in (1, 2):
            moved = np.nonzero(np.abs(s.ctrl[:, joints[stage]] - s.ctrl[0, joints[stage]]) > 1e-12)[0]
            if not moved.size:
                continue
            k = moved[0]
            touched = (s.sensors[: k + 1, pads[stage - 1]] > CONTACT_FORCE).any()  # the call at k saw it
            at_limit = s.ctrl[k - 1, joints[stage - 1]] >= hand.upper[joints[stage - 1]] - 1e-9
            assert touched or at_limit, (finger, stage, s.t[k])


def test_pi_baseline_settles_on_the_same_setpoint():
    pi = exp.run("pencil", "pi", lift_at=1.5, after=0.1)
    assert np.abs(steady_total(pi) - pi.task.target).max() <= 0.03
    assert_commands_bounded(pi, 0.5)


def test_release_opens_the_hand_after_holding():
    r = exp.run("pencil", "cffca", lift_at=2.0, after=0.0, release_at=1.2).result
    assert [e.phase for e in r.events.phases] == list(PHASES)
    s = r.series
    assert np.all(np.diff(s.ctrl[s.t > 1.25][:, get_hand("dhmn5").actuated_names.index("index_mp")]) < 0)
    assert s.sensor_force[-1].sum() == 0.0  # the fingers have let go


def test_the_readme_user_controller_runs_and_prints_what_the_readme_says():
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    after = text[text.index("A controller of your own") :]
    code = re.search(r"```python\n(.*?)```", after, re.S).group(1)
    stated = re.search(r"```text\n(.*?)```", after, re.S).group(1).splitlines()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README user controller", "exec"), {})
    assert out.getvalue().splitlines() == stated


class Push:
    """Torque mode: asks for 10 N·m on every joint (the limits are 0.2)."""

    rate, mode, label = 50.0, "torque", "push"

    def __init__(self, shape: int | None = None) -> None:
        self.shape = shape

    def start(self, context) -> None:
        self.n = context.q0.size if self.shape is None else self.shape

    def command(self, obs):
        return np.full(self.n, 10.0)


def test_torque_commands_are_clipped_to_the_motor_limits_and_bad_ones_refused():
    hand = get_hand("dhmn5")
    r = simulate(hand, None, servo_drive(hand, hand.q_neutral), 0.1, controller=Push(), static_plan=False)
    assert np.allclose(r.series.ctrl, hand.torque_limits) and np.all(np.abs(r.series.tau) <= hand.torque_limits)
    assert any("dt = 0.001" in w for w in r.warnings)  # 2 ms closed loop: the chatter warning
    with pytest.raises(InvalidInputError, match="one per actuated joint"):
        simulate(hand, None, servo_drive(hand, hand.q_neutral), 0.1, controller=Push(3), static_plan=False)
    bad = Push()
    bad.rate = 1e6
    with pytest.raises(InvalidInputError, match="rate"):
        simulate(hand, None, servo_drive(hand, hand.q_neutral), 0.1, controller=bad, static_plan=False)


def test_a_controller_without_sensor_sites_sees_no_pads():
    hand = get_hand("quad4")
    seen = []

    class Record:
        rate, mode, label = 100.0, "servo", "record"

        def start(self, context):
            seen.append(context.sites)

        def command(self, obs):
            seen.append(obs.sensors.size)
            return obs.q

    r = simulate(hand, None, servo_drive(hand, hand.q_neutral), 0.05, controller=Record(), static_plan=False)
    assert seen[0] == () and set(seen[1:]) == {0} and r.series.sensors.shape == (len(r.series.t), 0)
