"""Grasp quality: force closure, the Ferrari-Canny epsilon metric, maximum payload, least friction.

Primitive wrenches: each contact's friction cone is replaced by `n_edges` edges of unit normal force
(grasp.cone_edges, inscribed, so conservative); edge j of contact i gives the wrench
w = (f, (p_i - p_ref) x f / L), f = R_i e_j, with torques divided by a characteristic length L (m) so
force and torque are commensurate (default: the largest distance from p_ref to a contact; pass
GraspObject.characteristic_length for the object's largest radius). The L1 grasp wrench space (GWS)
is the convex hull of all primitive wrenches (total normal force <= 1); epsilon is the radius of the
largest origin-centred ball inside it (Ferrari & Canny 1992), in N per N of total normal force.

Epsilon is exact (equal to the full 6-D hull's nearest facet to ~1e-14 relative in the tests; the
value returned is always the offset of a true supporting plane of the GWS, so never below epsilon).
It is found by expanding an inner polytope toward the origin (EPA, see `epsilon_of_wrenches`), which
hulls only the wrenches the nearest facets ask for: at 10 opposed contacts ~25 of the 80 wrenches
(~1,000 facets built instead of qhull's ~6,400). The hull it grows is our own (`_epa.c`, compiled C):
through scipy's qhull the same expansion cost ~3 us a facet plus an array rebuild per added point, a
third of the full hull; ours builds a facet in ~0.3 us. A nearly round GWS (contacts all around the
object) still needs most wrenches (at 10 spread contacts ~70 of 80, ~14,000 facets built), so there
it is only about 10x the full hull, not 60x.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp
from scipy.spatial import ConvexHull, QhullError

from app.core import _epa
from app.core.defaults import GRAVITY
from app.core.errors import InvalidInputError
from app.core.gfo import FAMILIES, ForceProblem, ForceSolution, _report, run_socp
from app.core.grasp import Contact, check_friction, cone_edges, grasp_matrix


@dataclass(frozen=True)
class ClosureResult:
    """Force closure by linear programming on the primitive wrenches."""

    closed: bool
    """True iff the origin is strictly inside the GWS (every wrench can be resisted)."""
    t: float
    """Optimum of max t s.t. sum_j lambda_j w_j = 0, sum lambda = 1, lambda_j >= t (closure iff t > tol;
    negative when the origin is outside the GWS, 0 when the LP is infeasible or the rank is short)."""
    rank: int
    """Rank of the primitive wrenches (6 needed)."""
    reason: str
    """Why not closed; empty when closed."""


@dataclass(frozen=True)
class EpsilonResult:
    """The Ferrari-Canny epsilon metric."""

    value: float
    """N per N of total normal force (torques scaled by `length`); 0 for degenerate / open grasps."""
    reason: str
    """Why epsilon is 0; empty otherwise."""
    direction: np.ndarray
    """(6,) unit wrench direction of the weakest facet (zeros if degenerate)."""
    length: float
    """m, the torque scale used."""
    n_wrenches: int
    """Number of primitive wrenches."""
    n_hull_points: int
    """Primitive wrenches in the inner polytope when the search stopped."""
    iterations: int
    """Support-point additions."""


@dataclass(frozen=True, eq=False)
class PayloadResult:
    """The largest weight the grasp can hold within its friction, torque and force limits."""

    status: str
    """'bounded', 'unbounded' (no limit binds the load) or 'infeasible' (not even zero load)."""
    weight: float
    """N, largest load along gravity (inf if unbounded, nan if infeasible)."""
    mass: float
    """kg, weight / g."""
    limiting: tuple[str, ...]
    """Constraint families whose relaxation raises the payload: 'friction', 'torque', 'force_cap'."""
    limiting_joints: tuple[str, ...]
    """Joints at their torque limit at the optimum."""
    reason: str
    """Summary in words."""
    forces: ForceSolution | None
    """Contact forces at the maximum load (None unless bounded)."""


# --- primitive wrenches and force closure -----------------------------------------------------------


def primitive_wrenches(
    contacts: Sequence[Contact], mu, p_world_ref, *, n_edges: int = 8, length: float | None = None, margin=1.0
) -> tuple[np.ndarray, float]:
    """((m n_edges, 6) wrenches, length L in m): unit-normal-force cone edges, torques divided by L."""
    if not contacts:
        raise InvalidInputError("no contacts: quality needs at least one contact", field="contacts")
    mu = check_friction(mu, margin, len(contacts))
    ref = np.asarray(p_world_ref, dtype=float).reshape(3)
    if length is None:
        length = max(float(np.max([np.linalg.norm(c.p_world - ref) for c in contacts])), 1e-9)
    if not (math.isfinite(length) and length > 0):
        raise InvalidInputError(f"characteristic length must be > 0 (m), got {length}", field="length")
    R = np.stack([c.R_world_contact for c in contacts])  # (m, 3, 3)
    r = np.stack([c.p_world for c in contacts]) - ref  # (m, 3) lever arms
    if np.all(mu == mu[0]):
        edges = np.broadcast_to(cone_edges(mu[0], n_edges, margin), (len(contacts), n_edges, 3))
    else:
        edges = np.stack([cone_edges(mu_i, n_edges, margin) for mu_i in mu])
    f = np.einsum("mij,mkj->mki", R, edges)  # (m, n_edges, 3) world forces
    moments = np.cross(np.broadcast_to(r[:, None, :], f.shape), f) / length
    return np.concatenate([f, moments], axis=2).reshape(-1, 6), float(length)


def force_closure(contacts: Sequence[Contact], mu, p_world_ref, *, n_edges: int = 8, tol: float = 1e-9):
    """Force closure of frictional point contacts (polyhedral cones), see ClosureResult."""
    W, _ = primitive_wrenches(contacts, mu, p_world_ref, n_edges=n_edges)
    return closure_of_wrenches(W, tol)


def closure_of_wrenches(W: np.ndarray, tol: float = 1e-9) -> ClosureResult:
    """Closure test on (N, 6) wrenches: rank 6 and a strictly positive combination summing to zero.

    LP (clarabel): max t s.t. W^T lambda = 0, sum lambda = 1, lambda_j >= t. With rank 6 the origin is
    strictly inside conv(W) iff t* > 0 (a combination with every weight positive exists); t* < 0 means
    it is outside (no weights >= 0 reach it), and an infeasible LP that it is off W's affine hull. No
    lambda >= 0 rows: they would change nothing when t* > 0 and cost a third of the solve.
    """
    W = W / max(np.abs(W).max(), 1e-300)
    rank = int(np.linalg.matrix_rank(W, tol=1e-9))
    if rank < 6:
        return ClosureResult(False, 0.0, rank, f"the wrenches span only {rank} of 6 dimensions")
    n = W.shape[0]
    # x = (lambda (n), t); A x + s = b, s in zero^7 x nonneg^n, in CSC: column j of lambda holds (w_j, 1) in
    # rows 0-6 and -1 in row 7 + j (t - lambda_j <= 0), the column of t holds 1 in rows 7 .. 7 + n - 1
    data = np.concatenate([np.column_stack([W, np.ones(n), -np.ones(n)]).ravel(), np.ones(n)])
    rows = np.concatenate([np.column_stack([np.tile(np.arange(7), (n, 1)), 7 + np.arange(n)]).ravel(),
                           7 + np.arange(n)])
    A = sp.csc_matrix((data, rows, np.append(8 * np.arange(n + 1), 9 * n)), shape=(7 + n, n + 1))
    b = np.zeros(7 + n)
    b[6] = 1.0
    q = np.zeros(n + 1)
    q[-1] = -1.0
    cones = [clarabel.ZeroConeT(7), clarabel.NonnegativeConeT(n)]
    sol = clarabel.DefaultSolver(sp.csc_matrix((n + 1, n + 1)), q, A, b, cones, _lp_settings()).solve()
    if sol.status == clarabel.SolverStatus.PrimalInfeasible:
        return ClosureResult(False, 0.0, rank, "the origin is outside the grasp wrench space")
    t = float(sol.x[-1]) if sol.status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved) else 0.0
    if t > tol:
        return ClosureResult(True, t, rank, "")
    where = "outside" if t < -tol else "on the boundary of"
    return ClosureResult(False, t, rank, f"the origin is {where} the grasp wrench space")


def _lp_settings() -> clarabel.DefaultSettings:
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    return settings


# --- epsilon --------------------------------------------------------------------------------------


def epsilon(
    contacts: Sequence[Contact], mu, p_world_ref, *, n_edges: int = 8, length: float | None = None, tol=1e-10
) -> EpsilonResult:
    """Ferrari-Canny epsilon of frictional point contacts (see the module docstring)."""
    W, length = primitive_wrenches(contacts, mu, p_world_ref, n_edges=n_edges, length=length)
    return epsilon_of_wrenches(W, length, tol)


def epsilon_of_wrenches(W: np.ndarray, length: float = 1.0, tol: float = 1e-10) -> EpsilonResult:
    """Exact epsilon of the hull of (N, 6) wrenches by expansion of an inner polytope toward the origin.

    1. An upper bound: support values of 512 fixed unit directions D in one matrix product,
       min_k h(d_k) >= epsilon (h(u) = max_j u . w_j). A bound at or below 0 means the origin is out.
    2. Expansion (EPA, in the compiled `_epa`): from a simplex of the wrenches, take the inner
       polytope's facet nearest the origin and its support over ALL wrenches; if the support exceeds
       the facet's offset by more than `tol` (of the largest wrench coordinate), the support point joins
       the polytope, else that facet supports the GWS and its offset is epsilon. Only the wrenches the
       nearest facets ask for are ever hulled.
    3. Polish (also in `_epa`): the facets within `tol` of the nearest are refitted to the original
       wrenches at their vertices and their true supports h(u) taken; the smallest, or the sampled bound
       if smaller, is returned: the offset of a supporting plane of the GWS itself (never below
       epsilon), and epsilon to rounding but for near-ties within the joggle.

    The expansion works on a copy of W joggled by `_JOGGLE` of the largest coordinate (primitive
    wrenches are degenerate: each contact's lie in a 2-D plane). If it meets a floating-point
    inconsistency, the full qhull hull of W (the baseline) is taken instead.
    """
    W = np.ascontiguousarray(W, dtype=float)
    scale = max(float(np.abs(W).max()), 1e-300)
    rank = int(np.linalg.matrix_rank(W / scale, tol=1e-9))
    if rank < 6:
        return EpsilonResult(0.0, f"degenerate grasp: the wrenches span only {rank} of 6 dimensions",
                             np.zeros(6), length, len(W), 0, 0)
    gap = tol * scale
    h_dir = (W @ _DIRECTIONS.T).max(axis=0)
    k = int(np.argmin(h_dir))
    value, u, members, iterations = float(h_dir[k]), _DIRECTIONS[k], 0, 0
    if value > gap:
        P = W + _joggle(W.shape) * (_JOGGLE * scale)
        status, _, value, direction, _, _, _, members, iterations = _epa.expand(P, W, value, u, gap, gap)
        u = np.frombuffer(direction)
        if status == _EPA_ERROR:
            try:
                value, u, members = *_nearest_facet_of_hull(W), len(W)
            except QhullError as e:
                return EpsilonResult(0.0, f"degenerate grasp: qhull failed ({str(e).splitlines()[0]})", np.zeros(6),
                                     length, len(W), len(W), iterations)
    if value <= gap:
        return EpsilonResult(0.0, "not force closure: the origin is not strictly inside the grasp wrench space",
                             np.zeros(6), length, len(W), members, iterations)
    return EpsilonResult(value, "", u.copy(), length, len(W), members, iterations)


_N_DIRECTIONS = 500  # random unit directions sampled for the upper bound (plus the 12 +-axes)
_JOGGLE = 1e-9  # of the largest wrench coordinate, the perturbation of the expansion's copy of the wrenches
_EPA_ERROR = 2  # _epa.expand's status when floating point broke the hull's topology


def _unit_directions(n: int, seed: int = 0) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(n, 6))
    return np.vstack([np.eye(6), -np.eye(6), d / np.linalg.norm(d, axis=1, keepdims=True)])


_DIRECTIONS = _unit_directions(_N_DIRECTIONS)
_JOGGLES = np.random.default_rng(0).uniform(-1.0, 1.0, (4096, 6))  # fixed, so epsilon is deterministic


def _joggle(shape: tuple[int, ...]) -> np.ndarray:
    """A fixed uniform [-1, 1] perturbation of the given (N, 6) shape."""
    return _JOGGLES[: shape[0]] if shape[0] <= len(_JOGGLES) else np.random.default_rng(0).uniform(-1, 1, shape)


def _nearest_facet_of_hull(W: np.ndarray) -> tuple[float, np.ndarray]:
    """(offset, outward unit normal) of the full qhull hull's facet nearest the origin (raises QhullError)."""
    hull = ConvexHull(W)
    j = int(np.argmin(-hull.equations[:, 6]))
    return float(-hull.equations[j, 6]), hull.equations[j, :6].copy()


def epsilon_hull_baseline(W: np.ndarray) -> float:
    """Reference epsilon: the full 6-D qhull of all wrenches, nearest facet (0 if the origin is outside)."""
    try:
        return max(0.0, _nearest_facet_of_hull(W)[0])
    except QhullError:
        return 0.0


# --- maximum payload ------------------------------------------------------------------------------


POSITION_TOLERANCE = 1e-4  # m, how far from the detected contact point a force may act in the unboundedness test


def max_payload(
    problem: ForceProblem, p_world_com, gravity=GRAVITY, *, position_tolerance: float = POSITION_TOLERANCE
) -> PayloadResult:
    """Largest weight s (N) along gravity, acting at p_world_com, that the grasp holds within its limits.

    `problem.w_ext` is the disturbance on top of the weight (zeros for none). Solves
    max s s.t. G f = -(s w_unit + w_ext), cones, |tau_offset + J_h^T f| <= tau_max, f_n <= f_max,
    where w_unit is the wrench of a unit weight (force along gravity at p_world_com).

    Unbounded (weight inf) when the load can grow without limit: clarabel's certificate of dual
    infeasibility, or a recession direction of the program (see `_carried_for_free`: contact forces
    that balance the load, lie in the friction cones and cost no limited joint torque and no capped
    normal force, e.g. a palm contact under the load). clarabel does not certify that case (on quad4
    its solve ended "Solved" at 1.6e7 N), so it is tested directly. The moment balance of that test
    allows lever arms off by `position_tolerance` (m, default POSITION_TOLERANCE = 0.1 mm): coal's
    contact point of a cylinder pressed 2.5 mm into the palm sits 26 um off the line under its centre,
    and that offset alone "bounds" the payload at 8,400 kg. Pass 0 for the exact test.
    """
    g = np.asarray(gravity, dtype=float).reshape(3)
    g_norm = float(np.linalg.norm(g))
    if not g_norm > 0:
        raise InvalidInputError("gravity must be a non-zero 3-vector (m/s^2)", field="gravity")
    direction = g / g_norm
    r = np.asarray(p_world_com, dtype=float).reshape(3) - problem.p_world_ref
    unit = np.concatenate([direction, np.cross(r, direction)])
    if problem.stuck_mask.any():  # untouched joints over their limit
        return PayloadResult("infeasible", math.nan, math.nan, ("torque",), (),
                             "a joint no contact force acts on is over its torque limit", None)
    run = run_socp(problem, "max_load", load=unit)
    if run.status == "DualInfeasible":
        return PayloadResult("unbounded", math.inf, math.inf, (), (), _FREE_REASON, None)
    if not run.ok or run.x[-1] < 0:
        return PayloadResult("infeasible", math.nan, math.nan, (), (), "the grasp cannot hold even zero load", None)
    if _carried_for_free(problem, unit, position_tolerance):
        return PayloadResult("unbounded", math.inf, math.inf, (), (), _FREE_REASON, None)
    weight = float(run.x[-1])
    present = {"friction": True, "torque": bool(problem.torque_mask.any()), "force_cap": bool(problem.cap_mask.any())}
    limiting = tuple(fam for fam in FAMILIES if present[fam] and _relaxing_helps(problem, unit, fam, weight))
    loaded = _report(_with_load(problem, weight * unit), run.f, "socp", run.iterations, 0.0)
    joints = tuple(n for n, u in zip(loaded.joint_names, loaded.torque_utilisation, strict=True) if u >= 1 - 1e-5)
    reason = f"limited by {', '.join(limiting) or 'nothing identified'}"
    if joints:
        reason += f" (joints at their limit: {', '.join(joints)})"
    return PayloadResult("bounded", weight, weight / g_norm, limiting, joints, reason, loaded)


_FREE_REASON = ("no friction, torque or force limit binds: contact forces within the friction cones carry the load "
                "without changing any limited joint torque or capped normal force (e.g. a palm contact)")


def _carried_for_free(p: ForceProblem, unit: np.ndarray, lever: float = 0.0) -> bool:
    """Whether the program max s has a recession direction with ds = 1: some df in the friction cones
    with G df = -unit, J_h^T df = 0 on the torque-limited joints and df_n = 0 where f_n is capped.

    Adding t df to a feasible force raises the load by t and keeps every constraint, so a feasible
    grasp then holds any load. `lever` (m) relaxes the moment balance to |G_m df + unit_m| <= lever
    sum |df_i|: the forces may act up to `lever` from the detected contact points. One small SOCP
    (clarabel): feasibility, min sum df_n.
    """
    m, k = p.n_contacts, p.k
    nf, normals = k * m, np.arange(m) * k + 2
    unit = np.asarray(unit, dtype=float)
    rows, rhs = ([p.G[:3]], [-unit[:3]]) if lever > 0 else ([p.G], [-unit])
    if p.J_h is not None and p.tau_max is not None:
        limited = p.torque_mask & p.touched_mask
        rows.append(p.J_h[:, limited].T)
        rhs.append(np.zeros(int(limited.sum())))
    capped = np.flatnonzero(p.cap_mask)
    if capped.size:
        rows.append(np.eye(nf)[normals[capped]])
        rhs.append(np.zeros(capped.size))
    E, b = np.vstack(rows), np.concatenate(rhs)
    U, sv, Vt = np.linalg.svd(E, full_matrices=False)  # keep independent rows: a regular KKT system
    keep = sv > 1e-10 * sv[0]
    U, sv, Vt = U[:, keep], sv[keep], Vt[keep]
    if np.linalg.norm(b - U @ (U.T @ b)) > 1e-9 * (1.0 + np.linalg.norm(b)):
        return False  # no force change balances the load with the limited torques and capped forces fixed
    slope = np.sqrt(1.0 + (p.mu / p.margin) ** 2)  # |f_i| <= slope_i f_n,i inside the cone
    cone = np.zeros((nf, nf))  # per contact s = ((mu/lambda) f_n, f_x, f_y[, (mu/gamma) m_n]) in the SOC
    first = k * np.arange(m)
    cone[first, normals] = -p.mu / p.margin
    cone[first + 1, normals - 2] = cone[first + 2, normals - 1] = -1.0
    if k == 4:
        cone[first + 3, normals + 1] = -p.mu / p.torsion_mu
    blocks = [sv[:, None] * Vt, -np.eye(nf)[normals], cone]  # equalities, f_n >= 0, friction cones
    b_all = [U.T @ b, np.zeros(m + nf)]
    cones = [clarabel.ZeroConeT(sv.size), clarabel.NonnegativeConeT(m)] + [clarabel.SecondOrderConeT(k)] * m
    if lever > 0:  # (lever sum slope_i f_n,i, G_m df + unit_m) in the SOC
        moment = np.zeros((4, nf))
        moment[0, normals] = -lever * slope
        moment[1:] = -p.G[3:]
        blocks.append(moment)
        b_all.append(np.concatenate([[0.0], unit[3:]]))
        cones.append(clarabel.SecondOrderConeT(4))
    q = np.zeros(nf)
    q[normals] = 1.0
    A = sp.csc_matrix(np.vstack(blocks))
    sol = clarabel.DefaultSolver(sp.csc_matrix((nf, nf)), q, A, np.concatenate(b_all), cones, _lp_settings()).solve()
    if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        return False
    x = np.asarray(sol.x)  # check the certificate ourselves: it decides an infinite payload
    fc = x.reshape(m, k)
    size = 1.0 + float(np.linalg.norm(x))
    moment_gap = np.linalg.norm(p.G[3:] @ x + unit[3:]) - lever * float(slope @ fc[:, 2])
    return bool(np.linalg.norm(E @ x - b) <= 1e-6 * size and moment_gap <= 1e-6 * size
                and np.max(np.linalg.norm(fc[:, :2], axis=1) - (p.mu / p.margin) * fc[:, 2]) <= 1e-6 * size
                and fc[:, 2].min() >= -1e-6 * size)


def _relaxing_helps(problem: ForceProblem, unit: np.ndarray, family: str, weight: float) -> bool:
    cap = 2 * weight + 1.0  # bounded, so an unbounded relaxation shows as reaching the cap
    run = run_socp(problem, "max_load", frozenset({family}), load=unit, load_cap=cap)
    return run.ok and run.x[-1] > weight * (1 + 1e-6) + 1e-9


def _with_load(problem: ForceProblem, load_wrench: np.ndarray) -> ForceProblem:
    from dataclasses import replace

    return replace(problem, w_ext=problem.w_ext + load_wrench)


# --- least friction for given normal forces -----------------------------------------------------------


def min_friction(contacts: Sequence[Contact], normal_forces, w_ext, p_world_ref) -> float:
    """Smallest mu for which tangential forces exist that, with the given normal forces (N), balance w_ext.

    SOCP: min kappa s.t. G_t f_t = -w_ext - G_n f_n, ||f_t,i|| <= kappa f_n,i (inf if infeasible).
    """
    fn = np.asarray(normal_forces, dtype=float).reshape(-1)
    m = len(contacts)
    if fn.shape != (m,) or np.any(fn < 0):
        raise InvalidInputError(f"normal_forces must be {m} values >= 0 (N)", field="normal_forces")
    G = grasp_matrix(contacts, p_world_ref)
    tangential = np.sort(np.concatenate([3 * np.arange(m), 3 * np.arange(m) + 1]))
    nx = 2 * m + 1  # (f_t, kappa)
    A_eq = np.hstack([G[:, tangential], np.zeros((6, 1))])
    b_eq = -np.asarray(w_ext, dtype=float).reshape(6) - G[:, 3 * np.arange(m) + 2] @ fn
    A_soc = np.zeros((3 * m, nx))
    for i in range(m):
        A_soc[3 * i, -1] = -fn[i]
        A_soc[3 * i + 1, 2 * i], A_soc[3 * i + 2, 2 * i + 1] = -1.0, -1.0
    A = sp.csc_matrix(np.vstack([A_eq, A_soc]))
    q = np.zeros(nx)
    q[-1] = 1.0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    cones = [clarabel.ZeroConeT(6)] + [clarabel.SecondOrderConeT(3)] * m
    sol = clarabel.DefaultSolver(sp.csc_matrix((nx, nx)), q, A, np.concatenate([b_eq, np.zeros(3 * m)]), cones,
                                 settings).solve()
    if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        return math.inf
    return float(sol.x[-1])
