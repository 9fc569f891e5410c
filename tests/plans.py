"""Test helpers for planning a hand's document presets."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.core.hand import HandModel
from app.core.plan import GraspRequest
from app.core.presets import GraspPreset


def preset_request(hand: HandModel, preset: GraspPreset, **overrides: Any) -> GraspRequest:
    """A preset's load case: `hand` closed from the open pose (the preset's fingers) onto the object, with the
    preset's μ, λ and gravity; `overrides` replace any GraspRequest field."""
    fields: dict[str, Any] = dict(
        hand=hand,
        q=preset.q_open(hand),
        close=True,
        close_fingers=preset.fingers or None,
        obj=preset.grasp_object(),
        mu=preset.mu,
        margin=preset.margin,
        gravity=np.array(preset.gravity, dtype=float),
    )
    return GraspRequest(**(fields | overrides))
