"""Grasp force optimisation: contact forces that hold an object within friction, torque and force limits.

Two methods, one result type (`ForceSolution`):
- "iterative": document 000's method, F = -G^+ F_0 + (I - G^+ G) alpha, alpha_{k+1} = beta alpha_k
  from alpha_0, until every force lies in its margin-tightened friction cone. As in the document, alpha
  weights the contact *normals*: it has alpha_i at contact i's normal component and 0 at its tangential
  ones, so the internal forces squeeze the object along the normals (and do not depend on how the
  tangents x, y are chosen); alpha_0 is one weight (N) for every contact or one per contact.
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

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import clarabel
import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack

from app.core import defaults
from app.core.errors import InvalidInputError
from app.core.grasp import Contact, check_friction, cone_margin, grasp_matrix

METHODS = ("socp", "iterative")
OBJECTIVES = ("min_normal", "max_margin")
FAMILIES = ("friction", "torque", "force_cap")


@dataclass(frozen=True, eq=False)
class ForceProblem:
    """Everything the solvers need, as plain arrays (m contacts, k = 3 point / 4 soft, n joints).

    Immutable: the masks below are computed once per problem; build a new problem (`dataclasses.replace`)
    rather than writing into its arrays."""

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

    @cached_property
    def torque_mask(self) -> np.ndarray:
        """(n,) bool, joints with a finite limit."""
        return np.zeros(0, bool) if self.tau_max is None else np.isfinite(self.tau_max)

    @cached_property
    def touched_mask(self) -> np.ndarray:
        """(n,) bool, joints whose torque depends on the contact forces (non-zero column of J_h)."""
        return np.zeros(0, bool) if self.J_h is None else np.any(self.J_h != 0, axis=0)

    @cached_property
    def limited_mask(self) -> np.ndarray:
        """(n,) bool, joints with a finite limit whose torque depends on the contact forces."""
        return self.torque_mask & self.touched_mask

    @cached_property
    def stuck_mask(self) -> np.ndarray:
        """(n,) bool, joints over their limit whatever the contact forces (untouched, |tau_offset| > tau_max)."""
        if self.J_h is None:
            return np.zeros(0, bool)
        assert self.tau_offset is not None and self.tau_max is not None  # force_problem sets them with J_h
        return self.torque_mask & ~self.touched_mask & (np.abs(self.tau_offset) > self.tau_max)

    @cached_property
    def torque_limit(self) -> np.ndarray:
        """(n,) N m, tau_max with NaN where unknown."""
        limit = np.zeros(0) if self.tau_max is None else np.where(self.torque_mask, self.tau_max, np.nan)
        limit.setflags(write=False)  # shared by every solution of this problem
        return limit

    @cached_property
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


def object_wrench(mass, p_world_com, p_world_ref, gravity=defaults.GRAVITY, disturbance=None) -> np.ndarray:
    """(6,) external wrench on the object about p_world_ref: weight m g at the centre of mass + disturbance.

    `gravity` (3,) m/s^2 sets the direction (and g); `disturbance` (6,) N, N m about p_world_ref.
    """
    force = float(mass) * np.asarray(gravity, dtype=float).reshape(3)
    r = np.asarray(p_world_com, dtype=float).reshape(3) - np.asarray(p_world_ref, dtype=float).reshape(3)
    moment = [r[1] * force[2] - r[2] * force[1], r[2] * force[0] - r[0] * force[2], r[0] * force[1] - r[1] * force[0]]
    w = np.concatenate([force, moment])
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
    method: str = defaults.METHOD,
    objective: str = defaults.OBJECTIVE,
    *,
    alpha0: float | np.ndarray = defaults.ALPHA0,
    beta: float = defaults.BETA,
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
    """Document 000: f_k = -G^+ w + beta^k (I - G^+ G) alpha_0, alpha_0 on the normals, until f_k is in the cones.

    Each contact's worst cone condition h_i(s) = min((mu/lambda) f_n - ||f_t||, f_n) along f = -G^+ w + s d is
    concave in the scale s (linear minus a norm): once it is negative and no larger than at the previous
    scaling (to rounding), it only falls from there, and no further scaling can succeed — the method stops
    and says so.
    """
    if not beta > 1:
        raise InvalidInputError(f"beta must be > 1, got {beta}", field="beta")
    G_pinv = np.linalg.pinv(G := p.G)
    particular = -G_pinv @ p.w_ext
    normals = np.arange(p.n_contacts) * p.k + 2  # where each f_n sits in f
    weights = _alpha(alpha0, p.n_contacts)
    internal = -G_pinv @ (G[:, normals] @ weights)  # (I - G^+ G) alpha_0 with alpha_0 on the normals
    internal[normals] += weights
    previous = None
    for k in range(max_iter + 1):
        f = particular + beta**k * internal  # alpha_k = beta^k alpha_0
        h = _worst_cone_condition(p, f)
        if np.all(h >= 0):
            return _report(p, f, "iterative", k, start, *_limit_check(p, f))
        if previous is not None and np.any(stuck := (h < 0) & (h <= previous + 1e-12 * _scale(f))):
            reason = (f"friction: document 000's iterative method cannot reach the tightened cones: scaling its "
                      f"internal forces (I - G+ G) alpha along the normals pushes contact(s) {_indices(stuck)} "
                      f"further out (after {k} scalings); method 'socp' searches all internal forces")
            return _report(p, f, "iterative", k, start, ("friction",), (), reason)
        previous = h
    reason = f"friction: no forces inside the tightened cones after {max_iter} scalings of alpha (beta = {beta})"
    return _report(p, f, "iterative", max_iter, start, ("friction",), (), reason)


def _scale(f: np.ndarray) -> float:
    """N, the size of a force set: rounding in its cone conditions is ~1e-16 of this."""
    return float(np.max(np.abs(f), initial=0.0))


def _alpha(alpha0, m: int) -> np.ndarray:
    """(m,) N, document 000's initial weights of the contact normals: a scalar for every contact or one each."""
    a = np.asarray(alpha0, dtype=float).reshape(-1)
    if a.size not in (1, m) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InvalidInputError(f"alpha0 must be one positive number or one per contact ({m}), got {alpha0!r}",
                                field="alpha0")
    return np.broadcast_to(a, (m,))


