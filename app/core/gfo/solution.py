"""The result of either method (`ForceSolution`), built from a force set by `force_solution`."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.core.gfo.problem import ForceProblem
from app.core.grasp import cone_margin

UNDIAGNOSED = "infeasible (cause not diagnosed)"
"""The reason of an infeasible socp result solved with diagnose=False."""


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
    passive_names: tuple[str, ...] = ()
    """(e,) an underactuated hand's passive joints (see ForceProblem.J_p)."""
    passive_reaction: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """(e,) N m, each passive joint's stop reaction (0 off its stops: the springs and linkage balance it)."""

    @property
    def feasible(self) -> bool:
        return self.status == "feasible"


def torque_words(joints: Sequence[str], tau: np.ndarray, limit: np.ndarray) -> str:
    """ "torque: j needs |tau| N m (limit tau_max N m), ...": the words of a torque cause."""
    parts = [f"{j} needs {abs(t):.4g} N·m (limit {lim:.4g} N·m)" for j, t, lim in zip(joints, tau, limit, strict=True)]
    return "torque: " + ", ".join(parts)


def indices(mask: np.ndarray) -> str:
    """ "0, 2": the indices where `mask` is set, for a reason in words."""
    return ", ".join(str(i) for i in np.flatnonzero(mask))


def force_solution(
    p: ForceProblem,
    f: npt.ArrayLike,
    method: str,
    iterations: int,
    start: float,
    causes: Sequence[str] = (),
    joints: Sequence[str] = (),
    reason: str = "",
    status: str | None = None,
) -> ForceSolution:
    """The ForceSolution of force set `f` ((k m,) or (m, k)) for problem `p`: forces in both frames, torques,
    margins and residuals; feasible unless `causes` (or `status`) says otherwise. `start` is the
    time.perf_counter() at which the solve began (for `solve_time`)."""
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
        passive_names=p.passive_names,
        passive_reaction=p.passive_reaction(fc.reshape(-1)),
    )
