"""Grasp quality: closure, epsilon against the full-hull baseline, payload and least friction in closed form.

Document 001 (power grasp of a 3 kg cylinder) prints steady-state normal forces thumb proximal 30 N,
thumb medial 21 N, index 10 N, middle 9.6 N, ring 9.2 N (sum 79.8 N) and claims a static friction
force "greater than 30 N", without giving mu. Model 1 (closed form): the weight m g = 3 * 9.81 =
29.43 N along the cylinder axis is carried by friction, each contact at most mu f_n,i, so
mu_min = m g / sum f_n = 29.43 / 79.8 = 0.3688 (a lower bound for any layout; exceeding 30 N needs
mu >= 0.376). Model 2 (SOCP, quality.min_friction): given normal forces, free tangential forces,
full 6-D equilibrium. On a layout where the normal forces balance (radially and in moment) it
reproduces the closed form; on an opposed layout (thumb at 150 / 210 deg, fingers at -20 / 0 / 20
deg, at different heights, axis vertical) the radial imbalance of 51 N vs 28.8 N must also be taken
by circumferential friction and the SOCP needs mu = 0.8833 (cvxpy agrees).
"""

import math
from dataclasses import replace

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import brentq

from app.core import gfo, quality
from app.core.grasp import contact_from_normal, grasp_matrix
from app.core.quality import epsilon_metric

DOC001_NORMALS = np.array([30.0, 21.0, 10.0, 9.6, 9.2])  # N: thumb proximal, thumb medial, index, middle, ring
DOC001_WEIGHT = 3.0 * 9.81  # N


