"""The pads (app.sim.sensors): MuJoCo's touch reading against the contact forces inside each pad computed here from
the recorded contacts and Pinocchio's kinematics; what a controller sees (average, latency, noise, quantisation,
range) against closed forms; pad sizes declared in hand.toml; bounds."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from app.core.errors import InvalidInputError, UrdfError
from app.core.hand import load_hand
from app.core.library import get_hand
from app.core.presets import grasp_preset
from app.sim.cffca import Cffca, preset_task
from app.sim.drives import servo_drive
from app.sim.run import simulate
from app.sim.sensors import PAD_HALF_SIZE, SensorBank, SensorSettings
from app.sim.settings import SimSettings

HANDS = Path(__file__).resolve().parents[2] / "hands"


@pytest.fixture(scope="module")
def bottle_run():
    """dhmn5 closing on 004's bottle under the CFFCA (1 ms steps, a sample every step)."""
    hand = get_hand("dhmn5")
    p = grasp_preset(hand, "bottle")
    task = preset_task(p)
    q0 = p.q_open(hand)
    r = simulate(
        hand,
        p.grasp_object(),
        servo_drive(hand, q0),
        3.0,
        settings=SimSettings(timestep=0.001, sample_rate=1000),
        q0=q0,
        gravity=p.gravity,
        controller=Cffca(task),
        phases=task.phase_rules(),
        fixed_until=3.0,
        static_plan=False,
    )
    return hand, r


def test_pad_reading_is_the_contact_force_inside_the_pad(bottle_run):
    """Each pad's true reading (MuJoCo touch) = Σ normal force of the recorded contacts of its link whose point lies
    inside the pad box, with the box placed by Pinocchio's kinematics (a second engine) — to 1e-6 N."""
    hand, r = bottle_run
    s = r.series
    data = hand.create_data()
    sites = {x.name: x for x in hand.sensors}
    c = s.contacts
    checked = touched = 0
    for k in range(0, len(s.t), 7):
        pin.framesForwardKinematics(hand.model, data, s.q_joints[k])
        rows = np.nonzero(c.sample == k)[0]
        expected = np.zeros(len(s.sensor_sites))
        ambiguous = False
        for j, name in enumerate(s.sensor_sites):
            site = sites[name]
            T = data.oMf[hand.frame_ids[site.link]].homogeneous @ site.T_link_site
            half = np.asarray(site.half_size or PAD_HALF_SIZE)
            for i in rows[[s.links[c.link[i]] == site.link for i in rows]]:
                local = np.linalg.solve(T, np.r_[c.position[i], 1.0])[:3]
                margin = np.min(half - np.abs(local))
                ambiguous |= abs(margin) < 1e-5  # on the pad's edge: either answer is right
                expected[j] += c.normal_force[i] if margin > 0 else 0.0
        if ambiguous:
            continue
        np.testing.assert_allclose(s.sensor_force[k], expected, atol=1e-6)
        checked += 1
        touched += int(expected.max() > 0.05)
    assert checked > 300 and touched > 100  # the comparison saw real contacts, many of them


def test_contacts_outside_the_pads_are_not_sensed(bottle_run):
    """Not every contact is on a pad (004's ΣF_ij is what the pads see): the total contact force on the hand's links
    is at least the pads' total at every sample."""
    _, r = bottle_run
    s = r.series
    assert np.all(s.link_normal_force.sum(axis=1) >= s.sensor_force.sum(axis=1) - 1e-9)


def test_the_bank_averages_delays_quantises_and_clips():
    settings = SensorSettings(range=1.0, resolution=0.01, noise=0.0, sample_rate=100.0, latency=0.02)
    bank = SensorBank(2, settings, timestep=0.002)  # 5 steps a sample
    assert bank.every == 5
    seen = []
    for i in range(40):
        t = i * 0.002
        seen.append(bank.read(t).copy())
        bank.step(t, np.array([0.1234 * i, 2.0]))  # a ramp, and a force beyond the range
    # the sample taken over steps 5..9 is their mean (0.1234 × 7 = 0.8638 → 0.86), stamped at step 9's time,
    # readable 20 ms later (from step 19)
    assert seen[18][0] == pytest.approx(np.round(0.1234 * 2 / 0.01) * 0.01)  # still the sample of steps 0..4
    assert seen[19][0] == pytest.approx(0.86)
    assert seen[19][1] == 1.0  # clipped to the range
    assert np.all(np.abs(np.array(seen)[:, 0] / 0.01 - np.round(np.array(seen)[:, 0] / 0.01)) < 1e-9)


