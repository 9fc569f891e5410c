"""Picking a hand in the workbench until its first frame is drawn, in headless Chromium, for every library hand
(each with its first document object, as a pick brings it): server side and what the client adds.

The real app (uvicorn, the relay, viser) with the real catalogue; Debian's Chromium with software WebGL
(SwiftShader) at 800 x 600. Each pick is a user's: the hand dropdown opened, its option clicked. Timed:
- server: the session's own `hand_load_s` (from the pass that sees the new hand to its first frame sent:
  the model from the catalogue, sliders and meshes rebuilt, the object placed, the first plan drawn);
- client: in the page, from the option's click event to the first animation frame after the status block
  names the new hand (the frame that shows it), `performance.now()`; and to the moment the progress bar
  ("Loading <hand>…", the server's first answer) is in the page.
The first round builds each model (`cold`: the catalogue's LRU is empty for it); the later rounds pick a
model the catalogue keeps (`warm`, what a user who switches back meets). Medians over the warm rounds.
Target (issue 13): server side <= 2 s for dhmn5 with its object.

Run: python -m tests.benchmarks.bench_pick [rounds]   (default 3 warm rounds)
"""

from __future__ import annotations

import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from tests.benchmarks.common import print_table
from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS, VIEWPORT, LiveServer
from tests.browser.test_workbench_browser import control, open_workbench, sessions, wait_for_hand, wait_until

HANDS = ("tri8", "quad4", "tri9", "linkage3", "dhmn5")
TARGET_S = 2.0  # server side, dhmn5 with its object (issue 13)

ARM = """hand => new Promise(resolve => {
  window.__pick = {t0: null, t1: null, tp: null};
  document.addEventListener('click', () => { if (window.__pick.t0 === null) window.__pick.t0 = performance.now(); },
                            {capture: true, once: true});
  const shown = () => [...document.querySelectorAll('.hb-hand strong')].some(e => e.textContent === hand);
  const observer = new MutationObserver(() => {
    if (window.__pick.tp === null && document.querySelector('.hb-progress')) window.__pick.tp = performance.now();
    if (!shown()) return;
    observer.disconnect();
    requestAnimationFrame(() => { window.__pick.t1 = performance.now(); });
  });
  observer.observe(document.body, {subtree: true, childList: true, characterData: true});
  resolve(true);
})"""


def pick_once(page: Any, base: str, session_id: int, hand_id: str) -> tuple[float, float, float]:
    """Pick `hand_id` in the page; (server s, client s until its first frame, client s until the progress bar
    shows: the server's first answer, rendered)."""
    control(page, "Hand").click()
    option = page.get_by_role("option", name=hand_id, exact=True)
    option.wait_for()
    page.evaluate(ARM, hand_id)
    option.click()
    wait_until(lambda: page.evaluate("() => window.__pick.t1 !== null"), what=f"{hand_id}'s first frame")
    t0, t1, tp = page.evaluate("() => [window.__pick.t0, window.__pick.t1, window.__pick.tp]")
    wait_until(lambda: sessions(base)[session_id]["hand_id"] == hand_id and not sessions(base)[session_id]["busy"])
    wait_for_hand(page, hand_id)
    server = sessions(base)[session_id]["hand_load_s"]
    return float(server), (t1 - t0) / 1e3, ((tp if tp is not None else t1) - t0) / 1e3


def main(rounds: int = 3) -> int:
    from playwright.sync_api import sync_playwright

    if not CHROMIUM.exists():
        print(f"{CHROMIUM} not found: install Debian's chromium", file=sys.stderr)
        return 2
    data = Path(tempfile.mkdtemp(prefix="handbench-bench-pick-"))
    server = LiveServer(data)
    base = server.start()
    cold: dict[str, tuple[float, float, float]] = {}
    warm: dict[str, list[tuple[float, float, float]]] = {h: [] for h in HANDS}
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page, session_id = open_workbench(browser.new_context(viewport=VIEWPORT), base)
            page.set_default_timeout(120_000)
            for r in range(rounds + 1):
                for hand_id in HANDS:
                    timing = pick_once(page, base, session_id, hand_id)
                    (warm[hand_id].append(timing) if r else cold.__setitem__(hand_id, timing))
                    time.sleep(0.5)  # the quality job of the pass, off the pick's clock
            browser.close()
    finally:
        server.stop()
        shutil.rmtree(data, ignore_errors=True)
    rows = []
    for hand_id in HANDS:
        s = statistics.median(t[0] for t in warm[hand_id])
        c = statistics.median(t[1] for t in warm[hand_id])
        p = statistics.median(t[2] for t in warm[hand_id])
        cs, cc = cold[hand_id][:2]
        rows.append((hand_id, f"{cs:.2f}", f"{cc:.2f}", f"{p:.2f}", f"{s:.2f}", f"{c:.2f}", f"{c - s:+.2f}"))
    print_table(
        ("hand", "cold server", "cold client", "progress shown", "server", "client", "client adds"),
        rows,
        title=f"pick a hand -> first frame (s), medians of {rounds} warm rounds (Chromium, software WebGL, "
        f"{VIEWPORT['width']}x{VIEWPORT['height']})",
    )
    dhmn5 = statistics.median(t[0] for t in warm["dhmn5"])
    verdict = "met" if dhmn5 <= TARGET_S else "NOT met"
    print(f"target: dhmn5 server side <= {TARGET_S:g} s: {verdict} ({dhmn5:.2f} s warm, {cold['dhmn5'][0]:.2f} s cold)")
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1]) if len(sys.argv) > 1 else 3))