def _sphere_contacts(directions, radius=0.03):
    d = np.asarray(directions, dtype=float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    return [contact_from_normal(radius * v, -v) for v in d]


def _random_sphere_grasp(seed, m):
    return _sphere_contacts(np.random.default_rng(seed).normal(size=(m, 3)))


TETRAHEDRON = [[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]
EQUATOR = [[math.cos(a), math.sin(a), 0] for a in np.deg2rad([0, 120, 240])]


@pytest.mark.parametrize(("directions", "mu"), [(TETRAHEDRON, 0.5), (EQUATOR, 0.5), (TETRAHEDRON, 0.2)])
def test_force_closure_on_known_closed_grasps(directions, mu):
    result = quality.force_closure(_sphere_contacts(directions), mu, np.zeros(3))
    assert result.closed and result.rank == 6 and result.t > 0


def test_force_closure_false_on_open_grasps():
    antipodal = _sphere_contacts([[1, 0, 0], [-1, 0, 0]])
    frictionless = quality.force_closure(antipodal, 0.0, np.zeros(3))
    assert not frictionless.closed and frictionless.rank < 6 and "span only" in frictionless.reason
    one_side = _sphere_contacts([[0.2, 0, -1], [-0.2, 0.1, -1], [0, -0.2, -1], [0.1, 0.2, -1]])
    open_ = quality.force_closure(one_side, 0.5, np.zeros(3))
    assert not open_.closed and open_.t < 0 and "outside" in open_.reason  # every force pushes the object one way
    eps = quality.epsilon(one_side, 0.5, np.zeros(3))
    assert eps.value == 0.0 and eps.reason


@pytest.mark.parametrize(("seed", "m"), [(0, 3), (1, 3), (2, 4), (3, 4), (4, 6), (5, 8), (6, 10), (7, 12)])
def test_epsilon_equals_full_convex_hull_baseline(seed, m):
    contacts = _random_sphere_grasp(seed, m)
    W, length = quality.primitive_wrenches(contacts, 0.5, np.zeros(3), n_edges=8)
    baseline = quality.epsilon_hull_baseline(W)
    eps = quality.epsilon(contacts, 0.5, np.zeros(3), n_edges=8)
    assert eps.length == length
    assert abs(eps.value - baseline) <= 1e-9 * max(baseline, 1e-12) + 1e-12
    lp = quality.closure_of_wrenches(W)
    assert (eps.value > 0) == lp.closed
    assert quality.closure_from_epsilon(eps, quality.wrench_rank(W)).closed == lp.closed
    if eps.value > 0:
        assert math.isclose(np.max(W @ eps.direction), eps.value, rel_tol=1e-12)  # the facet supports the GWS


def _opposed_grasp(seed, m):
    """Thumb-versus-fingers: alternate contacts scattered around +x and -x (tests.benchmarks.bench_quality)."""
    rng = np.random.default_rng(seed)
    d = np.array([[1.0 if i % 2 == 0 else -1.0, 0, 0] for i in range(m)]) + rng.normal(size=(m, 3)) * 0.45
    return _sphere_contacts(d, radius=0.035)


@pytest.mark.parametrize(
    ("seed", "m", "n_edges", "mu"),
    [(10, 10, 8, 0.5), (11, 10, 8, 0.5), (12, 7, 16, 0.3), (13, 10, 4, 1.0), (14, 12, 8, 0.2)],
)
def test_epsilon_of_opposed_grasps_equals_the_baseline(seed, m, n_edges, mu):
    """Elongated wrench spaces: the expansion stops with a fraction of the wrenches in its inner polytope."""
    W, _ = quality.primitive_wrenches(_opposed_grasp(seed, m), mu, np.zeros(3), n_edges=n_edges, length=0.035)
    eps = quality.epsilon_of_wrenches(W)
    baseline = quality.epsilon_hull_baseline(W)
    assert baseline > 0 and abs(eps.value - baseline) <= 1e-9 * baseline
    assert eps.n_hull_points <= len(W)


def test_epsilon_falls_back_to_one_qhull_hull_when_the_expansion_breaks(monkeypatch):
    """A floating-point inconsistency in the expansion (status ERROR) gives the same epsilon by one hull."""
    W, _ = quality.primitive_wrenches(_opposed_grasp(10, 10), 0.5, np.zeros(3), length=0.035)
    exact = quality.epsilon_of_wrenches(W)
    assert exact.iterations > 0 and exact.n_hull_points < len(W)  # the expansion stopped early
    real_expand, calls = epsilon_metric._epa.expand, []

    def broken_expand(*args):
        calls.append(1)
        return (epsilon_metric._EPA_ERROR, *real_expand(*args)[1:])

    monkeypatch.setattr(epsilon_metric._epa, "expand", broken_expand)
    rebuilt = quality.epsilon_of_wrenches(W)
    assert calls and rebuilt.n_hull_points == len(W)  # the fallback hulled every wrench
    assert rebuilt.value == pytest.approx(exact.value, rel=1e-12)
    assert rebuilt.value == pytest.approx(quality.epsilon_hull_baseline(W), rel=1e-9)


def test_epsilon_is_zero_with_qhulls_message_when_both_hulls_fail(monkeypatch):
    from scipy.spatial import QhullError

    W, _ = quality.primitive_wrenches(_opposed_grasp(10, 10), 0.5, np.zeros(3), length=0.035)
    real_expand = epsilon_metric._epa.expand
    monkeypatch.setattr(epsilon_metric._epa, "expand", lambda *a: (epsilon_metric._EPA_ERROR, *real_expand(*a)[1:]))

    def failing_hull(*args, **kwargs):
        raise QhullError("QH6154 Qhull precision error: initial simplex is flat (simulated)")

    monkeypatch.setattr(epsilon_metric, "ConvexHull", failing_hull)
    eps = quality.epsilon_of_wrenches(W)
    assert eps.value == 0.0 and "qhull failed (QH6154" in eps.reason


def test_epsilon_of_a_nearly_round_wrench_space():
    """Contacts all around a sphere: most wrenches are needed, the value is still the baseline's."""
    from tests.benchmarks.bench_gfo import spread

    d = spread(10) + np.random.default_rng(10).normal(size=(10, 3)) * 0.05
    W, _ = quality.primitive_wrenches(_sphere_contacts(d, 0.035), 0.5, np.zeros(3), length=0.035)
    eps = quality.epsilon_of_wrenches(W)
    assert len(W) // 2 < eps.n_hull_points <= len(W)
    assert abs(eps.value - quality.epsilon_hull_baseline(W)) <= 1e-9 * eps.value


def _stress_grasp(rng, kind):
    """Random grasps of 3-8 contacts: anywhere on a sphere, opposed, on the equator (planar) or on a box's faces."""
    m = int(rng.integers(3, 9))
    if kind == "sphere":
        d = rng.normal(size=(m, 3))
    elif kind == "opposed":
        d = np.array([[1.0 if i % 2 == 0 else -1.0, 0, 0] for i in range(m)]) + rng.normal(size=(m, 3)) * 0.45
    elif kind == "equator":
        a = rng.uniform(0, 2 * np.pi, m)
        d = np.c_[np.cos(a), np.sin(a), np.zeros(m)]
    else:
        d = np.zeros((m, 3))
        d[np.arange(m), rng.integers(0, 3, m)] = rng.choice([-1.0, 1.0], m)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = 0.03 * d + (1 - np.abs(d)) * rng.uniform(-0.02, 0.02, (m, 3)) if kind == "box" else 0.035 * d
    return [contact_from_normal(pi, -di) for pi, di in zip(p, d, strict=True)]


@pytest.mark.parametrize("kind", ["sphere", "opposed", "equator", "box"])
def test_epsilon_equals_the_baseline_on_random_and_degenerate_grasps(kind, monkeypatch):
    """40 random grasps per kind (mu 0.1-1, 4-16 cone edges): the value is the full hull's, never below it, and
    the expansion never needed its qhull fallback. Planar grasps and box faces give coplanar wrenches."""
    rng = np.random.default_rng(["sphere", "opposed", "equator", "box"].index(kind))
    real_expand, statuses = epsilon_metric._epa.expand, []

    def spy(*args):
        out = real_expand(*args)
        statuses.append(out[0])
        return out

    monkeypatch.setattr(epsilon_metric._epa, "expand", spy)
    for _ in range(40):
        mu, n_edges = float(rng.choice([0.1, 0.3, 0.5, 1.0])), int(rng.choice([4, 8, 16]))
        W, length = quality.primitive_wrenches(_stress_grasp(rng, kind), mu, np.zeros(3), n_edges=n_edges, length=0.035)
        eps, baseline = quality.epsilon_of_wrenches(W, length).value, quality.epsilon_hull_baseline(W)
        assert abs(eps - baseline) <= 1e-9 * baseline + 1e-12
        assert eps >= baseline * (1 - 1e-12) - 1e-15  # the offset of a true supporting plane: never below epsilon
    assert statuses and epsilon_metric._EPA_ERROR not in statuses


def test_expansion_keeps_a_true_convex_hull():
    """The inner polytope `_epa.expand` leaves (every facet returned with an unlimited band) is the convex hull
    of its vertices: the same facets as qhull's hull of those points, each plane through its vertices."""
    from scipy.spatial import ConvexHull

    P = np.random.default_rng(3).normal(size=(60, 6))  # general position: qhull's hull is simplicial
    P[:, 0] *= 3.0  # elongated, so the expansion stops with part of the points
    h = P @ epsilon_metric._DIRECTIONS.T
    k = int(np.argmin(h.max(axis=0)))
    status, lower, value, _, V, N, O, members, _ = epsilon_metric._epa.expand(
        P, P, float(h.max(axis=0)[k]), epsilon_metric._DIRECTIONS[k], 1e-12, np.inf
    )
    V, N, O = np.frombuffer(V, np.int32).reshape(-1, 6), np.frombuffer(N).reshape(-1, 6), np.frombuffer(O)
    used = np.unique(V)
    assert status == 0 and len(used) == members < len(P)
    hull = ConvexHull(P[used])
    assert {frozenset(used[s]) for s in hull.simplices} == {frozenset(v) for v in V}
    assert np.abs(np.einsum("fk,fvk->fv", N, P[V]) - O[:, None]).max() < 1e-12  # planes through their vertices
    assert np.all(P[used] @ N.T <= O + 1e-12)  # every vertex below every plane: convex
    assert lower == pytest.approx(O.min()) and value <= lower + 1e-12
    assert lower == pytest.approx(float(np.min(-ConvexHull(P).equations[:, 6])), rel=1e-12)  # the full hull's


def test_expansion_rejects_bad_input_and_reports_flat_points():
    with pytest.raises(ValueError, match="7 or more points"):
        epsilon_metric._epa.expand(np.zeros((5, 6)), np.zeros((5, 6)), 1.0, np.ones(6) / 6**0.5, 1e-12, 0.0)
    bad = np.random.default_rng(0).normal(size=(20, 6))
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="finite"):
        epsilon_metric._epa.expand(bad, bad, 1.0, np.eye(6)[0], 1e-12, 0.0)
    flat = np.random.default_rng(0).normal(size=(20, 6))
    flat[:, 5] = 0.0  # rank 5: no first simplex
    assert epsilon_metric._epa.expand(flat, flat, 1.0, np.eye(6)[0], 1e-12, 0.0)[0] == epsilon_metric._EPA_ERROR


def test_epsilon_is_zero_with_a_reason_for_degenerate_grasps():
    two = _sphere_contacts([[1, 0, 0], [-1, 0, 0]])
    eps = quality.epsilon(two, 0.5, np.zeros(3))
    assert eps.value == 0.0 and "span only 5" in eps.reason


def _box_pair(N, mu, **kw):
    """Two antipodal contacts squeezing a box along x, gravity -z, normal force capped at N."""
    pair = [contact_from_normal([0.02, 0, 0], [-1, 0, 0]), contact_from_normal([-0.02, 0, 0], [1, 0, 0])]
    return gfo.force_problem(pair, np.zeros(6), p_world_ref=np.zeros(3), mu=mu, **kw)


def test_max_payload_of_a_squeezed_box_is_two_mu_n():
    N, mu = 5.0, 0.4
    result = quality.max_payload(_box_pair(N, mu, f_max=N), p_world_com=np.zeros(3))
    assert result.status == "bounded"
    assert math.isclose(result.weight, 2 * mu * N, rel_tol=1e-6)
    assert math.isclose(result.mass, 2 * mu * N / 9.81, rel_tol=1e-6)
    assert set(result.limiting) == {"friction", "force_cap"}
    assert result.forces.equilibrium_residual <= 1e-6
    unbounded = quality.max_payload(_box_pair(N, mu), p_world_com=np.zeros(3))
    assert unbounded.status == "unbounded" and unbounded.weight == math.inf


def test_max_payload_limited_by_torque_names_the_joint():
    # each contact driven by its own joint with Jacobian column = 0.05 m along the contact normal and the
    # world z tangent: tau_j = 0.05 (f_n + f_z); limit 0.1 N m; with mu = 0.4: f_z = 0.4 f_n, so
    # 0.05 * 1.4 f_n <= 0.1 -> f_n <= 1.4286 N, payload = 2 * 0.4 * f_n = 1.142857 N
    problem = _box_pair(1.0, 0.4)
    J = np.zeros((6, 2))
    for i in range(2):
        R = problem.R_world_contact[i]
        J[3 * i : 3 * i + 3, i] = 0.05 * (R.T @ np.array([0, 0, 1.0]) + np.array([0, 0, 1.0]))
    problem = gfo.force_problem(
        [contact_from_normal([0.02, 0, 0], [-1, 0, 0]), contact_from_normal([-0.02, 0, 0], [1, 0, 0])],
        np.zeros(6),
        p_world_ref=np.zeros(3),
        mu=0.4,
        J_h=J,
        tau_max=[0.1, 0.1],
        joint_names=["left", "right"],
    )
    result = quality.max_payload(problem, p_world_com=np.zeros(3))
    fn = 0.1 / (0.05 * 1.4)
    assert math.isclose(result.weight, 2 * 0.4 * fn, rel_tol=1e-6)
    assert "torque" in result.limiting and set(result.limiting_joints) == {"left", "right"}


def _cylinder_contacts(azimuths_deg, heights, radius=0.035):
    contacts = []
    for a, z in zip(np.deg2rad(azimuths_deg), heights, strict=True):
        radial = np.array([math.cos(a), math.sin(a), 0.0])
        contacts.append(contact_from_normal(radius * radial + [0, 0, z], -radial))
    return contacts


def _balanced_layout():
    """All five at z = 0: thumb proximal at 180 deg, fingers at +-phi / 0, thumb medial opposing the rest."""
    f = DOC001_NORMALS

    def rest(phi):
        u = lambda deg: np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])  # noqa: E731
        return f[0] * u(180) + f[2] * u(phi) + f[3] * u(0) + f[4] * u(-phi)

    phi = brentq(lambda p: np.linalg.norm(rest(p)) - f[1], 60, 120)
    s = -rest(phi) / f[1]
    medial = math.degrees(math.atan2(s[1], s[0]))
    return _cylinder_contacts([180, medial, phi, 0, -phi], [0, 0, 0, 0, 0])


