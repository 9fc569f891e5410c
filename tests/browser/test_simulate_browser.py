"""The Simulate tab in real Chromium (issue 14, "In the workbench" and "Done when"): quad4 and its 3 kg cylinder,
Run 0.5 s with progress in the status block, the run plays, Play again, the time slider taken to its end shows
the series' last sample (the object's pose read back from its gizmo, the joints drawn), the three plots are
there, and the CSV download has the rows REST's `series.csv` gives for the same request."""

from __future__ import annotations

import csv
import io
import json
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from app.core import library
from app.workbench.panel_object import size_text
from tests.browser.test_workbench_browser import (
    PATIENCE_MS,
    control,
    open_workbench,
    pick,
    scroll_to_center,
    sessions,
    wait_for_hand,
    wait_until,
)

pytestmark = pytest.mark.timeout(300)
DURATION = 0.5  # s simulated


def playback(base: str, session_id: int) -> dict[str, Any] | None:
    scene = sessions(base)[session_id]["scene"]
    return None if scene is None else scene["playback"]


def rest_csv(base: str, tab: dict[str, Any]) -> str:
    """series.csv of REST's default run for quad4's first preset in the tab's scene: its joints, and the object
    as the tab has it — where its gizmo holds it, and the size its Object tab shows (4 significant digits: the
    cylinder is 288.7 mm long there, 288.716 mm in the preset; the run is that sensitive)."""
    api = f"{base}/api/v1"
    preset = httpx.get(f"{api}/hands/quad4").raise_for_status().json()["grasp_presets"][0]
    body = {**preset["plan"], "duration": DURATION, "q": tab["q"]}
    pose = {"position": tab["object_position"], "quaternion": tab["object_wxyz"]}
    size_mm = size_text(tuple(x * 1e3 for x in body["object"]["size"]))  # as the Object tab writes it
    size = [float(x) * 1e-3 for x in size_mm.split(",")]
    body["object"] = {**body["object"], "pose": pose, "size": size}
    body.pop("close")
    sim = httpx.post(f"{api}/simulations", json=body).raise_for_status().json()
    deadline = time.monotonic() + 60
    while httpx.get(f"{api}/simulations/{sim['id']}").json()["status"] in ("queued", "running"):
        assert time.monotonic() < deadline
        time.sleep(0.1)
    return httpx.get(f"{api}/simulations/{sim['id']}/series.csv").raise_for_status().text


def table(text: str) -> tuple[list[str], np.ndarray]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], np.array(rows[1:], dtype=float)


