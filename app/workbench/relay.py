"""Put the viser client on the public port: its page at `/workbench/`, its websocket relayed to viser.

viser 1.1.1 has no hook to serve on an existing ASGI app, so:
- HTTP: the client is one self-contained `index.html` in viser's package (`client/build/`), the very
  folder viser's own HTTP handler serves; we serve that folder directly (no second hop).
- websocket: the client opens its websocket at its page URL, trailing slash dropped
  (`ws://host/workbench`); we accept
  it with the subprotocol viser chose (`viser-v<version>`, which viser checks), and pump frames both
  ways unchanged (binary msgpack and text alike). When either side closes, the other is closed with
  the same code, so a closed tab reaches viser as a disconnect and frees its session.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from pathlib import Path

import viser
import websockets
from fastapi import APIRouter, WebSocket
from fastapi.responses import RedirectResponse
from fastapi.staticfiles import StaticFiles
from starlette.websockets import WebSocketDisconnect, WebSocketState
from websockets.asyncio.client import ClientConnection, connect

from app.workbench import tabkey

log = logging.getLogger(__name__)

CLIENT_DIR = Path(viser.__file__).resolve().parent / "client" / "build"
PREFIX = "/workbench"
MAX_MESSAGE_BYTES = 50 * 1024 * 1024  # viser's own limit for browser -> server messages

router = APIRouter()


def client_files() -> StaticFiles:
    """The viser client build, for `app.mount(PREFIX, ...)` (after the websocket route)."""
    return StaticFiles(directory=CLIENT_DIR, html=True)


@router.get(PREFIX, include_in_schema=False)
def workbench_page() -> RedirectResponse:
    """`/workbench` -> `/workbench/`, so the client's relative URLs resolve under the prefix."""
    return RedirectResponse(PREFIX + "/")


@router.websocket(PREFIX)  # where viser's client connects: its page URL without the trailing slash
@router.websocket(PREFIX + "/{rest:path}")
async def relay(websocket: WebSocket) -> None:
    """Relay one browser websocket to viser's loopback server, frame by frame, until either closes."""
    workbench = getattr(websocket.app.state, "workbench", None)
    if workbench is None or not workbench.running:
        await websocket.close(code=1013, reason="workbench not running")
        return
    offered = list(websocket.scope.get("subprotocols", []))
    try:
        upstream = await connect(
            workbench.ws_url,
            subprotocols=offered or None,  # type: ignore[arg-type]
            compression=None,  # as viser does: its frames are already compact msgpack
            max_size=None,  # viser -> browser frames can be large (meshes); viser bounds them
            open_timeout=10,
            additional_headers=tabkey.headers(websocket.path_params.get("rest", "")),  # the tab's key, its scene
        )
    except (OSError, websockets.exceptions.WebSocketException, TimeoutError) as exc:
        log.warning("relay: cannot reach viser at %s: %s", workbench.ws_url, exc)
        await websocket.close(code=1011, reason="workbench unavailable")
        return
    async with upstream:
        await websocket.accept(subprotocol=upstream.subprotocol)
        await _pump_both_ways(websocket, upstream)


async def _pump_both_ways(browser: WebSocket, upstream: ClientConnection) -> None:
    """Run both pumps; the first side to close decides how the other side is closed."""
    pumps = {
        asyncio.create_task(_browser_to_viser(browser, upstream)),
        asyncio.create_task(_viser_to_browser(upstream, browser)),
    }
    done, pending = await asyncio.wait(pumps, return_when=asyncio.FIRST_COMPLETED)
    for task in pending:
        task.cancel()
    await asyncio.gather(*pending, return_exceptions=True)
    first = done.pop()
    closed_by: str
    code: int | None
    if first.exception() is not None:
        log.error("relay failed", exc_info=first.exception())
        closed_by, code = "viser", 1011
    else:
        closed_by, code = first.result()
    if closed_by == "browser":  # a closed tab: viser sees a clean disconnect and frees the session
        await upstream.close(code=_sendable(code))
    else:  # viser closed (shutdown, version mismatch): tell the browser why
        with contextlib.suppress(RuntimeError, OSError):
            if browser.application_state != WebSocketState.DISCONNECTED:
                await browser.close(code=_sendable(code), reason=upstream.close_reason or "")


async def _browser_to_viser(browser: WebSocket, upstream: ClientConnection) -> tuple[str, int | None]:
    """Forward until one side closes; returns which side and its close code."""
    while True:
        try:
            message = await browser.receive()
        except (WebSocketDisconnect, RuntimeError, OSError):
            return "browser", None
        if message["type"] == "websocket.disconnect":
            return "browser", message.get("code")
        data = message.get("bytes")
        if data is None:
            data = message.get("text")
        if data is None:
            continue
        try:
            await upstream.send(data)
        except websockets.exceptions.ConnectionClosed:
            return "viser", upstream.close_code


async def _viser_to_browser(upstream: ClientConnection, browser: WebSocket) -> tuple[str, int | None]:
    """Forward until one side closes; returns which side and its close code."""
    try:
        async for data in upstream:
            try:
                if isinstance(data, bytes):
                    await browser.send_bytes(data)
                else:
                    await browser.send_text(data)
            except (WebSocketDisconnect, RuntimeError, OSError):
                return "browser", None
    except websockets.exceptions.ConnectionClosed:
        pass
    return "viser", upstream.close_code


def _sendable(code: int | None) -> int:
    """A close code that may go on the wire (1005/1006/1015 are reserved for 'none'/'abnormal')."""
    if code is None or code in (1005, 1006, 1015):
        return 1000
    return code
