"""The Grasps tab in real Chromium (issue 15): Find grasps on tri8 and its sphere with a short budget, the list
fills, pressing entry 2 moves the hand (the sliders read the grasp's q) and the status shows that grasp's plan
(ΣFn equal to `POST /grasp-plans` at the grasp's hand pose within 1e-6); the JSON export is the list, in the REST
`grasps` shape.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import httpx
import pytest

from app.synthesis.ranking import significant
from tests.browser.test_workbench_browser import (
    HAND,
    PATIENCE_MS,
    control,
    open_workbench,
    pick,
    sessions,
    slider_thumb,
    wait_for_hand,
    wait_until,
)

pytestmark = pytest.mark.timeout(400)
SHOTS = Path("/tmp/handbench-shots")  # looked at by hand; not asserted
SHOTS.mkdir(exist_ok=True)


def test_find_grasps_browse_and_export(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    pick(page, "Hand", HAND)
    wait_for_hand(page, HAND)
    wait_until(lambda: sessions(live_server)[session_id]["passes"] > 0, what="the first pass")
    page.get_by_role("tab", name="Grasps").click()
    page.get_by_role("button", name="Find grasps").click()
    rows = page.get_by_role("button", name=re.compile(r"^(▶ )?#\d+ · "))
    rows.nth(1).wait_for(timeout=PATIENCE_MS)  # the list fills (at least two grasps)
    page.screenshot(path=str(SHOTS / "grasps-tri8-running.png"))  # the bar fills while the list grows
    page.get_by_text(re.compile(r"grasps from \d+ candidates")).wait_for(timeout=PATIENCE_MS)
    wait_until(lambda: not sessions(live_server)[session_id]["busy"], what="the search to end")

    with page.expect_download(timeout=PATIENCE_MS) as info:
        page.get_by_role("button", name="Export grasps (JSON)").click()
    exported = json.loads(Path(info.value.path()).read_bytes())
    assert exported["hand_id"] == HAND
    grasps = exported["grasps"]
    assert len(grasps) == rows.count() >= 2, "the export is the list"
    metrics = [significant(g["metric"]) for g in grasps]  # ties (to 9 digits) in the sampler's order
    assert metrics == sorted(metrics, reverse=True)
    for i, g in enumerate(grasps):  # each row states its grasp's ε and contacts
        label = rows.nth(i).inner_text()
        assert f"ε {g['metric']:.3g}" in label and f"{len(g['plan']['contacts'])} contacts" in label

    rows.nth(1).click()
    second = grasps[1]
    wait_until(
        lambda: (
            (s := sessions(live_server)[session_id])["q"] == pytest.approx(second["q"], abs=1e-12)
            and not s["busy"]
            and s["contacts"] > 0
        ),
        what="the tab to show grasp 2",
    )
    state = sessions(live_server)[session_id]
    page.get_by_role("tab", name="Hand").click()
    for name, value in second["q"].items():  # the sliders read the grasp's joints (0.1° steps)
        shown = float(slider_thumb(page, name).get_attribute("aria-valuenow"))
        assert shown == pytest.approx(math.degrees(value), abs=0.051)
    page.screenshot(path=str(SHOTS / "grasps-tri8-hand.png"))
    page.get_by_role("tab", name="Grasps").click()
    # the same grasp planned over REST at its hand pose, with the tab's object and load case
    preset = httpx.get(f"{live_server}/api/v1/hands/{HAND}").json()["grasp_presets"][0]["plan"]
    preset.pop("close_fingers")
    body = {**preset, "close": False, "q": second["q"], "hand_pose": second["hand_pose"]}
    rest = httpx.post(f"{live_server}/api/v1/grasp-plans", json=body).json()
    assert rest["status"] == "feasible"
    assert state["total_normal_force"] == pytest.approx(rest["total_normal_force"], abs=1e-6)
    assert state["total_normal_force"] == pytest.approx(second["plan"]["total_normal_force"], abs=1e-6)
    assert state["contacts"] == len(rest["contacts"])
    page.get_by_text(re.compile(r"ΣFn = " + re.escape(f"{rest['total_normal_force']:.3g} N"))).first.wait_for(
        timeout=PATIENCE_MS
    )
    assert "▶ #2" in rows.nth(1).inner_text()
    page.screenshot(path=str(SHOTS / "grasps-tri8.png"))

    page.get_by_role("button", name="Next grasp").click()  # to the third (or round to the first)
    third = grasps[2 % len(grasps)]
    wait_until(
        lambda: sessions(live_server)[session_id]["q"] == pytest.approx(third["q"], abs=1e-12), what="next grasp"
    )
    page.get_by_role("button", name="Previous grasp").click()
    wait_until(lambda: sessions(live_server)[session_id]["q"] == pytest.approx(second["q"], abs=1e-12), what="previous")
    page.close()


def test_dhmn5_on_its_bottle_shows_its_best_grasp(context: Any, live_server: str) -> None:
    """The 20-DOF hand on its document bottle: the best grasp shown is the exported one (ΣFn to 1e-6)."""
    page, session_id = open_workbench(context, live_server)
    pick(page, "Hand", "dhmn5")
    wait_for_hand(page, "dhmn5")
    wait_until(lambda: sessions(live_server)[session_id]["hand_id"] == "dhmn5", what="dhmn5")
    page.get_by_role("tab", name="Grasps").click()
    page.get_by_role("button", name="Find grasps").click()
    page.get_by_text(re.compile(r"grasps from \d+ candidates")).wait_for(timeout=PATIENCE_MS)
    wait_until(lambda: not sessions(live_server)[session_id]["busy"], what="the search to end")
    rows = page.get_by_role("button", name=re.compile(r"^(▶ )?#\d+ · "))
    with page.expect_download(timeout=PATIENCE_MS) as info:
        page.get_by_role("button", name="Export grasps (JSON)").click()
    best = json.loads(Path(info.value.path()).read_bytes())["grasps"][0]
    rows.first.click()
    wait_until(
        lambda: (
            (s := sessions(live_server)[session_id])["q"] == pytest.approx(best["q"], abs=1e-12)
            and not s["busy"]
            and s["contacts"] > 0
        ),
        what="the tab to show grasp 1",
    )
    state = sessions(live_server)[session_id]
    assert state["object"] == "bottle" and state["status"] == "feasible"
    assert state["total_normal_force"] == pytest.approx(best["plan"]["total_normal_force"], abs=1e-6)
    page.screenshot(path=str(SHOTS / "grasps-dhmn5-bottle.png"))
    page.close()


def test_the_physics_check_labels_the_best_rows(context: Any, live_server: str) -> None:
    """Physics check 2 on tri8's sphere: the best two rows start with the hold test's verdict and slip (held /
    slipped / dropped, mm), the third has none."""
    page, session_id = open_workbench(context, live_server)
    pick(page, "Hand", HAND)
    wait_for_hand(page, HAND)
    wait_until(lambda: sessions(live_server)[session_id]["passes"] > 0, what="the first pass")
    page.get_by_role("tab", name="Grasps").click()
    physics = control(page, "Physics check")
    physics.fill("2")
    physics.evaluate("e => e.blur()")
    page.wait_for_timeout(300)  # the number reaches the server
    page.get_by_role("button", name="Find grasps").click()
    page.get_by_text(re.compile(r"grasps from \d+ candidates")).wait_for(timeout=PATIENCE_MS)
    wait_until(lambda: not sessions(live_server)[session_id]["busy"], what="the search and its check to end")
    rows = page.get_by_role("button", name=re.compile(r"^(▶ )?#\d+ · "))
    assert rows.count() >= 3
    verdict = re.compile(r"^(▶ )?#\d+ · (held|slipped|dropped) \d+\.\d mm · ε ")
    assert verdict.search(rows.nth(0).inner_text()) and verdict.search(rows.nth(1).inner_text())
    assert not verdict.search(rows.nth(2).inner_text())
    page.screenshot(path=str(SHOTS / "grasps-tri8-physics.png"))
    page.close()
