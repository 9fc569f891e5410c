"""The one-port relay without a browser: the app's websocket at /workbench reaches the real viser."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import viser
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.main import create_app
from app.settings import Settings
from tests.workbench.tinyhands import TinyLibrary

SUBPROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    app = create_app(Settings(hand="tiny2"), library=TinyLibrary(Path(tmp_path_factory.mktemp("hands"))))
    with TestClient(app) as test_client:  # runs the lifespan: viser starts, and stops on exit
        yield test_client


def test_viser_runs_on_loopback_during_the_lifespan(client: TestClient) -> None:
    workbench = client.app.state.workbench  # type: ignore[attr-defined]
    assert workbench.running
    assert workbench.port > 0
    assert workbench.ws_url == f"ws://127.0.0.1:{workbench.port}/"


def test_workbench_page_is_the_viser_client(client: TestClient) -> None:
    response = client.get("/workbench/")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/html")
    assert "<title>Viser</title>" in response.text


def test_workbench_without_slash_redirects(client: TestClient) -> None:
    response = client.get("/workbench", follow_redirects=False)
    assert response.status_code == 307
    assert response.headers["location"] == "/workbench/"


@pytest.mark.parametrize("path", ["/workbench", "/workbench/"])
def test_relay_forwards_subprotocol_and_binary_frames(client: TestClient, path: str) -> None:
    with client.websocket_connect(path, subprotocols=[SUBPROTOCOL]) as ws:
        assert ws.accepted_subprotocol == SUBPROTOCOL
        message = ws.receive()
        assert message["type"] == "websocket.send"
        assert message.get("bytes"), "viser speaks binary msgpack frames"


def test_relay_passes_viser_version_check_through(client: TestClient) -> None:
    """viser closes a client of another version with 1002; the relay hands that code to the browser."""
    with (
        client.websocket_connect("/workbench", subprotocols=["viser-v0.0.0"]) as ws,
        pytest.raises(WebSocketDisconnect) as closed,
    ):
        while True:
            ws.receive_bytes()
    assert closed.value.code == 1002


def test_no_session_without_a_viewer_camera(client: TestClient) -> None:
    """viser counts a client as connected after its first camera message; a bare socket is no tab."""
    with client.websocket_connect("/workbench", subprotocols=[SUBPROTOCOL]) as ws:
        ws.receive()
        response = client.get("/api/v1/workbench/sessions")
    assert response.status_code == 200
    assert response.json() == {"sessions": []}


def test_the_tab_key_and_scene_in_the_path_reach_viser_as_handshake_headers(client: TestClient) -> None:
    """The page's websocket path `/workbench/tab/<key>/scene/<id>` (app/workbench/page.py): what the server
    reads back for the new session; any other path gives nothing."""
    workbench = client.app.state.workbench  # type: ignore[attr-defined]
    key, scene_id = "0123456789abcdef01234567", "fedcba9876543210"

    def handshakes() -> set[tuple[str | None, str | None, float]]:
        return {workbench._handshake(cid) for cid in workbench._server._websock_server._live_connections}

    path = f"/workbench/tab/{key}/scene/{scene_id}/dpr/200"
    with client.websocket_connect(path, subprotocols=[SUBPROTOCOL]) as ws:
        ws.receive()
        assert (key, scene_id, 2.0) in handshakes()
    with client.websocket_connect("/workbench/tab/not-a-key!", subprotocols=[SUBPROTOCOL]) as ws:
        ws.receive()
        assert (None, None, 1.0) in handshakes()  # (the first socket may not be forgotten by viser yet)


def test_a_shortcut_for_no_open_tab_or_no_shortcut_is_a_4xx_naming_it(client: TestClient) -> None:
    """POST /api/v1/workbench/tabs/<key>/keys (app/workbench/shortcuts.py): the uniform error body."""
    r = client.post("/api/v1/workbench/tabs/0123456789abcdef01234567/keys", json={"key": "c"})
    assert r.status_code == 404 and "no open workbench tab" in r.json()["error"]["message"]
    r = client.post("/api/v1/workbench/tabs/0123456789abcdef01234567/keys", json={"key": "w"})
    assert r.status_code == 422 and "not a workbench shortcut" in r.json()["error"]["message"]
    assert "ctrl+z" in r.json()["error"]["message"], "the message lists the valid keys"
    r = client.post("/api/v1/workbench/tabs/bad!/keys", json={"key": "c"})
    assert r.status_code == 422
