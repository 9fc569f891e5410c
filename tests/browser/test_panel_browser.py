"""The panel as a new user reads it, in real Chromium (issue 13, "Bring your own hand from the browser" and
"Readable panel"): a hand uploaded from the Hand tab shows what `handbench check` prints before it is added,
then is added and picked; refusals read like the API's; the status block's units and formats; sliders in
finger folders, thumb first; the progress bar while dhmn5 loads.
"""

from __future__ import annotations

import io
import re
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.browser.test_workbench_browser import (
    PATIENCE_MS,
    close_on_the_preset,
    open_workbench,
    pick,
    sessions,
    wait_for_hand,
    wait_until,
)
from tests.workbench.tinyhands import urdf_text

pytestmark = pytest.mark.timeout(400)

UPLOAD_BUTTON = "Upload a hand (URDF or zip)"
TITLE = "Browser tiny hand"


def choose_file(page: Any, name: str, data: bytes) -> None:
    """Click the Hand tab's upload button and pick a file in the chooser, as a user does."""
    with page.expect_file_chooser() as chooser:
        page.get_by_role("button", name=UPLOAD_BUTTON).click()
    chooser.value.set_files({"name": name, "mimeType": "application/octet-stream", "buffer": data})


def tiny_zip() -> bytes:
    """A zip of a 3-finger URDF and a hand.toml that names it (the tables an upload may carry)."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        z.writestr("tiny/tiny.urdf", urdf_text("tiny", 3))
        z.writestr("tiny/hand.toml", f'title = "{TITLE}"\n')
    return buffer.getvalue()


def cli_report(tmp_path: Path) -> list[str]:
    """What `handbench check` prints for the zip's files, unpacked here (no sandbox, no store)."""
    with zipfile.ZipFile(io.BytesIO(tiny_zip())) as z:
        z.extractall(tmp_path)
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "check", str(tmp_path / "tiny" / "tiny.urdf")],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    return out.stdout.rstrip("\n").split("\n")


def test_a_hand_uploaded_from_the_panel_shows_its_check_report_then_is_added_and_picked(
    context: Any, live_server: str, tmp_path: Path
) -> None:
    page, session_id = open_workbench(context, live_server)
    # no pause_rendering(page): viser's upload button sends the file's chunks from the render loop

    # a file that is no URDF: refused with the API's own message, in the Hand tab; the tab keeps working
    bad = b"<robot name='x'><link name='a'></robot"
    api = httpx.post(f"{live_server}/api/v1/hands", files={"file": ("broken.urdf", bad)}, timeout=30)
    assert api.status_code == 422
    choose_file(page, "broken.urdf", bad)
    refusal = page.get_by_text(re.compile(r"upload of 'broken\.urdf' refused"))
    refusal.first.wait_for(timeout=PATIENCE_MS)
    assert api.json()["error"]["message"] in refusal.first.inner_text()
    assert sessions(live_server)[session_id]["error"] is None

    # the zip: its report is shown before anything is added
    choose_file(page, "tiny.zip", tiny_zip())
    report = page.locator(".hb-report")
    report.wait_for(timeout=PATIENCE_MS)
    shown = report.inner_text().rstrip("\n").split("\n")
    printed = cli_report(tmp_path)
    assert shown[0] == f"hand: tiny — {TITLE}" and shown[1] == "source: upload: tiny.zip"
    body = printed[2 : printed.index("") + 1]  # joints ... up to the first blank line
    assert shown[2 : 2 + len(body)] == body, "the joints table, as `handbench check` prints it"
    for section in ("fingers: 3", "thumb: none found", "closing directions", "implausible values flagged: 0"):
        assert any(line.startswith(section) for line in shown), section
    assert [line for line in shown if line.startswith("  f")] == [line for line in printed if line.startswith("  f")]
    assert shown[-1] == "hand.toml: hand.toml", "the zip's one top folder is stripped (app.storage.zipsafe)"
    assert printed[-1] == f"hand.toml: {tmp_path / 'tiny' / 'hand.toml'}"
    listed = httpx.get(f"{live_server}/api/v1/hands", timeout=30).json()["hands"]
    assert "tiny" not in [h["id"] for h in listed], "nothing is added before the user says so"

    # an id the library holds: the API's 409 message, in the window; then a free id is added and picked
    hand_id = "browser-zip"
    id_field = page.get_by_role("dialog").locator("input").first  # the window's one field: the hand id
    id_field.fill("tri8")
    page.get_by_role("button", name="Add and pick").click()
    page.get_by_text("hand id 'tri8' is already taken (by the library); choose another id").wait_for(
        timeout=PATIENCE_MS
    )
    id_field.fill(hand_id)
    page.get_by_role("button", name="Add and pick").click()
    try:
        wait_until(lambda: sessions(live_server)[session_id]["hand_id"] == hand_id, what="the new hand to be picked")
        wait_for_hand(page, hand_id)
        assert page.locator(".hb-report").count() == 0, "the window closed"
        detail = httpx.get(f"{live_server}/api/v1/hands/{hand_id}", timeout=30).json()
        assert detail["origin"] == "upload" and detail["title"] == TITLE and len(detail["actuated_joints"]) == 6
        state = sessions(live_server)[session_id]
        assert state["error"] is None and len(state["q"]) == 6
    finally:
        httpx.delete(f"{live_server}/api/v1/hands/{hand_id}", timeout=10)
    page.close()


