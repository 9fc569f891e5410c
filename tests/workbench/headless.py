"""A real viser server with a connected client that is not a browser: a websocket that says hello
(viser counts a client as connected once it has sent its camera) and then reads and drops every
frame. The server serialises and sends exactly what it would send a browser, so the drawing calls
made on its `ClientHandle` cost what they cost in production."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import msgspec
import viser
from viser._messages import ViewerCameraMessage
from websockets.sync.client import connect


@contextmanager
def headless_client(timeout_s: float = 10.0) -> Iterator[tuple[viser.ViserServer, viser.ClientHandle]]:
    """(server, client): a viser server on loopback and the handle of one connected fake browser."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    connected: list[viser.ClientHandle] = []
    ready = threading.Event()

    def on_connect(client: viser.ClientHandle) -> None:
        connected.append(client)
        ready.set()

    server.on_client_connect(on_connect)
    try:
        with fake_browser(server.get_port(), timeout_s):
            if not ready.wait(timeout_s):
                raise RuntimeError("viser never saw the headless client connect")
            yield server, connected[0]
    finally:
        server.stop()
        time.sleep(0.05)


@contextmanager
def fake_browser(port: int, timeout_s: float = 10.0) -> Iterator[dict[str, int]]:
    """A websocket client of the viser server on `port` that says hello and drains every frame;
    yields its frame and byte counts. Closing it is a tab closing."""
    ws = connect(
        f"ws://127.0.0.1:{port}/",
        subprotocols=[f"viser-v{viser.__version__}"],
        max_size=None,
        compression=None,
        open_timeout=timeout_s,
    )
    hello = ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0),
        position=(0.3, -0.3, 0.3),
        fov=1.0,
        near=0.01,
        far=100.0,
        image_height=600,
        image_width=800,
        look_at=(0.0, 0.0, 0.0),
        up_direction=(0.0, 0.0, 1.0),
    )
    ws.send(msgspec.msgpack.encode(hello.as_serializable_dict()))
    received = {"frames": 0, "bytes": 0}

    def drain() -> None:
        try:
            for frame in ws:
                received["frames"] += 1
                received["bytes"] += len(frame)
        except Exception:  # closed
            pass

    reader = threading.Thread(target=drain, name="headless-client", daemon=True)
    reader.start()
    try:
        yield received
    finally:
        ws.close()
        reader.join(timeout=5)


@contextmanager
def headless_tab(library, hand_ids: list[str], hand_id: str, *, wait_s: float | None = 60.0) -> Iterator[tuple]:
    """(session, view): a workbench tab (`app.workbench.session.Session` on a real `ClientView`) on the headless
    client, showing `hand_id` of `hand_ids` from `library`, its first update done (waited for up to `wait_s`; None:
    not waited for). Closed afterwards, its playback first (a Simulate tab's frames stop with it)."""
    from app.workbench.session import Session
    from app.workbench.view import ClientView

    with headless_client() as (_, client):
        view = ClientView(client, hand_ids, hand_id)
        session = Session(client.client_id, library, view)
        try:
            session.request_update()
            if wait_s is not None:
                assert session.worker.wait_idle(wait_s)
            yield session, view
        finally:
            view.simulation.playback.close()
            session.close()
