"""Grasp force optimisation: document 000's example, SOCP against cvxpy, limits and infeasibility reasons.

Document 000 (sphere of diameter 60 mm, three contacts on a great circle, mu = 0.3, lambda = 1.2,
F_0 = [0.15, 0.173, 0.3, 0, 0, 0], alpha_0 = 0.3 * 1, beta = 1.2) prints the final forces
F1 = [-0.025, 0.1, 0.59], F2 = [0.075, 0.1, 0.54], F3 = [-0.05, 0.1, 0.46] N.
Contacts at 30, 150, 270 deg in the x-y plane, radius 0.03 m, z = inward normal, x = the in-plane
tangent pointing counter-clockwise (direction of increasing angle), y = z x x = -world z: with this
convention the printed tangential components have the signs and sizes of the method's output.
- The method converges after 3 scalings (alpha = 0.3 * 1.2^3) to
  F1 = [-0.0249, 0.1000, 0.5905], F2 = [0.0749, 0.1000, 0.5039], F3 = [-0.0500, 0.1000, 0.4607] N:
  every printed component agrees to the printed rounding except F2's normal force, printed 0.54,
  computed 0.5039 (0.036 N, 7 % high).
- The printed forces violate the document's own equilibrium G F + F_0 = 0: residual
  [+0.0317, -0.0186, 0.0000, 0, 0, 0] (N, N m): the world x and y force equations are off by
  0.032 N and 0.019 N (|r| = 0.037 N, 10 % of |F_0| = 0.378 N), consistent with an extra 0.036 N
  along contact 2's normal (0.866, -0.5, 0); the z-force and the three moment equations hold.
- The printed forces do lie inside the tightened cones (margins 0.044, 0.010, 0.004 N).
"""

import math

import cvxpy as cp
import numpy as np
import pytest

from app.core import gfo
from app.core.errors import InvalidInputError
from app.core.gfo import socp
from app.core.gfo.diagnose import diagnose
from app.core.grasp import Contact, cone_margin, contact_from_normal, grasp_matrix

DOC000_PRINTED = np.array([[-0.025, 0.1, 0.59], [0.075, 0.1, 0.54], [-0.05, 0.1, 0.46]])  # N, contact frames
DOC000_F0 = np.array([0.15, 0.173, 0.3, 0.0, 0.0, 0.0])  # N, N m


def _doc000_contacts():
    contacts = []
    for a in np.deg2rad([30.0, 150.0, 270.0]):
        p = 0.03 * np.array([math.cos(a), math.sin(a), 0.0])
        contacts.append(contact_from_normal(p, -p, tangent_hint=[-math.sin(a), math.cos(a), 0.0]))
    return contacts


def _doc000_problem(**kw):
    return gfo.force_problem(_doc000_contacts(), DOC000_F0, p_world_ref=np.zeros(3), mu=0.3, margin=1.2, **kw)


def test_document_000_iterative_meets_equilibrium_and_tightened_cones():
    problem = _doc000_problem()
    sol = gfo.solve(problem, "iterative", alpha0=0.3, beta=1.2)
    assert sol.feasible and sol.method == "iterative"
    assert sol.equilibrium_residual <= 1e-9
    assert np.all(sol.cone_margin >= 0) and np.all(sol.normal_force > 0)
    # minimality: one scaling fewer leaves some force outside its tightened cone
    G = problem.G
    G_pinv = np.linalg.pinv(G)
    on_normals = np.tile([0.0, 0.0, 1.0], 3)  # document 000: alpha weights the normal components
    f_prev = -G_pinv @ DOC000_F0 + (np.eye(9) - G_pinv @ G) @ (0.3 * 1.2 ** (sol.iterations - 1) * on_normals)
    assert np.min(cone_margin(f_prev.reshape(3, 3), 0.3, 1.2)) < 0
    assert sol.iterations == 3  # alpha = 0.3 * 1.2^3


def _rotated_about_normals(contacts, angles):
    """The same contacts with each frame turned by angles[i] (rad) about its normal: another tangent choice."""
    out = []
    for c, a in zip(contacts, angles, strict=True):
        Rz = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
        out.append(Contact(c.p_world, c.R_world_contact @ Rz))
    return out


