"""How joint values reach viser's URDF helper: names and order as yourdfpy sees them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.workbench.drawing import load_urdf, urdf_cfg
from tests.workbench.tinyhands import TinyLibrary


def test_urdf_cfg_follows_the_given_order_and_ignores_extra_joints() -> None:
    cfg = urdf_cfg(("b", "a"), {"a": 1.0, "b": 2.0, "mimic": 3.0})
    assert cfg.tolist() == [2.0, 1.0]


def test_urdf_cfg_leaves_unknown_joints_at_zero() -> None:
    assert urdf_cfg(("a", "z"), {"a": 1.0}).tolist() == [1.0, 0.0]


def test_yourdfpy_leaves_mimic_joints_to_itself(tmp_path: Path) -> None:
    hand = TinyLibrary(tmp_path).get_hand("tiny3")
    model = load_urdf(hand.urdf_path)
    names = tuple(model.actuated_joint_names)
    assert "f2_dist" not in names, "the mimic joint is computed by yourdfpy"
    assert "f0_dist" in names, "a coupling the URDF does not state must come from joint_values"
    values = hand.joint_values(np.full(len(hand.actuated_names), 0.5))
    model.update_cfg(urdf_cfg(names, values))
    assert model.cfg[names.index("f0_dist")] == pytest.approx(values["f0_dist"])


def test_every_library_hand_gives_the_drawing_all_its_joints() -> None:
    """Walk the real library: each URDF loads with its meshes, and `joint_values` names every joint
    yourdfpy treats as independent, so no drawn joint is left at zero."""
    library = pytest.importorskip("app.core.library")
    entries = library.list_hands()
    if not entries:
        pytest.skip("the hand library is empty")
    for entry in entries:
        hand = library.get_hand(entry.id)
        model = load_urdf(Path(entry.urdf_path))
        assert model.scene is not None and len(model.scene.geometry) > 0, entry.id
        values = hand.joint_values(hand.q_neutral)
        missing = set(model.actuated_joint_names) - set(values)
        assert not missing, f"{entry.id}: no value for {sorted(missing)}"
