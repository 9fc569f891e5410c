"""Closing skips grid points it is sure to clear (conservative advancement, `app.core.contact.moved_speeds`):
the speed bounds hold (finite differences of every moved shape's placement), and skipping never changes
where closing stops (against the same closing with every grid point evaluated)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from app.core import contact
from app.core.contact import close_until_contact, moved_shapes, moved_speeds
from app.core.hand import load_hand
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.objects import primitive
from app.core.presets import grasp_presets
from tests.core.gripper import gripper_urdf


def _hands():
    return {"dhmn5": get_hand("dhmn5"), "quad4": get_hand("quad4"), "gripper": load_hand(gripper_urdf())}


@pytest.mark.parametrize("name", ["dhmn5", "quad4", "gripper"])
def test_no_moved_shape_point_outruns_its_bound(name) -> None:
    hand = _hands()[name]
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(4):
        q = rng.uniform(hand.lower, hand.upper)
        for i in range(hand.n_act):
            shapes, speeds = moved_shapes(hand, i), moved_speeds(hand, i)
            assert len(shapes) == len(speeds)
            dq = np.zeros(hand.n_act)
            dq[i] = h
            a, b = kinematics(hand, q - dq), kinematics(hand, q + dq)
            for k, bound in zip(shapes, speeds, strict=True):
                s = hand.collisions[k]
                Ta = a.data.oMf[s.frame_id].homogeneous @ s.T_link_shape
                Tb = b.data.oMf[s.frame_id].homogeneous @ s.T_link_shape
                v_origin = np.linalg.norm(Tb[:3, 3] - Ta[:3, 3]) / (2 * h)
                w = np.linalg.norm(Tb[:3, :3] - Ta[:3, :3], 2) / (2 * h)  # rotation rate
                assert v_origin + w * s.radius <= bound * (1 + 1e-6) + 1e-9


def _plain_close(monkeypatch, hand, q, obj, fingers=None):
    with monkeypatch.context() as m:
        m.setattr(contact, "moved_speeds", lambda hand, i: np.full(len(moved_shapes(hand, i)), np.inf))
        return close_until_contact(hand, q, obj, fingers=fingers)


def test_skipping_never_changes_where_closing_stops(monkeypatch) -> None:
    rng = np.random.default_rng(11)
    for hand in _hands().values():
        cases = [(p.q_open(hand), p.grasp_object(), list(p.fingers)) for p in grasp_presets(hand)]
        for _ in range(3):  # a ball at random places in front of the hand
            ball = primitive("sphere", (float(rng.uniform(0.01, 0.04)),), mass=0.1)
            centre = kinematics(hand, hand.q_neutral).tip(hand.fingers[0].name) * rng.uniform(0.5, 1.0)
            T = np.eye(4)
            T[:3, 3] = centre + rng.normal(0, 0.01, 3)
            cases.append((hand.q_neutral, ball.with_pose(T), None))
        for q0, obj, fingers in cases:
            fast = close_until_contact(hand, q0, obj, fingers=fingers)
            plain = _plain_close(monkeypatch, hand, q0, obj, fingers)
            assert np.array_equal(fast, plain), hand.id


def _reference_gap(hand, q, i, shapes, obj, T, data, scene):
    """The plain query the fast one replaces: `kinematics` (checked q, frames) and every shape through coal."""

    def shape_gap(value):
        trial = q.copy()
        trial[i] = value
        every = contact.shape_gaps(kinematics(hand, trial, jacobians=False), obj, T)
        return [every[k] for k in shapes]

    return shape_gap


def test_the_moved_shapes_query_closes_where_the_plain_query_does(monkeypatch) -> None:
    """Closing queries only the moved shapes' pairs at joint placements (`contact._moved_gap`); with every
    shape queried after full forward kinematics, and every grid point evaluated, it stops at the same bits."""
    rng = np.random.default_rng(12)
    moved = total = 0
    for hand in _hands().values():
        cases = [(p.q_open(hand), p.grasp_object(), list(p.fingers)) for p in grasp_presets(hand)]
        for _ in range(3):
            ball = primitive("sphere", (float(rng.uniform(0.01, 0.04)),), mass=0.1)
            centre = kinematics(hand, hand.q_neutral).tip(hand.fingers[-1].name) * rng.uniform(0.5, 1.0)
            T = np.eye(4)
            T[:3, 3] = centre + rng.normal(0, 0.01, 3)
            cases.append((hand.q_neutral, ball.with_pose(T), None))
        total += len(cases)
        for q0, obj, fingers in cases:
            fast = close_until_contact(hand, q0, obj, fingers=fingers)
            moved += not np.array_equal(fast, hand.check_q(q0, clip=True))
            with monkeypatch.context() as m:
                m.setattr(contact, "_moved_gap", _reference_gap)
                plain = _plain_close(monkeypatch, hand, q0, obj, fingers)
            assert np.array_equal(fast, plain), hand.id
    assert moved >= total // 2, f"closing moved the fingers in {moved} of {total} cases only"


def test_the_advance_bound_is_numpys() -> None:
    """`contact._advance` (plain floats, per closing step) against the array expression it replaced, on gaps
    and speeds with NaN, infinities and zeros."""
    rng = np.random.default_rng(3)
    pool = [np.nan, np.inf, 0.0, 1e-3, 5e-4, -2e-3, 0.02, 0.3]
    speeds_pool = [0.0, np.inf, 0.05, 0.12, 1.0]
    for _ in range(3000):
        n = int(rng.integers(1, 5))
        gaps = np.array(rng.choice(pool, n))
        speeds = np.array(rng.choice(speeds_pool, n))
        with np.errstate(divide="ignore", invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices
            ref = float(np.nanmin(np.where(np.isnan(gaps), np.inf, (gaps - 1e-3) / speeds)))
        got = contact._advance(gaps.tolist(), speeds.tolist(), 1e-3)
        assert got == ref or (np.isnan(ref) and got == 0.0), (gaps, speeds, got, ref)
