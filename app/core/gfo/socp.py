"""The clarabel program: a second-order cone program assembled directly in clarabel's sparse form.

The sparsity pattern depends only on the problem's structure (contact count, model, joint count,
which joints / contacts are limited, objective), so one clarabel solver per structure is cached and
its data updated in place (`DefaultSolver.update`) between solves.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack

from app.core.errors import InvalidInputError
from app.core.gfo.problem import ForceProblem

FAMILIES = ("friction", "torque", "force_cap", "transmission")
"""Constraint families a program can relax (`run_socp(relax=...)`)."""


@dataclass(frozen=True)
class SocpRun:
    """Outcome of one clarabel solve."""

    ok: bool
    """Solved (or almost solved) to tolerance."""
    status: str
    """clarabel's status name."""
    x: np.ndarray
    """All decision variables: forces (k m), then the objective's extra variables."""
    f: np.ndarray
    """(k m,) the forces."""
    iterations: int


def run_socp(
    p: ForceProblem,
    objective: str = "min_normal",
    relax: frozenset[str] = frozenset(),
    load: np.ndarray | None = None,
    load_cap: float | None = None,
) -> SocpRun:
    """Solve one clarabel program: objective 'min_normal' | 'max_margin' | 'min_torque_excess' | 'max_load'.

    `relax` drops constraint families (see FAMILIES; dropping 'friction' keeps f_n >= 0). 'max_load'
    maximises s subject to G f = -(s load + w_ext), `load` (6,) the wrench of a unit load (app.core.quality.payload),
    and s <= `load_cap` if given.
    """
    program = _Program(p, objective, relax, load, load_cap)
    if program.inconsistent:  # part of the wrench lies outside what any contact force can produce
        x = np.full(program.nx, np.nan)
        return SocpRun(False, "WrenchOutsideGraspRange", x, x[: program.nf], 0)
    key = program.key()
    with _CACHE_LOCK:
        entry = _CACHE.get(key)
    if entry is None:
        entry = _CacheEntry(program)
        with _CACHE_LOCK:
            if len(_CACHE) >= _CACHE_SIZE:
                _CACHE.pop(next(iter(_CACHE)))
            _CACHE[key] = entry
    return entry.solve(program)


def _equilibrium_basis(G: np.ndarray, w_ext: np.ndarray, load: np.ndarray | None) -> tuple[np.ndarray | None, bool]:
    """(6, r) orthonormal basis of G's column space (None: all of R^6), and whether the load leaves it.

    Equilibrium G f = -w is posed as U^T G f = -U^T w: with r = 6 this is the system itself; with a
    rank-deficient G (two contacts, collinear contacts) it drops the dependent rows that would make
    clarabel's KKT system singular. The part of w outside the range must then be zero, else no force
    balances it ('inconsistent'); for the payload search, a load with such a part cannot grow.
    """
    # the common, full-rank case cheaply: G G^T - delta I positive definite (a Cholesky factorisation
    # exists) with delta = 1e-12 trace(G G^T) means sigma_min / sigma_max > ~1e-6, far above the 1e-10
    # rank threshold of the SVD below, whose answer would then be "all of R^6" too
    M = G @ G.T
    diagonal = M.ravel()[::7]
    diagonal -= 1e-12 * diagonal.sum()
    if lapack.dpotrf(M)[1] == 0:
        return None, False
    U, sv, _ = np.linalg.svd(G, full_matrices=False)
    scale = max(float(sv[0]) if sv.size else 0.0, 1e-300)
    basis = U[:, sv > 1e-10 * scale]
    if basis.shape[1] == 6:
        return None, False

    def outside(v: np.ndarray) -> bool:
        r = v - basis @ (basis.T @ v)
        return float(np.linalg.norm(r)) > 1e-9 * (1.0 + float(np.linalg.norm(v)))

    inconsistent = outside(w_ext) or (load is not None and outside(load))
    return basis, inconsistent


_CACHE: dict[tuple[object, ...], _CacheEntry] = {}
_CACHE_LOCK = threading.Lock()
_CACHE_SIZE = 64


def _use_torque_variables(nnz: int, k: int, n_tau: int) -> bool:
    """Whether torque rows with `nnz` non-zeros in all get variables of their own (see _Program)."""
    return nnz > 2 * k * n_tau  # more than two contacts' forces per joint on average


