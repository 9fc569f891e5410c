"""Contacts depend on the pose alone, not on what the cached contact scene computed before (the scene's GJK
starts from coal's default guess): a finger lying along the bottle (a line contact, whose witness point GJK
may put anywhere along the line) gives the same contacts, to the bit, before and after other poses."""

from __future__ import annotations

import numpy as np

from app.core import defaults
from app.core.contact import detect_contacts
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.objects import primitive
from app.synthesis import Conditions, SearchSettings, search_grasps


def test_the_same_pose_gives_the_same_contacts_whatever_came_before() -> None:
    hand = get_hand("dhmn5")
    bottle = primitive("cylinder", (0.032, 0.196), mass=0.0334, mu=0.2)  # document 004's bottle
    gravity = (0.0, -defaults.STANDARD_G, 0.0)
    settings = SearchSettings(max_candidates=40, time_limit=120.0, conditions=Conditions(gravity=gravity))
    grasps = search_grasps(hand, bottle, settings).grasps
    assert len(grasps) >= 2
    a, b = grasps[0], grasps[1]

    def points(g) -> np.ndarray:
        found = detect_contacts(kinematics(hand, g.q), bottle, T_world_hand=g.T_world_hand)
        return np.array([np.concatenate([c.p_world, c.normal]) for c in found])

    first = points(a)
    for _ in range(3):
        points(b)  # another pose in between
        assert np.array_equal(points(a), first)
