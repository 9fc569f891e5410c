"""The workbench as a person uses it, in real Chromium: landing page -> workbench -> pick a hand ->
drag a joint slider -> close the hand on the document's object -> see contacts, forces, cones; drag
the object's gizmo with the mouse; pick a hand uploaded over HTTP while the tab is open.

Server-side state is read through `GET /api/v1/workbench/sessions`; each tab's status block carries its
session id as an attribute (`data-session-id`, never shown), which is how a tab is matched to its session.
The same endpoint gives the tab's camera (as the browser reported it) and the gizmo's pose, from which the test
projects the gizmo's arrows to pixels to aim the mouse at one.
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

pytestmark = pytest.mark.timeout(400)

# How long a wait for a state may take on a loaded 2-core machine (software WebGL, the rest of the suite or
# other processes competing). Every wait below polls the state it needs (the sessions endpoint, or the page's
# text for what it shows) and returns as soon as it holds, so patience costs nothing on a fast machine; no
# test sleeps a fixed time to let something happen.
PATIENCE_S = 90.0
PATIENCE_MS = PATIENCE_S * 1000
HAND = "tri8"  # document 000's hand; its grasp preset is the 60 mm sphere
JOINT = "middle_mcp"  # limits -45 .. 90 deg; open pose -30 deg


def sessions(base: str) -> dict[int, dict[str, Any]]:
    response = httpx.get(f"{base}/api/v1/workbench/sessions", timeout=PATIENCE_S)
    assert response.status_code == 200
    return {s["session_id"]: s for s in response.json()["sessions"]}


def wait_until(condition: Callable[[], bool], timeout_s: float = PATIENCE_S, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def session_id_of(page: Any) -> int:
    """Wait until the tab's viser scene is connected and has drawn its first pass (the status block names
    the hand); read the session id the block carries."""
    page.locator(".hb-status .hb-hand").first.wait_for(timeout=PATIENCE_MS)
    value = page.locator(".hb-status").first.get_attribute("data-session-id")
    assert value is not None and value.isdigit()
    return int(value)


def open_workbench(context: Any, base: str) -> tuple[Any, int]:
    page = context.new_page()
    page.goto(f"{base}/workbench/")
    return page, session_id_of(page)


def pause_rendering(page: Any) -> None:
    """Stop a tab's WebGL render loop (its websocket and its panel stay live). Two software-rendered
    (SwiftShader) viser scenes bring each other down to ~1 frame/s on a 2-core machine, and every input
    event waits for a frame: the tab the test does not drive is paused."""
    page.evaluate("() => { window.requestAnimationFrame = () => 0; }")


def control(page: Any, label: str, timeout_s: float = PATIENCE_S) -> Any:
    """The input a viser GUI row labels `label` (the row's <label for=...> points at it). Retried:
    right after a hand is picked, the label found may belong to the folder being replaced."""
    labels = page.locator("label", has_text=re.compile(rf"^{re.escape(label)}$"))
    deadline = time.monotonic() + timeout_s
    while True:
        labels.first.wait_for(timeout=timeout_s * 1000)
        target = page.locator(f'[id="{labels.last.get_attribute("for")}"]')  # the newest row
        if target.count() == 1:
            return target
        if time.monotonic() > deadline:
            raise AssertionError(f"no input labelled {label!r}")
        time.sleep(0.1)


def wait_for_hand(page: Any, hand_id: str) -> None:
    """Wait until the page's status block names `hand_id` (sent after the hand's sliders were rebuilt)."""
    hand = page.locator(".hb-hand strong", has_text=re.compile(rf"^{re.escape(hand_id)}$"))
    hand.first.wait_for(timeout=PATIENCE_MS)


def pick(page: Any, label: str, option: str) -> None:
    """Choose `option` in the dropdown `label` (a Mantine Select: click it, then the option). An option the
    server adds while the list is open (an upload reaching the tab) appears in it; if the list closed
    meanwhile (the panel re-rendered), it is opened again."""
    deadline = time.monotonic() + PATIENCE_S
    choice = page.get_by_role("option", name=option, exact=True)
    while True:
        control(page, label).click()
        try:
            choice.wait_for(timeout=5000)
            choice.click()
            return
        except Exception:  # playwright's TimeoutError: not offered yet, or the list was re-rendered
            if time.monotonic() > deadline:
                raise AssertionError(f"the {label!r} list never offered {option!r}") from None
            page.keyboard.press("Escape")


def slider_thumb(page: Any, joint: str) -> Any:
    return control(page, joint).locator('[role="slider"]')


def scroll_to_center(locator: Any) -> None:
    """Scroll the panel so `locator` sits in its middle: at its bottom edge viser's dock resize handle takes
    the mouse, and at its top the status block (kept in view) covers it."""
    locator.evaluate("e => e.scrollIntoView({block: 'center', inline: 'nearest'})")


def press_slider(page: Any, joint: str) -> tuple[dict[str, float], dict[str, float], float]:
    """Scroll `joint`'s slider to the panel's middle and press the mouse on its thumb: (thumb box, track
    box, y of the press) for the caller to move along and release."""
    thumb = slider_thumb(page, joint)
    scroll_to_center(thumb)
    box = thumb.bounding_box()
    root = thumb.locator("xpath=ancestor::*[contains(@class, 'mantine-Slider-root')][1]").bounding_box()
    assert box is not None and root is not None
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] / 2, y)
    page.mouse.down()
    return box, root, y


def drag_slider(page: Any, joint: str, fraction: float) -> None:
    """Drag `joint`'s thumb with the mouse to `fraction` (0..1) of its track."""
    box, root, y = press_slider(page, joint)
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
    page.get_by_text(re.compile("server ok")).wait_for(timeout=PATIENCE_MS)

    page.get_by_role("link", name="Open the workbench").click()
    # the tab's key (and the screen's pixel ratio, app/workbench/page.py) in the websocket path
    page.wait_for_url(re.compile(r"/workbench/(\?websocket=[^&]+/workbench/tab/[0-9a-f]{24}(/dpr/[0-9]{3})?)?$"))
    session_id = session_id_of(page)

    state = sessions(live_server)[session_id]
    assert state["hand_id"] == DEFAULT_HAND
    assert state["object"] == "cylinder_envelope", "a new tab holds its hand's document object"
    page.close()


