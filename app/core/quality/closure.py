"""Force closure: is the origin strictly inside the grasp wrench space? A linear program (clarabel)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import clarabel
import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from app.core.grasp import Contact
from app.core.quality.wrenches import primitive_wrenches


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


def force_closure(
    contacts: Sequence[Contact], mu: npt.ArrayLike, p_world_ref: npt.ArrayLike, *, n_edges: int = 8, tol: float = 1e-9
) -> ClosureResult:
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
    rows = np.concatenate(
        [np.column_stack([np.tile(np.arange(7), (n, 1)), 7 + np.arange(n)]).ravel(), 7 + np.arange(n)]
    )
    A = sp.csc_matrix((data, rows, np.append(8 * np.arange(n + 1), 9 * n)), shape=(7 + n, n + 1))
    b = np.zeros(7 + n)
    b[6] = 1.0
    q = np.zeros(n + 1)
    q[-1] = -1.0
    cones = [clarabel.ZeroConeT(7), clarabel.NonnegativeConeT(n)]
    sol = clarabel.DefaultSolver(sp.csc_matrix((n + 1, n + 1)), q, A, b, cones, lp_settings()).solve()
    if sol.status == clarabel.SolverStatus.PrimalInfeasible:
        return ClosureResult(False, 0.0, rank, "the origin is outside the grasp wrench space")
    t = float(sol.x[-1]) if sol.status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved) else 0.0
    if t > tol:
        return ClosureResult(True, t, rank, "")
    where = "outside" if t < -tol else "on the boundary of"
    return ClosureResult(False, t, rank, f"the origin is {where} the grasp wrench space")


def lp_settings() -> clarabel.DefaultSettings:
    """clarabel's default settings, silent: the small programs of this package."""
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    return settings
