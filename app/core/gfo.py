"""Grasp force optimisation: contact forces that hold an object within friction, torque and force limits.

Two methods, one result type (`ForceSolution`):
- "iterative": document 000's method, F = -G^+ F_0 + (I - G^+ G) alpha, alpha_{k+1} = beta alpha_k
  from alpha_0, until every force lies in its margin-tightened friction cone.
- "socp": a second-order cone program solved by clarabel, assembled directly in clarabel's sparse
  form. The sparsity pattern depends only on the problem's structure (contact count, model, joint
  count, which joints / contacts are limited, objective), so one clarabel solver per structure is
  cached and its data updated in place (`DefaultSolver.update`) between solves.

Sign conventions (see grasp.py): f is the force the hand applies to the object, in contact frames;
equilibrium is G f = -w_ext, w_ext the external wrench on the object (weight + disturbance) about
`p_world_ref`; the motor torques are tau = tau_offset + J_h^T f, tau_offset e.g. the hand's own gravity
torques, and must satisfy |tau| <= tau_max on joints with a known (finite) limit.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from app.core.errors import InvalidInputError
from app.core.grasp import Contact, check_friction, cone_margin, grasp_matrix

METHODS = ("socp", "iterative")
OBJECTIVES = ("min_normal", "max_margin")
FAMILIES = ("friction", "torque", "force_cap")
STANDARD_GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s^2


@dataclass(frozen=True, eq=False)
class ForceProblem:
    """Everything the solvers need, as plain arrays (m contacts, k = 3 point / 4 soft, n joints)."""

    G: np.ndarray
    """(6, k m) grasp matrix about the reference point."""
    w_ext: np.ndarray
    """(6,) external wrench on the object (N, N m about the reference point); equilibrium G f = -w_ext."""
    mu: np.ndarray
    """(m,) friction coefficients."""
    R_world_contact: np.ndarray
    """(m, 3, 3) contact frames, to report forces in the world frame."""
    p_world_ref: np.ndarray
    """(3,) m, the point moments are taken about."""
    margin: float = 1.0
    """lambda >= 1: cones tightened to ||f_t|| <= (mu / lambda) f_n."""
    model: str = "point"
    """'point' (k = 3) or 'soft' (k = 4, torsional moment about the normal)."""
    torsion_mu: float = 0.0
    """m, soft model: |m_n| <= torsion_mu f_n (elliptic cone with the tangential force)."""
    J_h: np.ndarray | None = None
    """(k m, n) hand Jacobian in contact frames, or None (no torque limits)."""
    tau_max: np.ndarray | None = None
    """(n,) N m; NaN or inf = unknown, unconstrained."""
    tau_offset: np.ndarray | None = None
    """(n,) N m added to J_h^T f (e.g. the hand's gravity torques); zeros if None."""
    f_max: np.ndarray | None = None
    """(m,) N, maximum normal force per contact (inf = none)."""
    normal_budget: float | None = None
    """N, bound on the total normal force; needed by 'max_margin' unless every contact has f_max."""
    joint_names: tuple[str, ...] = ()
    """Names of the n actuated joints (defaults to q0, q1, ...)."""

    @property
    def n_contacts(self) -> int:
        return self.mu.size

    @property
    def k(self) -> int:
        """Force components per contact: 3 point, 4 soft."""
        return 3 if self.model == "point" else 4

    @property
    def n_joints(self) -> int:
        return 0 if self.J_h is None else self.J_h.shape[1]

    @property
    def torque_mask(self) -> np.ndarray:
        """(n,) bool, joints with a finite limit."""
        return np.zeros(0, bool) if self.tau_max is None else np.isfinite(self.tau_max)

    @property
    def touched_mask(self) -> np.ndarray:
        """(n,) bool, joints whose torque depends on the contact forces (non-zero column of J_h)."""
        return np.zeros(0, bool) if self.J_h is None else np.any(self.J_h != 0, axis=0)

    @property
    def cap_mask(self) -> np.ndarray:
        """(m,) bool, contacts with a finite normal-force cap."""
        return np.zeros(self.n_contacts, bool) if self.f_max is None else np.isfinite(self.f_max)


@dataclass(frozen=True, eq=False)
class ForceSolution:
    """Contact forces, joint torques and how well they meet the limits."""

    method: str
    """'socp' or 'iterative'."""
    status: str
    """'feasible' or 'infeasible'."""
    reason: str
    """Empty when feasible; else which constraint family cannot be met, in words with numbers
    (`UNDIAGNOSED` when solved with diagnose=False)."""
    causes: tuple[str, ...]
    """Constraint families that make the problem infeasible: 'friction', 'torque', 'force_cap', 'geometry'
    (empty when feasible or not diagnosed)."""
    limiting_joints: tuple[str, ...]
    """Joints whose limit cannot be met, when 'torque' is a cause."""
    f_contact: np.ndarray
    """(m, k) N (and N m for the soft torsion), per contact in its frame: (f_x, f_y, f_n[, m_n]).

    When infeasible: the forces of the least-relaxed problem that could be solved (e.g. the smallest
    torque overload), so the limits they break can be shown; NaN if none or not diagnosed."""
    f_world: np.ndarray
    """(m, 3) N, the same forces in the world frame."""
    normal_force: np.ndarray
    """(m,) N."""
    cone_margin: np.ndarray
    """(m,) N, (mu/lambda) f_n - ||f_t||: distance inside the tightened cone (< 0 = slipping)."""
    joint_names: tuple[str, ...]
    """(n,) actuated joint names."""
    joint_torque: np.ndarray
    """(n,) N m, tau_offset + J_h^T f, the torque each motor must deliver."""
    torque_limit: np.ndarray
    """(n,) N m, NaN where unknown."""
    torque_utilisation: np.ndarray
    """(n,) |tau| / tau_max, NaN where the limit is unknown."""
    total_normal_force: float
    """N, sum of normal forces."""
    equilibrium_residual: float
    """||G f + w_ext|| (N and N m mixed, 2-norm)."""
    cone_violation: float
    """N, max(0, -min cone_margin)."""
    torque_excess: float
    """N m, max(0, max_j |tau_j| - tau_max_j)."""
    force_cap_excess: float
    """N, max(0, max_i f_n,i - f_max,i)."""
    iterations: int
    """Interior-point iterations (socp, main solve) or scalings of alpha (iterative)."""
    solve_time: float
    """s, wall time of the whole solve including diagnosis."""

    @property
    def feasible(self) -> bool:
        return self.status == "feasible"


# --- building problems ------------------------------------------------------------------------------


def object_wrench(mass, p_world_com, p_world_ref, gravity=STANDARD_GRAVITY, disturbance=None) -> np.ndarray:
    """(6,) external wrench on the object about p_world_ref: weight m g at the centre of mass + disturbance.

    `gravity` (3,) m/s^2 sets the direction (and g); `disturbance` (6,) N, N m about p_world_ref.
    """
    force = float(mass) * np.asarray(gravity, dtype=float).reshape(3)
    r = np.asarray(p_world_com, dtype=float).reshape(3) - np.asarray(p_world_ref, dtype=float).reshape(3)
    w = np.concatenate([force, np.cross(r, force)])
    return w if disturbance is None else w + _vector(disturbance, 6, "disturbance")


def force_problem(
    contacts: Sequence[Contact],
    w_ext,
    *,
    p_world_ref,
    mu,
    margin: float = 1.0,
    model: str = "point",
    torsion_mu: float = 0.0,
    J_h=None,
    tau_max=None,
    tau_offset=None,
    f_max=None,
    normal_budget: float | None = None,
    joint_names: Sequence[str] | None = None,
) -> ForceProblem:
    """Validate inputs and build a ForceProblem from contacts (see ForceProblem for the fields)."""
    m = len(contacts)
    if m == 0:
        raise InvalidInputError("no contacts: a grasp needs at least one contact", field="contacts")
    G = grasp_matrix(contacts, p_world_ref, model)
    if model == "soft" and not torsion_mu > 0:
        raise InvalidInputError("the soft-finger model needs torsion_mu > 0 (m)", field="torsion_mu")
    J, tmax, toff, names = _joint_data(J_h, tau_max, tau_offset, joint_names, G.shape[1])
    fcap = None if f_max is None else np.broadcast_to(np.asarray(f_max, dtype=float), (m,)).copy()
    if fcap is not None and np.any(fcap < 0):
        raise InvalidInputError("f_max must be >= 0 (N)", field="f_max")
    return ForceProblem(
        G=G,
        w_ext=_vector(w_ext, 6, "w_ext"),
        mu=check_friction(mu, margin, m),
        R_world_contact=np.stack([c.R_world_contact for c in contacts]),
        p_world_ref=_vector(p_world_ref, 3, "p_world_ref"),
        margin=float(margin),
        model=model,
        torsion_mu=float(torsion_mu),
        J_h=J,
        tau_max=tmax,
        tau_offset=toff,
        f_max=fcap,
        normal_budget=normal_budget,
        joint_names=names,
    )


def _joint_data(J_h, tau_max, tau_offset, joint_names, n_rows: int):
    if J_h is None:
        if tau_max is not None:
            raise InvalidInputError("tau_max needs the hand Jacobian J_h", field="J_h")
        return None, None, None, ()
    J = np.asarray(J_h, dtype=float)
    if J.ndim != 2 or J.shape[0] != n_rows or not np.all(np.isfinite(J)):
        raise InvalidInputError(f"J_h must be a finite ({n_rows}, n) matrix, got shape {J.shape}", field="J_h")
    n = J.shape[1]
    tmax = np.full(n, np.inf) if tau_max is None else _vector(tau_max, n, "tau_max", finite=False)
    tmax = np.where(np.isnan(tmax), np.inf, tmax)
    if np.any(tmax < 0):
        raise InvalidInputError("tau_max must be >= 0 (N m); use NaN or inf for unknown", field="tau_max")
    toff = np.zeros(n) if tau_offset is None else _vector(tau_offset, n, "tau_offset")
    names = tuple(joint_names) if joint_names is not None else tuple(f"q{j}" for j in range(n))
    if len(names) != n:
        raise InvalidInputError(f"joint_names must name all {n} joints, got {len(names)}", field="joint_names")
    return J, tmax, toff, names


def _vector(v, n: int, name: str, finite: bool = True) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (n,) or (finite and not np.all(np.isfinite(a))):
        raise InvalidInputError(f"{name} must be {n} finite numbers, got shape {a.shape}", field=name)
    return a


# --- solving ----------------------------------------------------------------------------------------


def solve(
    problem: ForceProblem,
    method: str = "socp",
    objective: str = "min_normal",
    *,
    alpha0: float | np.ndarray = 0.3,
    beta: float = 1.2,
    max_iter: int = 200,
    diagnose: bool = True,
) -> ForceSolution:
    """Solve for contact forces. `alpha0`, `beta`, `max_iter` are the iterative method's parameters.

    `diagnose=False` (socp): an infeasible result skips the relaxed re-solves that name the cause —
    status 'infeasible', reason "infeasible (cause not diagnosed)", no causes, NaN forces. Feasible
    results are unchanged. For live paths that diagnose later.
    """
    start = time.perf_counter()
    if method == "socp":
        return _solve_socp(problem, objective, start, diagnose)
    if method == "iterative":
        return _solve_iterative(problem, alpha0, beta, max_iter, start)
    raise InvalidInputError(f"unknown force method {method!r}; valid: {', '.join(METHODS)}", field="method")


def _solve_iterative(p: ForceProblem, alpha0, beta: float, max_iter: int, start: float) -> ForceSolution:
    if not beta > 1:
        raise InvalidInputError(f"beta must be > 1, got {beta}", field="beta")
    G_pinv = np.linalg.pinv(G := p.G)
    particular = -G_pinv @ p.w_ext
    null = np.eye(G.shape[1]) - G_pinv @ G
    alpha = np.broadcast_to(np.asarray(alpha0, dtype=float), (G.shape[1],)).copy()
    for k in range(max_iter + 1):
        f = particular + null @ alpha
        if _in_cones(p, f):
            return _report(p, f, "iterative", k, start, *_limit_check(p, f))
        alpha *= beta
    reason = f"friction: no forces inside the tightened cones after {max_iter} scalings of alpha (beta = {beta})"
    return _report(p, f, "iterative", max_iter, start, ("friction",), (), reason)


def _in_cones(p: ForceProblem, f: np.ndarray) -> bool:
    fc = f.reshape(p.n_contacts, p.k)
    return bool(np.all(cone_margin(fc, p.mu, p.margin, p.torsion_mu) >= 0) and np.all(fc[:, 2] >= 0))


def _limit_check(p: ForceProblem, f: np.ndarray):
    """Causes, limiting joints and reason for a force set that meets the cones (iterative method)."""
    causes, joints, words = [], (), []
    if p.J_h is not None:
        tau = p.tau_offset + p.J_h.T @ f
        over = np.abs(tau) > p.tau_max
        if over.any():
            joints = tuple(str(j) for j in np.asarray(p.joint_names)[over])
            causes.append("torque")
            words.append(_torque_words(joints, tau[over], p.tau_max[over]))
    fn = f.reshape(p.n_contacts, p.k)[:, 2]
    if p.f_max is not None and np.any(fn > p.f_max):
        causes.append("force_cap")
        words.append("force_cap: normal force above f_max at contact(s) " + _indices(fn > p.f_max))
    return tuple(causes), joints, "; ".join(words)


def _torque_words(joints, tau, limit) -> str:
    parts = [f"{j} needs {abs(t):.4g} N m (limit {lim:.4g} N m)" for j, t, lim in zip(joints, tau, limit, strict=True)]
    return "torque: " + ", ".join(parts)


def _indices(mask) -> str:
    return ", ".join(str(i) for i in np.flatnonzero(mask))


UNDIAGNOSED = "infeasible (cause not diagnosed)"


def _solve_socp(p: ForceProblem, objective: str, start: float, diagnose: bool = True) -> ForceSolution:
    if objective not in OBJECTIVES:
        raise InvalidInputError(f"unknown objective {objective!r}; valid: {', '.join(OBJECTIVES)}", field="objective")
    if p.J_h is not None and (stuck := p.torque_mask & ~p.touched_mask & (np.abs(p.tau_offset) > p.tau_max)).any():
        joints = tuple(str(j) for j in np.asarray(p.joint_names)[stuck])
        reason = _torque_words(joints, p.tau_offset[stuck], p.tau_max[stuck]) + ", whatever the contact forces"
        relaxed = run_socp(p, "min_normal", frozenset({"torque"}))
        f = relaxed.f if relaxed.ok else np.full(p.G.shape[1], np.nan)
        return _report(p, f, "socp", relaxed.iterations, start, ("torque",), joints, reason)
    run = run_socp(p, objective)
    if run.ok and (objective != "max_margin" or run.x[-1] >= -1e-9):
        return _report(p, run.f, "socp", run.iterations, start)
    if not diagnose:
        f = np.full(p.G.shape[1], np.nan)
        return _report(p, f, "socp", run.iterations, start, reason=UNDIAGNOSED, status="infeasible")
    causes, joints, reason, f = _diagnose(p, run if objective == "min_normal" else None)
    return _report(p, f, "socp", run.iterations, start, causes, joints, reason)


def _diagnose(p: ForceProblem, full: SocpRun | None = None):
    """Find the constraint family at fault by re-solving with families relaxed.

    Friction comes first: if the cones alone (no hand limits) cannot hold the load, the cause is
    'friction' ('geometry' if even free tangential forces cannot). Otherwise the hand's limits are
    at fault: each of 'torque' / 'force_cap' whose relaxation alone restores feasibility (both if
    only relaxing both does).
    """
    hand = [fam for fam, on in (("torque", p.torque_mask.any()), ("force_cap", p.cap_mask.any())) if on]
    full = full if full is not None else run_socp(p, "min_normal")  # the failed main solve, when it was this one
    if full.ok:  # only max_margin's normal budget can be at fault
        total = float(full.f.reshape(p.n_contacts, p.k)[:, 2].sum())
        reason = f"force_cap: normal_budget {p.normal_budget:.4g} N is below the least total normal force {total:.4g} N"
        return ("force_cap",), (), reason, full.f
    if not (run_socp(p, "min_normal", frozenset(hand)) if hand else full).ok:
        free = run_socp(p, "min_normal", frozenset(FAMILIES))
        if not free.ok:
            reason = "geometry: the contacts cannot balance the external wrench even with free tangential forces"
            return ("geometry",), (), reason, np.full(p.G.shape[1], np.nan)
        reason = f"friction: the tightened cones (mu / lambda >= {np.min(p.mu) / p.margin:.3g}) cannot hold the load"
        return ("friction",), (), reason, free.f
    if len(hand) == 1:  # relaxing the one hand family is what just succeeded
        return _explain(p, tuple(hand))
    causes = tuple(fam for fam in hand if run_socp(p, "min_normal", frozenset({fam})).ok) or tuple(hand)
    return _explain(p, causes)


def _explain(p: ForceProblem, causes: tuple[str, ...]):
    joints, words = (), []
    others = frozenset(causes) - {"torque"}
    if "torque" in causes and (elastic := run_socp(p, "min_torque_excess", others)).ok:
        f = elastic.f
        tau = p.tau_offset + p.J_h.T @ f
        over = np.abs(tau) > p.tau_max * (1 + 1e-6) + 1e-9
        joints = tuple(str(j) for j in np.asarray(p.joint_names)[over])
        words.append(_torque_words(joints, tau[over], p.tau_max[over]))
    else:
        f = run_socp(p, "min_normal", frozenset(causes)).f
    if "force_cap" in causes:
        words.append("force_cap: the normal-force caps f_max are too low for the friction available")
    return causes, joints, "; ".join(words), f


def _report(p: ForceProblem, f, method: str, iterations: int, start: float, causes=(), joints=(), reason="",
            status: str | None = None):
    fc = np.asarray(f, dtype=float).reshape(p.n_contacts, p.k)
    margins = cone_margin(fc, p.mu, p.margin, p.torsion_mu)
    if p.J_h is not None:
        tau = p.tau_offset + p.J_h.T @ fc.reshape(-1)
        limit = np.where(np.isfinite(p.tau_max), p.tau_max, np.nan)
    else:
        tau, limit = np.zeros(0), np.zeros(0)
    with np.errstate(divide="ignore", invalid="ignore"):
        util = np.abs(tau) / limit
    cap = np.full(p.n_contacts, np.inf) if p.f_max is None else p.f_max
    return ForceSolution(
        method=method,
        status=status or ("infeasible" if causes else "feasible"),
        reason=reason,
        causes=tuple(causes),
        limiting_joints=tuple(joints),
        f_contact=fc,
        f_world=np.einsum("mij,mj->mi", p.R_world_contact, fc[:, :3]),
        normal_force=fc[:, 2].copy(),
        cone_margin=margins,
        joint_names=p.joint_names,
        joint_torque=tau,
        torque_limit=limit,
        torque_utilisation=util,
        total_normal_force=float(fc[:, 2].sum()),
        equilibrium_residual=float(np.linalg.norm(p.G @ fc.reshape(-1) + p.w_ext)),
        cone_violation=float(max(0.0, -np.min(margins))),
        torque_excess=float(max(0.0, np.max(np.abs(tau) - limit, initial=0.0, where=~np.isnan(limit)))),
        force_cap_excess=float(max(0.0, np.max(fc[:, 2] - cap))),
        iterations=int(iterations),
        solve_time=time.perf_counter() - start,
    )


# --- the clarabel program ---------------------------------------------------------------------------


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
    maximises s subject to G f = -(s load + w_ext), `load` (6,) the wrench of a unit load (quality.py),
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
        return entry.solve(program, fresh=True)
    return entry.solve(program, fresh=False)


def _equilibrium_basis(G: np.ndarray, w_ext: np.ndarray, load) -> tuple[np.ndarray, bool]:
    """(6, r) orthonormal basis of G's column space, and whether the load leaves it.

    Equilibrium G f = -w is posed as U^T G f = -U^T w: with r = 6 this is the same system rotated; with
    a rank-deficient G (two contacts, collinear contacts) it drops the dependent rows that would make
    clarabel's KKT system singular. The part of w outside the range must then be zero, else no force
    balances it ('inconsistent'); for the payload search, a load with such a part cannot grow.
    """
    U, sv, _ = np.linalg.svd(G, full_matrices=False)
    scale = max(float(sv[0]) if sv.size else 0.0, 1e-300)
    basis = U[:, sv > 1e-10 * scale]
    if basis.shape[1] == 6:
        return np.eye(6), False
    def outside(v):
        r = v - basis @ (basis.T @ v)
        return float(np.linalg.norm(r)) > 1e-9 * (1.0 + float(np.linalg.norm(v)))
    inconsistent = outside(w_ext) or (load is not None and outside(load))
    return basis, inconsistent


_CACHE: dict[tuple, _CacheEntry] = {}
_CACHE_LOCK = threading.Lock()
_CACHE_SIZE = 64


class _Program:
    """Dense assembly of min q^T x s.t. A x + s = b, s in (zero, nonnegative, second-order cones).

    Every entry that is structurally non-zero is recorded in `mask`, whatever its value, so that the
    CSC pattern depends only on `key()` and clarabel's data can be updated in place.
    """

    def __init__(self, p: ForceProblem, objective: str, relax: frozenset[str], load, load_cap: float | None):
        self.p, self.objective, self.relax = p, objective, relax
        self.load, self.load_cap = load, load_cap
        m, k = p.n_contacts, p.k
        self.nf = k * m
        # joints untouched by the contacts have a constant torque: checked once in _solve_socp, no rows
        limited = p.torque_mask & p.touched_mask
        self.torque = limited if "torque" not in relax or objective == "min_torque_excess" else limited & False
        self.pattern = p.J_h[:, self.torque] != 0 if p.J_h is not None else np.zeros((self.nf, 0), bool)
        self.cap = p.cap_mask if "force_cap" not in relax else np.zeros(m, bool)
        self.friction = "friction" not in relax
        implied = self.friction and objective != "max_margin"
        self.unilateral = ~(implied & (p.mu > 0))
        self.budget = objective == "max_margin" and p.normal_budget is not None
        if objective == "max_margin" and not (self.budget or self.cap.all()):
            raise InvalidInputError(
                "objective 'max_margin' needs bounded forces: give f_max for every contact or normal_budget",
                field="objective",
            )
        n_extra = {"min_normal": 0, "max_margin": 1, "max_load": 1, "min_torque_excess": int(self.torque.sum())}
        if objective not in n_extra:
            raise InvalidInputError(f"unknown program objective {objective!r}; valid: {', '.join(n_extra)}")
        self.nx = self.nf + n_extra[objective]
        self.basis, self.inconsistent = _equilibrium_basis(p.G, p.w_ext, load)
        self._build()

    def key(self) -> tuple:
        p = self.p
        return (self.objective, p.n_contacts, p.model, p.n_joints, self.basis.shape[1], self.torque.tobytes(),
                self.cap.tobytes(),
                np.packbits(self.pattern).tobytes(), self.unilateral.tobytes(),
                self.friction, self.budget, self.load_cap is not None)

    def _rows(self, n: int) -> slice:
        r = slice(self._row, self._row + n)
        self._row += n
        return r

    def _put(self, rows, cols, values) -> None:
        self.A[rows, cols] = values
        self.mask[rows, cols] = True

    def _build(self) -> None:
        p, nf, m, k = self.p, self.nf, self.p.n_contacts, self.p.k
        n_tau, n_cap = int(self.torque.sum()), int(self.cap.sum())
        n_eq = self.basis.shape[1]
        n_rows = n_eq + 2 * n_tau + n_cap + int(self.unilateral.sum()) + int(self.budget)
        n_rows += n_tau if self.objective == "min_torque_excess" else 0
        n_rows += int(self.load_cap is not None)
        n_rows += k * m if self.friction else 0
        self.A, self.mask = np.zeros((n_rows, self.nx)), np.zeros((n_rows, self.nx), bool)
        self.b, self.q = np.zeros(n_rows), np.zeros(self.nx)
        normals = np.arange(m) * k + 2
        self._row = 0
        eq = self._rows(n_eq)  # equilibrium in the row space of G: rank-deficient grasps keep a regular KKT system
        U = self.basis
        self._put(eq, slice(0, nf), U.T @ p.G)
        self.b[eq] = -U.T @ p.w_ext
        if self.objective == "max_load":
            self._put(eq, nf, U.T @ self.load)
        self._nonnegative_rows(normals, n_tau, n_cap)
        self.n_nonneg = self._row - n_eq
        if self.friction:
            self._cone_rows(normals)
        self._objective(normals)

    def _nonnegative_rows(self, normals, n_tau: int, n_cap: int) -> None:
        p, nf = self.p, self.nf
        if n_tau:
            Jt = p.J_h.T[self.torque]
            up, down = self._rows(n_tau), self._rows(n_tau)
            self.A[up, :nf], self.A[down, :nf] = Jt, -Jt
            self.mask[up, :nf] = self.mask[down, :nf] = self.pattern.T  # only J_h's structural non-zeros
            self.b[up] = p.tau_max[self.torque] - p.tau_offset[self.torque]
            self.b[down] = p.tau_max[self.torque] + p.tau_offset[self.torque]
            if self.objective == "min_torque_excess":
                e = np.arange(nf, nf + n_tau)
                self._put(up, e, -np.eye(n_tau))
                self._put(down, e, -np.eye(n_tau))
                self._put(self._rows(n_tau), e, -np.eye(n_tau))  # e >= 0
        if n_cap:
            rows = np.arange(self._row, self._row + n_cap)
            self._rows(n_cap)
            self._put(rows, normals[self.cap], 1.0)
            self.b[rows] = p.f_max[self.cap]
        rows = np.arange(self._row, self._row + int(self.unilateral.sum()))  # f_n >= 0 where the cone
        self._rows(rows.size)  # does not imply it (mu = 0, relaxed friction, or the max_margin shift)
        self._put(rows, normals[self.unilateral], -1.0)
        if self.budget:
            r = self._rows(1).start
            self._put(r, normals, 1.0)
            self.b[r] = p.normal_budget
        if self.load_cap is not None:
            r = self._rows(1).start
            self._put(r, self.nf, 1.0)
            self.b[r] = self.load_cap

    def _cone_rows(self, normals) -> None:
        """Per contact s = ((mu/lambda) f_n - t, f_x, f_y[, (mu/gamma) m_n]) in the second-order cone."""
        p, k, m = self.p, self.p.k, self.p.n_contacts
        first = self._row + k * np.arange(m)
        self._rows(k * m)
        self._put(first, normals, -p.mu / p.margin)
        self._put(first + 1, normals - 2, -1.0)
        self._put(first + 2, normals - 1, -1.0)
        if k == 4:
            self._put(first + 3, normals + 1, -p.mu / p.torsion_mu)
        if self.objective == "max_margin":
            self._put(first, self.nf, 1.0)

    def _objective(self, normals) -> None:
        if self.objective == "min_normal":
            self.q[normals] = 1.0
        elif self.objective in ("max_margin", "max_load"):
            self.q[self.nf] = -1.0
        else:
            self.q[self.nf :] = 1.0 / self.p.tau_max[self.torque]
            self.q[normals] = 1e-6 / max(1.0, float(np.linalg.norm(self.p.w_ext)))  # tie-break: smallest forces

    def cones(self) -> list:
        cones = [clarabel.ZeroConeT(self.basis.shape[1]), clarabel.NonnegativeConeT(self.n_nonneg)]
        if self.friction:
            cones += [clarabel.SecondOrderConeT(self.p.k)] * self.p.n_contacts
        return cones

    def csc(self) -> sp.csc_matrix:
        rows, cols = np.nonzero(self.mask.T)  # column-major order: CSC data order
        return sp.csc_matrix((self.A[cols, rows], (cols, rows)), shape=self.A.shape)

    def data(self) -> np.ndarray:
        """Values of A in the CSC order of `csc()`."""
        return self.A.T[self.mask.T]


class _CacheEntry:
    """One clarabel solver for one problem structure, updated in place between solves."""

    def __init__(self, program: _Program):
        self.lock = threading.Lock()
        self.solver = None
        self.mask = program.mask
        self.q = program.q

    def solve(self, program: _Program, fresh: bool) -> SocpRun:
        with self.lock:
            if fresh or self.solver is None or not np.array_equal(program.mask, self.mask):
                self.mask = program.mask
                P = sp.csc_matrix((program.nx, program.nx))
                A, cones = program.csc(), program.cones()
                self.solver = clarabel.DefaultSolver(P, program.q, A, program.b, cones, _settings())
            else:
                if np.array_equal(program.q, self.q):
                    self.solver.update(A=program.data(), b=program.b)
                else:
                    self.solver.update(q=program.q, A=program.data(), b=program.b)
            self.q = program.q
            sol = self.solver.solve()
        ok = sol.status in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved)
        x = np.asarray(sol.x, dtype=float)
        return SocpRun(ok, str(sol.status), x, x[: program.nf], int(sol.iterations))


def _settings() -> clarabel.DefaultSettings:
    s = clarabel.DefaultSettings()
    s.verbose = False
    s.presolve_enable = False  # presolve would forbid data updates
    s.chordal_decomposition_enable = False
    s.iterative_refinement_enable = False  # ~40 % faster on these small, well-scaled KKT systems; residuals stay < 1e-9
    return s


def clear_cache() -> None:
    """Forget the cached clarabel solvers (tests, benchmarks)."""
    with _CACHE_LOCK:
        _CACHE.clear()
