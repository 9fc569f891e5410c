"""The grasp search (issue 15): every returned grasp re-checked independently (tests/synthesis/recheck.py),
reproducibility, budgets, cancellation, progress, pinches on a two-finger gripper, refinement, ranking.

Searches are small (a few dozen candidates) to keep the run short; each hand's search runs once per module.
"""

from __future__ import annotations

import dataclasses
import math
import threading

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.core import defaults
from app.core.budget import Budget
from app.core.errors import InvalidInputError
from app.core.hand import load_hand
from app.core.library import get_hand
from app.core.objects import primitive
from app.core.quality import force_closure
from app.synthesis import Conditions, SearchSettings, metric_value, search_grasps
from app.synthesis.ranking import significant
from tests.conftest import public_hand
from tests.core.gripper import gripper_urdf
from tests.core.test_closing import load_mirror, mirror_q
from tests.synthesis.recheck import cone_margins, deepest_penetration, equilibrium_residual, joint_torques

GRAVITY = (0.0, 0.0, -defaults.STANDARD_G)


def _case(name: str):
    if name == "tri8":
        return get_hand("tri8"), primitive("sphere", (0.03,), mass=0.04, mu=0.3), 24
    if name == "gripper":
        return load_hand(gripper_urdf()), primitive("box", (0.03, 0.03, 0.03), mass=0.05), 16
    if name == "dhmn5":
        return get_hand("dhmn5"), primitive("sphere", (0.035,), mass=0.1, mu=0.5), 16
    if name == "quad4":
        return get_hand("quad4"), primitive("cylinder", (0.035, 0.2), mass=0.3), 16
    if name == "allegro":
        allegro = load_hand(public_hand("allegro_right", "allegro_hand_right.urdf"))
        return allegro, primitive("sphere", (0.035,), mass=0.1), 12
    if name == "leap":
        leap = load_hand(public_hand("leap_right", "leap_hand_right.urdf"))
        return leap, primitive("sphere", (0.035,), mass=0.1), 12
    raise KeyError(name)


CASES = ("tri8", "gripper", "dhmn5", "quad4", "allegro", "leap")
_RESULTS: dict = {}


def searched(name: str):
    if name not in _RESULTS:
        hand, obj, n = _case(name)
        settings = SearchSettings(max_candidates=n, time_limit=120.0, seed=1, conditions=Conditions(gravity=GRAVITY))
        _RESULTS[name] = (hand, obj, search_grasps(hand, obj, settings))
    return _RESULTS[name]


@pytest.mark.parametrize("name", CASES)
def test_every_returned_grasp_passes_independent_checks(name) -> None:
    hand, obj, result = searched(name)
    assert result.grasps, f"{name}: no grasp found in {result.candidates_checked} candidates: {result.stages}"
    mu = obj.mu
    for g in result.grasps:
        plan = g.plan
        assert plan.status == "feasible", plan.reason
        # penetration: a separate coal query on the returned pose, below the 1 mm bound
        assert deepest_penetration(hand, obj, g.T_world_hand, g.q) <= defaults.PENETRATION_TOLERANCE + 1e-9
        # equilibrium G f + w = 0, recomputed from the world forces and points
        assert equilibrium_residual(plan, obj, GRAVITY) < 1e-6 * max(1.0, obj.mass * defaults.STANDARD_G)
        # inside the tightened friction cones
        assert cone_margins(plan, mu).min() >= -1e-7
        # torques τ = J^T f from the hand's Jacobian at the returned q, within the motors' limits
        tau = joint_torques(hand, g.T_world_hand, g.q, plan)
        assert np.allclose(tau, plan.forces.joint_torque, atol=1e-7, rtol=1e-6)
        limits = hand.torque_limits
        known = np.isfinite(limits)
        assert np.all(np.abs(tau[known]) <= limits[known] * (1 + 1e-6) + 1e-9)
        # force closure, by the LP (a second method beside the ε the search used)
        if len(hand.fingers) >= 3:
            assert force_closure(plan.contacts, mu, obj.com_world, R_world_ref=obj.T_world_object[:3, :3]).closed
            assert g.force_closure and plan.epsilon.value > 0


