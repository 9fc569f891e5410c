"""Browser-test fixtures: the real server on a free loopback port, and Debian's Chromium via Playwright.

The server is the real app (uvicorn, real sockets, the viser relay) with the real hand library
(the tests grasp the documents' objects), uploads in a temporary data folder. Chromium is never
downloaded: the tests use /usr/bin/chromium and skip, saying why, when it is missing.
"""

from __future__ import annotations

import shutil
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import uvicorn

from app.main import create_app, uvicorn_config
from app.settings import Settings

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
DEFAULT_HAND = "tri9"  # a new tab's hand; the tests pick tri8 themselves
# Software WebGL (SwiftShader) renders viser's scene at ~3 frames/s at 1280x800 and ~30 at 800x600 on
# this machine; input events wait for frames, so a small viewport keeps the tests fast.
VIEWPORT = {"width": 800, "height": 600}


class LiveServer:
    """uvicorn serving `create_app()` in a thread, on a port the OS picked."""

    def __init__(self, data_dir: Path):
        app = create_app(Settings(hand=DEFAULT_HAND, data_dir=data_dir))
        self._server = uvicorn.Server(uvicorn_config(app, "127.0.0.1", 0))
        self._server.config.log_level = "warning"
        self._thread = threading.Thread(target=self._server.run, name="live-server", daemon=True)

    def start(self, timeout_s: float = 20.0) -> str:
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self._server.started:
            if time.monotonic() > deadline or not self._thread.is_alive():
                raise RuntimeError("server did not start")
            time.sleep(0.05)
        port = self._server.servers[0].sockets[0].getsockname()[1]
        url = f"http://127.0.0.1:{port}"
        wait_for_health(url, deadline)
        return url

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(timeout=15)


def wait_for_health(url: str, deadline: float) -> None:
    """Poll `GET /api/v1/health` until it answers 200 or `deadline` (monotonic s) passes."""
    while True:
        try:
            if httpx.get(f"{url}/api/v1/health", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        if time.monotonic() > deadline:
            raise RuntimeError(f"{url} never became healthy")
        time.sleep(0.1)


@pytest.fixture(scope="package")
def live_server() -> Iterator[str]:
    """Base URL of a running server."""
    folder = Path(tempfile.mkdtemp(prefix="handbench-data-"))
    server = LiveServer(folder)
    try:
        yield server.start()
    finally:
        server.stop()
        shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="package")
def browser() -> Iterator[object]:
    """Debian's headless Chromium, with a fresh temporary profile."""
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} not found: install Debian's chromium to run the browser tests")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright (python) not installed")
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


@pytest.fixture
def context(browser: object) -> Iterator[object]:
    """A fresh browser context (own cookies and storage) per test."""
    ctx = browser.new_context(viewport=VIEWPORT)  # type: ignore[attr-defined]
    ctx.set_default_timeout(90_000)  # clicks and fills wait for a loaded machine (test_workbench_browser.PATIENCE_S)
    try:
        yield ctx
    finally:
        ctx.close()
