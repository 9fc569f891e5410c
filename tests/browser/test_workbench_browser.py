"""The workbench as a person uses it: landing page -> workbench -> drag a joint slider, in real Chromium.

Server-side state is read through `GET /api/v1/workbench/sessions`; each tab shows its session id
in its status line ("Session <id>"), which is how a tab is matched to its session.
"""

from __future__ import annotations

import io
import re
import time
from collections.abc import Callable
from typing import Any

import httpx
import numpy as np
import pytest

from tests.browser.conftest import DEFAULT_HAND

pytestmark = pytest.mark.timeout(120)

CONNECT_TIMEOUT_MS = 20_000
JOINT = "f0_prox"  # a proximal joint of the tiny hand: limits -11.5 .. 85.9 deg, neutral 20 deg


def sessions(base: str) -> dict[int, dict[str, Any]]:
    response = httpx.get(f"{base}/api/v1/workbench/sessions", timeout=5)
    assert response.status_code == 200
    return {s["session_id"]: s for s in response.json()["sessions"]}


def wait_until(condition: Callable[[], bool], timeout_s: float = 10.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def session_id_of(page: Any) -> int:
    """Wait until the tab's viser scene is connected and has drawn its status line; read its id."""
    status = page.get_by_text(re.compile(r"Session \d+")).first
    status.wait_for(timeout=CONNECT_TIMEOUT_MS)
    page.get_by_text("Updated in").first.wait_for(timeout=CONNECT_TIMEOUT_MS)
    match = re.search(r"Session (\d+)", status.inner_text())
    assert match is not None
    return int(match.group(1))


def open_workbench(context: Any, base: str) -> tuple[Any, int]:
    page = context.new_page()
    page.goto(f"{base}/workbench/")
    return page, session_id_of(page)


def slider_thumb(page: Any, joint: str) -> Any:
    """The Mantine slider thumb of `joint`'s row (the row's label points at the slider root)."""
    label = page.locator("label", has_text=re.compile(rf"^{joint}$")).first
    slider_id = label.get_attribute("for")
    return page.locator(f'[id="{slider_id}"] [role="slider"]')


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

    state = sessions(live_server)
    assert session_id in state
    assert state[session_id]["hand_id"] == DEFAULT_HAND
    assert state[session_id]["q"][JOINT] == pytest.approx(np.radians(20.0))
    page.close()


def test_slider_moves_its_own_session_only(context: Any, live_server: str, tmp_path: Any) -> None:
    page_a, id_a = open_workbench(context, live_server)
    page_b, id_b = open_workbench(context, live_server)
    assert id_a != id_b
    before = sessions(live_server)
    q_b = before[id_b]["q"]

    drag_slider(page_a, JOINT, 0.9)

    wait_until(
        lambda: sessions(live_server)[id_a]["q"][JOINT] > np.radians(60.0),
        what=f"session {id_a}'s {JOINT} to follow the slider",
    )
    after = sessions(live_server)
    assert after[id_b]["q"] == q_b, "the other tab's session must not change"
    assert after[id_b]["passes"] == before[id_b]["passes"]
    thumb_value = float(slider_thumb(page_a, JOINT).get_attribute("aria-valuenow"))
    assert np.radians(thumb_value) == pytest.approx(after[id_a]["q"][JOINT], abs=np.radians(0.2))
    assert float(slider_thumb(page_b, JOINT).get_attribute("aria-valuenow")) == pytest.approx(20.0)
    # The drag sent several updates; coalescing never runs more passes than were requested.
    assert before[id_a]["passes"] < after[id_a]["passes"] <= after[id_a]["requests"]

    page_a.wait_for_timeout(500)  # let the scene render the new pose
    png = page_a.screenshot(path=str(tmp_path / "workbench.png"))
    assert image_std(png) > 5.0, "the workbench screenshot looks blank"
    page_a.close()
    page_b.close()


def test_closed_tab_frees_its_session(context: Any, live_server: str) -> None:
    page_a, id_a = open_workbench(context, live_server)
    page_b, id_b = open_workbench(context, live_server)
    assert {id_a, id_b} <= set(sessions(live_server))

    page_b.close()

    wait_until(lambda: id_b not in sessions(live_server), what=f"session {id_b} to be freed")
    assert id_a in sessions(live_server), "the other tab keeps its session"
    page_a.close()
    wait_until(lambda: id_a not in sessions(live_server), what=f"session {id_a} to be freed")
