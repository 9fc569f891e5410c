"""Force closure: is the origin strictly inside the grasp wrench space? A linear program (clarabel)."""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import clarabel
import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from app.core.grasp import Contact
from app.core.quality.epsilon_metric import EpsilonResult
from app.core.quality.wrenches import primitive_wrenches, wrench_rank


@dataclass(frozen=True)
class ClosureResult:
    """Force closure by linear programming on the primitive wrenches."""

    closed: bool
    """True iff the origin is strictly inside the GWS (every wrench can be resisted)."""
    t: float
    """Optimum of max t s.t. sum_j lambda_j w_j = 0, sum lambda = 1, lambda_j >= t (closure iff t > tol;
    negative when the origin is outside the GWS, 0 when the LP is infeasible or the rank is short);
    NaN when the answer was read from an exact epsilon (`closure_from_epsilon`) and the LP never ran."""
    rank: int
    """Rank of the primitive wrenches (6 needed)."""
    reason: str
    """Why not closed; empty when closed."""


def force_closure(
    contacts: Sequence[Contact],
    mu: npt.ArrayLike,
    p_world_ref: npt.ArrayLike,
    *,
    n_edges: int = 8,
    tol: float = 1e-9,
    R_world_ref: np.ndarray | None = None,
) -> ClosureResult:
    """Force closure of frictional point contacts (polyhedral cones), see ClosureResult; `R_world_ref`: the
    object's orientation, which orients the cone pyramids (`primitive_wrenches`)."""
    W, _ = primitive_wrenches(contacts, mu, p_world_ref, n_edges=n_edges, R_world_ref=R_world_ref)
    return closure_of_wrenches(W, tol)


def closure_from_epsilon(eps: EpsilonResult, rank: int) -> ClosureResult:
    """Force closure read from the exact Ferrari-Canny epsilon of the same wrenches (`rank`: their
    `wrench_rank`): the origin is strictly inside the GWS iff rank 6 and epsilon > 0, which is what the LP
    decides too (the tests hold the two to agree on random and real grasps). `plan_grasp` computes epsilon
    anyway, so it skips the LP (a third of the quality step on document 000's plan)."""
    if rank < 6:
        return ClosureResult(False, math.nan, rank, f"the wrenches span only {rank} of 6 dimensions")
    if eps.value > 0:
        return ClosureResult(True, math.nan, rank, "")
    return ClosureResult(False, math.nan, rank, "the origin is not strictly inside the grasp wrench space")


def closure_of_wrenches(W: np.ndarray, tol: float = 1e-9, *, rank: int | None = None) -> ClosureResult:
    """Closure test on (N, 6) wrenches: rank 6 and a strictly positive combination summing to zero.

    LP (clarabel): max t s.t. W^T lambda = 0, sum lambda = 1, lambda_j >= t. With rank 6 the origin is
    strictly inside conv(W) iff t* > 0 (a combination with every weight positive exists); t* < 0 means
    it is outside (no weights >= 0 reach it), and an infeasible LP that it is off W's affine hull. No
    lambda >= 0 rows: they would change nothing when t* > 0 and cost a third of the solve. `rank`: W's
    `wrench_rank` when the caller already has it. The LP's matrices keep their sparsity pattern for a given
    number of wrenches, so each thread reuses one pattern per size and only writes the values.
    """
    rank = wrench_rank(W) if rank is None else rank
    W = W / max(np.abs(W).max(), 1e-300)
    if rank < 6:
        return ClosureResult(False, 0.0, rank, f"the wrenches span only {rank} of 6 dimensions")
    n = W.shape[0]
    P, A, b, q = _lp_matrices(n)
    # column j of lambda holds (w_j, 1) in rows 0-6 and -1 in row 7 + j; the column of t is all ones
    A.data[: 8 * n].reshape(n, 8)[:, :6] = W
    cones = [clarabel.ZeroConeT(7), clarabel.NonnegativeConeT(n)]
    sol = clarabel.DefaultSolver(P, q, A, b, cones, lp_settings()).solve()
    if sol.status == clarabel.SolverStatus.PrimalInfeasible:
        return ClosureResult(False, 0.0, rank, "the origin is outside the grasp wrench space")
    t = float(sol.x[-1]) if sol.status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved) else 0.0
    if t > tol:
        return ClosureResult(True, t, rank, "")
    where = "outside" if t < -tol else "on the boundary of"
    return ClosureResult(False, t, rank, f"the origin is {where} the grasp wrench space")


_LP_CACHE = threading.local()  # per thread: n -> the closure LP's (P, A, b, q), A's values overwritten per call


def _lp_matrices(n: int) -> tuple[sp.csc_matrix, sp.csc_matrix, np.ndarray, np.ndarray]:
    """The closure LP for n wrenches: P = 0, A (CSC) with the fixed entries set (W's to be written), b, q.

    x = (lambda (n), t); A x + s = b, s in zero^7 x nonneg^n: column j of lambda holds (w_j, 1) in rows 0-6
    and -1 in row 7 + j (t - lambda_j <= 0), the column of t holds 1 in rows 7 .. 7 + n - 1. clarabel copies
    the matrices when the solver is built, so one thread can reuse them call after call."""
    cache = _LP_CACHE.__dict__.setdefault("by_n", {})
    if n not in cache:
        data = np.concatenate([np.column_stack([np.zeros((n, 6)), np.ones(n), -np.ones(n)]).ravel(), np.ones(n)])
        rows = np.concatenate(
            [np.column_stack([np.tile(np.arange(7), (n, 1)), 7 + np.arange(n)]).ravel(), 7 + np.arange(n)]
        )
        A = sp.csc_matrix((data, rows, np.append(8 * np.arange(n + 1), 9 * n)), shape=(7 + n, n + 1))
        b = np.zeros(7 + n)
        b[6] = 1.0
        q = np.zeros(n + 1)
        q[-1] = -1.0
        if len(cache) > 64:  # bounded: sizes are few in practice (contacts x cone edges)
            cache.clear()
        cache[n] = (sp.csc_matrix((n + 1, n + 1)), A, b, q)
    matrices: tuple[sp.csc_matrix, sp.csc_matrix, np.ndarray, np.ndarray] = cache[n]
    return matrices


def lp_settings() -> clarabel.DefaultSettings:
    """clarabel's default settings, silent: the small programs of this package."""
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    return settings
