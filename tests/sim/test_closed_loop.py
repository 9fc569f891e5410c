"""Closed-loop runs (issue 17): document 004's experiments on dhmn5 under the CFFCA and the PI baseline, the
controller interface (a user's controller from the README, torque mode, bad commands), release.

Bands are 004's (±0.03 N pencil, ±0.2 N bottle) and were measured here first (`python -m tests.sim.experiments_004`:
steady amplitude 0.020 N pencil / 0.063 N bottle under the CFFCA, 0.015 / 0.020 N under the PI)."""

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


# --- held after the lift (004's lifting condition Σ f F = G: the weight along every contact's tangent) ------------


def _link_contacts(run: exp.GraspRun, t: float) -> dict[str, tuple[np.ndarray, float]]:
    """Per hand link at time t: (its contacts' force-weighted mean normal, their normal force sum)."""
    s = run.result.series
    c = s.contacts
    k = int(np.searchsorted(s.t, t))
    out: dict[str, tuple[np.ndarray, float]] = {}
    for link in {s.links[c.link[j]] for j in np.nonzero(c.sample == k)[0]}:
        rows = np.nonzero((c.sample == k) & (np.array(s.links)[c.link] == link))[0]
        fn = c.normal_force[rows]
        n = (c.normal[rows] * fn[:, None]).sum(axis=0)
        out[link] = (n / np.linalg.norm(n), float(fn.sum()))
    return out


def _pad(run: exp.GraspRun, link: str, t: float) -> float:
    s = run.result.series
    k = int(np.searchsorted(s.t, t))
    return float(sum(f for n, f in zip(s.sensor_sites, s.sensor_force[k], strict=True) if n == f"{link}_sensor"))


@pytest.fixture(scope="module")
def pencil_lifted():
    return exp.run("pencil", "cffca", lift_at=1.5, after=1.0)


def test_the_pencil_pinch_is_opposed_within_the_friction_cone_on_both_pads(pencil_lifted):
    """The preset puts the pencil where the precision closing meets it (tests/sim/pencil_pose.py): just before the
    lift the thumb's and the index's contact normals are within the friction cone's half-angle atan(f) = 11.3° of
    opposed (they were 44° apart), and each lies on its distal pad (the pad reads its link's whole contact force)."""
    r, t = pencil_lifted, pencil_lifted.lift_at - 0.02
    links = _link_contacts(r, t)
    assert set(links) == {"thumb_distal", "index_distal"}, links
    (n_t, f_t), (n_i, f_i) = links["thumb_distal"], links["index_distal"]
    apart = np.degrees(np.arccos(np.clip(-n_t @ n_i, -1.0, 1.0)))
    assert apart < np.degrees(np.arctan(0.2)), apart
    for link, f in (("thumb_distal", f_t), ("index_distal", f_i)):
        assert _pad(r, link, t) == pytest.approx(f, rel=1e-6), link


def test_the_pencil_is_held_after_the_lift_at_004s_setpoint(pencil_lifted):
    """At F_q (CFFCA: ΣF settles ~5 % above it, its completion zone) the pencil moves less than the slip threshold
    in the 1 s after the holder lets go, and the pads still carry it (ΣF within 20 % of the steady value)."""
    r = pencil_lifted
    assert r.held and r.slip < 0.002, (r.held, r.slip)
    s = r.result.series
    end = s.sensor_force[-10:].sum(axis=1).mean()
    assert end == pytest.approx(r.metrics.target + r.metrics.steady_error, rel=0.2)


def test_f_q_leaves_no_margin_the_pi_at_exactly_f_q_drops_the_pencil():
    """004's F_q = G / f is the lifting condition with equality: the PI, which settles on F_q itself (error ≈ 0),
    loses the pencil once the holder lets go; 1.5 × F_q holds it."""
    at = exp.run("pencil", "pi", lift_at=1.5, after=1.0)
    assert abs(at.metrics.steady_error) < 0.01 * at.metrics.target
    assert not at.held and at.slip > 0.02, (at.held, at.slip)
    above = exp.run("pencil", "pi", lift_at=1.5, after=1.0, setpoint=1.5)
    assert above.held and above.slip < 0.002, (above.held, above.slip)


def test_the_bottle_rests_on_the_thumb_s_pad_and_holds_at_three_times_f_q_not_at_f_q():
    """The preset's bottle (43, 0, 130) mm: the thumb's contact lies on its medial pad (the pad reads the link's
    whole contact force; before, 1.56 of 3.24 N lay beside it); at F_q the bottle is dropped, at 3 × F_q — the
    smallest setpoint measured to hold (README) — it moves less than the slip threshold."""
    at = exp.run("bottle", "cffca", lift_at=4.0, after=1.0)
    t = at.lift_at - 0.02
    links = _link_contacts(at, t)
    assert "thumb_medial" in links and _pad(at, "thumb_medial", t) == pytest.approx(links["thumb_medial"][1], rel=1e-6)
    assert not at.held and at.slip > 0.02, (at.held, at.slip)
    firm = exp.run("bottle", "cffca", lift_at=4.0, after=1.0, setpoint=3.0)
    assert firm.held and firm.slip < 0.002, (firm.held, firm.slip)


def test_the_pencil_preset_is_where_the_pinch_meets_it():
    """tests/sim/pencil_pose.py recomputes the preset's pencil from the core's kinematics and collision shapes: the
    axis where the precision closing brings both distal phalanges 2r apart (xz, within 0.2 mm of the preset's),
    0.04 rad of closing from the open pose."""
    from tests.sim.pencil_pose import pinch

    found = pinch()
    p = exp.grasp_preset(get_hand("dhmn5"), "pencil")
    assert np.allclose(found.axis_xz, [p.position[0], p.position[2]], atol=2e-4), (found.axis_xz, p.position)
    assert found.s == pytest.approx(0.04, abs=2e-3) and found.apart < 1.0
