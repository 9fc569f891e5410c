"""The workbench as a person uses it, in real Chromium: landing page -> workbench -> pick a hand ->
drag a joint slider -> close the hand on the document's object -> see contacts, forces, cones.

Server-side state is read through `GET /api/v1/workbench/sessions`; each tab shows its session id
in its status line ("Session <id>"), which is how a tab is matched to its session.
"""

from __future__ import annotations

import io
import math
import re
import time
from collections.abc import Callable
from typing import Any

import httpx
import numpy as np
import pytest

from tests.browser.conftest import DEFAULT_HAND

pytestmark = pytest.mark.timeout(150)

CONNECT_TIMEOUT_MS = 30_000
HAND = "tri8"  # document 000's hand; its grasp preset is the 60 mm sphere
JOINT = "middle_mcp"  # limits -45 .. 90 deg; open pose -30 deg


def sessions(base: str) -> dict[int, dict[str, Any]]:
    response = httpx.get(f"{base}/api/v1/workbench/sessions", timeout=5)
    assert response.status_code == 200
    return {s["session_id"]: s for s in response.json()["sessions"]}


def wait_until(condition: Callable[[], bool], timeout_s: float = 15.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def session_id_of(page: Any) -> int:
    """Wait until the tab's viser scene is connected and has drawn its status line; read its id."""
    status = page.get_by_text(re.compile(r"Session \d+")).first
    status.wait_for(timeout=CONNECT_TIMEOUT_MS)
    page.get_by_text(re.compile("updated in")).first.wait_for(timeout=CONNECT_TIMEOUT_MS)
    match = re.search(r"Session (\d+)", status.inner_text())
    assert match is not None
    return int(match.group(1))


def open_workbench(context: Any, base: str) -> tuple[Any, int]:
    page = context.new_page()
    page.goto(f"{base}/workbench/")
    return page, session_id_of(page)


def control(page: Any, label: str) -> Any:
    """The input a viser GUI row labels `label` (the row's <label for=...> points at it)."""
    row_label = page.locator("label", has_text=re.compile(rf"^{re.escape(label)}$")).first
    return page.locator(f'[id="{row_label.get_attribute("for")}"]')


def pick(page: Any, label: str, option: str) -> None:
    """Choose `option` in the dropdown `label` (a Mantine Select: click it, then the option)."""
    control(page, label).click()
    page.get_by_role("option", name=option, exact=True).click()


def slider_thumb(page: Any, joint: str) -> Any:
    return control(page, joint).locator('[role="slider"]')


def drag_slider(page: Any, joint: str, fraction: float) -> None:
    """Drag `joint`'s thumb with the mouse to `fraction` (0..1) of its track."""
    thumb = slider_thumb(page, joint)
    box = thumb.bounding_box()
    root = thumb.locator("xpath=ancestor::*[contains(@class, 'mantine-Slider-root')][1]").bounding_box()
    assert box is not None and root is not None
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] / 2, y)
    page.mouse.down()
    target_x = root["x"] + fraction * root["width"]
    for step in range(1, 6):
        page.mouse.move(box["x"] + (target_x - box["x"]) * step / 5, y)
        page.wait_for_timeout(60)  # the client sends slider updates at most every 50 ms
    page.mouse.up()


def image_std(png: bytes) -> float:
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
    return float(pixels.std())


def test_landing_page_opens_the_workbench(context: Any, live_server: str) -> None:
    page = context.new_page()
    page.goto(live_server + "/")
    assert "handbench" in page.title()
    assert page.get_by_role("link", name="API documentation").get_attribute("href") == "/docs"
    page.get_by_text(re.compile("server ok")).wait_for(timeout=5000)

    page.get_by_role("link", name="Open the workbench").click()
    page.wait_for_url(re.compile(r"/workbench/$"))
    session_id = session_id_of(page)

    state = sessions(live_server)[session_id]
    assert state["hand_id"] == DEFAULT_HAND
    assert state["object"] == "cylinder_envelope", "a new tab holds its hand's document object"
    page.close()