def test_pick_a_hand_move_a_joint_close_it_see_the_forces_and_drag_the_object(
    context: Any, live_server: str, tmp_path: Any
) -> None:
    page_b, id_b = open_workbench(context, live_server)  # the second tab: must stay as it is
    pause_rendering(page_b)
    page_a, id_a = open_workbench(context, live_server)
    assert id_a != id_b
    before_b = sessions(live_server)[id_b]

    pick(page_a, "Hand", HAND)
    wait_until(lambda: sessions(live_server)[id_a]["hand_id"] == HAND, what=f"session {id_a} to load {HAND}")
    wait_for_hand(page_a, HAND)
    state = sessions(live_server)[id_a]
    assert state["object"] == "sphere60" and state["q"][JOINT] == pytest.approx(math.radians(-30.0))
    assert state["contacts"] == 0, "open: the fingers do not touch the sphere yet"

    drag_slider(page_a, JOINT, 0.05)  # towards -38 deg: more open
    wait_until(
        lambda: sessions(live_server)[id_a]["q"][JOINT] < math.radians(-33.0),
        what=f"session {id_a}'s {JOINT} to follow the slider",
    )
    thumb = float(slider_thumb(page_a, JOINT).get_attribute("aria-valuenow"))
    assert math.radians(thumb) == pytest.approx(sessions(live_server)[id_a]["q"][JOINT], abs=math.radians(0.2))

    page_a.get_by_role("button", name="Close until contact").click()
    wait_until(
        lambda: sessions(live_server)[id_a]["contacts"] > 0 and not sessions(live_server)[id_a]["busy"],
        what=f"session {id_a} to close on the sphere",
    )
    state = sessions(live_server)[id_a]
    assert state["status"] == "feasible", state["reason"]
    assert state["contacts"] >= 3, "every finger touches the sphere"
    assert state["arrows"] == state["contacts"] and state["cones"] == state["contacts"]
    assert state["total_normal_force"] > 0
    assert state["q"][JOINT] > math.radians(-30.0), "the slider's joint flexed onto the sphere"
    page_a.get_by_text(re.compile("feasible")).first.wait_for(timeout=PATIENCE_MS)
    wait_until(lambda: sessions(live_server)[id_a]["epsilon"] is not None, what="quality after the fast pass")
    assert float(slider_thumb(page_a, JOINT).get_attribute("aria-valuenow")) == pytest.approx(
        math.degrees(state["q"][JOINT]), abs=0.1
    ), "the page's slider shows the closed angle"

    after_b = sessions(live_server)[id_b]
    assert after_b["hand_id"] == DEFAULT_HAND and after_b["q"] == before_b["q"], "the other tab is unaffected"
    assert after_b["passes"] == before_b["passes"] and after_b["contacts"] == 0
    assert float(slider_thumb(page_b, "index_mcp").get_attribute("aria-valuenow")) == pytest.approx(0.0)

    page_a.wait_for_timeout(800)  # let the scene render the grasp
    png = page_a.screenshot(path=str(tmp_path / "workbench.png"))
    assert image_std(png) > 5.0, "the workbench screenshot looks blank"

    # drag the sphere with the mouse on the gizmo (viser's transform controls, in the WebGL canvas)
    before, after, direction = drag_the_gizmo(page_a, live_server, id_a)
    shift = np.subtract(after["object_position"], before["object_position"])
    assert abs(shift @ direction) > 0.9 * np.linalg.norm(shift), "the object moved along the dragged arrow"
    gizmo = after["scene"]
    held = np.add(gizmo["gizmo_position"], R_world_camera(gizmo["gizmo_wxyz"]) @ np.asarray(gizmo["object_in_gizmo"]))
    assert held == pytest.approx(after["object_position"]), "planned where the gizmo holds the object"
    assert (after["contacts"], after["total_normal_force"]) != (before["contacts"], before["total_normal_force"]), (
        "contacts and forces recomputed at the new pose"
    )
    assert after["cones"] == after["contacts"]
    assert sessions(live_server)[id_b]["passes"] == before_b["passes"], "the other tab still untouched"
    page_a.close()
    page_b.close()