@pytest.mark.parametrize("name", CASES)
def test_ranked_by_the_metric_and_no_near_duplicates(name) -> None:
    hand, obj, result = searched(name)
    s = result.settings
    values = [significant(g.metric) for g in result.grasps]  # ties (to 9 digits) in the sampler's order
    assert values == sorted(values, reverse=True)
    for g in result.grasps:  # the reported metric is the plan's ε, recomputed from the plan
        assert g.metric == pytest.approx(g.plan.epsilon.value, abs=1e-12)
    for i, a in enumerate(result.grasps):
        for b in result.grasps[i + 1 :]:
            d = np.linalg.norm(a.T_world_hand[:3, 3] - b.T_world_hand[:3, 3])
            angle = Rotation.from_matrix(a.T_world_hand[:3, :3].T @ b.T_world_hand[:3, :3]).magnitude()
            dq = np.abs(a.q - b.q).max()
            assert d > s.merge_distance or angle > s.merge_angle or dq > s.merge_joints


def test_two_finger_gripper_gets_pinches() -> None:
    hand, obj, result = searched("gripper")
    assert len(hand.fingers) == 2
    assert result.grasps
    for g in result.grasps:
        assert g.pinch and set(g.fingers) == {"left", "right"}
        assert {c.finger for c in g.plan.contacts} >= {"left", "right"}, "both jaws touch"


def test_gripper_pinch_without_palm_holds_the_load() -> None:
    """A cylinder longer than the jaws are deep: the pads pinch it with no palm under it. Two point contacts
    never close (no torque about the line through them), so the grasp comes back without closure, holding
    its stated load within friction and torque limits."""
    hand = load_hand(gripper_urdf())
    pin_obj = primitive("cylinder", (0.012, 0.3), mass=0.02)
    s = SearchSettings(metric="payload", max_candidates=24, time_limit=60.0, conditions=Conditions(gravity=GRAVITY))
    result = search_grasps(hand, pin_obj, s)
    assert result.grasps, result.stages
    assert all(g.pinch and g.plan.status == "feasible" for g in result.grasps)
    for g in result.grasps:
        assert equilibrium_residual(g.plan, pin_obj, GRAVITY) < 1e-6
        if not g.force_closure:
            assert any("no force closure" in w for w in g.plan.warnings)


def test_same_seed_same_grasps_and_another_seed_other_candidates() -> None:
    hand, obj, _ = _case("tri8")
    s = SearchSettings(max_candidates=28, time_limit=120.0, seed=7, refine_steps=2)
    a, b = search_grasps(hand, obj, s), search_grasps(hand, obj, s)
    assert [g.candidate for g in a.grasps] == [g.candidate for g in b.grasps]
    for x, y in zip(a.grasps, b.grasps, strict=True):
        assert np.array_equal(x.T_world_hand, y.T_world_hand) and np.array_equal(x.q, y.q)
        assert x.metric == y.metric
    c = search_grasps(hand, obj, SearchSettings(max_candidates=28, time_limit=120.0, seed=8, refine_steps=2))
    sampled = [[g for g in r.grasps if not g.source.on_axis and g.source.preset is None] for r in (a, c)]
    assert sampled[0] and sampled[1]
    poses_a = {tuple(np.round(g.T_world_hand, 9).ravel()) for g in sampled[0]}
    poses_c = {tuple(np.round(g.T_world_hand, 9).ravel()) for g in sampled[1]}
    assert not (poses_a & poses_c), "sampled candidates (after the document and principal-axis ones) depend on the seed"


def test_candidate_budget_bounds_the_search_and_progress_is_reported() -> None:
    hand, obj, _ = _case("tri8")
    seen = []
    result = search_grasps(hand, obj, SearchSettings(max_candidates=9, time_limit=120.0), progress=seen.append)
    assert result.candidates_checked == 9 and result.stopped == "candidates"
    assert sum(result.stages.values()) == 9
    checked = [p.candidates_checked for p in seen]
    assert checked[:9] == list(range(1, 10)) and checked == sorted(checked)
    assert all(0.0 <= p.fraction <= 1.0 for p in seen)
    assert seen[8].fraction == 1.0