def test_iterative_forces_do_not_depend_on_the_tangent_convention():
    """alpha weights the normals, so turning the tangents x, y about each normal leaves the world forces alone
    (weighting every component would add alpha (x_i + y_i) along tangents that differ between conventions)."""
    corners = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / math.sqrt(3)  # a tetrahedron's
    contacts = [contact_from_normal(0.03 * d, -d) for d in corners]
    w = gfo.object_wrench(0.1, [0.002, 0, 0], np.zeros(3), disturbance=[0.1, 0, 0, 0, 0.001, 0])
    problem = gfo.force_problem(contacts, w, p_world_ref=np.zeros(3), mu=0.5, margin=1.2)
    turned = gfo.force_problem(
        _rotated_about_normals(contacts, [0.4, 2.0, -1.1, 0.7]), w, p_world_ref=np.zeros(3), mu=0.5, margin=1.2
    )
    a, b = gfo.solve(problem, "iterative"), gfo.solve(turned, "iterative")
    assert a.feasible and b.feasible and a.iterations == b.iterations
    assert np.allclose(a.f_world, b.f_world, atol=1e-12)
    assert np.allclose(a.normal_force, b.normal_force, atol=1e-12)


def test_document_000_example_is_the_same_whether_alpha_weights_the_normals_or_every_component():
    """In 000's symmetric example the tangential parts of alpha = 0.3 * 1 (equal forces along -z and a pure
    moment about z) lie in G's row space: the projector removes them, so both readings give the same forces."""
    G = grasp_matrix(_doc000_contacts(), np.zeros(3))
    null = np.eye(9) - np.linalg.pinv(G) @ G
    assert np.allclose(null @ np.tile([1.0, 1.0, 0.0], 3), 0.0, atol=1e-12)
    every = -np.linalg.pinv(G) @ DOC000_F0 + null @ (0.3 * 1.2**3 * np.ones(9))
    assert np.allclose(gfo.solve(_doc000_problem(), "iterative").f_contact.reshape(-1), every, atol=1e-12)


def test_iterative_method_stops_when_scaling_only_pushes_a_contact_out():
    """Contacts at 0, 90 and 225 degrees on a sphere's equator, mu = 0.1, holding 0.1 N along -z. Equal normal
    weights are not an internal force (the normals sum to (-0.29, -0.29, 0)): their projection onto G's null
    space tilts contacts 0 and 1 outside their cones, so large alphas fail. The method stops once scaling makes
    them worse and names them; weights (1, 1, sqrt 2), a true internal squeeze, succeed, as does the socp."""
    a = math.radians(225)
    contacts = [
        contact_from_normal([0.03, 0, 0], [-1, 0, 0]),
        contact_from_normal([0, 0.03, 0], [0, -1, 0]),
        contact_from_normal([0.03 * math.cos(a), 0.03 * math.sin(a), 0], [-math.cos(a), -math.sin(a), 0]),
    ]
    problem = gfo.force_problem(contacts, [0, 0, -0.1, 0, 0, 0], p_world_ref=np.zeros(3), mu=0.1, margin=1.0)
    G = problem.G
    d = (np.eye(9) - np.linalg.pinv(G) @ G)[:, [2, 5, 8]] @ np.ones(3)  # the direction the method scales
    out = cone_margin(d.reshape(3, 3), 0.1, 1.0) < 0
    assert list(np.flatnonzero(out)) == [0, 1]  # independent check that no large alpha can succeed
    sol = gfo.solve(problem, "iterative", max_iter=200)
    assert sol.status == "infeasible" and sol.causes == ("friction",)
    assert 1 <= sol.iterations < 200 and "document 000's iterative method cannot reach" in sol.reason
    assert "contact(s) 0, 1 " in sol.reason
    assert gfo.solve(problem, "socp").feasible
    squeeze = gfo.solve(problem, "iterative", alpha0=[1.0, 1.0, math.sqrt(2)])
    assert squeeze.feasible and squeeze.equilibrium_residual < 1e-12 and squeeze.cone_margin.min() >= 0
    with pytest.raises(InvalidInputError, match="alpha0 must be one positive number or one per contact"):
        gfo.solve(problem, "iterative", alpha0=[1.0, 1.0])


