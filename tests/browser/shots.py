"""Screenshots of every library hand closed on its first document preset, in real Chromium.

Run: python -m tests.browser.shots [folder]   (default /tmp/shots; one <hand>.png each)

Not a test: a way to look at what the workbench draws (palm, fingers, phalanges, the object in the
hand). Same server and browser as the browser tests, at a larger window.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS, LiveServer
from tests.browser.test_workbench_browser import close_on_the_preset, open_workbench, sessions

HANDS = ("tri8", "quad4", "tri9", "linkage3", "dhmn5")
WINDOW = {"width": 1280, "height": 800}


def main(folder: Path) -> None:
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
            for hand_id in HANDS:
                state = close_on_the_preset(page, base, session_id, hand_id)
                time.sleep(2.0)  # let the software renderer draw the grasp
                page.screenshot(path=str(folder / f"{hand_id}.png"))
                state = sessions(base)[session_id]
                print(
                    f"{hand_id}: {state['object']}, {state['contacts']} contacts, {state['status']} "
                    f"{state['reason']}".rstrip(),
                    flush=True,
                )
            browser.close()
    finally:
        server.stop()
        shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("/tmp/shots"))