def test_time_budget_bounds_the_search() -> None:
    hand, obj, _ = _case("dhmn5")
    limit = 0.4
    result = search_grasps(hand, obj, SearchSettings(max_candidates=10_000, time_limit=limit))
    assert result.stopped == "time"
    assert result.candidates_checked < 10_000
    assert result.elapsed < limit + 0.3  # the core stops at its next checkpoint (one closing step)


def test_cancel_from_another_thread_stops_it() -> None:
    hand, obj, _ = _case("dhmn5")
    budget = Budget(60.0)
    timer = threading.Timer(0.3, budget.cancel)
    timer.start()
    try:
        result = search_grasps(hand, obj, SearchSettings(max_candidates=10_000, time_limit=60.0), budget=budget)
    finally:
        timer.cancel()
    assert result.stopped == "cancelled" and result.elapsed < 1.0


def test_refinement_never_lowers_the_metric() -> None:
    hand, obj, _ = _case("tri8")
    base = SearchSettings(max_candidates=20, time_limit=120.0, seed=3, refine_steps=0, max_grasps=50)
    plain = {g.candidate: g.metric for g in search_grasps(hand, obj, base).grasps}
    refined = search_grasps(hand, obj, dataclasses.replace(base, refine_steps=8))
    assert any(g.refined for g in refined.grasps), "some step raised the metric"
    for g in refined.grasps:
        if g.refined:
            assert significant(g.metric) > significant(plain[g.candidate])
            assert g.metric == metric_value(g.plan, "epsilon")


@pytest.mark.parametrize("metric", ["payload", "min_normal", "torque_margin"])
def test_other_metrics_rank_by_their_recomputed_value(metric) -> None:
    hand, obj, _ = _case("tri8")
    s = SearchSettings(metric=metric, max_candidates=16, time_limit=120.0, conditions=Conditions(gravity=GRAVITY))
    result = search_grasps(hand, obj, s)
    assert result.grasps
    for g in result.grasps:
        f = g.plan.forces
        if metric == "min_normal":
            expected = -float(f.f_contact[:, 2].sum())
        elif metric == "torque_margin":
            expected = 1.0 - float(np.max(np.abs(f.joint_torque) / hand.torque_limits))
        else:
            expected = g.plan.payload.weight
        assert g.metric == pytest.approx(expected, rel=1e-9, abs=1e-12)
    values = [significant(g.metric) for g in result.grasps]  # ties (to 9 digits) in the sampler's order
    assert values == sorted(values, reverse=True)


def test_the_mirrored_hand_finds_the_mirrored_grasps() -> None:
    """tri8 with every flexion axis negated (tests/core/test_closing.py) is the same mechanism under
    q_flexion -> -q_flexion: the search must place it the same way and close it to the negated joints."""
    tri8, obj, _ = _case("tri8")
    mirror = load_mirror(tri8)
    s = SearchSettings(max_candidates=14, time_limit=120.0, refine_steps=0)
    a, b = search_grasps(tri8, obj, s), search_grasps(mirror, obj, s)
    assert a.grasps and [g.candidate for g in a.grasps] == [g.candidate for g in b.grasps]
    for x, y in zip(a.grasps, b.grasps, strict=True):
        assert np.allclose(x.T_world_hand, y.T_world_hand, atol=1e-9)
        assert np.allclose(mirror_q(tri8, x.q), y.q, atol=1e-6)
        assert y.metric == pytest.approx(x.metric, rel=1e-6)


