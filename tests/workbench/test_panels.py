"""Panel text built from plans: torque bars, status and quality lines."""

from __future__ import annotations

import math

import numpy as np

from app.core.library import get_hand
from app.core.plan import GraspRequest, plan_grasp
from app.core.presets import grasp_preset
from app.workbench.panel_forces import bar_color, torque_bars_html
from app.workbench.panels import plan_line, quality_line


def test_one_torque_bar_per_joint_red_past_100_percent() -> None:
    html = torque_bars_html(("a_mcp", "b_pip", "c_dip"), np.array([0.4, 1.3, np.nan]))
    for name in ("a_mcp", "b_pip", "c_dip"):  # one row each, named once, and clickable (data-hb-joint)
        assert html.count(f'data-hb-joint="{name}"') == 1 and html.count(f">{name}</span>") == 1
    assert "40 %" in html and "130 %" in html and "limit ?" in html
    assert bar_color(1.3) == "#e02d2d" in html, "past 100 %: red"
    assert bar_color(0.4) == "#2eb85c" and bar_color(0.9) == "#f0b41e" and bar_color(math.nan) == "#9aa0a6"
    assert "width:86.7%" in html, "bars are capped at 150 %: 130 % fills 87 % of the track"
    far = torque_bars_html(("a_mcp", "b_pip"), np.array([9.994, 4687.29]))
    assert "999 %" in far and "4687× τmax" in far and "468729" not in far, "from 1,000 %: the multiple of the limit"


def test_status_lines_without_a_plan() -> None:
    assert "Plan grasp forces" in plan_line(None, live=False)
    assert "cannot plan" in plan_line(None, live=True, error="margin λ must be >= 1")
    assert quality_line(None) == ""


def test_the_quality_line_says_how_much_the_grasp_holds() -> None:
    """quad4 palm up: the palm carries the 3 kg, no limit binds ("unlimited"); tri8 on its sphere: a mass."""
    lines = {}
    for hand_id, name in (("quad4", "cylinder3kg"), ("tri8", "sphere60")):
        hand = get_hand(hand_id)
        p = grasp_preset(hand, name)
        plan = plan_grasp(
            GraspRequest(
                hand=hand,
                q=p.q_open(hand),
                close=True,
                obj=p.grasp_object(),
                margin=p.margin,
                gravity=np.array(p.gravity),
            )
        )
        lines[hand_id] = (quality_line(plan), plan.payload)
    assert lines["quad4"][1].status == "unbounded" and "max payload unlimited" in lines["quad4"][0]
    tri8_line, tri8_payload = lines["tri8"]
    assert tri8_payload.status == "bounded" and 1e-4 < tri8_payload.mass < 1.0
    assert f"max payload {tri8_payload.mass * 1000:.3g} g" in tri8_line  # below 1 kg: grams
    assert "ε = " in tri8_line and "force closure ✓" in tri8_line


def test_the_hand_tab_lists_a_hand_file_s_flagged_values() -> None:
    """A hand with placeholder efforts (100 N·m on tri8's finger joints) lists its flags; tri8 itself none."""
    import copy

    from app.core.hand import load_hand
    from app.workbench.panel_hand import FLAG_LINES_SHOWN, flag_lines

    tri8 = get_hand("tri8")
    meta = copy.deepcopy(tri8.metadata)
    for joint in meta["joints"]:
        if "torque_limit" in joint:
            joint["torque_limit"] = 100.0
    fake = load_hand(tri8.urdf_path, metadata=meta, hand_id="fake")
    assert flag_lines(tri8) == []
    lines = flag_lines(fake)
    assert lines[0].startswith(f"⚠ {len(fake.flags)} implausible values") and len(fake.flags) > FLAG_LINES_SHOWN
    assert lines[1 : 1 + FLAG_LINES_SHOWN] == [f"- {f.message}" for f in fake.flags[:FLAG_LINES_SHOWN]]
    assert f"{len(fake.flags) - FLAG_LINES_SHOWN} more" in lines[-1]
