"""Least friction: the smallest mu with which given normal forces can balance a wrench."""

from __future__ import annotations

import math
from collections.abc import Sequence

import clarabel
import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from app.core.errors import InvalidInputError
from app.core.grasp import Contact, grasp_matrix
from app.core.quality.closure import lp_settings


def min_friction(
    contacts: Sequence[Contact], normal_forces: npt.ArrayLike, w_ext: npt.ArrayLike, p_world_ref: npt.ArrayLike
) -> float:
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
    cones = [clarabel.ZeroConeT(6)] + [clarabel.SecondOrderConeT(3)] * m
    sol = clarabel.DefaultSolver(
        sp.csc_matrix((nx, nx)), q, A, np.concatenate([b_eq, np.zeros(3 * m)]), cones, lp_settings()
    ).solve()
    if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        return math.inf
    return float(sol.x[-1])
