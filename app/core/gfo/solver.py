"""`solve`: contact forces by either method, "socp" (the default) or "iterative" (document 000).

"socp" validates the objective, reports joints over their limit whatever the contact forces, solves
the clarabel program (socp.py) and, when that is infeasible, names the cause (diagnose.py).
"""

from __future__ import annotations

import time

import numpy as np

from app.core import defaults
from app.core.errors import InvalidInputError
from app.core.gfo import socp
from app.core.gfo.diagnose import diagnose as diagnose_infeasible
from app.core.gfo.iterative import solve_iterative
from app.core.gfo.problem import ForceProblem
from app.core.gfo.solution import UNDIAGNOSED, ForceSolution, force_solution, torque_words

METHODS = ("socp", "iterative")
OBJECTIVES = ("min_normal", "max_margin")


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
        if problem.n_passive:
            raise InvalidInputError(
                "method 'iterative' (document 000) has no passive-joint constraints, which this underactuated "
                f"hand needs ({', '.join(problem.passive_names)}); use 'socp'",
                field="method",
            )
        return solve_iterative(problem, alpha0, beta, max_iter, start)
    raise InvalidInputError(f"unknown force method {method!r}; valid: {', '.join(METHODS)}", field="method")


def _solve_socp(p: ForceProblem, objective: str, start: float, diagnose: bool = True) -> ForceSolution:
    """The socp method: stuck joints first, then the program, then (if asked and infeasible) the cause."""
    if objective not in OBJECTIVES:
        raise InvalidInputError(f"unknown objective {objective!r}; valid: {', '.join(OBJECTIVES)}", field="objective")
    if (stuck := p.stuck_mask).any():
        joints = tuple(str(j) for j in np.asarray(p.joint_names)[stuck])
        assert p.tau_offset is not None and p.tau_max is not None  # a stuck joint has J_h, so these too
        reason = torque_words(joints, p.tau_offset[stuck], p.tau_max[stuck]) + ", whatever the contact forces"
        relaxed = socp.run_socp(p, "min_normal", frozenset({"torque"}))
        f = relaxed.f if relaxed.ok else np.full(p.G.shape[1], np.nan)
        return force_solution(p, f, "socp", relaxed.iterations, start, ("torque",), joints, reason)
    run = socp.run_socp(p, objective)
    if run.ok and (objective != "max_margin" or run.x[-1] >= -1e-9):
        return force_solution(p, run.f, "socp", run.iterations, start)
    if not diagnose:
        f = np.full(p.G.shape[1], np.nan)
        return force_solution(p, f, "socp", run.iterations, start, reason=UNDIAGNOSED, status="infeasible")
    causes, joints, reason, f = diagnose_infeasible(p, run if objective == "min_normal" else None)
    return force_solution(p, f, "socp", run.iterations, start, causes, joints, reason)