def test_document_000_printed_forces_against_its_equations():
    ours = gfo.solve(_doc000_problem(), "iterative").f_contact
    G = grasp_matrix(_doc000_contacts(), np.zeros(3))
    residual = G @ DOC000_PRINTED.reshape(-1) + DOC000_F0
    # all moment equations and the z-force equation hold; x, y force equations are off by ~0.03 / 0.02 N
    assert np.all(np.abs(residual[2:]) < 1e-12)
    assert abs(residual[0] - 0.0317) < 5e-4 and abs(residual[1] + 0.0186) < 5e-4
    # printed components agree with the method to rounding, except contact 2's normal force
    deviation = np.abs(DOC000_PRINTED - ours)
    deviation_f2n = deviation[1, 2]
    deviation[1, 2] = 0.0
    assert np.all(deviation <= 0.006)  # printed to 2 significant digits
    assert 0.03 < deviation_f2n < 0.04
    assert np.all(cone_margin(DOC000_PRINTED, 0.3, 1.2) > 0)


def test_document_000_socp_is_no_worse_than_the_iterative_method():
    problem = _doc000_problem()
    socp, it = gfo.solve(problem, "socp"), gfo.solve(problem, "iterative")
    assert socp.feasible and socp.equilibrium_residual <= 1e-6 and np.all(socp.cone_margin >= -1e-7)
    assert socp.total_normal_force <= it.total_normal_force + 1e-7


def _random_instance(seed, m=5, n=8, with_caps=False):
    """A closed grasp on a 30 mm sphere with random weight, Jacobian and limits that allow a solution."""
    rng = np.random.default_rng(seed)
    directions = rng.normal(size=(m, 3)) + np.array([[0, 0, 0]])
    contacts = [contact_from_normal(0.03 * d / np.linalg.norm(d), -d) for d in directions]
    w = gfo.object_wrench(
        rng.uniform(0.05, 0.3),
        rng.normal(size=3) * 0.003,
        np.zeros(3),
        disturbance=np.concatenate([rng.normal(size=3) * 0.2, rng.normal(size=3) * 0.002]),
    )
    J = rng.normal(size=(3 * m, n)) * 0.04
    free = gfo.solve(gfo.force_problem(contacts, w, p_world_ref=np.zeros(3), mu=0.6, J_h=J), "socp")
    tau_max = np.abs(free.joint_torque) * rng.uniform(1.0, 3.0, n) + 0.01
    tau_max[0] = np.nan  # unknown limit
    kw = {"f_max": np.max(free.normal_force) * 1.5} if with_caps else {}
    offset = rng.normal(size=n) * 0.002
    return gfo.force_problem(
        contacts, w, p_world_ref=np.zeros(3), mu=0.6, margin=1.1, J_h=J, tau_max=tau_max, tau_offset=offset, **kw
    )


def _cvxpy_optimum(p: gfo.ForceProblem, objective: str) -> float:
    m = p.n_contacts
    f = cp.Variable((m, 3))
    t = cp.Variable()
    cons = [p.G @ cp.reshape(f, (3 * m,), order="C") == -p.w_ext, f[:, 2] >= 0]
    shift = t if objective == "max_margin" else 0
    cons += [cp.norm(f[i, :2]) <= p.mu[i] / p.margin * f[i, 2] - shift for i in range(m)]
    if p.J_h is not None:
        tau = p.tau_offset + p.J_h.T @ cp.reshape(f, (3 * m,), order="C")
        lim = np.isfinite(p.tau_max)
        cons += [cp.abs(tau[lim]) <= p.tau_max[lim]]
    if p.f_max is not None:
        cons += [f[:, 2] <= p.f_max]
    if objective == "max_margin":
        prob = cp.Problem(cp.Maximize(t), cons)
    else:
        prob = cp.Problem(cp.Minimize(cp.sum(f[:, 2])), cons)
    prob.solve(solver=cp.CLARABEL)
    assert prob.status == "optimal"
    return float(prob.value)