def test_quad4_runs_plays_and_scrubs_to_its_last_sample(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    pick(page, "Hand", "quad4")
    wait_for_hand(page, "quad4")
    wait_until(lambda: sessions(live_server)[session_id]["object"] == "cylinder3kg", what="the cylinder")
    tab = sessions(live_server)[session_id]
    page.get_by_role("tab", name="Simulate").click()
    page.evaluate(
        """() => { window.__progress = [];
        new MutationObserver(() => { const p = document.querySelector('.hb-progress');
          if (p) window.__progress.push(p.textContent); })
        .observe(document.body, {subtree: true, childList: true, characterData: true}); }"""
    )
    duration = control(page, "Duration (s)")
    duration.fill(str(DURATION))
    duration.evaluate("e => e.blur()")  # (Tab would open the Gravity menu over Run)
    page.wait_for_timeout(300)  # the number reaches the server
    page.get_by_role("button", name="Run simulation").click()
    page.get_by_text("Steady normal forces").wait_for(timeout=PATIENCE_MS)
    summary = page.get_by_text("document 001's STEP torques;").inner_text()
    assert f"; {DURATION:g} s in" in summary, summary
    assert any("Simulating quad4, 0.5 s" in label for label in page.evaluate("() => window.__progress"))

    wait_until(lambda: (p := playback(live_server, session_id)) is not None and not p["playing"], what="the run")
    frames = playback(live_server, session_id)["frames"]  # type: ignore[index]
    page.get_by_role("button", name="Play", exact=True).click()
    wait_until(lambda: playback(live_server, session_id)["frames"] > frames + 5, what="playing again")  # type: ignore[index]
    thumb = control(page, "Time (s)").locator('[role="slider"]')
    scroll_to_center(thumb)
    thumb.focus()
    thumb.press("End")  # the slider's end: the run's last sample
    end = DURATION - 0.01  # s, the last sample's time at 100 Hz
    wait_until(
        lambda: (p := playback(live_server, session_id)) is not None and not p["playing"] and abs(p["t"] - end) < 1e-9,
        timeout_s=20,
        what=f"the last sample (now {playback(live_server, session_id)})",
    )
    state = playback(live_server, session_id)
    assert state is not None

    with page.expect_download(timeout=PATIENCE_MS) as info:
        page.get_by_role("button", name="Download CSV").click()
    assert info.value.suggested_filename == "quad4-simulation.csv"
    header, ours = table(Path(info.value.path()).read_text())
    rest_header, rest = table(rest_csv(live_server, tab))
    assert header == rest_header and ours.shape == rest.shape == (50, len(header))
    np.testing.assert_allclose(ours, rest, rtol=1e-6, atol=1e-9)

    column = {name: k for k, name in enumerate(header)}
    q_last = [ours[-1, column[f"q:{name}"]] for name in state["q"]]
    np.testing.assert_allclose(list(state["q"].values()), q_last, atol=1e-8)
    pose = [ours[-1, column[f"object_{c}"]] for c in ("x", "y", "z")]
    np.testing.assert_allclose(state["object_position"], pose, atol=1e-8)  # the gizmo's pose, read back
    wxyz = [ours[-1, column[f"object_q{c}"]] for c in ("w", "x", "y", "z")]
    assert abs(float(np.dot(state["object_wxyz"], wxyz))) == pytest.approx(1.0, abs=1e-7)
    assert state["contacts"] > 0 and state["arrows"] > 0, "contact markers and arrows drawn with the sample"
    assert state["fps"] >= 20, state  # 30 frames a second asked; software WebGL on 2 shared cores
    titles = page.evaluate("() => [...document.querySelectorAll('.js-plotly-plot .gtitle')].map(e => e.textContent)")
    for title in ("Normal force per link", "Object displacement", "Motor torques"):
        assert any(t.startswith(title) for t in titles), titles
    widths = page.evaluate(
        """() => { const status = document.querySelector('.hb-status');
        const view = status.closest('.mantine-ScrollArea-viewport');
        const plots = [...view.querySelectorAll('.js-plotly-plot')].map(e => e.getBoundingClientRect().right);
        return {view: view.getBoundingClientRect().right, status: status.getBoundingClientRect().right, plots}; }"""
    )
    assert widths["status"] <= widths["view"] + 0.5, f"the panel is wider than its box: {widths}"
    assert all(right <= widths["view"] + 0.5 for right in widths["plots"]), f"a plot is clipped: {widths}"
    page.close()


CLOSED_LOOP_S, LIFT_S = 1.5, 1.2  # s simulated, the lift


def test_dhmn5_bottle_under_cffca_bars_equal_the_csv_and_the_phase_is_the_result_s(
    context: Any, live_server: str
) -> None:
    """Issue 17 in the tab: dhmn5 and its bottle, CFFCA, held until a lift, 1.5 s; scrubbed to 60 % of the run,
    the bar panel's numbers are the downloaded CSV's `pad:` columns at that sample (1e-6), the phase the status
    names is the one `events.phases` of the downloaded JSON gives for that time, the pads are drawn, and the bar
    panel lies inside the panel's box."""
    page, session_id = open_workbench(context, live_server)
    pick(page, "Hand", "dhmn5")
    wait_for_hand(page, "dhmn5")
    wait_until(lambda: sessions(live_server)[session_id]["object"] == "bottle", what="the bottle")
    page.get_by_role("tab", name="Simulate").click()
    pick(page, "Controller", "CFFCA (document 004)")
    duration = control(page, "Duration (s)")
    duration.fill(str(CLOSED_LOOP_S))
    duration.evaluate("e => e.blur()")
    control(page, "Hold until a lift").check()
    lift = control(page, "Lift at (s)")
    lift.fill(str(LIFT_S))
    lift.evaluate("e => e.blur()")
    page.wait_for_timeout(300)
    page.get_by_role("button", name="Run simulation").click()
    page.get_by_text("F_q = ").first.wait_for(timeout=PATIENCE_MS)
    summary = page.get_by_text("F_q = ").first.inner_text()
    assert "1.6366 N" in summary and "document 004" in summary, summary
    wait_until(lambda: (p := playback(live_server, session_id)) is not None and not p["playing"], what="the run")

    thumb = control(page, "Time (s)").locator('[role="slider"]')
    scroll_to_center(thumb)
    track = thumb.locator("xpath=ancestor::*[contains(@class, 'mantine-Slider-root')][1]").bounding_box()
    page.mouse.click(track["x"] + 0.6 * track["width"], track["y"] + track["height"] / 2)
    wait_until(
        lambda: (
            (p := playback(live_server, session_id)) is not None and 0.4 * CLOSED_LOOP_S < p["t"] < 0.8 * CLOSED_LOOP_S
        ),
        what="the scrubbed time",
    )
    state = playback(live_server, session_id)
    assert state is not None and state["pads"] is not None and state["pads"]["shown"], state
    k = state["sample"]

    def bars() -> list[tuple[str, str, str]]:
        return page.evaluate(
            """() => [...document.querySelectorAll('[data-hb-site]')].map(e => [e.dataset.hbSite,
                e.dataset.hbValue, e.querySelector('.hb-pad-value').textContent])"""
        )

    head = page.locator(".hb-pads-head")
    wait_until(lambda: f"t = {state['t']:.2f} s" in head.inner_text(), what="the bar panel at the scrubbed time")
    rows = bars()
    assert len(rows) == 20

    with page.expect_download(timeout=PATIENCE_MS) as info:
        page.get_by_role("button", name="Download CSV").click()
    header, ours = table(Path(info.value.path()).read_text())
    with page.expect_download(timeout=PATIENCE_MS) as info:
        page.get_by_role("button", name="Download JSON").click()
    result = json.loads(Path(info.value.path()).read_text())
    t_k = ours[k, header.index("t")]
    assert abs(t_k - state["t"]) < 0.006, (t_k, state["t"])  # the frame shows its nearest sample
    sites = result["series"]["sensor_sites"]
    expected = [ours[k, header.index(f"pad:{site}")] for site in sites]
    np.testing.assert_allclose([float(v) for _, v, _ in rows], expected, rtol=0, atol=1e-6)
    np.testing.assert_allclose([float(text.split()[0]) for _, _, text in rows], expected, atol=5e-4)  # 3 decimals
    assert [label.split()[0] for label, _, _ in rows] == [
        next(f for f, s in sensor_index().items() if s == site) for site in sites
    ], "each row is labelled with its pad's F_ij"

    phases = result["events"]["phases"]
    assert phases and phases[0]["phase"] == "approach"
    now = [p for p in phases if p["t"] <= t_k + 1e-9][-1]
    status = page.locator(".hb-status").first.inner_text()
    assert f"phase {now['phase']} (from {now['t']:.2f} s" in status, status
    assert state["pads"]["phase"] == now["phase"]

    box = page.evaluate(
        """() => { const pads = document.querySelector('.hb-pads');
        const view = pads.closest('.mantine-ScrollArea-viewport');
        return {view: view.getBoundingClientRect().right, pads: pads.getBoundingClientRect().right}; }"""
    )
    assert box["pads"] <= box["view"] + 0.5, f"the bar panel is wider than the panel: {box}"
    page.close()


def sensor_index() -> dict[str, str]:
    """dhmn5's F_ij -> sensor site (hand.toml [extra.sensor_index])."""
    return dict(library.get_hand("dhmn5").metadata["extra"]["sensor_index"])
