"""Grasp quality: force closure, the Ferrari-Canny epsilon metric, maximum payload, least friction.

Primitive wrenches: each contact's friction cone is replaced by `n_edges` edges of unit normal force
(grasp.cone_edges, inscribed, so conservative); edge j of contact i gives the wrench
w = (f, (p_i - p_ref) x f / L), f = R_i e_j, with torques divided by a characteristic length L (m) so
force and torque are commensurate (default: the largest distance from p_ref to a contact; pass
GraspObject.characteristic_length for the object's largest radius). The L1 grasp wrench space (GWS)
is the convex hull of all primitive wrenches (total normal force <= 1); epsilon is the radius of the
largest origin-centred ball inside it (Ferrari & Canny 1992), in N per N of total normal force.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp
from scipy.spatial import ConvexHull, QhullError

from app.core.errors import InvalidInputError
from app.core.gfo import FAMILIES, STANDARD_GRAVITY, ForceProblem, ForceSolution, _report, run_socp
from app.core.grasp import Contact, check_friction, cone_edges, grasp_matrix


@dataclass(frozen=True)
class ClosureResult:
    """Force closure by linear programming on the primitive wrenches."""

    closed: bool
    """True iff the origin is strictly inside the GWS (every wrench can be resisted)."""
    t: float
    """Optimum of max t s.t. sum_j lambda_j w_j = 0, sum lambda = 1, lambda_j >= t (closure iff t > tol)."""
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

    LP (clarabel): max t s.t. W^T lambda = 0, sum lambda = 1, lambda_j >= t, lambda >= 0. With rank 6
    the origin is strictly inside conv(W) iff t* > 0 (a combination with every weight positive exists).
    """
    W = W / max(np.abs(W).max(), 1e-300)
    rank = int(np.linalg.matrix_rank(W, tol=1e-9))
    if rank < 6:
        return ClosureResult(False, 0.0, rank, f"the wrenches span only {rank} of 6 dimensions")
    n = W.shape[0]
    # x = (lambda (n), t); A x + s = b with s in zero^7 x nonneg^(2n); assembled dense (tiny), then CSC
    A = np.zeros((7 + 2 * n, n + 1))
    A[:6, :n] = W.T
    A[6, :n] = 1.0
    A[7 : 7 + n, :n] = -np.eye(n)  # t - lambda_j <= 0
    A[7 : 7 + n, n] = 1.0
    A[7 + n :, :n] = -np.eye(n)  # -lambda_j <= 0
    A = sp.csc_matrix(A)
    b = np.concatenate([np.zeros(6), [1.0], np.zeros(2 * n)])
    q = np.zeros(n + 1)
    q[-1] = -1.0
    cones = [clarabel.ZeroConeT(7), clarabel.NonnegativeConeT(2 * n)]
    sol = clarabel.DefaultSolver(sp.csc_matrix((n + 1, n + 1)), q, A, b, cones, _lp_settings()).solve()
    if sol.status == clarabel.SolverStatus.PrimalInfeasible:
        return ClosureResult(False, 0.0, rank, "the origin is outside the grasp wrench space")
    t = float(sol.x[-1]) if sol.status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved) else 0.0
    closed = t > tol
    return ClosureResult(closed, t, rank, "" if closed else "the origin is on the boundary of the grasp wrench space")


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
    """Exact epsilon of the hull of (N, 6) wrenches by inner-polytope expansion (EPA-like).

    Keep an inner polytope P = conv(S), S a subset of the wrenches. Take P's facet nearest the origin
    (outward normal u, offset d) and the support h(u) = max_j u . w_j over ALL wrenches. If
    h(u) <= d + tol, then P is inside the GWS, which is inside {x : u . x <= h(u)}, so epsilon lies in
    [d, d + tol]: return d. Otherwise add the support point to S and repeat (in batches: the support
    points of the `_BATCH` nearest facets at once). Each step adds a new vertex, so it terminates.
    When the inner polytope would hold more than half the wrenches (a nearly round GWS, where most
    wrenches are vertices anyway) one joggled hull of all of them is cheaper and is used instead.
    qhull runs incrementally with joggled input ('QJ'), which avoids the wide-merge failures of
    6-D facet merging on these degenerate point sets (each contact's wrenches span a 3-D subspace);
    the joggle perturbs offsets by ~1e-11 relative.
    """
    scale = max(float(np.abs(W).max()), 1e-300)
    zero = lambda reason, k=0, it=0: EpsilonResult(0.0, reason, np.zeros(6), length, len(W), k, it)  # noqa: E731
    rank = int(np.linalg.matrix_rank(W / scale, tol=1e-9))
    if rank < 6:
        return zero(f"degenerate grasp: the wrenches span only {rank} of 6 dimensions")
    if len(W) <= _DIRECT_HULL_MAX:  # few wrenches (<= 6 contacts): one joggled hull is the cheapest exact answer
        try:
            u, d = _nearest_facet(ConvexHull(W, qhull_options="QJ"))
        except QhullError as e:
            return zero(f"degenerate grasp: qhull failed ({str(e).splitlines()[0]})")
        if d <= tol * scale:
            return zero("not force closure: the origin is not strictly inside the grasp wrench space", len(W))
        return EpsilonResult(d, "", u, length, len(W), len(W), 0)
    chosen = _initial_subset(W)
    if chosen is None:
        return zero("degenerate grasp: the wrenches lie in a hyperplane (no 6-D hull)")
    try:
        hull = ConvexHull(W[chosen], incremental=True, qhull_options="QJ")
    except QhullError as e:
        return zero(f"degenerate grasp: qhull failed ({str(e).splitlines()[0]})")
    in_hull = np.zeros(len(W), bool)
    in_hull[chosen] = True
    for iteration in range(len(W) + 1):  # noqa: B007 (iteration reported below)
        offsets = -hull.equations[:, 6]
        nearest = np.argsort(offsets)[:_BATCH]
        U, d_all = hull.equations[nearest, :6], offsets[nearest]
        support = W @ U.T  # (N, batch): supports of the batch's facet normals
        best = np.argmax(support, axis=0)
        h = support[best, np.arange(len(nearest))]
        u, d = U[0], float(d_all[0])
        if h[0] <= d + tol * scale or in_hull[best[0]]:
            break
        new = np.unique(best[(h > d_all + tol * scale) & ~in_hull[best]])
        if in_hull.sum() + new.size > _FULL_HULL_FRACTION * len(W):  # nearly round GWS: one full hull is cheaper
            hull.close()
            hull = ConvexHull(W, qhull_options="QJ")
            u, d = _nearest_facet(hull)
            in_hull[:] = True
            break
        hull.add_points(W[new])
        in_hull[new] = True
    hull.close()
    if d <= tol * scale:
        return zero("not force closure: the origin is not strictly inside the grasp wrench space",
                    int(in_hull.sum()), iteration)
    return EpsilonResult(float(d), "", u.copy(), length, len(W), int(in_hull.sum()), iteration)