def test_document_001_least_friction_closed_form_and_socp():
    weight = gfo.object_wrench(3.0, np.zeros(3), np.zeros(3))  # axis vertical, centre of mass at the origin
    closed_form = DOC001_WEIGHT / DOC001_NORMALS.sum()
    assert math.isclose(closed_form, 0.36880, abs_tol=1e-5)
    balanced = quality.min_friction(_balanced_layout(), DOC001_NORMALS, weight, np.zeros(3))
    assert math.isclose(balanced, closed_form, rel_tol=1e-6)
    opposed = _cylinder_contacts([150, 210, 20, 0, -20], [-0.02, 0.01, 0.03, 0.0, -0.03])
    mu_opposed = quality.min_friction(opposed, DOC001_NORMALS, weight, np.zeros(3))
    assert mu_opposed > closed_form
    assert math.isclose(mu_opposed, _cvxpy_min_friction(opposed, DOC001_NORMALS, weight), rel_tol=1e-5)


def _cvxpy_min_friction(contacts, fn, w):
    m = len(contacts)
    ft, kappa = cp.Variable((m, 2)), cp.Variable()
    f = cp.hstack([cp.hstack([ft[i], fn[i]]) for i in range(m)])
    cons = [grasp_matrix(contacts, np.zeros(3)) @ f == -w] + [cp.norm(ft[i]) <= kappa * fn[i] for i in range(m)]
    prob = cp.Problem(cp.Minimize(kappa), cons)
    prob.solve(solver=cp.CLARABEL)
    return float(prob.value)