class _Program:
    """min q^T x s.t. A x + s = b, s in (zero cone, nonnegative cone, second-order cones), for one problem.

    Variables: the forces f (k m), then [the limited joints' torques tau,] then the objective's extras
    (t, s or e; last). Rows, top to bottom: equilibrium (in G's row space: rank-deficient grasps keep a
    regular KKT system)[, tau = tau_offset + J_h^T f]; nonnegative rows: torque up, torque down
    [, e >= 0], force caps, f_n >= 0 where the cone does not imply it, normal budget, load cap; then one
    second-order cone per contact. The torques get variables of their own when contacts share joints
    (`torque_variables`): each J_h^T row then appears once, not twice, and the KKT system stays sparser
    (less clarabel time on many contacts sharing joints, see bench_gfo). Which entries can be non-zero depends only on
    `key()`: the structure is laid out once per key (`layout`, kept by `_CacheEntry`) and each solve
    only writes its own numbers into a copy (`values`).
    """

    def __init__(
        self, p: ForceProblem, objective: str, relax: frozenset[str], load: np.ndarray | None, load_cap: float | None
    ) -> None:
        self.p, self.objective, self.relax = p, objective, relax
        self.load, self.load_cap = load, load_cap
        m, k = p.n_contacts, p.k
        self.nf = k * m
        # joints untouched by the contacts have a constant torque: checked once in solver.py, no rows
        limited = p.limited_mask
        self.torque = limited if "torque" not in relax or objective == "min_torque_excess" else limited & False
        self.n_tau = n_tau = int(self.torque.sum())
        self.pattern: np.ndarray | None = None  # (k m, n_tau) bool, J_h's structural non-zeros
        self.torque_variables = False
        if n_tau:
            assert p.J_h is not None  # a limited joint needs J_h
            self.pattern = pattern = p.J_h[:, self.torque] != 0
            self.torque_variables = _use_torque_variables(int(pattern.sum()), k, n_tau)
        self.cap = p.cap_mask if "force_cap" not in relax else np.zeros(m, bool)
        stops = p.stops if p.stops is not None and "transmission" not in relax else np.zeros(0)
        self.peq, self.pstop = stops == 0, stops != 0  # passive rows: equalities, stop inequalities
        self.stop_sign = stops[self.pstop]
        self.friction = "friction" not in relax
        implied = self.friction and objective != "max_margin"
        self.unilateral = ~(implied & (p.mu > 0))
        self.budget = objective == "max_margin" and p.normal_budget is not None
        if objective == "max_margin" and not (self.budget or self.cap.all()):
            raise InvalidInputError(
                "objective 'max_margin' needs bounded forces: give f_max for every contact or normal_budget",
                field="objective",
            )
        n_extra = {"min_normal": 0, "max_margin": 1, "max_load": 1, "min_torque_excess": n_tau}
        if objective not in n_extra:
            raise InvalidInputError(f"unknown program objective {objective!r}; valid: {', '.join(n_extra)}")
        self.extra = self.nf + (n_tau if self.torque_variables else 0)  # first extra variable
        self.nx = self.extra + n_extra[objective]
        self.basis, self.inconsistent = _equilibrium_basis(p.G, p.w_ext, load)
        self.n_eq = 6 if self.basis is None else self.basis.shape[1]
        # first row of each block
        n_cap = int(self.cap.sum())
        self.r_tau = self.n_eq + int(self.peq.sum())  # first torque-variable row (after the passive equalities)
        self.n_zero = self.r_tau + (n_tau if self.torque_variables else 0)
        self.r_up = self.n_zero + int(self.pstop.sum())  # stop rows sit between the zero block and r_up
        self.r_down = self.r_up + n_tau
        self.r_e = self.r_down + n_tau
        self.r_cap = self.r_e + (n_tau if objective == "min_torque_excess" else 0)
        self.r_unilateral = self.r_cap + n_cap
        self.r_budget = self.r_unilateral + int(self.unilateral.sum())
        self.r_load_cap = self.r_budget + int(self.budget)
        self.r_cone = self.r_load_cap + int(load_cap is not None)
        self.n_rows = self.r_cone + (self.nf if self.friction else 0)

    def key(self) -> tuple[object, ...]:
        p = self.p
        pattern = b"" if self.pattern is None else np.packbits(self.pattern).tobytes()
        return (
            self.objective,
            p.n_contacts,
            p.model,
            p.n_joints,
            self.n_eq,
            self.peq.tobytes(),
            self.pstop.tobytes(),
            self.stop_sign.tobytes(),
            self.torque.tobytes(),
            self.cap.tobytes(),
            pattern,
            self.unilateral.tobytes(),
            self.friction,
            self.budget,
            self.load_cap is not None,
        )

    def layout(self) -> _Layout:
        """The structure of this program's key: every entry that can be non-zero (whatever its value in
        this problem) and the entries that are the same for every problem of the key."""
        nf, nx, m, k, n_tau, extra = self.nf, self.nx, self.p.n_contacts, self.p.k, self.n_tau, self.extra
        A, mask = np.zeros((self.n_rows, nx)), np.zeros((self.n_rows, nx), bool)

        def put(rows: np.ndarray | int, cols: np.ndarray | int, value: float) -> None:
            A[rows, cols] = value
            mask[rows, cols] = True

        normals = np.arange(m) * k + 2
        mask[: self.r_tau, :nf] = True  # equilibrium and passive equalities: dense over the forces
        mask[self.n_zero : self.r_up, :nf] = True  # passive stop rows
        if self.objective == "max_load":
            mask[: self.n_eq, extra] = True
        up, down = np.arange(self.r_up, self.r_down), np.arange(self.r_down, self.r_e)
        pattern = self.pattern
        if n_tau and self.torque_variables:
            assert pattern is not None  # set whenever n_tau > 0
            tau = np.arange(nf, nf + n_tau)
            mask[self.r_tau : self.n_zero, :nf] = pattern.T  # J_h^T f - tau = -tau_offset
            put(np.arange(self.r_tau, self.n_zero), tau, -1.0)
            put(up, tau, 1.0)  # tau <= tau_max
            put(down, tau, -1.0)  # -tau <= tau_max
        elif n_tau:
            assert pattern is not None
            mask[up, :nf] = mask[down, :nf] = pattern.T  # only J_h's structural non-zeros
        if n_tau and self.objective == "min_torque_excess":
            e = np.arange(extra, extra + n_tau)
            put(up, e, -1.0)
            put(down, e, -1.0)
            put(np.arange(self.r_e, self.r_e + n_tau), e, -1.0)  # e >= 0
        put(np.arange(self.r_cap, self.r_unilateral), normals[self.cap], 1.0)
        put(np.arange(self.r_unilateral, self.r_budget), normals[self.unilateral], -1.0)  # f_n >= 0 where the
        if self.budget:  # cone does not imply it (mu = 0, relaxed friction, or the max_margin shift)
            put(self.r_budget, normals, 1.0)
        if self.load_cap is not None:
            put(self.r_load_cap, extra, 1.0)
        first = self.r_cone + k * np.arange(m)
        if self.friction:  # per contact s = ((mu/lambda) f_n - t, f_x, f_y[, (mu/gamma) m_n]) in the cone
            mask[first, normals] = True
            put(first + 1, normals - 2, -1.0)
            put(first + 2, normals - 1, -1.0)
            if k == 4:
                mask[first + 3, normals + 1] = True
            if self.objective == "max_margin":
                put(first, extra, 1.0)
        q = np.zeros(nx)
        if self.objective == "min_normal":
            q[normals] = 1.0
        elif self.objective in ("max_margin", "max_load"):
            q[extra] = -1.0
        cones = [clarabel.ZeroConeT(self.n_zero), clarabel.NonnegativeConeT(self.r_cone - self.n_zero)]
        if self.friction:
            cones += [clarabel.SecondOrderConeT(k)] * m
        return _Layout(A, mask, q, cones, normals, first)

    def values(self, layout: _Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """This problem's A (values in CSC order), b and q."""
        p, nf, n_eq = self.p, self.nf, self.n_eq
        A, b = layout.A.copy(), np.zeros(self.n_rows)
        U = self.basis
        A[:n_eq, :nf] = p.G if U is None else U.T @ p.G
        b[:n_eq] = -p.w_ext if U is None else -(U.T @ p.w_ext)
        if self.objective == "max_load":
            A[:n_eq, self.extra] = self.load if U is None else U.T @ self.load
        if self.peq.size:  # passive rows: J_p^T f + tau_p = 0, or its sign on a stop
            assert p.J_p is not None and p.tau_p is not None  # stops come with J_p
            Jp, tp = p.J_p.T, p.tau_p
            A[n_eq : self.r_tau, :nf] = Jp[self.peq]
            b[n_eq : self.r_tau] = -tp[self.peq]
            sign = self.stop_sign[:, None]  # +1: J_p^T f + tau_p >= 0, i.e. -(J_p^T f) <= tau_p
            A[self.n_zero : self.r_up, :nf] = -sign * Jp[self.pstop]
            b[self.n_zero : self.r_up] = self.stop_sign * tp[self.pstop]
        if self.n_tau:
            assert p.J_h is not None and p.tau_max is not None and p.tau_offset is not None  # limited joints
            Jt = p.J_h.T[self.torque]
            tmax, toff = p.tau_max[self.torque], p.tau_offset[self.torque]
            if self.torque_variables:
                A[self.r_tau : self.n_zero, :nf] = Jt
                b[self.r_tau : self.n_zero] = -toff
                b[self.r_up : self.r_down] = b[self.r_down : self.r_e] = tmax
            else:
                A[self.r_up : self.r_down, :nf] = Jt
                A[self.r_down : self.r_e, :nf] = -Jt
                b[self.r_up : self.r_down] = tmax - toff
                b[self.r_down : self.r_e] = tmax + toff
        if self.r_unilateral > self.r_cap:
            assert p.f_max is not None  # capped contacts only with f_max
            b[self.r_cap : self.r_unilateral] = p.f_max[self.cap]
        if self.budget:
            b[self.r_budget] = p.normal_budget
        if self.load_cap is not None:
            b[self.r_load_cap] = self.load_cap
        if self.friction:
            A[layout.first, layout.normals] = -p.mu / p.margin
            if p.k == 4:
                A[layout.first + 3, layout.normals + 1] = -p.mu / p.torsion_mu
        q = layout.q
        if self.objective == "min_torque_excess":
            q = q.copy()
            assert p.tau_max is not None  # only asked for with 'torque' a cause: a joint has a limit
            q[self.extra :] = 1.0 / p.tau_max[self.torque]
            q[layout.normals] = 1e-6 / max(1.0, float(np.linalg.norm(p.w_ext)))  # tie-break: smallest forces
        return A.ravel()[layout.order], b, q


class _Layout:
    """The structure shared by every program of one key: CSC pattern, constant entries, cones."""

    def __init__(
        self, A: np.ndarray, mask: np.ndarray, q: np.ndarray, cones: list[Any], normals: np.ndarray, first: np.ndarray
    ) -> None:
        self.A, self.q, self.cones = A, q, cones  # A: the constant entries, zeros elsewhere (n_rows, nx)
        self.normals, self.first = normals, first  # (m,) column of each f_n, (m,) first row of each cone
        cols, rows = np.nonzero(mask.T)  # column-major: CSC order
        self.order = rows * A.shape[1] + cols  # where each CSC entry sits in A.ravel()
        self.indices = rows.astype(np.int64)
        self.indptr = np.concatenate([[0], np.cumsum(mask.sum(axis=0))]).astype(np.int64)
        self.shape = A.shape

    def csc(self, data: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((data, self.indices, self.indptr), shape=self.shape)


class _CacheEntry:
    """One clarabel solver for one problem structure, updated in place between solves."""

    def __init__(self, program: _Program):
        self.lock = threading.Lock()
        self.layout = program.layout()
        self.settings = _settings(program.torque_variables)
        self.solver: clarabel.DefaultSolver | None = None
        self.q: np.ndarray | None = None  # the q of the last solve: unchanged (same object) needs no update

    def solve(self, program: _Program) -> SocpRun:
        data, b, q = program.values(self.layout)
        with self.lock:
            if self.solver is None:
                P = sp.csc_matrix((program.nx, program.nx))
                self.solver = clarabel.DefaultSolver(P, q, self.layout.csc(data), b, self.layout.cones, self.settings)
            elif q is self.q:
                self.solver.update(A=data, b=b)
            else:
                self.solver.update(q=q, A=data, b=b)
            self.q = q
            sol = self.solver.solve()
        ok = sol.status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)
        x = np.asarray(sol.x, dtype=float)
        return SocpRun(ok, str(sol.status), x, x[: program.nf], int(sol.iterations))


def _settings(torque_variables: bool = False) -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False  # presolve would forbid data updates
    s.chordal_decomposition_enable = False
    s.iterative_refinement_enable = False  # faster on these small, well-scaled KKT systems; residuals stay < 1e-9
    if torque_variables:  # that form stops ~1e-8 N inside the cones' apex at the default 1e-8: one iteration more
        s.tol_feas = s.tol_gap_abs = s.tol_gap_rel = 1e-9
    return s


def clear_cache() -> None:
    """Forget the cached clarabel solvers (tests, benchmarks)."""
    with _CACHE_LOCK:
        _CACHE.clear()