def _nearest_facet(hull: ConvexHull) -> tuple[np.ndarray, float]:
    """(outward unit normal, offset) of the hull facet nearest the origin."""
    j = int(np.argmin(-hull.equations[:, 6]))
    return hull.equations[j, :6].copy(), float(-hull.equations[j, 6])


_DIRECT_HULL_MAX = 48  # up to this many wrenches the expansion costs more than one full hull
_BATCH = 16  # facets nearest the origin whose support points are added per step
_FULL_HULL_FRACTION = 0.5  # once the inner polytope would hold more of the wrenches, hull them all at once


def _initial_subset(W: np.ndarray) -> np.ndarray | None:
    """Indices of support points along +-axes and +-principal directions, affinely spanning 6-D."""
    centred = W - W.mean(axis=0)
    _, _, Vt = np.linalg.svd(centred, full_matrices=False)
    directions = np.vstack([np.eye(6), -np.eye(6), Vt, -Vt])
    rng = np.random.default_rng(0)
    for _ in range(20):
        idx = np.unique(np.argmax(W @ directions.T, axis=0))
        if len(idx) >= 7 and np.linalg.matrix_rank(W[idx] - W[idx].mean(axis=0), tol=1e-9 * np.abs(W).max()) == 6:
            return idx
        directions = np.vstack([directions, rng.normal(size=(12, 6))])
    if np.linalg.matrix_rank(centred, tol=1e-9 * np.abs(W).max()) == 6:
        return np.arange(len(W))
    return None


def epsilon_hull_baseline(W: np.ndarray) -> float:
    """Reference epsilon: the full 6-D qhull of all wrenches, nearest facet (0 if the origin is outside)."""
    try:
        hull = ConvexHull(W)
    except QhullError:
        return 0.0
    return max(0.0, float(np.min(-hull.equations[:, 6])))


# --- maximum payload ------------------------------------------------------------------------------


def max_payload(problem: ForceProblem, p_world_com, gravity=STANDARD_GRAVITY) -> PayloadResult:
    """Largest weight s (N) along gravity, acting at p_world_com, that the grasp holds within its limits.

    `problem.w_ext` is the disturbance on top of the weight (zeros for none). Solves
    max s s.t. G f = -(s w_unit + w_ext), cones, |tau_offset + J_h^T f| <= tau_max, f_n <= f_max,
    where w_unit is the wrench of a unit weight (force along gravity at p_world_com).
    """
    g = np.asarray(gravity, dtype=float).reshape(3)
    g_norm = float(np.linalg.norm(g))
    if not g_norm > 0:
        raise InvalidInputError("gravity must be a non-zero 3-vector (m/s^2)", field="gravity")
    direction = g / g_norm
    r = np.asarray(p_world_com, dtype=float).reshape(3) - problem.p_world_ref
    unit = np.concatenate([direction, np.cross(r, direction)])
    run = run_socp(problem, "max_load", load=unit)
    if run.status == "DualInfeasible":
        return PayloadResult("unbounded", math.inf, math.inf, (), (), "no friction, torque or force limit binds", None)
    if not run.ok or run.x[-1] < 0:
        return PayloadResult("infeasible", math.nan, math.nan, (), (), "the grasp cannot hold even zero load", None)
    weight = float(run.x[-1])
    present = {"friction": True, "torque": bool(problem.torque_mask.any()), "force_cap": bool(problem.cap_mask.any())}
    limiting = tuple(fam for fam in FAMILIES if present[fam] and _relaxing_helps(problem, unit, fam, weight))
    loaded = _report(_with_load(problem, weight * unit), run.f, "socp", run.iterations, 0.0)
    joints = tuple(n for n, u in zip(loaded.joint_names, loaded.torque_utilisation, strict=True) if u >= 1 - 1e-5)
    reason = f"limited by {', '.join(limiting) or 'nothing identified'}"
    if joints:
        reason += f" (joints at their limit: {', '.join(joints)})"
    return PayloadResult("bounded", weight, weight / g_norm, limiting, joints, reason, loaded)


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
