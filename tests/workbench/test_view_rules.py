"""The View tab's rules without a browser (issue 13): the arrow scale, the camera fit, label placement,
the see-through opacities. References: closed forms and the inverse projection (`camera.project`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.workbench.camera import PRESETS, CameraShot, fit_view, free_tangents, preset_direction, project
from app.workbench.layers import (
    ARROW_FRACTION,
    XRAY_OPACITY,
    arrow_scale,
    label_position,
    link_opacities,
    nice_newtons_per_cm,
)


@pytest.mark.parametrize("hand_size", [0.08, 0.2, 0.35])
@pytest.mark.parametrize("largest", [1e-3, 0.37, 2.0, 55.0, 1.2e4])
def test_the_largest_arrow_is_a_fixed_fraction_of_the_hand(hand_size: float, largest: float) -> None:
    f = np.array([[0.0, 0.0, largest], [0.1 * largest, 0.0, 0.0]])
    npc = arrow_scale(f, hand_size)
    assert npc is not None
    length_m = largest / npc * 0.01  # drawn length of the largest force
    target = ARROW_FRACTION * hand_size
    assert 0.4 * target <= length_m <= target * (1 + 1e-9), "rounded up to 1-2-5: between 40 % and 100 % of it"
    mantissa = npc / 10 ** math.floor(math.log10(npc))
    assert min(abs(mantissa - m) for m in (1.0, 2.0, 5.0, 10.0)) < 1e-9


def test_no_force_means_no_arrow_scale_not_a_huge_one() -> None:
    assert arrow_scale(np.zeros((3, 3)), 0.2) is None
    assert arrow_scale(np.full((2, 3), 1e-9), 0.2) is None, "solver round-off is not a force"
    assert arrow_scale(np.full((2, 3), np.nan), 0.2) is None
    assert nice_newtons_per_cm(2.0, 5.0) == 0.5  # 2 N in at most 5 cm: 0.4 N/cm rounds up to 0.5


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("canvas", [(800, 600), (1280, 800), (1920, 1080)])
def test_the_fit_keeps_every_point_in_the_free_canvas_and_touches_its_edges(preset: str, canvas) -> None:
    rng = np.random.default_rng(7)
    points = rng.normal(size=(300, 3)) * [0.06, 0.03, 0.04] + [0.05, -0.02, 0.12]
    shot = CameraShot(fov=math.radians(60.0), canvas=canvas)
    direction = preset_direction(preset, np.zeros(3), np.array([0.0, 0.05, 0.1]), np.array([0.5, -0.6, 0.5]))
    pose = fit_view(points, direction, shot)
    px = project(points, pose, shot)
    width, height = canvas
    free_right = width - shot.panel_px - shot.margin_px
    assert px[:, 0].min() >= shot.margin_px - 1e-6 and px[:, 0].max() <= free_right + 1e-6, "beside the panel"
    assert px[:, 1].min() >= shot.margin_px - 1e-6 and px[:, 1].max() <= height - shot.margin_px + 1e-6
    # as close as it can be: the subject spans the free width or the free height (one of them is tight)
    spans = (
        (px[:, 0].max() - px[:, 0].min()) / (free_right - shot.margin_px),
        (px[:, 1].max() - px[:, 1].min()) / (height - 2 * shot.margin_px),
    )
    assert max(spans) == pytest.approx(1.0, abs=1e-6)
    axis = (pose.look_at - pose.position) / np.linalg.norm(pose.look_at - pose.position)
    assert axis @ -direction == pytest.approx(1.0), "looks along the preset's direction"


def test_a_panel_wider_than_the_canvas_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="no room beside"):
        free_tangents(CameraShot(canvas=(300, 300)))


def test_a_label_sits_its_offset_away_from_the_hand_centre() -> None:
    center, tip = np.array([0.0, 0.0, 0.1]), np.array([0.03, 0.04, 0.1])
    p = label_position(tip, center, 0.01)
    assert np.linalg.norm(p - tip) == pytest.approx(0.01)
    assert np.linalg.norm(p - center) == pytest.approx(0.05 + 0.01), "outward, along centre -> tip"
    assert np.allclose(label_position(center, center, 0.01), center + [0, 0, 0.01]), "at the centre: up"


def test_auto_see_through_only_the_touching_links() -> None:
    links = np.array([0, 1, 1, 2, 3])
    auto = link_opacities(links, frozenset({1, 3}), "auto")
    assert auto.tolist() == pytest.approx([1.0, XRAY_OPACITY, XRAY_OPACITY, 1.0, XRAY_OPACITY])
    assert np.all(link_opacities(links, frozenset({1}), "x-ray") == pytest.approx(XRAY_OPACITY))
    assert np.all(link_opacities(links, frozenset({1}), "solid") == 1.0)
    with pytest.raises(ValueError, match="valid: auto, solid, x-ray"):
        link_opacities(links, frozenset(), "ghost")


@pytest.mark.parametrize("ratio", [1.25, 2.0, 3.0])
def test_on_a_hidpi_canvas_the_fit_is_the_one_of_its_css_size(ratio: float) -> None:
    """viser reports its canvas in drawing-buffer px (CSS px x devicePixelRatio) while the panel is CSS px:
    the same window on a HiDPI screen must give the same camera (the panel keeps its share of the canvas)."""
    rng = np.random.default_rng(3)
    points = rng.normal(size=(200, 3)) * [0.05, 0.04, 0.03]
    direction = np.array([0.5, -0.6, 0.5])
    css = CameraShot.on_canvas(math.radians(60.0), (800, 600), 1.0)
    hidpi = CameraShot.on_canvas(math.radians(60.0), (round(800 * ratio), round(600 * ratio)), ratio)
    a, b = fit_view(points, direction, css), fit_view(points, direction, hidpi)
    assert np.allclose(a.position, b.position, atol=1e-3 * np.linalg.norm(a.position - a.look_at))
    assert hidpi.panel_px / hidpi.canvas[0] == pytest.approx(css.panel_px / css.canvas[0], rel=1e-3)
