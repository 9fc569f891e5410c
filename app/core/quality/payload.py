"""Maximum payload: the largest weight along gravity a grasp holds within its friction, torque and force limits."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import clarabel
import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from app.core.defaults import GRAVITY
from app.core.errors import InvalidInputError
from app.core.gfo import FAMILIES, ForceProblem, ForceSolution, force_solution, run_socp
from app.core.kinematics import cross3
from app.core.quality.closure import lp_settings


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


POSITION_TOLERANCE = 1e-4  # m, how far from the detected contact point a force may act in the unboundedness test


def max_payload(
    problem: ForceProblem,
    p_world_com: npt.ArrayLike,
    gravity: npt.ArrayLike = GRAVITY,
    *,
    position_tolerance: float = POSITION_TOLERANCE,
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
    unit = np.concatenate([direction, cross3(r, direction)])
    if problem.stuck_mask.any():  # untouched joints over their limit
        return PayloadResult(
            "infeasible",
            math.nan,
            math.nan,
            ("torque",),
            (),
            "a joint no contact force acts on is over its torque limit",
            None,
        )
    run = run_socp(problem, "max_load", load=unit)
    if run.status == "DualInfeasible":
        return PayloadResult("unbounded", math.inf, math.inf, (), (), _FREE_REASON, None)
    if not run.ok or run.x[-1] < 0:
        return PayloadResult("infeasible", math.nan, math.nan, (), (), "the grasp cannot hold even zero load", None)
    if _carried_for_free(problem, unit, position_tolerance):
        return PayloadResult("unbounded", math.inf, math.inf, (), (), _FREE_REASON, None)
    weight = float(run.x[-1])
    present = {
        "friction": True,
        "torque": bool(problem.torque_mask.any()),
        "force_cap": bool(problem.cap_mask.any()),
        "transmission": problem.n_passive > 0,
    }
    limiting = tuple(fam for fam in FAMILIES if present[fam] and _relaxing_helps(problem, unit, fam, weight))
    loaded = force_solution(_with_load(problem, weight * unit), run.f, "socp", run.iterations, 0.0)
    joints = tuple(n for n, u in zip(loaded.joint_names, loaded.torque_utilisation, strict=True) if u >= 1 - 1e-5)
    reason = f"limited by {', '.join(limiting) or 'nothing identified'}"
    if joints:
        reason += f" (joints at their limit: {', '.join(joints)})"
    return PayloadResult("bounded", weight, weight / g_norm, limiting, joints, reason, loaded)


_FREE_REASON = (
    "no friction, torque or force limit binds: contact forces within the friction cones carry the load "
    "without changing any limited joint torque or capped normal force (e.g. a palm contact)"
)


def _carried_for_free(p: ForceProblem, unit: np.ndarray, lever: float = 0.0) -> bool:
    """Whether the program max s has a recession direction with ds = 1: some df in the friction cones
    with G df = -unit, J_h^T df = 0 on the torque-limited joints, J_p^T df = 0 on the passive ones and df_n = 0
    where f_n is capped.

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
    if p.J_p is not None:  # an underactuated hand's passive joints must stay balanced (stops: kept too)
        rows.append(p.J_p.T)
        rhs.append(np.zeros(p.n_passive))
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
    sol = clarabel.DefaultSolver(sp.csc_matrix((nf, nf)), q, A, np.concatenate(b_all), cones, lp_settings()).solve()
    if sol.status not in (clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved):
        return False
    x = np.asarray(sol.x)  # check the certificate ourselves: it decides an infinite payload
    fc = x.reshape(m, k)
    size = 1.0 + float(np.linalg.norm(x))
    moment_gap = np.linalg.norm(p.G[3:] @ x + unit[3:]) - lever * float(slope @ fc[:, 2])
    return bool(
        np.linalg.norm(E @ x - b) <= 1e-6 * size
        and moment_gap <= 1e-6 * size
        and np.max(np.linalg.norm(fc[:, :2], axis=1) - (p.mu / p.margin) * fc[:, 2]) <= 1e-6 * size
        and fc[:, 2].min() >= -1e-6 * size
    )


def _relaxing_helps(problem: ForceProblem, unit: np.ndarray, family: str, weight: float) -> bool:
    cap = 2 * weight + 1.0  # bounded, so an unbounded relaxation shows as reaching the cap
    run = run_socp(problem, "max_load", frozenset({family}), load=unit, load_cap=cap)
    return run.ok and run.x[-1] > weight * (1 + 1e-6) + 1e-9


def _with_load(problem: ForceProblem, load_wrench: np.ndarray) -> ForceProblem:
    return replace(problem, w_ext=problem.w_ext + load_wrench)
