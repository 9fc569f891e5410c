"""Issue 11, item 7: viser's own loopback port is no way around the public port's checks.

Any web page can open a websocket to any loopback port; browsers always send the page's Origin on a
websocket handshake. viser's loopback server must refuse such handshakes (app.workbench.server
`_refuse_browser_handshakes`), while the relay (which sends no Origin) still connects.
"""

from __future__ import annotations

import asyncio

import pytest
import viser
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from tests.browser.conftest import LiveServer


@pytest.fixture(scope="module")
def workbench(tmp_path_factory):
    server = LiveServer(tmp_path_factory.mktemp("guard"))
    server.start()
    yield server._server.config.app.state.workbench
    server.stop()


async def _handshake(url: str, origin: str | None) -> int:
    """101 when the websocket opened, else the HTTP status of the refusal."""
    extra = {"origin": origin} if origin else {}
    try:
        async with connect(url, subprotocols=[f"viser-v{viser.__version__}"], **extra):  # type: ignore[list-item]
            return 101
    except InvalidStatus as exc:
        return exc.response.status_code


def test_viser_port_refuses_a_browser_page_and_accepts_the_relay(workbench) -> None:
    assert asyncio.run(_handshake(workbench.ws_url, "http://evil.example")) == 403
    port = workbench.ws_url.rsplit(":", 1)[1].strip("/")
    assert asyncio.run(_handshake(workbench.ws_url, f"http://127.0.0.1:{port}")) == 403  # its own page too
    assert asyncio.run(_handshake(workbench.ws_url, None)) == 101  # the relay's way in
