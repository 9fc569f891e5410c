"""Grasp quality: force closure, the Ferrari-Canny epsilon metric, maximum payload, least friction.

- wrenches.py: the primitive wrenches (friction-cone edges of unit normal force, torques over a length L);
- closure.py: force closure by linear programming on them (`ClosureResult`);
- epsilon_metric.py: epsilon, exact, by expanding an inner polytope (`_epa.c`) (`EpsilonResult`);
- payload.py: the largest weight within friction, torque and force limits (`PayloadResult`);
- friction.py: the least friction coefficient for given normal forces.
"""

from app.core.quality.closure import ClosureResult, closure_from_epsilon, closure_of_wrenches, force_closure
from app.core.quality.epsilon_metric import EpsilonResult, epsilon, epsilon_hull_baseline, epsilon_of_wrenches
from app.core.quality.friction import min_friction
from app.core.quality.payload import POSITION_TOLERANCE, PayloadResult, max_payload
from app.core.quality.wrenches import primitive_wrenches, wrench_rank

__all__ = [
    "POSITION_TOLERANCE",
    "ClosureResult",
    "EpsilonResult",
    "PayloadResult",
    "closure_from_epsilon",
    "closure_of_wrenches",
    "epsilon",
    "epsilon_hull_baseline",
    "epsilon_of_wrenches",
    "force_closure",
    "max_payload",
    "min_friction",
    "primitive_wrenches",
    "wrench_rank",
]
