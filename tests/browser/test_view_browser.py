"""The View tab in real Chromium (issue 13, "See what is computed" and "Frame the view"): every
contact of the documents' grasps shows in the fitted view, the layers and the x-ray hand change what
is drawn, the fit keeps hand and object beside the panel, clicking a marker inspects the contact, and
the browser's console's WebGL errors are counted (printed).

Pixels are checked against the tab's camera as the browser reported it (position, orientation,
vertical field of view, canvas size: `GET /api/v1/workbench/sessions`), projected with the pinhole
model (`to_pixels`); the reported canvas (the drawing buffer) is checked against the aspect of the
page's canvas element first.
"""

from __future__ import annotations

import io
import re
from typing import Any

import numpy as np
import pytest

from tests.browser.conftest import VIEWPORT
from tests.browser.test_workbench_browser import (
    PATIENCE_MS,
    close_notices,
    close_on_the_preset,
    control,
    open_workbench,
    pick,
    sessions,
    steady_scene,
    to_pixels,
    wait_until,
)

pytestmark = pytest.mark.timeout(400)
GL_ERROR = "GL_INVALID"


def rgb(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def magenta(pixels: np.ndarray) -> np.ndarray:
    """Where a pixel is the contact markers' magenta (235, 0, 235), lit or seen through the translucent
    object or a see-through link: red and blue both well above green."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return (r - g > 60) & (b - g > 60) & (np.abs(r - b) < 90)


def view_tab(page: Any) -> None:
    page.get_by_role("tab", name="View").click()


def fit(page: Any, base: str, session_id: int) -> dict[str, Any]:
    close_notices(page)
    view_tab(page)
    page.get_by_role("button", name="Fit view").click()
    page.wait_for_timeout(500)
    return steady_scene(base, session_id)


def panel_left(page: Any) -> float:
    """x (px) of the control panel's left edge, as laid out in the page."""
    box = (
        page.get_by_text("handbench", exact=True)
        .first.locator("xpath=ancestor::*[contains(@class,'mantine-Paper-root')][1]")
        .bounding_box()
    )
    assert box is not None
    return float(box["x"])


def check_canvas(page: Any, scene: dict[str, Any]) -> dict[str, float]:
    """The canvas element's box; viser reports its drawing buffer (CSS px x devicePixelRatio, lowered by
    viser's adaptive resolution when frames are slow: 700 x 525 for an 800 x 600 canvas seen here), so the
    reported size has the element's aspect ratio, and `css_scale` maps reported pixels to the page's."""
    canvas = page.locator("canvas").first.bounding_box()
    width, height = scene["image_size"]
    assert abs(canvas["width"] / canvas["height"] - width / height) < 0.01, "the reported canvas's aspect ratio"
    return {**canvas, "css_scale": canvas["width"] / width}


@pytest.mark.parametrize("hand_id", ["tri8", "tri9", "dhmn5"])
def test_every_contact_of_the_document_grasp_shows_in_the_fitted_view(
    context: Any, live_server: str, hand_id: str, tmp_path: Any
) -> None:
    every_contact_shows(context, live_server, hand_id, tmp_path)


def test_on_a_hidpi_screen_the_fitted_view_keeps_the_contacts_beside_the_panel(
    browser: Any, live_server: str, tmp_path: Any
) -> None:
    """devicePixelRatio 2: viser's canvas is twice the CSS size in its own pixels, the panel is not; the page
    passes the ratio (app/workbench/page.py) and the fit scales the panel by it."""
    ctx = browser.new_context(viewport=VIEWPORT, device_scale_factor=2)
    ctx.set_default_timeout(90_000)
    try:
        every_contact_shows(ctx, live_server, "tri8", tmp_path)
    finally:
        ctx.close()


def every_contact_shows(context: Any, live_server: str, hand_id: str, tmp_path: Any) -> None:
    """The fitted view of `hand_id`'s document grasp has hand and object beside the panel and magenta at every
    contact's projected pixel (CSS px: the screenshot is taken at CSS scale)."""
    page, session_id = open_workbench(context, live_server)
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if GL_ERROR in m.text else None)
    state = close_on_the_preset(page, live_server, session_id, hand_id)
    scene = fit(page, live_server, session_id)
    canvas = check_canvas(page, scene)
    page.wait_for_timeout(1500)  # software rendering: let the frame land
    png = page.screenshot(path=str(tmp_path / f"{hand_id}.png"), scale="css")
    pixels = rgb(png)
    marks = magenta(pixels)
    markers = scene["markers"]
    assert len(markers) == state["contacts"] > 0
    left = panel_left(page)
    scale = canvas["css_scale"]  # drawing-buffer px -> CSS px
    framed = np.array([scale * to_pixels(scene, np.asarray(p)) for p in scene["framed"]]) + [canvas["x"], canvas["y"]]
    assert len(framed) >= 8 and framed.min() >= 0, "hand and object inside the canvas"
    assert framed[:, 0].max() < left and framed[:, 1].max() <= canvas["height"], "beside the panel, not under it"
    hidden = []
    for k, p in enumerate(markers):
        x, y = scale * to_pixels(scene, np.asarray(p)) + [canvas["x"], canvas["y"]]
        assert 0 <= x < left and 0 <= y < canvas["height"], f"contact {k} at ({x:.0f}, {y:.0f}) px is off the free view"
        i, j = round(y), round(x)
        if not marks[max(i - 5, 0) : i + 6, max(j - 5, 0) : j + 6].any():  # within 5 px of its centre
            hidden.append(k)
    assert not hidden, f"{hand_id}: contacts {hidden} of {len(markers)} not visible (no magenta at their pixel)"
    # WebGL warnings (issue 13): viser's InstancedMesh2 draws a new batched mesh once before it has bound its
    # integer instanceIndex attribute (created in its first onAfterRender), and Chromium logs
    # GL_INVALID_OPERATION for that draw; the mesh draws from the next frame (the markers above are seen).
    # One line per batch viser creates: reported, not asserted.
    print(f"{hand_id}: {len(errors)} WebGL error lines in the console", errors[:1])
    page.close()


