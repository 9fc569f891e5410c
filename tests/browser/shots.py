"""Screenshots of every library hand closed on its first document preset, in real Chromium.

Run: python -m tests.browser.shots [folder]            (default /tmp/shots; one <hand>.png each)
     python -m tests.browser.shots [folder] simulate   (the Simulate tab: quad4 holding its cylinder and tri9's
                                                         envelope mid-playback, <hand>-sim.png, and their plots,
                                                         <hand>-sim-plots.png)
     python -m tests.browser.shots [folder] design     (the Design tab on linkage3: a 40 × 25 run with the μ band
                                                         relaxed, design #2 picked and closed: design-*.png)
     python -m tests.browser.shots [folder] closedloop (dhmn5 + bottle under CFFCA: the pads coloured mid-playback,
                                                         dhmn5-cffca.png, the bar panel, dhmn5-cffca-pads.png,
                                                         the plots, dhmn5-cffca-plots*.png)

Not a test: a way to look at what the workbench draws (palm, fingers, phalanges, the object in the
hand). Same server and browser as the browser tests, at a larger window.
"""

from __future__ import annotations

import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS, LiveServer
from tests.browser.test_workbench_browser import (
    PATIENCE_MS,
    close_on_the_preset,
    control,
    open_workbench,
    pick,
    scroll_to_center,
    sessions,
    wait_for_hand,
    wait_until,
)

HANDS = ("tri8", "quad4", "tri9", "linkage3", "dhmn5")
WINDOW = {"width": 1280, "height": 800}
SIMULATE = (("quad4", 3.0, 0.8), ("tri9", 1.5, 0.7))  # hand, s simulated, where to stop playback (fraction)


def run_and_scrub(page, base: str, session_id: int, fraction: float) -> None:  # type: ignore[no-untyped-def]
    """Press Run on the Simulate tab, wait for the run and its playback to end, then click the time slider at
    `fraction` of its track and let the software renderer draw that frame."""
    page.get_by_role("button", name="Run simulation").click()
    page.get_by_text("Steady normal forces").wait_for(timeout=PATIENCE_MS)
    wait_until(lambda: not (sessions(base)[session_id]["scene"]["playback"] or {}).get("playing", True))
    thumb = control(page, "Time (s)").locator('[role="slider"]')
    scroll_to_center(thumb)
    track = thumb.locator("xpath=ancestor::*[contains(@class, 'mantine-Slider-root')][1]").bounding_box()
    page.mouse.click(track["x"] + fraction * track["width"], track["y"] + track["height"] / 2)
    time.sleep(2.5)


def simulate_shots(page, base: str, session_id: int, folder: Path) -> None:  # type: ignore[no-untyped-def]
    """Each SIMULATE hand: run its document drive, stop playback at a fraction of the run, screenshot the scene
    and then the tab's plots."""
    for hand_id, duration, fraction in SIMULATE:
        page.get_by_role("tab", name="Hand").click()
        pick(page, "Hand", hand_id)
        wait_for_hand(page, hand_id)
        page.get_by_role("tab", name="Simulate").click()
        field = control(page, "Duration (s)")
        field.fill(f"{duration:g}")
        field.evaluate("e => e.blur()")  # (Tab would open the Gravity menu over Run)
        page.wait_for_timeout(300)
        page.screenshot(path=str(folder / f"{hand_id}-sim-panel.png"))
        run_and_scrub(page, base, session_id, fraction)
        page.locator(".hb-status").first.evaluate("e => e.scrollIntoView()")
        page.screenshot(path=str(folder / f"{hand_id}-sim.png"))
        page.locator(".js-plotly-plot").first.evaluate("e => e.scrollIntoView({block: 'start'})")
        time.sleep(1.0)
        page.screenshot(path=str(folder / f"{hand_id}-sim-plots.png"))
        print(f"{hand_id}: {sessions(base)[session_id]['scene']['playback']}", flush=True)


