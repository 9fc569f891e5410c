"""Playback's frame logic (app.workbench.playback) against a real run's series (quad4 closing on its 3 kg
cylinder under document 001's drive, 0.3 s): frames at sample times are the samples, between two samples the
linear (joints, position) and spherical (orientation, scipy's Slerp at the midpoint) interpolation, contacts
those of the nearest sample, whose forces sum to the run's own per-link sums; the clock's time mapping; the
link poses drawn equal the live pipeline's for the same joints."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from app.core import library
from app.core.presets import grasp_presets
from app.sim.documents import document_drive, preset_scene
from app.sim.run import simulate
from app.workbench.layers import ARROW_FRACTION
from app.workbench.pipeline import link_poses
from app.workbench.playback import Clock, HandPoser, Track, frame_at


@pytest.fixture(scope="module")
def run():
    hand = library.get_hand("quad4")
    scene = preset_scene(hand, grasp_presets(hand)[0])
    result = simulate(hand, scene.obj, document_drive(hand, scene), 0.3, q0=scene.q_open, static_plan=False)
    assert result.status == "done", result.reason
    assert result.series is not None and len(result.series.contacts.sample) > 0, "the hand touches the cylinder"
    return hand, result.series, Track.of(result.series)


def test_a_frame_at_a_sample_time_is_that_sample(run) -> None:
    hand, s, track = run
    for i in (0, 7, len(s.t) // 2, len(s.t) - 1):
        f = frame_at(track, float(s.t[i]))
        assert f.sample == i
        np.testing.assert_allclose(f.q, s.q[i], atol=1e-12)
        np.testing.assert_allclose(f.q_joints, s.q_joints[i], atol=1e-12)
        np.testing.assert_allclose(f.object_position, s.object_position[i], atol=1e-12)
        np.testing.assert_allclose(f.object_wxyz, s.object_wxyz[i], atol=1e-9)
        rows = s.contacts.sample == i
        np.testing.assert_allclose(np.sort(f.contact_position, axis=0), np.sort(s.contacts.position[rows], axis=0))


def test_between_two_samples_joints_and_position_are_linear_and_the_orientation_spherical(run) -> None:
    hand, s, track = run
    i = len(s.t) - 5  # late in the run: the object has turned a little
    t0, t1 = float(s.t[i]), float(s.t[i + 1])
    quarter = frame_at(track, t0 + 0.25 * (t1 - t0))
    np.testing.assert_allclose(quarter.q, 0.75 * s.q[i] + 0.25 * s.q[i + 1], atol=1e-12)
    np.testing.assert_allclose(quarter.object_position, 0.75 * s.object_position[i] + 0.25 * s.object_position[i + 1])
    assert quarter.sample == i, "contacts: the nearest sample"
    mid = frame_at(track, 0.5 * (t0 + t1) + 1e-9)
    assert mid.sample == i + 1
    xyzw = np.roll(s.object_wxyz[i : i + 2], -1, axis=1)
    expected = Slerp([0.0, 1.0], Rotation.from_quat(xyzw))(0.5 + 1e-9 / (t1 - t0))
    got = Rotation.from_quat(np.roll(mid.object_wxyz, -1))
    assert (got.inv() * expected).magnitude() < 1e-7
    assert np.linalg.norm(mid.object_wxyz) == pytest.approx(1.0)


def test_times_outside_the_run_show_its_ends(run) -> None:
    hand, s, track = run
    assert frame_at(track, -5.0).sample == 0 and frame_at(track, -5.0).t == s.t[0]
    last = frame_at(track, 99.0)
    assert last.sample == len(s.t) - 1
    np.testing.assert_allclose(last.object_position, s.object_position[-1])


def test_a_frame_s_contact_forces_sum_per_link_to_the_run_s_per_link_forces(run) -> None:
    hand, s, track = run
    i = int(np.argmax(np.bincount(s.contacts.sample)))  # the sample with the most contacts
    f = frame_at(track, float(s.t[i]))
    rows = np.nonzero(s.contacts.sample == i)[0]
    assert len(f.contact_force) == len(rows) > 0
    per_link = np.zeros((len(s.links), 3))
    np.add.at(per_link, s.contacts.link[rows], f.contact_force)
    np.testing.assert_allclose(per_link, s.link_force_world[i], atol=1e-9)
    normal = np.einsum("kj,kj->k", f.contact_force, s.contacts.normal[rows])
    np.testing.assert_allclose(normal, s.contacts.normal_force[rows], atol=1e-9)


def test_the_drawn_link_poses_are_the_live_pipeline_s_for_the_same_joints(run) -> None:
    hand, s, track = run
    q = s.q[-1]
    np.testing.assert_allclose(HandPoser(hand)(hand.q_joints(q)), link_poses(hand, q), atol=1e-12)


def test_the_clock_maps_wall_time_to_simulated_time() -> None:
    c = Clock(0.0, 3.0)
    assert c.time(100.0) == 0.0, "paused at the start"
    c.play(100.0)
    assert c.time(100.5) == pytest.approx(0.5)
    c.set_speed(2.0, 100.5)
    assert c.time(101.0) == pytest.approx(1.5), "twice as fast from the change on"
    c.pause(101.0)
    assert c.time(200.0) == pytest.approx(1.5), "paused: time stands"
    c.seek(2.9, 200.0)
    c.set_speed(0.25, 200.0)
    c.play(200.0)
    assert c.time(200.2) == pytest.approx(2.95)
    assert c.time(260.0) == 3.0 and c.at_end(260.0), "it stops at the end"
    c.play(260.0)
    assert c.time(260.0) == 0.0, "play at the end starts over"
    c.seek(-1.0, 261.0)
    assert c.time(261.0) == 0.0
    with pytest.raises(ValueError, match="positive"):
        c.set_speed(0.0, 0.0)


def test_arrows_are_scaled_for_the_settled_grasp(run) -> None:
    """The last sample's largest force is drawn 40 … 100 % of ARROW_FRACTION of the hand's size (the live
    analysis's rule); without contacts there, the run's largest."""
    hand, s, track = run
    last = s.contacts.sample == len(s.t) - 1
    forces = s.contacts.force_world[last] if last.any() else s.contacts.force_world
    largest = float(np.linalg.norm(forces, axis=1).max())
    scale = track.newtons_per_cm(0.2)
    assert scale is not None
    longest_cm = ARROW_FRACTION * 0.2 * 100
    assert 0.4 * longest_cm <= largest / scale <= longest_cm * (1 + 1e-9)