@pytest.mark.parametrize("seed", range(4))
def test_socp_matches_cvxpy_and_respects_every_limit(seed):
    problem = _random_instance(seed, with_caps=seed % 2 == 1)
    sol = gfo.solve(problem, "socp")
    assert sol.feasible, sol.reason
    assert sol.equilibrium_residual <= 1e-6
    assert np.min(sol.cone_margin) >= -1e-7 and np.min(sol.normal_force) >= -1e-9
    known = np.isfinite(sol.torque_limit)
    assert np.all(np.abs(sol.joint_torque[known]) <= sol.torque_limit[known] + 1e-7)
    assert np.isnan(sol.torque_utilisation[0]) and np.all(sol.torque_utilisation[known] <= 1 + 1e-7)
    if problem.f_max is not None:
        assert np.all(sol.normal_force <= problem.f_max + 1e-7)
    assert math.isclose(sol.total_normal_force, _cvxpy_optimum(problem, "min_normal"), rel_tol=1e-5, abs_tol=1e-7)


def test_max_margin_matches_cvxpy():
    problem = _random_instance(7, with_caps=True)
    sol = gfo.solve(problem, "socp", objective="max_margin")
    assert sol.feasible and sol.equilibrium_residual <= 1e-6
    assert math.isclose(np.min(sol.cone_margin), _cvxpy_optimum(problem, "max_margin"), rel_tol=1e-5)
    with pytest.raises(InvalidInputError, match="needs bounded forces"):
        gfo.solve(_random_instance(7), "socp", objective="max_margin")


def test_cached_solver_update_gives_the_same_answer_as_a_fresh_solver():
    a, b = _random_instance(11), _random_instance(12)
    gfo.clear_cache()
    gfo.solve(a, "socp")
    updated = gfo.solve(b, "socp")  # same structure: data update in place
    assert len(socp._CACHE) == 1
    gfo.clear_cache()
    fresh = gfo.solve(b, "socp")
    assert updated.equilibrium_residual <= 1e-6 and np.min(updated.cone_margin) >= -1e-7
    assert math.isclose(updated.total_normal_force, fresh.total_normal_force, rel_tol=1e-6)


def _hand(limit_index: float):
    """Doc 000's grasp held by a 3-finger hand, 2 joints per finger; joint 'index_mcp' drives contact 0."""
    rng = np.random.default_rng(5)
    J = np.zeros((9, 6))
    for i in range(3):
        J[3 * i : 3 * i + 3, 2 * i : 2 * i + 2] = rng.normal(size=(3, 2)) * 0.05
    names = ["index_mcp", "index_pip", "middle_mcp", "middle_pip", "thumb_mcp", "thumb_pip"]
    limits = np.array([limit_index, 1.0, 1.0, 1.0, 1.0, 1.0])
    return _doc000_problem(J_h=J, tau_max=limits, joint_names=names)


def test_torque_limit_too_small_names_the_joint():
    ok = gfo.solve(_hand(1.0), "socp")
    assert ok.feasible
    need = abs(ok.joint_torque[0])
    sol = gfo.solve(_hand(0.01 * need), "socp")
    assert sol.status == "infeasible" and sol.causes == ("torque",)
    assert sol.limiting_joints == ("index_mcp",) and "index_mcp" in sol.reason
    assert sol.torque_utilisation[0] > 1 and sol.torque_excess > 0
    iterative = gfo.solve(_hand(0.01 * need), "iterative")
    assert iterative.causes == ("torque",) and "index_mcp" in iterative.limiting_joints