def _worst_cone_condition(p: ForceProblem, f: np.ndarray) -> np.ndarray:
    """(m,) N, min(cone margin, f_n) per contact: >= 0 where the force is inside its tightened cone."""
    fc = f.reshape(p.n_contacts, p.k)
    return np.minimum(cone_margin(fc, p.mu, p.margin, p.torsion_mu, checked=False), fc[:, 2])


def _limit_check(p: ForceProblem, f: np.ndarray):
    """Causes, limiting joints and reason for a force set that meets the cones (iterative method)."""
    causes: list[str] = []
    joints: tuple[str, ...] = ()
    words: list[str] = []
    if p.J_h is not None:
        assert p.tau_offset is not None and p.tau_max is not None  # force_problem sets them with J_h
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
    if (stuck := p.stuck_mask).any():
        joints = tuple(str(j) for j in np.asarray(p.joint_names)[stuck])
        assert p.tau_offset is not None and p.tau_max is not None  # a stuck joint has J_h, so these too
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
        if p.normal_budget is None:  # max_margin failed inside the solver although forces exist
            reason = (f"solver: the max-margin program did not converge, although forces within every limit exist "
                      f"(min-normal solution shown, total normal force {total:.4g} N)")
            return ("solver",), (), reason, full.f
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
    joints: tuple[str, ...] = ()
    words: list[str] = []
    others = frozenset(causes) - {"torque"}
    if "torque" in causes and (elastic := run_socp(p, "min_torque_excess", others)).ok:
        f = elastic.f
        # 'torque' is a cause only when some joint has a limit: J_h, tau_max and tau_offset are given
        assert p.J_h is not None and p.tau_max is not None and p.tau_offset is not None
        tau = p.tau_offset + p.J_h.T @ f
        over = np.abs(tau) > p.tau_max * (1 + 1e-6) + 1e-9
        joints = tuple(str(j) for j in np.asarray(p.joint_names)[over])
        words.append(_torque_words(joints, tau[over], p.tau_max[over]))
    else:
        f = run_socp(p, "min_normal", frozenset(causes)).f
    if "force_cap" in causes:
        words.append("force_cap: the normal-force caps f_max are too low for the friction available")
    return causes, joints, "; ".join(words), f