def test_noise_is_seeded_and_has_its_standard_deviation():
    def readings(seed: int) -> np.ndarray:
        bank = SensorBank(1, SensorSettings(resolution=0.0, noise=0.002, latency=0.0, seed=seed), 0.01)
        out = []
        for i in range(20000):
            bank.step(i * 0.01, np.array([0.5]))
            out.append(bank.read(i * 0.01 + 1e-9)[0])
        return np.array(out[1:])

    a, b, c = readings(1), readings(1), readings(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.std(a) == pytest.approx(0.002, rel=0.03) and np.mean(a) == pytest.approx(0.5, abs=1e-4)


def test_settings_out_of_bounds_name_the_setting():
    for kwargs, field in (
        ({"range": 0.0}, "sensors.range"),
        ({"noise": -1.0}, "sensors.noise"),
        ({"sample_rate": 1000.0}, "sensors.sample_rate"),  # beyond 1 / timestep at 2 ms
        ({"latency": 2.0}, "sensors.latency"),
        ({"pad_half_size": (0.01, 0.01, 0.0)}, "sensors.pad_half_size"),
    ):
        with pytest.raises(InvalidInputError) as err:
            SensorSettings(**kwargs).check(0.002)
        assert err.value.field == field


def test_hand_toml_may_declare_a_pad_size(tmp_path):
    meta = tomllib.loads((HANDS / "dhmn5" / "hand.toml").read_text(encoding="utf-8"))
    meta["sensors"][0]["size"] = [0.01, 0.005, 0.003]
    urdf = HANDS / "dhmn5" / "dhmn5.urdf"
    hand = load_hand(urdf, metadata=meta, hand_id="dhmn5_pads")
    assert hand.sensors[0].half_size == (0.01, 0.005, 0.003) and hand.sensors[1].half_size is None
    meta["sensors"][0]["size"] = [0.01, 0.005]
    with pytest.raises(UrdfError, match="three pad half-extents"):
        load_hand(urdf, metadata=meta, hand_id="dhmn5_pads")


def test_a_reading_is_the_quantised_mean_of_the_true_pad_force_over_its_sample_period():
    """Noise off, no latency: what the controller reads at a sample is the mean of MuJoCo's pad force over the
    sample period before it, quantised — checked on every sample of a real closing, against the recorded forces."""
    hand = get_hand("dhmn5")
    p = grasp_preset(hand, "pencil")
    task = preset_task(p)
    q0 = p.q_open(hand)
    sensors = SensorSettings(noise=0.0, latency=0.0)
    r = simulate(
        hand,
        p.grasp_object(),
        servo_drive(hand, q0),
        1.0,
        settings=SimSettings(timestep=0.001, sample_rate=1000),
        q0=q0,
        gravity=(0.0, 0.0, 0.0),
        controller=Cffca(task),
        sensors=sensors,
        phases=task.phase_rules(),
        fixed_until=1.0,
        static_plan=False,
    )
    s, every = r.series, 10  # 100 Hz pads at 1 ms steps
    res = sensors.resolution
    checked = 0
    for k in range(2 * every, len(s.t), every):  # the sample over steps k-10 … k-1 is readable from step k on
        expected = np.clip(np.round(s.sensor_force[k - every : k].mean(axis=0) / res) * res, 0.0, sensors.range)
        np.testing.assert_allclose(s.sensors[k], expected, atol=1e-9)
        np.testing.assert_array_equal(s.sensors[k + 1 : k + every], np.broadcast_to(s.sensors[k], (every - 1, 20)))
        checked += int(expected.max() > 0.05)
    assert checked > 30