def test_friction_force_cap_and_geometry_reasons():
    contacts = _doc000_contacts()
    weight = gfo.object_wrench(0.5, np.zeros(3), np.zeros(3), gravity=[0, 0, -9.81])
    slippery = gfo.force_problem(contacts, weight, p_world_ref=np.zeros(3), mu=0.0)
    sol = gfo.solve(slippery, "socp")
    assert sol.causes == ("friction",) and "friction" in sol.reason
    # with a cap of 1 N per contact, friction mu = 0.5 can hold at most 3 * 0.5 * 1 = 1.5 N < 4.9 N
    capped = gfo.force_problem(contacts, weight, p_world_ref=np.zeros(3), mu=0.5, f_max=1.0)
    assert gfo.solve(capped, "socp").causes == ("force_cap",)  # friction alone (uncapped) would hold it
    one_side = [contact_from_normal([0, 0, -0.03], [0, 0, 1]), contact_from_normal([0.01, 0, -0.028], [0, 0, 1])]
    sideways = gfo.object_wrench(0.1, np.zeros(3), np.zeros(3), gravity=[0, 0, 9.81])  # pulls away from both
    sol = gfo.solve(gfo.force_problem(one_side, sideways, p_world_ref=np.zeros(3), mu=1.0), "socp")
    assert sol.causes == ("geometry",)


def test_soft_finger_resists_torque_about_the_contact_axis():
    pair = [contact_from_normal([0.03, 0, 0], [-1, 0, 0]), contact_from_normal([-0.03, 0, 0], [1, 0, 0])]
    twist = np.array([0, 0, 0, 0.01, 0, 0])  # N m about the line through both contacts
    point = gfo.solve(gfo.force_problem(pair, twist, p_world_ref=np.zeros(3), mu=0.5), "socp")
    assert not point.feasible
    soft = gfo.solve(
        gfo.force_problem(pair, twist, p_world_ref=np.zeros(3), mu=0.5, model="soft", torsion_mu=0.005), "socp"
    )
    assert soft.feasible and soft.equilibrium_residual <= 1e-6 and np.min(soft.cone_margin) >= -1e-7
    # elliptic cone: |m_n| <= torsion_mu f_n, the two moments share 0.01 N m -> f_n >= 0.01 / (2 * 0.005)
    assert math.isclose(soft.total_normal_force, 2.0, rel_tol=1e-5)


def test_object_wrench_moment_and_input_errors():
    w = gfo.object_wrench(2.0, [0.1, 0, 0], np.zeros(3))
    assert np.allclose(w, [0, 0, -19.62, 0, 19.62 * 0.1, 0])
    with pytest.raises(InvalidInputError, match="valid: socp, iterative"):
        gfo.solve(_doc000_problem(), "magic")
    with pytest.raises(InvalidInputError, match="valid: min_normal, max_margin"):
        gfo.solve(_doc000_problem(), "socp", objective="fast")


def test_rank_deficient_pinch_is_solved_by_both_methods():
    """Two antipodal contacts: G has rank 5 (no moment about the contact line). The weight is still held;
    a moment about that line is not (the 'geometry' cause)."""
    from app.core.gfo import force_problem, object_wrench, solve
    from app.core.grasp import contact_from_normal, grasp_matrix

    contacts = [contact_from_normal([0.02, 0, 0], [-1, 0, 0]), contact_from_normal([-0.02, 0, 0], [1, 0, 0])]
    assert np.linalg.matrix_rank(grasp_matrix(contacts, np.zeros(3))) == 5
    w = object_wrench(0.05, np.zeros(3), np.zeros(3))
    problem = force_problem(contacts, w, p_world_ref=np.zeros(3), mu=0.6, margin=1.2)
    for method in ("socp", "iterative"):
        sol = solve(problem, method)
        assert sol.status == "feasible", (method, sol.reason)
        assert sol.equilibrium_residual < 1e-6 and sol.cone_margin.min() > -1e-7
    # closed form: each contact carries half the weight tangentially, normal force = (m g / 2) / (mu / lambda)
    assert solve(problem, "socp").normal_force == pytest.approx([0.05 * 9.81 / 2 / 0.5] * 2, rel=1e-6)
    twist = force_problem(contacts, w + np.array([0, 0, 0, 0.01, 0, 0]), p_world_ref=np.zeros(3), mu=0.6)
    sol = solve(twist, "socp")
    assert sol.status == "infeasible" and sol.causes == ("geometry",)