def test_pick_a_hand_move_a_joint_close_it_and_see_the_forces(context: Any, live_server: str, tmp_path: Any) -> None:
    page_b, id_b = open_workbench(context, live_server)  # the second tab: must stay as it is
    page_a, id_a = open_workbench(context, live_server)
    assert id_a != id_b
    before_b = sessions(live_server)[id_b]

    pick(page_a, "Hand", HAND)
    wait_until(lambda: sessions(live_server)[id_a]["hand_id"] == HAND, what=f"session {id_a} to load {HAND}")
    state = sessions(live_server)[id_a]
    assert state["object"] == "sphere60" and state["q"][JOINT] == pytest.approx(math.radians(-30.0))
    assert state["contacts"] == 0, "open: the fingers do not touch the sphere yet"

    drag_slider(page_a, JOINT, 0.05)  # towards -38 deg: more open
    wait_until(lambda: sessions(live_server)[id_a]["q"][JOINT] < math.radians(-33.0),
               what=f"session {id_a}'s {JOINT} to follow the slider")
    thumb = float(slider_thumb(page_a, JOINT).get_attribute("aria-valuenow"))
    assert math.radians(thumb) == pytest.approx(sessions(live_server)[id_a]["q"][JOINT], abs=math.radians(0.2))

    page_a.get_by_role("button", name="Close until contact").click()
    wait_until(lambda: sessions(live_server)[id_a]["contacts"] > 0 and not sessions(live_server)[id_a]["busy"],
               what=f"session {id_a} to close on the sphere")
    state = sessions(live_server)[id_a]
    assert state["status"] == "feasible", state["reason"]
    assert state["contacts"] >= 3, "every finger touches the sphere"
    assert state["arrows"] == state["contacts"] and state["cones"] == state["contacts"]
    assert state["total_normal_force"] > 0
    assert state["q"][JOINT] > math.radians(-30.0), "the slider's joint flexed onto the sphere"
    page_a.get_by_text(re.compile("feasible")).first.wait_for(timeout=10_000)
    wait_until(lambda: sessions(live_server)[id_a]["epsilon"] is not None, what="quality after the fast pass")
    assert float(slider_thumb(page_a, JOINT).get_attribute("aria-valuenow")) == pytest.approx(
        math.degrees(state["q"][JOINT]), abs=0.1), "the page's slider shows the closed angle"

    after_b = sessions(live_server)[id_b]
    assert after_b["hand_id"] == DEFAULT_HAND and after_b["q"] == before_b["q"], "the other tab is unaffected"
    assert after_b["passes"] == before_b["passes"] and after_b["contacts"] == 0
    assert float(slider_thumb(page_b, "index_mcp").get_attribute("aria-valuenow")) == pytest.approx(0.0)

    page_a.wait_for_timeout(800)  # let the scene render the grasp
    png = page_a.screenshot(path=str(tmp_path / "workbench.png"))
    assert image_std(png) > 5.0, "the workbench screenshot looks blank"
    page_a.close()
    page_b.close()


def test_an_impossible_mass_is_reported_in_the_panel(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    page.get_by_role("tab", name="Object").click()
    mass = control(page, "Mass (g)")
    mass.fill("-5")
    mass.press("Enter")
    page.get_by_text(re.compile("mass must be a positive number of grams")).first.wait_for(timeout=10_000)
    state = sessions(live_server)[session_id]
    assert "mass" in state["message"] and state["error"] is None
    assert state["object"] == "cylinder_envelope", "the session keeps the last valid object"
    page.close()


def test_closed_tab_frees_its_session(context: Any, live_server: str) -> None:
    page_a, id_a = open_workbench(context, live_server)
    page_b, id_b = open_workbench(context, live_server)
    assert {id_a, id_b} <= set(sessions(live_server))

    page_b.close()

    wait_until(lambda: id_b not in sessions(live_server), what=f"session {id_b} to be freed")
    assert id_a in sessions(live_server), "the other tab keeps its session"
    page_a.close()
    wait_until(lambda: id_a not in sessions(live_server), what=f"session {id_a} to be freed")