def design_shots(page, base: str, session_id: int, folder: Path) -> None:  # type: ignore[no-untyped-def]
    """linkage3's Design tab: a run (μ band 5°–175°: 003's has no feasible design), design #2 picked, the hand
    closed; the panel at each step, then each of its plots scrolled to the panel's bottom edge."""
    page.get_by_role("tab", name="Hand").click()
    pick(page, "Hand", "linkage3")
    wait_for_hand(page, "linkage3")
    page.get_by_role("tab", name="Design").click()
    band = control(page, "μ band (deg)").locator("xpath=ancestor::*[4]").locator("input")
    for k, value in enumerate(("5", "175")):
        band.nth(k).fill(value)
        band.nth(k).evaluate("e => e.blur()")
    page.wait_for_timeout(400)
    page.screenshot(path=str(folder / "design-panel.png"))
    page.get_by_role("button", name="Run optimisation").click()
    page.get_by_text("feasible non-dominated designs").wait_for(timeout=PATIENCE_MS)
    page.get_by_role("button", name=re.compile(r"^#1 · Σf")).evaluate("e => e.scrollIntoView({block: 'center'})")
    time.sleep(1.0)
    page.screenshot(path=str(folder / "design-run.png"))
    page.get_by_role("button", name=re.compile(r"^#2 · Σf")).click()
    wait_for_hand(page, "linkage3-run1-2")
    page.get_by_role("tab", name="Hand").click()
    page.get_by_role("button", name="Close until contact").click()
    wait_until(lambda: (s := sessions(base)[session_id])["contacts"] > 0 and not s["busy"] and s["epsilon"] is not None)
    page.get_by_role("tab", name="Design").click()
    page.get_by_text("Phalanx forces of the current grasp").evaluate("e => e.scrollIntoView({block: 'end'})")
    time.sleep(2.0)
    page.screenshot(path=str(folder / "design-picked.png"))
    plots = page.locator(".js-plotly-plot")
    for k in range(plots.count()):
        plots.nth(k).evaluate("e => e.scrollIntoView({block: 'end'})")
        time.sleep(1.0)
        page.screenshot(path=str(folder / f"design-plot-{k}.png"))


CLOSED_LOOP = ("dhmn5", 3.0, 2.0, 0.6)  # hand, s simulated, lift at (s), where to stop playback (fraction)


def closed_loop_shots(page, base: str, session_id: int, folder: Path) -> None:  # type: ignore[no-untyped-def]
    """dhmn5 and its bottle under document 004's CFFCA with a lift: the scene mid-playback (pads coloured), the
    bar panel, and the plots."""
    hand_id, duration, lift_at, fraction = CLOSED_LOOP
    page.get_by_role("tab", name="Hand").click()
    pick(page, "Hand", hand_id)
    wait_for_hand(page, hand_id)
    page.get_by_role("tab", name="Simulate").click()
    pick(page, "Controller", "CFFCA (document 004)")
    field = control(page, "Duration (s)")
    field.fill(f"{duration:g}")
    field.evaluate("e => e.blur()")
    control(page, "Hold until a lift").check()
    field = control(page, "Lift at (s)")
    field.fill(f"{lift_at:g}")
    field.evaluate("e => e.blur()")
    page.wait_for_timeout(300)
    page.screenshot(path=str(folder / f"{hand_id}-cffca-panel.png"))
    run_and_scrub(page, base, session_id, fraction)
    page.screenshot(path=str(folder / f"{hand_id}-cffca-pads.png"))
    page.locator(".hb-status").first.evaluate("e => e.scrollIntoView()")
    page.screenshot(path=str(folder / f"{hand_id}-cffca.png"))
    for key, view in (("2", "palm"), ("3", "side")):  # the pressed pads face the bottle
        page.evaluate("() => document.activeElement && document.activeElement.blur()")
        page.keyboard.press(key)
        time.sleep(2.5)
        page.screenshot(path=str(folder / f"{hand_id}-cffca-{view}.png"))
    plots = page.locator(".js-plotly-plot")
    for k in range(plots.count()):
        plots.nth(k).evaluate("e => e.scrollIntoView({block: 'end'})")
        time.sleep(1.0)
        page.screenshot(path=str(folder / f"{hand_id}-cffca-plots{k}.png"))
    print(f"{hand_id}: {sessions(base)[session_id]['scene']['playback']}", flush=True)


def main(folder: Path, simulate: bool = False, design: bool = False, closed_loop: bool = False) -> None:
    from playwright.sync_api import sync_playwright

    folder.mkdir(parents=True, exist_ok=True)
    data = Path(tempfile.mkdtemp(prefix="handbench-shots-"))
    server = LiveServer(data)
    base = server.start()
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            context = browser.new_context(viewport=WINDOW)
            page, session_id = open_workbench(context, base)
            close_notices = page.locator(".mantine-Notification-root button")  # "software WebGL" notice
            if close_notices.count():
                close_notices.first.click()
            for hand_id in () if simulate or design or closed_loop else HANDS:
                state = close_on_the_preset(page, base, session_id, hand_id)
                time.sleep(2.0)  # let the software renderer draw the grasp
                page.screenshot(path=str(folder / f"{hand_id}.png"))
                state = sessions(base)[session_id]
                print(
                    f"{hand_id}: {state['object']}, {state['contacts']} contacts, {state['status']} "
                    f"{state['reason']}".rstrip(),
                    flush=True,
                )
            if simulate:
                simulate_shots(page, base, session_id, folder)
            if design:
                design_shots(page, base, session_id, folder)
            if closed_loop:
                closed_loop_shots(page, base, session_id, folder)
            browser.close()
    finally:
        server.stop()
        shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    main(
        Path(sys.argv[1]) if len(sys.argv) > 1 else Path("/tmp/shots"),
        simulate="simulate" in sys.argv[2:],
        design="design" in sys.argv[2:],
        closed_loop="closedloop" in sys.argv[2:],
    )