def test_layers_and_x_ray_change_what_is_drawn(context: Any, live_server: str, tmp_path: Any) -> None:
    page, session_id = open_workbench(context, live_server)
    close_on_the_preset(page, live_server, session_id, "tri8")
    fit(page, live_server, session_id)
    page.wait_for_timeout(1500)
    before = int(magenta(rgb(page.screenshot())).sum())
    assert before > 50, "the markers show"

    scene = steady_scene(live_server, session_id)
    canvas = check_canvas(page, scene)
    x, y = canvas["css_scale"] * to_pixels(scene, np.asarray(scene["markers"][0])) + [canvas["x"], canvas["y"]]
    page.mouse.click(x, y)  # click the first contact's marker
    wait_until(lambda: "Contact" in sessions(live_server)[session_id]["scene"]["inspect"], what="the contact card")
    card = sessions(live_server)[session_id]["scene"]["inspect"]
    assert "Fn =" in card and "friction used" in card and "cone margin" in card, card
    page.get_by_text(re.compile(r"friction used")).first.wait_for(timeout=PATIENCE_MS)
    control(page, "Contacts").click()
    wait_until(lambda: not sessions(live_server)[session_id]["scene"]["visible"]["contacts"], what="contacts off")
    page.wait_for_timeout(1500)
    after = int(magenta(rgb(page.screenshot(path=str(tmp_path / "no-contacts.png")))).sum())
    assert after < 0.05 * before, f"magenta pixels {before} -> {after}: the markers are gone"
    state = sessions(live_server)[session_id]["scene"]
    assert state["visible"]["arrows"] and state["visible"]["cones"] and state["visible"]["hand"], "only that layer"
    control(page, "Hand meshes").click()
    wait_until(lambda: not sessions(live_server)[session_id]["scene"]["visible"]["hand"], what="hand off")

    auto = sessions(live_server)[session_id]["scene"]["see_through"]
    assert auto > 0, "auto: the links touching the sphere are see-through"
    pick(page, "See-through", "x-ray")
    wait_until(lambda: sessions(live_server)[session_id]["scene"]["xray"] == "x-ray", what="x-ray on")
    assert sessions(live_server)[session_id]["scene"]["see_through"] > auto, "x-ray: every link see-through"
    page.close()


def test_shortcut_keys_toggle_layers_and_question_mark_lists_them(context: Any, live_server: str) -> None:
    """The page's script sends shortcut keys to its own tab (app/workbench/shortcuts.py); the View tab's
    controls change as if clicked, and `?` lists every shortcut. Keys typed into a text field are text."""
    from app.workbench.shortcuts import SHORTCUTS

    page, session_id = open_workbench(context, live_server)
    close_on_the_preset(page, live_server, session_id, "tri8")
    scene = lambda: sessions(live_server)[session_id]["scene"]  # noqa: E731
    assert scene()["visible"]["contacts"] and scene()["xray"] == "auto"
    close_notices(page)
    page.keyboard.press("c")
    wait_until(lambda: not scene()["visible"]["contacts"], what="c: contacts off")
    view_tab(page)
    assert not control(page, "Contacts").is_checked(), "the View tab's box follows the key"
    page.keyboard.press("x")
    wait_until(lambda: scene()["xray"] == "solid", what="x: see-through auto -> solid")
    page.keyboard.press("c")
    wait_until(lambda: scene()["visible"]["contacts"], what="c again: contacts on")
    page.keyboard.press("?")
    rows = page.locator("#handbench-shortcuts tr")
    rows.first.wait_for(timeout=PATIENCE_MS)
    assert rows.count() == len(SHORTCUTS) + 1, "every shortcut and ? itself"
    page.keyboard.press("Escape")
    page.locator("#handbench-shortcuts").wait_for(state="detached", timeout=PATIENCE_MS)
    page.get_by_role("tab", name="Object").click()
    control(page, "Friction μ").click()
    page.keyboard.press("c")
    page.wait_for_timeout(1000)
    assert scene()["visible"]["contacts"], "a key typed into a field is text, not a shortcut"
    page.close()


def test_a_clicked_torque_bar_highlights_its_joint_and_a_second_click_clears_it(context: Any, live_server: str) -> None:
    """The status block's torque bars carry their joint (data-hb-joint); the page's script sends a click to the
    tab (POST …/tabs/<key>/highlight), which sets the View tab's joint picker."""
    page, session_id = open_workbench(context, live_server)
    close_on_the_preset(page, live_server, session_id, "tri8")
    close_notices(page)
    scene = lambda: sessions(live_server)[session_id]["scene"]  # noqa: E731
    assert scene()["joint_highlight"] == "none"
    bars = page.locator("[data-hb-joint]")
    bars.first.wait_for(timeout=PATIENCE_MS)
    name = bars.nth(1).get_attribute("data-hb-joint")
    assert name is not None and name != "none"
    bars.nth(1).click()
    wait_until(lambda: scene()["joint_highlight"] == name, what=f"{name} highlighted")
    view_tab(page)
    assert control(page, "Highlight joint").input_value() == name, "the View tab's picker follows"
    page.locator(f'[data-hb-joint="{name}"]').first.click()
    wait_until(lambda: scene()["joint_highlight"] == "none", what="a second click: none")
    page.close()
