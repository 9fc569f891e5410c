"""Keep and share work, in real Chromium (issue 13): a scene downloaded from the Scene tab, loaded after a reload
and another hand, gives the same plan; a reload keeps the tab's state; the share link opens the scene in a
new browser; Undo puts a dragged joint back; the JSON and CSV exports are what `POST /grasp-plans` answers
for the same scene; the screenshot is a PNG of the scene.

Plans are compared through `GET /api/v1/workbench/sessions` (contacts, ΣFn, ε, q) and the REST answer.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.browser.conftest import VIEWPORT
from tests.browser.test_workbench_browser import (
    HAND,
    JOINT,
    PATIENCE_MS,
    PATIENCE_S,
    close_on_the_preset,
    image_std,
    open_workbench,
    pick,
    press_slider,
    session_id_of,
    sessions,
    slider_thumb,
    wait_for_hand,
    wait_until,
)

pytestmark = pytest.mark.timeout(400)

SAME = ("hand_id", "object", "contacts", "status")


def same_plan(a: dict[str, Any], b: dict[str, Any]) -> None:
    """Two sessions show the same plan: hand, object, contacts, status, ΣFn, ε and every joint."""
    assert {k: a[k] for k in SAME} == {k: b[k] for k in SAME}
    assert a["total_normal_force"] == pytest.approx(b["total_normal_force"], rel=1e-9)
    assert a["epsilon"] == pytest.approx(b["epsilon"], rel=1e-9)
    assert a["q"] == pytest.approx(b["q"], abs=1e-12)
    assert a["object_position"] == pytest.approx(b["object_position"], abs=1e-12)


def settled(base: str, session_id: int) -> dict[str, Any]:
    """The session's state once its quality is computed and no job runs."""
    wait_until(
        lambda: (
            (s := sessions(base).get(session_id)) is not None
            and s["passes"] > 0
            and not s["busy"]
            and (s["contacts"] == 0 or s["epsilon"] is not None)
        ),
        what=f"session {session_id} to settle",
    )
    return sessions(base)[session_id]


def scene_tab(page: Any) -> None:
    page.get_by_role("tab", name="Scene").click()


def download(page: Any, button: str) -> list[tuple[str, bytes]]:
    """Click `button`; the file it downloads (name, bytes)."""
    with page.expect_download(timeout=PATIENCE_MS) as info:
        page.get_by_role("button", name=button).click()
    return [(info.value.suggested_filename, Path(info.value.path()).read_bytes())]


def test_save_reload_and_load_give_the_same_plan(context: Any, live_server: str, tmp_path: Path) -> None:
    page, session_id = open_workbench(context, live_server)
    close_on_the_preset(page, live_server, session_id, HAND)
    saved_state = settled(live_server, session_id)
    scene_tab(page)
    [(name, data)] = download(page, "Download scene")
    assert name == f"{HAND}-scene.json"
    scene = json.loads(data)
    assert scene["format"] == "handbench-scene" and scene["plan_request"]["hand_id"] == HAND
    assert scene["plan_request"]["q"] == pytest.approx(saved_state["q"], abs=1e-12), "the exact closed angles"

    page.reload()  # the tab keeps its state
    reloaded_id = session_id_of(page)
    assert reloaded_id != session_id
    same_plan(settled(live_server, reloaded_id), saved_state)

    pick(page, "Hand", "quad4")  # somewhere else entirely
    wait_until(lambda: sessions(live_server)[reloaded_id]["hand_id"] == "quad4", what="quad4")
    wait_for_hand(page, "quad4")
    scene_tab(page)
    (tmp_path / name).write_bytes(data)
    with page.expect_file_chooser(timeout=PATIENCE_MS) as chooser:
        page.get_by_role("button", name="Load scene file").click()
    chooser.value.set_files(str(tmp_path / name))
    wait_until(lambda: sessions(live_server)[reloaded_id]["hand_id"] == HAND, what="the scene's hand")
    same_plan(settled(live_server, reloaded_id), saved_state)

    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "handbench-scene", "version": 1, "plan_request": {"hand_id": "tri8", "close": true}}')
    with page.expect_file_chooser(timeout=PATIENCE_MS) as chooser:
        page.get_by_role("button", name="Load scene file").click()
    chooser.value.set_files(str(bad))
    page.get_by_text(re.compile("bad.json: plan_request.close is not a scene field")).wait_for(timeout=PATIENCE_MS)
    same_plan(sessions(live_server)[reloaded_id], saved_state)  # the tab as it was
    page.close()