def _report(
    p: ForceProblem,
    f,
    method: str,
    iterations: int,
    start: float,
    causes=(),
    joints=(),
    reason="",
    status: str | None = None,
):
    fc = np.asarray(f, dtype=float).reshape(p.n_contacts, p.k)
    fn = fc[:, 2]
    margins = cone_margin(fc, p.mu, p.margin, p.torsion_mu, checked=False)
    if p.J_h is not None:
        tau = p.tau_offset + p.J_h.T @ fc.reshape(-1)
        limit = p.torque_limit
        magnitude = np.abs(tau)
        with np.errstate(divide="ignore", invalid="ignore"):
            util = magnitude / limit
        excess = float(np.max(magnitude - p.tau_max, initial=0.0))  # tau_max is inf where unknown
    else:
        tau = limit = util = np.zeros(0)
        excess = 0.0
    residual = p.G @ fc.reshape(-1) + p.w_ext
    return ForceSolution(
        method=method,
        status=status or ("infeasible" if causes else "feasible"),
        reason=reason,
        causes=tuple(causes),
        limiting_joints=tuple(joints),
        f_contact=fc,
        f_world=(p.R_world_contact @ fc[:, :3, None])[:, :, 0],
        normal_force=fn.copy(),
        cone_margin=margins,
        joint_names=p.joint_names,
        joint_torque=tau,
        torque_limit=limit,
        torque_utilisation=util,
        total_normal_force=float(fn.sum()),
        equilibrium_residual=math.sqrt(float(residual @ residual)),
        cone_violation=max(0.0, -float(margins.min())),
        torque_excess=max(0.0, excess),
        force_cap_excess=0.0 if p.f_max is None else max(0.0, float(np.max(fn - p.f_max))),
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
    return entry.solve(program)


def _equilibrium_basis(G: np.ndarray, w_ext: np.ndarray, load) -> tuple[np.ndarray | None, bool]:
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

    def outside(v):
        r = v - basis @ (basis.T @ v)
        return float(np.linalg.norm(r)) > 1e-9 * (1.0 + float(np.linalg.norm(v)))

    inconsistent = outside(w_ext) or (load is not None and outside(load))
    return basis, inconsistent


_CACHE: dict[tuple, _CacheEntry] = {}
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
    (20 contacts on 20 joints: ~25 % less clarabel time). Which entries can be non-zero depends only on
    `key()`: the structure is laid out once per key (`layout`, kept by `_CacheEntry`) and each solve
    only writes its own numbers into a copy (`values`).
    """

    def __init__(self, p: ForceProblem, objective: str, relax: frozenset[str], load, load_cap: float | None):
        self.p, self.objective, self.relax = p, objective, relax
        self.load, self.load_cap = load, load_cap
        m, k = p.n_contacts, p.k
        self.nf = k * m
        # joints untouched by the contacts have a constant torque: checked once in _solve_socp, no rows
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
        self.n_zero = self.n_eq + (n_tau if self.torque_variables else 0)
        self.r_up = self.n_zero
        self.r_down = self.r_up + n_tau
        self.r_e = self.r_down + n_tau
        self.r_cap = self.r_e + (n_tau if objective == "min_torque_excess" else 0)
        self.r_unilateral = self.r_cap + n_cap
        self.r_budget = self.r_unilateral + int(self.unilateral.sum())
        self.r_load_cap = self.r_budget + int(self.budget)
        self.r_cone = self.r_load_cap + int(load_cap is not None)
        self.n_rows = self.r_cone + (self.nf if self.friction else 0)

    def key(self) -> tuple:
        p = self.p
        pattern = b"" if self.pattern is None else np.packbits(self.pattern).tobytes()
        return (
            self.objective,
            p.n_contacts,
            p.model,
            p.n_joints,
            self.n_eq,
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

        def put(rows, cols, value):
            A[rows, cols] = value
            mask[rows, cols] = True

        normals = np.arange(m) * k + 2
        mask[: self.n_eq, :nf] = True
        if self.objective == "max_load":
            mask[: self.n_eq, extra] = True
        up, down = np.arange(self.r_up, self.r_down), np.arange(self.r_down, self.r_e)
        pattern = self.pattern
        if n_tau and self.torque_variables:
            assert pattern is not None  # set whenever n_tau > 0
            tau = np.arange(nf, nf + n_tau)
            mask[self.n_eq : self.n_zero, :nf] = pattern.T  # J_h^T f - tau = -tau_offset
            put(np.arange(self.n_eq, self.n_zero), tau, -1.0)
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
        if self.n_tau:
            assert p.J_h is not None and p.tau_max is not None and p.tau_offset is not None  # limited joints
            Jt = p.J_h.T[self.torque]
            tmax, toff = p.tau_max[self.torque], p.tau_offset[self.torque]
            if self.torque_variables:
                A[n_eq : self.n_zero, :nf] = Jt
                b[n_eq : self.n_zero] = -toff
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

    def __init__(self, A, mask, q, cones, normals, first):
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
    s.iterative_refinement_enable = False  # ~40 % faster on these small, well-scaled KKT systems; residuals stay < 1e-9
    if torque_variables:  # that form stops ~1e-8 N inside the cones' apex at the default 1e-8: one iteration more
        s.tol_feas = s.tol_gap_abs = s.tol_gap_rel = 1e-9
    return s


def clear_cache() -> None:
    """Forget the cached clarabel solvers (tests, benchmarks)."""
    with _CACHE_LOCK:
        _CACHE.clear()