def test_named_fingers_close_only_those() -> None:
    hand, obj, _ = _case("dhmn5")
    pencil = primitive("cylinder", (0.00325, 0.177), mass=0.00433, mu=0.5)
    s = SearchSettings(max_candidates=6, time_limit=120.0, fingers=("thumb", "index"), refine_steps=0)
    result = search_grasps(hand, pencil, s)
    assert result.candidates_checked == 6
    for g in result.grasps:
        assert g.fingers == ("thumb", "index")
        closed = hand.finger("middle").joints
        idx = [hand.actuated_names.index(j) for j in closed]
        assert np.array_equal(g.q[idx], g.q_open[idx]), "fingers not named stay at their open pose"


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"metric": "grip"}, "metric"),
        ({"max_candidates": 0}, "max_candidates"),
        ({"max_grasps": 10_001}, "max_grasps"),
        ({"time_limit": math.inf}, "time_limit"),
        ({"time_limit": 0.0}, "time_limit"),
        ({"fingers": ("sixth",)}, "fingers.sixth"),
        ({"fingers": ()}, "fingers"),
    ],
)
def test_bad_settings_are_named(change, field) -> None:
    hand, obj, _ = _case("tri8")
    with pytest.raises(InvalidInputError) as err:
        search_grasps(hand, obj, SearchSettings(**change))
    assert err.value.field == field
    if field == "metric":
        assert "epsilon, payload, min_normal, torque_margin" in err.value.message


def test_the_penetration_recheck_sees_a_hand_pushed_into_the_object() -> None:
    """The reference itself: the gripper's best grasp (its base CLEARANCE from the cube's face, backed off on a
    principal axis) moved 4 mm further along its approach reaches 4 mm − CLEARANCE into the cube."""
    from app.synthesis.candidates import CLEARANCE

    hand, obj, result = searched("gripper")
    g = result.grasps[0]
    assert g.source.on_axis and deepest_penetration(hand, obj, g.T_world_hand, g.q) == 0.0
    pushed = g.T_world_hand.copy()
    pushed[:3, 3] += 0.004 * g.source.approach
    assert deepest_penetration(hand, obj, pushed, g.q) == pytest.approx(0.004 - CLEARANCE, abs=1e-6)


def test_the_gripper_palm_frame_follows_its_geometry() -> None:
    """tests/core/gripper.py: jaws close along x at z = BASE_TOP, the gripper points up +z. The palm origin is
    midway between the knuckles, the approach axis +z, x across the jaws, the reach the pads' top above it."""
    from app.synthesis import palm_frames
    from tests.core import gripper as g

    hand = load_hand(gripper_urdf())
    frame = palm_frames(hand, hand.q_neutral)[0]
    assert np.allclose(frame.T_hand_palm[:3, 3], [0.0, 0.0, g.BASE_TOP], atol=1e-12)
    assert np.allclose(frame.approach, [0.0, 0.0, 1.0], atol=1e-12)
    assert abs(frame.T_hand_palm[0, 0]) == pytest.approx(1.0)
    R = frame.T_hand_palm[:3, :3]
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
    tip_top = g.OUTER_LEN + 0.04  # outer finger, then the inner finger's 40 mm (its tip at the link's end)
    assert 0.5 * tip_top < frame.reach <= tip_top + 1e-9


def test_cheap_first_checks_agree_with_the_whole_pipeline() -> None:
    """The cheap checks only skip work: on the same candidates they pass exactly those the full pipeline
    (closing inside plan_grasp, diagnosis on) passes, at the same closed configuration and ε."""
    from app.synthesis.candidates import back_off, sample_candidates
    from app.synthesis.checks import evaluate, naive_outcome
    from app.synthesis.preshapes import preshapes

    hand, obj, _ = _case("tri8")
    gen = sample_candidates(hand, obj, preshapes(hand), np.random.default_rng(4), np.array(GRAVITY))
    conditions = Conditions(gravity=GRAVITY)
    passed = 0
    for _ in range(16):
        c = back_off(hand, obj, next(gen), 1.0)
        a, b = evaluate(hand, obj, c, conditions), naive_outcome(hand, obj, c, conditions)
        assert a.passed == b.passed
        assert np.array_equal(a.q, b.q)
        if a.passed:
            passed += 1
            assert a.plan.epsilon.value == pytest.approx(b.plan.epsilon.value, rel=1e-9)
    assert passed >= 2