def _closure_t_highs(W):
    """The same LP solved independently with scipy's HiGHS: max t s.t. W^T l = 0, sum l = 1, l >= t."""
    from scipy.optimize import linprog

    W = W / np.abs(W).max()
    n = W.shape[0]
    A_eq = np.vstack([np.hstack([W.T, np.zeros((6, 1))]), np.hstack([np.ones(n), 0.0])])
    b_eq = np.concatenate([np.zeros(6), [1.0]])
    A_ub = np.hstack([-np.eye(n), np.ones((n, 1))])
    c = np.zeros(n + 1)
    c[-1] = -1.0
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(n), A_eq=A_eq, b_eq=b_eq, bounds=[(None, None)] * (n + 1), method="highs")
    return -res.fun if res.status == 0 else None


def test_closure_lp_matches_an_independent_solver():
    from app.core.quality import closure_of_wrenches

    rng = np.random.default_rng(7)
    for trial in range(40):
        W = rng.normal(size=(12 + trial, 6))
        if trial % 3 == 0:
            W[:, 0] = np.abs(W[:, 0])  # all on one side: open
        ours = closure_of_wrenches(W)
        reference = _closure_t_highs(W)
        if reference is None:
            assert not ours.closed
        else:
            assert ours.t == pytest.approx(reference, abs=1e-7)
            assert ours.closed == (reference > 1e-9)