def test_the_share_link_opens_the_scene_in_another_browser(browser: Any, context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    close_on_the_preset(page, live_server, session_id, HAND)
    shared = settled(live_server, session_id)
    scene_tab(page)
    page.get_by_role("button", name="Share link").click()
    link = page.locator("a", has_text=re.compile(r"^/workbench/\?scene=[0-9a-f]{16}$"))
    link.wait_for(timeout=PATIENCE_MS)
    href = link.get_attribute("href")
    assert href is not None and href == link.inner_text()
    page.close()

    other = browser.new_context(viewport=VIEWPORT)  # no cookies, no history: a colleague's browser
    other.set_default_timeout(PATIENCE_MS)
    try:
        fresh = other.new_page()
        fresh.goto(live_server + href)
        fresh_id = session_id_of(fresh)
        wait_until(lambda: sessions(live_server)[fresh_id]["hand_id"] == HAND, what="the shared scene's hand")
        same_plan(settled(live_server, fresh_id), shared)
        fresh.close()

        broken = other.new_page()
        broken.goto(live_server + "/workbench/?scene=0000000000000000")
        session_id_of(broken)  # the default hand instead
        broken.get_by_role("tab", name="Scene").click()
        broken.get_by_text(re.compile("the shared scene cannot be opened: no shared scene")).wait_for(
            timeout=PATIENCE_MS
        )
    finally:
        other.close()


def move_slider(page: Any, joint: str, fraction: float) -> None:
    """Press `joint`'s thumb and release it at `fraction` of its track in one mouse move: one update (on a
    loaded machine a software-rendered tab sends a many-step drag's updates seconds apart; how a drag
    becomes one undo step is tests/workbench/test_history.py's)."""
    _, root, y = press_slider(page, joint)
    page.mouse.move(root["x"] + fraction * root["width"], y)
    page.mouse.up()


def test_undo_puts_the_dragged_joint_back(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    pick(page, "Hand", HAND)
    wait_until(lambda: sessions(live_server)[session_id]["hand_id"] == HAND, what=HAND)
    wait_for_hand(page, HAND)
    before = settled(live_server, session_id)["q"][JOINT]
    assert before == pytest.approx(math.radians(-30.0))

    move_slider(page, JOINT, 0.05)  # towards -38 deg
    wait_until(lambda: sessions(live_server)[session_id]["q"][JOINT] < math.radians(-33.0), what="the move")
    dragged = settled(live_server, session_id)["q"][JOINT]
    scene_tab(page)
    page.get_by_role("button", name="Undo").click()
    wait_until(
        lambda: sessions(live_server)[session_id]["q"][JOINT] == pytest.approx(before, abs=1e-9),
        what="undo to restore the joint",
    )
    page.get_by_role("tab", name="Hand").click()
    thumb = float(slider_thumb(page, JOINT).get_attribute("aria-valuenow"))
    assert thumb == pytest.approx(-30.0, abs=0.05), "the page's slider is back too"

    scene_tab(page)
    page.get_by_role("button", name="Redo").click()
    wait_until(
        lambda: sessions(live_server)[session_id]["q"][JOINT] == pytest.approx(dragged, abs=1e-9),
        what="redo to take the drag again",
    )
    page.close()


def test_exports_are_the_rest_plan_of_the_same_scene(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    close_on_the_preset(page, live_server, session_id, HAND)
    settled(live_server, session_id)
    scene_tab(page)
    [(name, data)] = download(page, "Export plan (JSON)")
    assert name == f"{HAND}-plan.json"
    exported = json.loads(data)
    rest = httpx.post(f"{live_server}/api/v1/grasp-plans", json=exported["scene"]["plan_request"], timeout=PATIENCE_S)
    assert rest.status_code == 200, rest.text
    answer = rest.json()
    plan = exported["plan"]
    assert set(plan) == set(answer) and plan["status"] == answer["status"]
    assert len(plan["contacts"]) == len(answer["contacts"]) >= 3
    for mine, theirs in zip(plan["contacts"], answer["contacts"], strict=True):
        assert mine["link"] == theirs["link"]
        assert mine["position"] == pytest.approx(theirs["position"], abs=1e-9)
        assert mine["force_world"] == pytest.approx(theirs["force_world"], abs=1e-6)
    assert plan["quality"]["epsilon"] == pytest.approx(answer["quality"]["epsilon"], rel=1e-6)

    files = dict(download(page, "Contacts CSV") + download(page, "Torques CSV"))
    contacts = list(csv.DictReader(io.StringIO(files[f"{HAND}-contacts.csv"].decode())))
    assert len(contacts) == len(answer["contacts"])
    for row, c in zip(contacts, answer["contacts"], strict=True):
        assert row["link"] == c["link"]
        assert [float(row[f"{a} [m]"]) for a in "xyz"] == pytest.approx(c["position"], abs=1e-9)
        assert [float(row[f"f_{a} [N]"]) for a in "xyn"] == pytest.approx(c["force_local"], abs=1e-6)
    torques = list(csv.DictReader(io.StringIO(files[f"{HAND}-torques.csv"].decode())))
    assert [r["joint"] for r in torques] == list(answer["joint_torques"])
    for r in torques:
        assert float(r["torque [N·m]"]) == pytest.approx(answer["joint_torques"][r["joint"]]["torque"], abs=1e-6)

    [(shot, png)] = download(page, "Screenshot (PNG)")
    assert shot == f"{HAND}.png" and png.startswith(b"\x89PNG")
    assert image_std(png) > 5.0, "the screenshot shows the scene, not a blank canvas"
    page.close()
