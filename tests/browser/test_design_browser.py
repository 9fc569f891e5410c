"""The Design tab in real Chromium (issue 16, "Done when"; document 003, `003_c04659a870a4ef1f.txt`): linkage3,
a small NSGA-II run (20 × 5, seed 2, μ band relaxed to 5°–175°: 003's own band has no feasible design) with its
progress, the front's rows against REST's run of the same request, a picked design rebuilding the hand (the
design line on the page against the REST point), closing it, its phalanx forces against the core's plan of the
core's rebuild; screenshots in DESIGN_SHOTS when set."""

from __future__ import annotations

import os
import re
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest

from app.core.hand.redesign import redesigned
from app.core.library import get_hand
from app.core.plan import plan_grasp
from app.core.presets import grasp_preset
from app.workbench import design_study as study
from tests.browser.test_workbench_browser import (
    PATIENCE_MS,
    control,
    open_workbench,
    pick,
    sessions,
    wait_for_hand,
    wait_until,
)
from tests.plans import preset_request

pytestmark = pytest.mark.timeout(400)
BODY = {"hand_id": "linkage3", "population": 20, "generations": 5, "seed": 2, "transmission_deg": [5, 175]}
SHOTS = os.environ.get("DESIGN_SHOTS")


def shot(page: Any, name: str) -> None:
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        time.sleep(1.0)  # the software renderer draws the frame
        page.screenshot(path=str(Path(SHOTS) / f"{name}.png"))


def rest_front(base: str) -> list[dict[str, Any]]:
    api = f"{base}/api/v1"
    run = httpx.post(f"{api}/design-optimizations", json=BODY).raise_for_status().json()
    deadline = time.monotonic() + 60
    while (state := httpx.get(f"{api}/design-optimizations/{run['id']}").json())["status"] in ("queued", "running"):
        assert time.monotonic() < deadline
        time.sleep(0.1)
    assert state["status"] == "done", state
    return list(state["result"]["pareto"])


def fill(page: Any, label: str, value: str) -> None:
    field = control(page, label)
    field.fill(value)
    field.evaluate("e => e.blur()")


def test_a_small_run_picks_a_design_that_rebuilds_the_hand(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    pick(page, "Hand", "linkage3")
    wait_for_hand(page, "linkage3")
    page.get_by_role("tab", name="Design").click()
    page.get_by_text("a1, b1, c1, a2, b2, c2 = 32.92, 40.57, 17.82, 30.14, 36.81, 13.14 mm").wait_for(
        timeout=PATIENCE_MS
    )
    for label, value in (("Population", "20"), ("Generations", "5"), ("Seed", "2")):
        fill(page, label, value)
    band = page.locator("label", has_text=re.compile(r"^μ band \(deg\)$")).last
    inputs = page.locator(f'[id="{band.get_attribute("for")}"]').locator("xpath=ancestor::*[3]").locator("input")
    if inputs.count() < 2:
        inputs = band.locator("xpath=ancestor::*[4]").locator("input")
    for k, value in enumerate(("5", "175")):
        inputs.nth(k).fill(value)
        inputs.nth(k).evaluate("e => e.blur()")
    page.wait_for_timeout(400)  # the numbers reach the server
    page.evaluate(
        """() => { window.__progress = [];
        new MutationObserver(() => { const p = document.querySelector('.hb-progress');
          if (p) window.__progress.push(p.textContent); })
        .observe(document.body, {subtree: true, childList: true, characterData: true}); }"""
    )
    shot(page, "design-panel")
    page.get_by_role("button", name="Run optimisation").click()
    page.get_by_text("feasible non-dominated designs").wait_for(timeout=PATIENCE_MS)
    assert any("Optimising linkage3's linkages" in p for p in page.evaluate("() => window.__progress"))
    shot(page, "design-run")

    front = rest_front(live_server)
    rows = page.get_by_role("button", name=re.compile(r"^#\d+ · Σf"))
    assert rows.count() == min(len(front), 12)
    for k in range(rows.count()):
        text = rows.nth(k).inner_text()
        total = float(re.search(r"Σf ([\d.]+) N", text).group(1))  # type: ignore[union-attr]
        assert total == pytest.approx(-front[k]["objectives"]["F1_neg_total_force_N"], abs=0.005), (k, text)

    rows.nth(1).click()
    wait_until(lambda: sessions(live_server)[session_id]["hand_id"] == "linkage3-run1-2", what="the rebuilt hand")
    wait_for_hand(page, "linkage3-run1-2")
    picked = front[1]["variables"]
    mm = ", ".join(f"{picked[k] * 1e3:.2f}" for k in ("a1", "b1", "c1", "a2", "b2", "c2"))
    page.get_by_role("tab", name="Design").click()
    page.get_by_text(f"a1, b1, c1, a2, b2, c2 = {mm} mm").wait_for(timeout=PATIENCE_MS)
    assert page.get_by_role("button", name=re.compile(r"^▶ #2 · Σf")).count() == 1
    shot(page, "design-picked")

    page.get_by_role("tab", name="Hand").click()
    page.get_by_role("button", name="Close until contact").click()
    wait_until(
        lambda: (s := sessions(live_server)[session_id])["contacts"] > 0 and not s["busy"] and s["epsilon"] is not None,
        what="the rebuilt hand to close",
    )
    page.get_by_role("tab", name="Design").click()
    table = page.get_by_text("Phalanx forces of the current grasp")
    table.wait_for(timeout=PATIENCE_MS)
    core = redesigned(get_hand("linkage3"), picked)
    plan = plan_grasp(preset_request(core, grasp_preset(core, "sphere35_on_palm")))
    expected = study.phalanx_forces(core, plan)
    state = sessions(live_server)[session_id]
    assert np.allclose(list(state["q"].values()), plan.q, atol=1e-9), "closed to the core's configuration"
    for finger, f in expected.items():
        row = page.locator("tr", has=page.locator("td", has_text=re.compile(rf"^{finger}$"))).first
        cells = [float(c) for c in row.locator("td").all_inner_texts()[1:5]]
        assert cells[:3] == pytest.approx(list(f), abs=0.005) and cells[3] == pytest.approx(f.sum(), abs=0.005)
    titles = page.evaluate("() => [...document.querySelectorAll('.js-plotly-plot .gtitle')].map(e => e.textContent)")
    for title in ("Pareto front", "Transmission angles (thumb_motor)", "Ejection map"):
        assert any(t.startswith(title) for t in titles), titles
    widths = page.evaluate(
        """() => { const status = document.querySelector('.hb-status');
        const view = status.closest('.mantine-ScrollArea-viewport');
        const shown = [...view.querySelectorAll('.js-plotly-plot, button')].filter(e => e.offsetParent !== null);
        return {view: view.getBoundingClientRect().right, right: shown.map(e => e.getBoundingClientRect().right)}; }"""
    )
    assert all(right <= widths["view"] + 0.5 for right in widths["right"]), f"a plot or row is clipped: {widths}"
    table.evaluate("e => e.scrollIntoView({block: 'center'})")
    shot(page, "design-forces")
    if SHOTS:
        plots = page.locator(".js-plotly-plot")
        for k in range(plots.count()):
            plots.nth(k).scroll_into_view_if_needed()
            time.sleep(0.5)
            plots.nth(k).screenshot(path=str(Path(SHOTS) / f"design-plot-{k}.png"))