# --- library hands: epsilon of real grasps, no qhull output -----------------------------------------


def _library_presets():
    from app.core.library import list_library_hands

    return [(e.id, gp["name"]) for e in list_library_hands() for gp in e.metadata.get("grasp_presets", [])]


def _closed_plan(hand_id, preset_name, *, dx=0.0, quality_on=True, **overrides):
    from app.core.library import get_hand
    from app.core.objects import pose_from
    from app.core.plan import GraspRequest, plan_grasp
    from app.core.presets import grasp_preset

    hand = get_hand(hand_id)
    preset = grasp_preset(hand, preset_name)
    obj = preset.grasp_object()
    if dx:
        position = np.asarray(preset.position) + [dx, 0.0, 0.0]
        obj = obj.with_pose(pose_from(position, preset.wxyz))
    request = dict(
        hand=hand,
        q=preset.q_open(hand),
        close=True,
        obj=obj,
        margin=preset.margin,
        gravity=np.asarray(preset.gravity, dtype=float),
        quality=quality_on,
    )
    request.update(overrides)
    return hand, obj, plan_grasp(GraspRequest(**request))


@pytest.mark.parametrize(("hand_id", "preset_name"), _library_presets())
def test_epsilon_of_library_grasps_equals_the_baseline_and_qhull_stays_silent(hand_id, preset_name, capfd):
    _, obj, plan = _closed_plan(hand_id, preset_name)  # quality on: closure, epsilon and payload
    out, err = capfd.readouterr()
    assert "qhull" not in (out + err).lower() and "precision" not in (out + err).lower()
    if not plan.contacts:
        pytest.skip("the preset does not touch")
    W, _ = quality.primitive_wrenches(
        list(plan.contacts),
        obj.mu,
        plan.p_world_ref,
        length=obj.characteristic_length,
        R_world_ref=obj.T_world_object[:3, :3],
    )
    baseline = quality.epsilon_hull_baseline(W)
    assert abs(plan.epsilon.value - baseline) <= 1e-9 * max(baseline, 1e-12)
    lp = quality.closure_of_wrenches(W)  # the plan reads closure from ε; the LP must agree
    assert plan.closure.closed == lp.closed and plan.closure.rank == lp.rank


