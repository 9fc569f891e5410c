"""A `GraspPlan` as plain JSON data: the body of `POST /api/v1/grasp-plans`, and the workbench's plan export.

One function, so the REST answer and a file exported from the workbench have the same shape (see
`app.api.schemas.GraspPlanResponse` for every field and its unit). NaN and infinities become None (JSON
has neither).
"""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from app.core.analyses import friction_use
from app.core.hand import HandModel
from app.core.plan import GraspPlan
from app.core.rotations import wxyz_from_matrices


def num(x: Any) -> float | None:
    """A float, or None when NaN / infinite."""
    x = float(x)
    return x if math.isfinite(x) else None


def column(a: ArrayLike) -> list[float | None]:
    """(n,) array as a list of floats, NaN / inf as None (one check for the whole array)."""
    values = np.asarray(a, dtype=float).reshape(-1)
    if np.all(np.isfinite(values)):
        return cast(list[float | None], values.tolist())
    return [num(x) for x in values]


def rows(a: ArrayLike) -> list[list[float | None]]:
    """(n, k) array as a list of n lists of floats, NaN / inf as None (one check for the whole array)."""
    values = np.asarray(a, dtype=float)
    if np.all(np.isfinite(values)):
        return cast(list[list[float | None]], values.tolist())
    return [[num(x) for x in row] for row in values]


def quats_wxyz(R: np.ndarray) -> list[list[float]]:
    """Unit quaternions [w, x, y, z] (w >= 0) of (n, 3, 3) rotation matrices, as JSON lists (one conversion)."""
    if len(R) == 0:
        return []
    return cast(list[list[float]], wxyz_from_matrices(R).tolist())


def plan_answer(p: GraspPlan, hand: HandModel | None, mu: float | None = None) -> dict[str, Any]:
    """The response body of a plan, as plain dicts and lists (`mu`: the plan's friction coefficient, for each
    contact's friction use; None: not reported)."""
    f = p.forces
    n = len(p.contacts)
    use = column(friction_use(f.f_contact, mu)) if f is not None and mu is not None else [None] * n
    quats = quats_wxyz(np.stack([c.R_world_contact for c in p.contacts])) if n else []
    if f is not None:
        local, world = rows(f.f_contact), rows(f.f_world)
        normal, margin = column(f.normal_force), column(f.cone_margin)
    else:
        local = world = [[None] * 3] * n
        normal = margin = [None] * n
    contacts = [
        {
            "position": c.p_world.tolist(),
            "normal": c.normal.tolist(),
            "quaternion": quats[i],
            "link": c.link,
            "finger": c.finger,
            "phalanx": c.phalanx,
            "gap": float(c.gap),
            "force_local": local[i],
            "force_world": world[i],
            "normal_force": normal[i],
            "cone_margin": margin[i],
            "friction_use": use[i],
        }
        for i, c in enumerate(p.contacts)
    ]
    torques = {}
    if f is not None:
        for name, tau, limit, use in zip(
            f.joint_names, f.joint_torque, f.torque_limit, f.torque_utilisation, strict=True
        ):
            torques[name] = {"torque": num(tau), "limit": num(limit), "utilisation": num(use)}
    quality = None
    if p.closure is not None and p.epsilon is not None:
        quality = {
            "force_closure": bool(p.closure.closed),
            "epsilon": float(p.epsilon.value),
            "closure_reason": p.closure.reason,
            "epsilon_reason": p.epsilon.reason,
            "length": float(p.epsilon.length),
        }
    payload = None
    if p.payload is not None:
        payload = {
            "status": p.payload.status,
            "weight": num(p.payload.weight),
            "mass": num(p.payload.mass),
            "limiting": list(p.payload.limiting),
            "limiting_joints": list(p.payload.limiting_joints),
            "reason": p.payload.reason,
        }
    q = None if p.q is None or hand is None else dict(zip(hand.actuated_names, p.q.tolist(), strict=True))
    timings = dict.fromkeys(("kinematics", "contacts", "forces", "quality", "total"), 0.0)
    timings.update((k, float(v)) for k, v in p.timings.items())
    causes = list(f.causes) if f is not None else ["geometry"]
    return {
        "status": p.status,
        "reason": p.reason,
        "warnings": list(p.warnings),
        "max_penetration": float(p.max_penetration),
        "penetrating_links": [
            {"link": d.link, "finger": d.finger, "depth": float(d.depth), "position": d.p_world.tolist()}
            for d in p.penetrations
        ],
        "causes": ["penetration", *causes] if p.status == "penetrating" else causes,
        "limiting_joints": list(f.limiting_joints) if f is not None else [],
        "method": f.method if f is not None else "",
        "hand_id": None if hand is None else hand.id,
        "q": q,
        "reference_point": p.p_world_ref.tolist(),
        "contacts": contacts,
        "joint_torques": torques,
        "passive_joints": {}
        if f is None
        else {n: num(r) for n, r in zip(f.passive_names, f.passive_reaction, strict=True)},
        "total_normal_force": num(f.total_normal_force) if f is not None else None,
        "equilibrium_residual": num(f.equilibrium_residual) if f is not None else None,
        "quality": quality,
        "max_payload": payload,
        "timings": timings,
        "joint_loads": None,  # filled when asked for (app.core.joint_loads.loads_json)
    }