def _counting_run_socp(monkeypatch):
    calls = []
    real = socp.run_socp

    def counted(*args, **kw):
        calls.append(args[1:2] + (kw,))
        return real(*args, **kw)

    monkeypatch.setattr(socp, "run_socp", counted)
    return calls


@pytest.mark.parametrize(
    "make",
    [
        lambda: _hand(1e-4),
        lambda: gfo.force_problem(
            _doc000_contacts(), gfo.object_wrench(0.5, np.zeros(3), np.zeros(3)), p_world_ref=np.zeros(3), mu=0.0
        ),
    ],
)
def test_without_diagnosis_an_infeasible_result_skips_the_relaxed_solves(monkeypatch, make):
    problem = make()
    calls = _counting_run_socp(monkeypatch)
    diagnosed = gfo.solve(problem, "socp")
    n_diagnosed = len(calls)
    calls.clear()
    quick = gfo.solve(problem, "socp", diagnose=False)
    assert diagnosed.status == quick.status == "infeasible" and diagnosed.causes
    assert len(calls) == 1 < n_diagnosed  # the main solve only
    assert quick.causes == () and quick.limiting_joints == () and quick.reason == gfo.UNDIAGNOSED
    assert "not diagnosed" in quick.reason and np.all(np.isnan(quick.f_contact))


def test_without_diagnosis_a_feasible_result_is_unchanged(monkeypatch):
    problem = _hand(1.0)
    diagnosed = gfo.solve(problem, "socp")
    calls = _counting_run_socp(monkeypatch)
    quick = gfo.solve(problem, "socp", diagnose=False)
    assert len(calls) == 1 and quick.status == diagnosed.status == "feasible"
    assert quick.reason == "" and quick.causes == ()
    np.testing.assert_array_equal(quick.f_contact, diagnosed.f_contact)
    np.testing.assert_array_equal(quick.joint_torque, diagnosed.joint_torque)


@pytest.mark.parametrize("own_torque_variables", [False, True])
def test_both_torque_forms_match_cvxpy_and_name_the_same_joints(monkeypatch, own_torque_variables):
    """Torque limits as rows -tau_max <= tau_offset + J_h^T f <= tau_max, or with the torques as variables
    of their own (chosen when contacts share joints): the same optimum, the same limiting joints."""
    monkeypatch.setattr(socp, "_use_torque_variables", lambda nnz, k, n_tau: own_torque_variables)
    gfo.clear_cache()
    try:
        for seed in range(4):
            problem = _random_instance(seed, with_caps=seed % 2 == 1)
            sol = gfo.solve(problem, "socp")
            assert sol.feasible and sol.equilibrium_residual <= 1e-9
            assert np.min(sol.cone_margin) >= -1e-7 and np.min(sol.normal_force) >= -1e-9
            known = np.isfinite(sol.torque_limit)
            assert np.all(np.abs(sol.joint_torque[known]) <= sol.torque_limit[known] + 1e-7)
            optimum = _cvxpy_optimum(problem, "min_normal")
            assert math.isclose(sol.total_normal_force, optimum, rel_tol=1e-5, abs_tol=1e-7)
        ok = gfo.solve(_hand(1.0), "socp")
        weak = gfo.solve(_hand(0.01 * abs(ok.joint_torque[0])), "socp")
        assert weak.causes == ("torque",) and weak.limiting_joints == ("index_mcp",)
    finally:
        gfo.clear_cache()


def test_a_max_margin_solver_failure_with_min_normal_forces_existing_is_reported_not_raised():
    """If clarabel fails on max_margin (bounded by force caps, no normal budget) while min-normal forces
    exist, the diagnosis says 'solver' and shows those forces (it used to raise a TypeError formatting the
    absent budget). Drive the diagnosis directly: real solver failures are not reproducible on demand."""
    problem = _random_instance(7, with_caps=True)
    assert problem.normal_budget is None
    causes, joints, reason, f = diagnose(problem)
    assert causes == ("solver",) and joints == () and "did not converge" in reason
    reference = gfo.solve(problem, "socp")
    np.testing.assert_allclose(f.reshape(-1, 3)[:, 2].sum(), reference.total_normal_force, rtol=1e-6)