@pytest.mark.parametrize(
    ("hand_id", "preset_name"), [("tri8", "sphere60"), ("tri9", "cylinder_envelope"), ("dhmn5", "bottle")]
)
def test_epsilon_and_closure_do_not_change_when_the_whole_scene_turns(hand_id, preset_name):
    """The same grasp with hand, object and gravity turned together by a rotation: the cone pyramids are fixed on
    the object (primitive_wrenches' R_world_ref), so epsilon and closure stay; pyramids oriented by the world
    axes (the contacts' own frames) read another epsilon for the same contacts."""
    from scipy.spatial.transform import Rotation

    from app.core.plan import GraspRequest, plan_grasp
    from app.core.presets import grasp_preset

    hand, obj, plan = _closed_plan(hand_id, preset_name)
    preset = grasp_preset(hand, preset_name)
    assert plan.epsilon is not None and plan.epsilon.value > 0
    turned = []
    for seed in (1, 2):
        T = np.eye(4)
        T[:3, :3] = Rotation.random(random_state=seed).as_matrix()
        request = GraspRequest(
            hand=hand,
            q=plan.q,
            T_world_hand=T,
            obj=obj.with_pose(T @ obj.T_world_object),
            margin=preset.margin,
            gravity=T[:3, :3] @ np.asarray(preset.gravity, dtype=float),
        )
        again = plan_grasp(request)
        assert len(again.contacts) == len(plan.contacts)
        assert again.epsilon.value == pytest.approx(plan.epsilon.value, rel=1e-6)
        assert again.closure.closed == plan.closure.closed
        world_axes, _ = quality.primitive_wrenches(
            list(again.contacts), obj.mu, again.p_world_ref, length=obj.characteristic_length
        )
        turned.append(quality.epsilon_of_wrenches(world_axes, obj.characteristic_length).value)
    assert max(abs(e / plan.epsilon.value - 1) for e in turned) > 1e-3  # what the world-axis pyramids gave


# --- maximum payload: unbounded when free contact forces carry the load; bounded checked by bisection --------------


def _palm_grasp(gravity):
    """A 35 mm object on a palm contact (no joint: its force costs no torque) held by two three-joint fingers."""
    centre = np.zeros(3)
    palm = contact_from_normal([-0.035, 0, 0], [1, 0, 0])
    fingers = [
        contact_from_normal(
            0.035 * np.array([math.cos(a), math.sin(a), 0.0]), -np.array([math.cos(a), math.sin(a), 0.0])
        )
        for a in np.deg2rad([60, -60])
    ]
    J = np.zeros((9, 6))  # contact-frame rows (palm, finger 1, finger 2) x joints; full-rank 3x3 blocks per finger
    rng = np.random.default_rng(3)
    for i in (1, 2):
        J[3 * i : 3 * i + 3, 3 * (i - 1) : 3 * i] = 0.04 * (np.eye(3) + 0.3 * rng.normal(size=(3, 3)))
    problem = gfo.force_problem(
        [palm, *fingers],
        np.zeros(6),
        p_world_ref=centre,
        mu=0.5,
        margin=1.2,
        J_h=J,
        tau_max=np.full(6, 0.2),
        joint_names=[f"j{k}" for k in range(6)],
    )
    return problem, centre, np.asarray(gravity, dtype=float)