def test_the_document_placement_is_tried_first_and_only_on_its_object() -> None:
    """quad4's document 001 grasp of the 3 kg cylinder (hand.toml's preset): the search's first candidate is
    the hand placed where the preset puts the cylinder in the hand (backed off along its approach only), and
    it holds the load; the same cylinder 1 % wider is not the document's object and gets no such candidate."""
    from app.core.objects import pose_from
    from app.core.presets import grasp_preset

    hand = get_hand("quad4")
    p = grasp_preset(hand, "cylinder3kg")
    T_world_object = pose_from((0.1, -0.2, 0.3), (0.5, 0.5, -0.5, 0.5))
    obj = primitive(p.kind, p.size, mass=p.mass, mu=p.mu, pose=T_world_object)
    R_world_hand = (T_world_object @ np.linalg.inv(pose_from(p.position, p.wxyz)))[:3, :3]
    gravity = tuple(R_world_hand @ np.array(p.gravity))  # the document's load case is in the hand's frame
    conditions = Conditions(mu=p.mu, gravity=gravity, margin=p.margin)
    r = search_grasps(hand, obj, SearchSettings(max_candidates=1, refine_steps=0, conditions=conditions))
    assert r.stages["passed"] == 1 and r.time_to_first is not None
    g = r.grasps[0]
    assert g.candidate == 0 and g.source.preset == "cylinder3kg" and np.array_equal(g.q_open, p.q_open(hand))
    T_hand_object = np.linalg.inv(g.T_world_hand) @ T_world_object
    expected = pose_from(p.position, p.wxyz)
    assert np.allclose(T_hand_object[:3, :3], expected[:3, :3], atol=1e-12)
    back = g.source.backed_off * (g.T_world_hand[:3, :3].T @ g.source.approach)  # hand frame
    assert np.allclose(T_hand_object[:3, 3], expected[:3, 3] + back, atol=1e-12)
    assert g.plan.status == "feasible" and force_closure(g.plan.contacts, p.mu, obj.com_world).closed
    wider = primitive(p.kind, (p.size[0] * 1.01, p.size[1]), mass=p.mass, mu=p.mu, pose=T_world_object)
    r = search_grasps(hand, wider, SearchSettings(max_candidates=3, refine_steps=0, conditions=conditions))
    assert all(g.source.preset is None for g in r.grasps) and r.stages["passed"] < 3


def test_the_fast_checks_agree_with_the_reference_path(monkeypatch) -> None:
    """The fast path (cheap checks first, closing with the moved shapes' query and skipped grid points) and
    the reference path (the whole pipeline on each candidate, closing with full forward kinematics, every
    shape through coal and every grid point evaluated: tests/core/test_closing_skip.py's reference) on a
    fixed set of dhmn5 candidates: the same verdicts, closed joints and metrics to 1e-9."""
    from app.core import contact
    from app.synthesis.candidates import back_off, sample_candidates
    from app.synthesis.checks import evaluate, naive_outcome
    from app.synthesis.preshapes import preshapes
    from tests.core.test_closing_skip import _reference_gap

    hand, obj, _ = _case("dhmn5")
    gen = sample_candidates(hand, obj, preshapes(hand), np.random.default_rng(2), np.array(GRAVITY))
    conditions = Conditions(gravity=GRAVITY)
    backed = [back_off(hand, obj, next(gen), 1.0) for _ in range(30)][::2]  # axis and sampled ones
    fast = [evaluate(hand, obj, c, conditions) for c in backed]
    with monkeypatch.context() as m:
        m.setattr(contact, "_moved_gap", _reference_gap)
        m.setattr(contact, "moved_speeds", lambda hand, i: np.full(len(contact.moved_shapes(hand, i)), np.inf))
        reference = [naive_outcome(hand, obj, c, conditions) for c in backed]
    passed = 0
    for a, b in zip(fast, reference, strict=True):
        assert a.passed == b.passed and np.array_equal(a.q, b.q)
        if a.passed:
            passed += 1
            for metric in ("epsilon", "payload", "min_normal", "torque_margin"):
                assert metric_value(a.plan, metric) == pytest.approx(metric_value(b.plan, metric), rel=1e-9, abs=1e-12)
    assert passed >= 3 and len(fast) - passed >= 3  # both verdicts are compared


