"""Panel text built from plans: torque bars, status and quality lines."""

from __future__ import annotations

import math

import numpy as np

from app.workbench.panel_forces import bar_color, torque_bars_html
from app.workbench.panels import plan_line, quality_line


def test_one_torque_bar_per_joint_red_past_100_percent() -> None:
    html = torque_bars_html(("a_mcp", "b_pip", "c_dip"), np.array([0.4, 1.3, np.nan]))
    assert html.count("a_mcp") == 1 and html.count("b_pip") == 1 and html.count("c_dip") == 1
    assert "40 %" in html and "130 %" in html and "limit ?" in html
    assert bar_color(1.3) == "#e02d2d" in html, "past 100 %: red"
    assert bar_color(0.4) == "#2eb85c" and bar_color(0.9) == "#f0b41e" and bar_color(math.nan) == "#9aa0a6"
    assert "width:86.7%" in html, "bars are capped at 150 %: 130 % fills 87 % of the track"


def test_status_lines_without_a_plan() -> None:
    assert "Plan grasp forces" in plan_line(None, live=False)
    assert "cannot plan" in plan_line(None, live=True, error="margin lambda must be >= 1")
    assert quality_line(None) == ""