def _largest_feasible_weight(problem, com, gravity, hi):
    """Bisection on the weight with the grasp-force SOCP (gfo.solve) at each weight: (largest feasible, lo, hi)."""
    g = np.linalg.norm(gravity)

    def holds(weight):
        loaded = replace(problem, w_ext=gfo.object_wrench(weight / g, com, problem.p_world_ref, gravity))
        return gfo.solve(loaded, "socp", diagnose=False).status == "feasible"

    lo = 0.0
    assert holds(lo) and not holds(hi)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    return lo, holds


def test_payload_carried_by_a_palm_contact_is_unbounded():
    problem, com, g = _palm_grasp([-9.81, 0, 0])  # the weight presses the object onto the palm
    result = quality.max_payload(problem, com, g)
    assert result.status == "unbounded" and result.weight == math.inf and result.mass == math.inf
    assert "palm" in result.reason


def test_payload_bounded_by_torque_limits_agrees_with_bisection_on_the_force_socp():
    problem, com, g = _palm_grasp([0, 0, -9.81])  # sideways to the palm: the fingers must squeeze, torque binds
    result = quality.max_payload(problem, com, g)
    assert result.status == "bounded" and "torque" in result.limiting and result.limiting_joints
    weight, holds = _largest_feasible_weight(problem, com, g, hi=4 * result.weight)
    assert result.weight == pytest.approx(weight, rel=1e-5)
    assert holds(0.999 * result.weight) and not holds(1.001 * result.weight)


def test_payload_of_quad4_pressed_onto_its_palm_is_unbounded():
    """The issue's case: quad4's 3 kg cylinder 3 mm toward the palm, gravity -x (into the palm), margin 1.2.

    The cylinder then sits 2.5 mm inside the palm, beyond the default penetration tolerance (such a plan is
    `penetrating` and claims no quality); the case is about the palm's torque-free contact, so the test
    allows 3 mm and checks that the plan says how deep the palm is."""
    _, _, plan = _closed_plan(
        "quad4", "cylinder3kg", dx=-0.003, gravity=np.array([-9.81, 0, 0]), margin=1.2, penetration_tolerance=0.003
    )
    assert "palm" in [c.link for c in plan.contacts]
    palm = min(c.gap for c in plan.contacts if c.link == "palm")
    assert any(f"link 'palm' is {-palm * 1e3:.2f} mm inside" in w for w in plan.warnings), plan.warnings
    assert plan.payload.status == "unbounded" and plan.payload.weight == math.inf


def test_payload_of_library_grasps_agrees_with_bisection_on_the_pipeline():
    """tri8's document grasp (torque-limited): just below the payload the plan is feasible, just above it is not."""
    from app.core.plan import GraspRequest, plan_grasp
    from app.core.presets import grasp_preset

    hand, obj, plan = _closed_plan("tri8", "sphere60")
    preset = grasp_preset(hand, "sphere60")
    payload = plan.payload
    assert payload.status == "bounded" and "torque" in payload.limiting

    def feasible(mass):
        request = GraspRequest(
            hand=hand,
            q=plan.q,
            obj=replace(obj, mass=mass),
            margin=preset.margin,
            gravity=np.asarray(preset.gravity, dtype=float),
            quality=False,
        )
        return plan_grasp(request).status == "feasible"

    assert feasible(0.999 * payload.mass) and not feasible(1.001 * payload.mass)


def test_exact_unboundedness_test_sees_a_26_micron_lever_as_bounded():
    """position_tolerance=0: a palm contact 26 um off the line under the centre 'bounds' the payload (at ~1e5 N)."""
    problem, com, g = _palm_grasp([-9.81, 0, 0])
    com_off = com + [0.0, 0.0, 26e-6]
    exact = quality.max_payload(problem, com_off, g, position_tolerance=0.0)
    assert exact.status == "bounded" and exact.weight > 1e3
    assert quality.max_payload(problem, com_off, g).status == "unbounded"