def test_the_status_block_s_units_and_formats(context: Any, live_server: str) -> None:
    """tri8 closed on its sphere: the status block reads '✓ feasible', then contacts, ΣFn in N with 3
    significant digits (the session's own number), the solve time in ms; quality on its own line; no
    internal words, no 'N m', no 'mu'; the hand's joints counted once."""
    page, session_id = open_workbench(context, live_server)
    state = close_on_the_preset(page, live_server, session_id, "tri8")
    block = page.locator(".hb-status")
    plan = block.locator(".hb-plan")
    wait_until(lambda: "ε =" in block.locator(".hb-quality").inner_text(), what="the quality line")
    text = block.inner_text()
    lines = [line for line in text.split("\n") if line.strip()]
    assert lines[0] == "tri8 · 8 joints: 8 motors", lines[0]
    assert plan.inner_text().split("\n")[0] == "✓ feasible"
    total = f"{state['total_normal_force']:.3g} N"
    match = re.search(r"(\d+) contacts · ΣFn = (\S+ N) · solved in (\S+) ms", plan.inner_text())
    assert match is not None, plan.inner_text()
    assert int(match.group(1)) == state["contacts"] and match.group(2) == total
    assert 0 < float(match.group(3)) < 1e3
    quality = block.locator(".hb-quality").inner_text()
    assert re.fullmatch(r"ε = [\d.]+ · force closure ✓ · max payload [\d.]+ g", quality), quality
    for word in ("Session", "N m", " mu", "mu ", "e-1", "e+"):
        assert word not in text, word
    assert block.get_attribute("data-session-id") == str(session_id)
    page.close()


def test_sliders_in_finger_folders_thumb_first_and_progress_while_dhmn5_loads(context: Any, live_server: str) -> None:
    page, session_id = open_workbench(context, live_server)
    page.evaluate(
        """() => { window.__progress = [];
        new MutationObserver(() => { const p = document.querySelector('.hb-progress');
          if (p) window.__progress.push(p.textContent); })
        .observe(document.body, {subtree: true, childList: true, characterData: true}); }"""
    )
    pick(page, "Hand", "dhmn5")
    wait_until(lambda: sessions(live_server)[session_id]["hand_id"] == "dhmn5", what="dhmn5 to load")
    wait_for_hand(page, "dhmn5")
    seen = page.evaluate("() => window.__progress")
    assert any("Loading dhmn5…" in label for label in seen), seen
    wait_until(lambda: page.locator(".hb-progress").count() == 0, what="the progress bar to go")

    folders = page.evaluate(
        """() => [...document.querySelectorAll('label')].map(l => {
            let e = l.parentElement;
            while (e && !(e.firstElementChild && /\\(deg\\)$/.test(e.firstElementChild.textContent.trim())))
              e = e.parentElement;
            return [l.textContent.trim(), e ? e.firstElementChild.textContent.trim() : null]; })
          .filter(([, folder]) => folder !== null)"""
    )
    order = list(dict.fromkeys(folder for _, folder in folders))
    assert order == ["thumb (deg)", "index (deg)", "middle (deg)", "ring (deg)", "little (deg)"], order
    for joint, folder in folders:
        assert joint.startswith(folder.removesuffix(" (deg)") + "_"), (joint, folder)
    assert len(folders) == 20, "one slider per actuated joint"
    page.close()
