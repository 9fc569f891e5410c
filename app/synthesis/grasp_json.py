"""A found grasp as plain JSON data: one entry of `GET /api/v1/grasp-searches/{id}`'s `grasps`, and of the
workbench Grasps tab's export (one serializer, so both have the same shape; see
`app.api.grasp_search_schemas.FoundGraspOut` for each field and its unit).
"""

from __future__ import annotations

from typing import Any

from app.core.hand import HandModel
from app.core.plan_json import num, plan_answer
from app.core.rotations import wxyz_from_matrices
from app.synthesis.search import FoundGrasp


def grasp_answer(g: FoundGrasp, hand: HandModel, mu: float | None) -> dict[str, Any]:
    """`g` with its plan as `POST /grasp-plans` answers it (`mu`: the
    friction coefficient it was planned with, for each contact's friction use)."""
    T = g.T_world_hand
    plan = plan_answer(g.plan, hand, mu)
    return {
        "T_world_hand": T.tolist(),
        "hand_pose": {"position": T[:3, 3].tolist(), "quaternion": wxyz_from_matrices(T[None, :3, :3])[0].tolist()},
        "q": dict(zip(hand.actuated_names, map(float, g.q), strict=True)),
        "q_open": dict(zip(hand.actuated_names, map(float, g.q_open), strict=True)),
        "fingers": list(g.fingers),
        "preshape": g.preshape,
        "metric": num(g.metric),
        "force_closure": g.force_closure,
        "candidate": g.candidate,
        "refined": g.refined,
        "plan": plan,
    }


class GraspList:
    """The ranked list as JSON, each grasp serialized once however often the list is reported (a search's
    progress reports it after every candidate)."""

    def __init__(self, hand: HandModel, mu: float | None):
        self.hand, self.mu = hand, mu
        self._done: dict[int, tuple[FoundGrasp, dict[str, Any]]] = {}

    def __call__(self, grasps: tuple[FoundGrasp, ...]) -> list[dict[str, Any]]:
        """The list, best first."""
        done = {}
        for g in grasps:
            kept = self._done.get(id(g))
            done[id(g)] = kept if kept is not None and kept[0] is g else (g, grasp_answer(g, self.hand, self.mu))
        self._done = done
        return [done[id(g)][1] for g in grasps]
