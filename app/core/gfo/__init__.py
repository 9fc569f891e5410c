"""Grasp force optimisation: contact forces that hold an object within friction, torque and force limits.

Two methods, one result type (`ForceSolution`), one entry (`solve`):
- "iterative" (iterative.py): document 000's method, F = -G^+ F_0 + (I - G^+ G) alpha, alpha scaled by
  beta until every force lies in its margin-tightened friction cone;
- "socp" (socp.py): a second-order cone program solved by clarabel, one cached solver per problem
  structure; when it is infeasible, diagnose.py names the constraint family at fault.
problem.py builds the `ForceProblem` (arrays, sign conventions); solution.py the `ForceSolution`.
"""

from app.core.gfo.problem import ForceProblem, force_problem, object_wrench
from app.core.gfo.socp import FAMILIES, SocpRun, clear_cache, run_socp
from app.core.gfo.solution import UNDIAGNOSED, ForceSolution, force_solution
from app.core.gfo.solver import METHODS, OBJECTIVES, solve

__all__ = [
    "FAMILIES",
    "METHODS",
    "OBJECTIVES",
    "UNDIAGNOSED",
    "ForceProblem",
    "ForceSolution",
    "SocpRun",
    "clear_cache",
    "force_problem",
    "force_solution",
    "object_wrench",
    "run_socp",
    "solve",
]