def test_an_impossible_mass_is_reported_in_the_panel(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    page.get_by_role("tab", name="Object").click()
    mass = control(page, "Mass (g)")
    mass.fill("-5")
    mass.press("Enter")
    page.get_by_text(re.compile("mass must be a positive number of grams")).first.wait_for(timeout=PATIENCE_MS)
    state = sessions(live_server)[session_id]
    assert "mass" in state["message"] and state["error"] is None
    assert state["object"] == "cylinder_envelope", "the session keeps the last valid object"
    page.close()


def test_closed_tab_frees_its_session(context: Any, live_server: str) -> None:
    page_a, id_a = open_workbench(context, live_server)
    pause_rendering(page_a)
    page_b, id_b = open_workbench(context, live_server)
    assert {id_a, id_b} <= set(sessions(live_server))

    page_b.close()

    wait_until(lambda: id_b not in sessions(live_server), what=f"session {id_b} to be freed")
    assert id_a in sessions(live_server), "the other tab keeps its session"
    page_a.close()
    wait_until(lambda: id_a not in sessions(live_server), what=f"session {id_a} to be freed")


def close_on_the_preset(page: Any, base: str, session_id: int, hand_id: str) -> dict[str, Any]:
    """Pick `hand_id` in the page (it comes with its first document preset), close it, wait for quality."""
    pick(page, "Hand", hand_id)
    wait_until(lambda: sessions(base)[session_id]["hand_id"] == hand_id, what=f"session {session_id} to load {hand_id}")
    wait_for_hand(page, hand_id)
    page.get_by_role("button", name="Close until contact").click()
    wait_until(
        lambda: (
            sessions(base)[session_id]["contacts"] > 0
            and not sessions(base)[session_id]["busy"]
            and sessions(base)[session_id]["epsilon"] is not None
        ),
        what=f"session {session_id} to close {hand_id} and compute quality",
    )
    return sessions(base)[session_id]


def test_the_20_dof_hand_closes_on_its_bottle_under_its_load_case(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    state = close_on_the_preset(page, live_server, session_id, "dhmn5")
    assert state["object"] == "bottle", "dhmn5's first document preset"
    assert state["status"] == "feasible", state["reason"]
    assert state["contacts"] >= 5 and state["arrows"] > 0 and state["cones"] == state["contacts"]
    page.get_by_text(re.compile("✓ feasible")).first.wait_for(timeout=PATIENCE_MS)
    page.get_by_role("tab", name="Forces").click()
    assert control(page, "Margin λ").input_value() == "1.2"
    gx = control(page, "Gravity (m/s²)")  # a vector's label points at its first input; y and z follow it
    gravity = [gx, gx.locator("xpath=following::input[1]"), gx.locator("xpath=following::input[2]")]
    assert [float(g.input_value()) for g in gravity] == [0.0, -9.81, 0.0], "the bottle's load case"
    page.close()


def red_pixels(png: bytes) -> int:
    """Pixels of a screenshot that are clearly red (red exceeds green and blue by 90 of 255)."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    return int(np.sum(rgb[..., 0] - np.maximum(rgb[..., 1], rgb[..., 2]) > 90))


def test_a_finger_dragged_through_the_sphere_is_penetrating_and_marked(
    context: Any, live_server: str, tmp_path: Any
) -> None:
    """Issue 10: a slider flexing tri8's middle fingertip into the sphere was a green "✓ feasible"."""
    page, session_id = open_workbench(context, live_server)
    state = close_on_the_preset(page, live_server, session_id, HAND)
    assert state["status"] == "feasible" and state["penetration_markers"] == 0, state["reason"]
    page.wait_for_timeout(800)
    before = red_pixels(page.screenshot(path=str(tmp_path / "closed.png")))

    drag_slider(page, "middle_ip", 0.8)  # 0 .. 90 deg: ~72 deg, the fingertip ~12 mm inside the sphere
    wait_until(
        lambda: (
            sessions(live_server)[session_id]["status"] == "penetrating"
            and sessions(live_server)[session_id]["penetration_markers"] >= 1
        ),
        what="the live status to say so",
    )
    state = sessions(live_server)[session_id]
    assert state["penetrating_links"][0] == "middle_distal" and state["max_penetration"] > 5e-3
    assert "middle_distal" in state["reason"] and state["epsilon"] is None
    page.get_by_text(re.compile("✗ penetrating")).first.wait_for(timeout=PATIENCE_MS)
    page.get_by_text(re.compile("quality not assessed")).first.wait_for(timeout=PATIENCE_MS)
    page.wait_for_timeout(800)
    png = page.screenshot(path=str(tmp_path / "penetrating.png"))
    assert red_pixels(png) > before + 200, f"the fingertip drawn red shows in the scene ({before} red pixels before)"
    page.close()


def R_world_camera(wxyz: list[float]) -> np.ndarray:
    w, x, y, z = wxyz
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def to_pixels(scene: dict[str, Any], p_world: np.ndarray) -> np.ndarray:
    """Canvas pixel (x right, y down) of a world point: viser's camera is OpenCV's (+z forward, +y down)
    with a vertical field of view."""
    p = R_world_camera(scene["camera_wxyz"]).T @ (np.asarray(p_world) - np.asarray(scene["camera_position"]))
    width, height = scene["image_size"]
    f = height / 2 / math.tan(scene["fov"] / 2)
    assert p[2] > 0, "the point is in front of the camera"
    return np.array([width / 2 + f * p[0] / p[2], height / 2 + f * p[1] / p[2]])


def steady_scene(base: str, session_id: int) -> dict[str, Any]:
    """The tab's camera and gizmo once the browser has stopped moving the camera (it reports it throttled)."""
    last: list[Any] = [None]

    def steady() -> bool:
        scene = sessions(base)[session_id]["scene"]
        same = scene is not None and scene == last[0]
        last[0] = scene
        return same

    wait_until(lambda: (time.sleep(0.3), steady())[1], what="the camera to settle")
    return last[0]


def close_notices(page: Any) -> None:
    """Close the "software WebGL" notice viser shows in this headless Chromium (it covers the scene's top left)."""
    buttons = page.locator(".mantine-Notification-root button")
    for k in range(buttons.count()):
        buttons.nth(k).click()


def drag_the_gizmo(page: Any, base: str, session_id: int, pixels: float = 40.0) -> tuple[dict, dict, np.ndarray]:
    """Drag one arrow of the object's gizmo `pixels` along itself with the mouse; returns the session's
    state before and after (re-planned) and the arrow's world direction."""
    close_notices(page)
    before = sessions(base)[session_id]
    scene = steady_scene(base, session_id)
    canvas = page.locator("canvas").first.bounding_box()
    origin = np.asarray(scene["gizmo_position"])
    R_gizmo = R_world_camera(scene["gizmo_wxyz"])  # the same quaternion -> matrix
    offset = np.array([canvas["x"], canvas["y"]])
    k = canvas["width"] / scene["image_size"][0]  # viser reports its drawing buffer: CSS px x its resolution scale
    o = k * to_pixels(scene, origin) + offset

    def on_canvas(xy: np.ndarray) -> bool:  # not under the panel or a notification
        tag = page.evaluate("([x, y]) => document.elementFromPoint(x, y)?.tagName ?? null", xy.tolist())
        return tag == "CANVAS"

    # aim 85 % along an arrow (its hit cylinder spans the whole arrow; the rotation arcs cross the axes
    # at 65 %): the axis drawn longest on screen among those the panel does not cover
    grips = {a: k * to_pixels(scene, origin + 0.85 * scene["gizmo_scale"] * R_gizmo[:, a]) + offset for a in range(3)}
    axis = max((k for k in grips if on_canvas(grips[k])), key=lambda k: np.linalg.norm(grips[k] - o))
    along = (grips[axis] - o) / np.linalg.norm(grips[axis] - o)
    start = grips[axis]
    page.mouse.move(*start)
    page.mouse.down()
    for step in range(1, 9):  # slower than the client's 50 ms throttle
        page.mouse.move(*(start + along * pixels * step / 8))
        page.wait_for_timeout(60)
    page.mouse.up()

    def replanned() -> bool:
        s = sessions(base)[session_id]
        quality_done = s["epsilon"] is not None or s["status"] == "penetrating"  # penetrating: none is claimed
        return (
            s["passes"] > before["passes"]
            and not s["busy"]
            and quality_done
            and np.linalg.norm(np.subtract(s["object_position"], before["object_position"])) > 2e-3
        )

    wait_until(replanned, what="the dragged object to be re-planned")
    return before, sessions(base)[session_id], R_gizmo[:, axis]


def test_a_hand_uploaded_while_the_tab_is_open_can_be_picked_there(context: Any, live_server: str) -> None:
    from tests.workbench.tinyhands import urdf_text

    page, session_id = open_workbench(context, live_server)
    hand_id = "browser-upload"
    r = httpx.post(
        f"{live_server}/api/v1/hands",
        files={"file": ("tiny.urdf", urdf_text("tiny", 3).encode())},
        data={"id": hand_id},
        timeout=30,
    )
    assert r.status_code == 201, r.text
    try:
        pick(page, "Hand", hand_id)  # no "Refresh hand list": the picker offers it by itself
        wait_until(lambda: sessions(live_server)[session_id]["hand_id"] == hand_id, what="the uploaded hand to load")
        wait_for_hand(page, hand_id)
        state = sessions(live_server)[session_id]
        assert state["error"] is None and len(state["q"]) == 6 and state["object"] == "sphere"
    finally:
        assert httpx.delete(f"{live_server}/api/v1/hands/{hand_id}", timeout=10).status_code == 204
    page.close()