def test_the_payload_left_out_of_low_ranked_grasps_changes_no_returned_grasp(monkeypatch) -> None:
    """The search plans candidates without the maximum payload and adds it to the grasps of its top
    max_grasps (`checks.full_plan`) before each progress report and at the end: the grasps returned, with or
    without reports, and those every report shows, all have it, and they are the grasps of the same search with
    the payload planned on every candidate (poses and joints exactly, ε and payload to 1e-9)."""
    from app.synthesis import checks, search

    hand, obj, _ = _case("dhmn5")
    s = SearchSettings(max_candidates=40, max_grasps=4, refine_steps=3, seed=3, conditions=Conditions(gravity=GRAVITY))
    shown: list = []
    watched = search_grasps(hand, obj, s, progress=lambda p: shown.extend(p.grasps))  # filled at each report
    lazy = search_grasps(hand, obj, s)  # filled at the end
    with monkeypatch.context() as m:
        m.setattr(search, "evaluate", lambda *a, payload=True, **k: checks.evaluate(*a, **k))  # always with it
        every = search_grasps(hand, obj, s)
    assert lazy.stages["passed"] > 2 * s.max_grasps  # some passing grasps were never given their payload
    assert shown and all(not g.partial and g.plan.payload is not None for g in shown)
    assert len(lazy.grasps) == len(watched.grasps) == len(every.grasps) == s.max_grasps
    for a, b in [*zip(lazy.grasps, every.grasps, strict=True), *zip(watched.grasps, every.grasps, strict=True)]:
        assert not a.partial and a.plan.payload.status == b.plan.payload.status
        assert (a.candidate, a.refined) == (b.candidate, b.refined)
        assert np.array_equal(a.T_world_hand, b.T_world_hand) and np.array_equal(a.q, b.q)
        assert a.metric == pytest.approx(b.metric, rel=1e-9)
        assert a.plan.payload.weight == pytest.approx(b.plan.payload.weight, rel=1e-9)


def test_the_sampler_draws_more_of_the_preshape_and_side_the_checks_reward() -> None:
    """`CandidateSampler.tell`: after the fixed candidates (document placements, principal axes), a sampler told
    that only `spread+` on palm side 0 passes draws that arm far above its prior share (the module docstring's
    formula: its prior is FIRST_SIDE of a wrapping preshape's weight), and two samplers of one seed told the same
    verdicts give the same candidates; an untold sampler keeps the prior's share."""
    from app.synthesis.candidates import FIRST_SIDE, PINCH_WEIGHT, sample_candidates
    from app.synthesis.preshapes import preshapes

    hand, obj, _ = _case("dhmn5")
    shapes = preshapes(hand)
    wrapping = [len(p.fingers) >= 3 for p in shapes]
    prior = FIRST_SIDE / sum(1.0 if w else PINCH_WEIGHT for w in wrapping)  # spread+ (wrapping), side 0

    def draws(told: bool, n: int) -> list:
        sampler = sample_candidates(hand, obj, shapes, np.random.default_rng(5), np.array(GRAVITY))
        out = []
        while len(out) < n:
            c = next(sampler)
            if c.on_axis or c.preset is not None:  # the fixed candidates: untold here
                continue
            out.append(c)
            if told:
                sampler.tell(c, "passed" if (c.preshape.name, c.side) == ("spread+", 0) else "closure")
        return out

    taught, again, untaught = draws(True, 300), draws(True, 300), draws(False, 1500)
    assert [(c.preshape.name, c.side, c.roll) for c in taught] == [(c.preshape.name, c.side, c.roll) for c in again]
    share = np.mean([(c.preshape.name, c.side) == ("spread+", 0) for c in taught[150:]])
    untold = np.mean([(c.preshape.name, c.side) == ("spread+", 0) for c in untaught])
    assert abs(untold - prior) < 4 * math.sqrt(prior * (1 - prior) / len(untaught)), (untold, prior)
    assert share > 4 * prior, (share, prior)
