"""The one place for handbench's defaults and physical constants (SI units).

The core's request types, the REST schemas and the workbench all read these names; nothing else
writes a default μ, λ, gravity, method, contact band or tolerance down a second time.
"""

from __future__ import annotations

from typing import Final

STANDARD_G = 9.81  # m/s^2, magnitude of gravity; turns the documents' kg into N
GRAVITY = (0.0, 0.0, -STANDARD_G)  # m/s^2, world frame (= hand base frame unless posed): fingers up
MU = 0.5  # friction coefficient when neither the request nor the object states one
MARGIN = 1.2  # lambda >= 1: friction cones tightened to mu / lambda (document 000's stability margin)
METHOD: Final = "socp"  # grasp-force method: socp | iterative (document 000)
OBJECTIVE: Final = "min_normal"  # socp objective
ALPHA0 = 0.3  # document 000's iterative method: initial normal-force scaling
BETA = 1.2  # document 000's iterative method: growth factor of alpha per iteration
CONTACT_BAND = 1e-3  # m: a hand shape closer than this to the object counts as touching
PENETRATION_TOLERANCE = 1e-3  # m: a plan whose hand is deeper than this inside the object is not feasible

# Plausibility of a hand file (app.core.plausibility): values beyond these are flagged, never refused.
MAX_FINGERTIP_FORCE = 300.0  # N: an effort limit pushing harder than this at its farthest lever is a placeholder
INERTIA_SIZE_FACTOR = 2.0  # a principal moment above this * m * r^2 (r: the link's geometry about its COM) is flagged
MIMIC_RANGE_TOLERANCE = 0.01  # rad (revolute; 1e-4 m for prismatic): a coupled joint driven past its limits by more
MIMIC_RANGE_TOLERANCE_M = 1e-4  # m, the prismatic counterpart of MIMIC_RANGE_TOLERANCE


def mu_for(request_mu: float | None, object_mu: float | None = None) -> float:
    """The friction coefficient a plan uses: the request's μ, else the object's, else `MU`.

    The one statement of this rule: the planner, the REST API and the workbench's drawing all call it.
    """
    if request_mu is not None:
        return float(request_mu)
    return float(object_mu) if object_mu is not None else MU
