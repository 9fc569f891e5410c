"""The viser server's lifecycle and the sessions of its clients.

viser binds its own websocket server on loopback (a free port unless `HANDBENCH_VISER_PORT` says
otherwise; read back with `get_port()`, since viser silently moves to port+1 when its port is busy).
Browsers never talk to it directly: `app.workbench.relay` forwards the public `/workbench/` websocket
to `ws_url`. Each viser client (one per tab) gets a `Session`; a closed tab frees it. A
`HandListWatcher` passes hands added or removed meanwhile (the REST API's uploads) to every session's
hand picker.
"""

from __future__ import annotations

import contextlib
import io
import logging
import threading
from pathlib import Path

import viser
import websockets.asyncio.server

from app.core.errors import HandbenchError
from app.workbench import shortcuts, tabkey
from app.workbench.hands import HandLibrary, HandListWatcher, HandUploads, hand_ids, initial_hand_id
from app.workbench.scene_file import Scene
from app.workbench.scene_store import SharedScenes, TabScenes
from app.workbench.session import Session, SessionSnapshot
from app.workbench.view import ClientView

log = logging.getLogger(__name__)

VISER_HOST = "127.0.0.1"  # never exposed: the relay is the only way in


def _refuse_browser_handshakes() -> None:
    """Make viser's loopback server refuse every websocket handshake that carries an Origin header.

    Any web page a user visits can open a websocket to any loopback port (browsers allow it and send the
    page's Origin), so viser's own port would be a way around the public port's Origin, Host and token
    checks (app.api.security). The relay connects without an Origin (it is not a browser), so refusing
    Origin-bearing handshakes there (403) leaves only the relayed, checked path. viser 1.1.1 has no
    hook for it: we wrap `websockets.asyncio.server.serve`, which viser calls when it starts (no other
    websockets server runs in this process; uvicorn has its own protocol implementation).
    """
    serve = websockets.asyncio.server.serve
    if getattr(serve, "handbench_guard", False):
        return

    def guarded(handler, *args, process_request=None, **kwargs):  # type: ignore[no-untyped-def]
        def check(connection, request):  # type: ignore[no-untyped-def]
            if "Origin" in request.headers:
                return connection.respond(403, "the workbench is served at /workbench/ on handbench's port\n")
            return process_request(connection, request) if process_request is not None else None

        return serve(handler, *args, process_request=check, **kwargs)

    guarded.handbench_guard = True  # type: ignore[attr-defined]
    websockets.asyncio.server.serve = guarded  # type: ignore[misc,assignment]


class Workbench:
    """Owns the `viser.ViserServer` and maps its client ids to `Session`s; lists and loads hands from
    `library` (the app's hand catalogue, given by the composition root), and adds uploaded ones through
    `uploads` (the same catalogue under the app's upload caps)."""

    def __init__(
        self,
        default_hand: str,
        *,
        library: HandLibrary,
        viser_port: int = 0,
        scenes_dir: Path | None = None,
        uploads: HandUploads | None = None,
    ):
        """`scenes_dir`: where shared scenes are kept (None: in memory)."""
        self.default_hand = default_hand
        self._library = library
        self._uploads = uploads  # None: the tabs offer no hand upload
        self._viser_port = viser_port
        self.shared = SharedScenes(scenes_dir)
        self.tabs = TabScenes()
        self._server: viser.ViserServer | None = None
        self._lock = threading.Lock()  # guards _sessions
        self._sessions: dict[int, Session] = {}
        self._tab_views: dict[str, tuple[int, ClientView]] = {}  # tab key -> its newest session's id and view
        self._watcher: HandListWatcher | None = None

    @property
    def library(self) -> HandLibrary:
        return self._library

    def start(self) -> None:
        """Start viser on loopback and register the per-client callbacks (blocks until it listens)."""
        assert self._server is None, "workbench already started"
        # viser prints a banner with its own loopback port (rich.print, whatever `verbose` says); users must
        # never open that port (the workbench is relayed through the public one), so the banner is swallowed
        # and `handbench serve` prints the one URL to open (app.main.announce_when_ready).
        _refuse_browser_handshakes()
        with contextlib.redirect_stdout(io.StringIO()):
            server = viser.ViserServer(host=VISER_HOST, port=self._viser_port, label="handbench", verbose=False)
        server.gui.configure_theme(control_width="medium", show_share_button=False, show_logo=False)
        server.on_client_connect(self._open_session)
        server.on_client_disconnect(self._close_session)
        self._server = server
        self._watcher = HandListWatcher(
            lambda: hand_ids(self.library), self._hands_changed, active=lambda: bool(self._sessions)
        )
        self._watcher.start()
        log.info("viser listening on %s", self.ws_url)

    def stop(self) -> None:
        """Close every session and stop viser."""
        if self._watcher is not None:
            self._watcher.stop()
            self._watcher = None
        with self._lock:
            sessions = list(self._sessions.values())
            self._sessions.clear()
            self._tab_views.clear()
        for session in sessions:
            session.close()
        if self._server is not None:
            self._server.stop()
            self._server = None

    @property
    def running(self) -> bool:
        return self._server is not None

    @property
    def port(self) -> int:
        """The loopback port viser actually bound."""
        assert self._server is not None, "workbench not started"
        return self._server.get_port()

    @property
    def ws_url(self) -> str:
        """Where the relay connects for each browser websocket."""
        return f"ws://{VISER_HOST}:{self.port}/"

    def sessions(self) -> list[SessionSnapshot]:
        """Snapshots of the open sessions, by session id."""
        with self._lock:
            sessions = sorted(self._sessions.values(), key=lambda s: s.session_id)
        return [session.snapshot() for session in sessions]

    def session(self, session_id: int) -> Session | None:
        with self._lock:
            return self._sessions.get(session_id)

    def _hands_changed(self, hand_ids: list[str]) -> None:
        """The watcher saw the hand list change: every open tab's picker offers the new list."""
        with self._lock:
            sessions = list(self._sessions.values())
        for session in sessions:
            session.hands_changed(hand_ids)

    def _open_session(self, client: viser.ClientHandle) -> None:
        """viser connect callback (thread pool): build the tab's GUI and session, then its first pass."""
        try:
            hand_ids, first = initial_hand_id(self.library, self.default_hand)
        except Exception as exc:  # no library yet, or an empty one: say so in the tab
            log.exception("hand library unavailable")
            client.gui.add_markdown(f"**Error:** no hand library ({exc})")
            return
        tab, scene_id, pixel_ratio = self._handshake(client.client_id)
        keep = None if tab is None else (lambda scene: self.tabs.put(tab, scene))
        view = ClientView(client, hand_ids, first, uploads=self._uploads is not None, pixel_ratio=pixel_ratio)
        session = Session(client.client_id, self.library, view, shared=self.shared, keep=keep, uploads=self._uploads)
        with self._lock:
            self._sessions[client.client_id] = session
            if tab is not None:
                self._tab_views[tab] = (client.client_id, view)
        # Connect and disconnect callbacks share viser's pool and may run in either order; viser
        # forgets a client before its disconnect callbacks run, so this check closes the gap.
        assert self._server is not None
        if client.client_id not in self._server.get_clients():
            self._close_session(client)
            return
        scene, problem = self._initial_scene(tab, scene_id)
        if problem:
            session.say("scene", problem)
        if scene is not None:
            session.open_scene(scene)
        else:
            session.request_update()

    def _handshake(self, client_id: int) -> tabkey.Handshake:
        """The tab key, shared scene id and pixel ratio the relay passed with this client's handshake
        (`app.workbench.tabkey`).

        viser 1.1.1 keeps each client's websocket connection (with its handshake request) in its server's
        `_live_connections`, and has no public way to it; a viser without it gives (None, None, 1.0): tabs
        then start afresh on a reload."""
        connections = getattr(getattr(self._server, "_websock_server", None), "_live_connections", {})
        request = getattr(connections.get(client_id), "request", None)
        if request is None:
            return tabkey.tab_of("")
        tab, scene, dpr = (request.headers.get(h) for h in (tabkey.TAB_HEADER, tabkey.SCENE_HEADER, tabkey.DPR_HEADER))
        path = f"tab/{tab}" + (f"/scene/{scene}" if scene else "") + (f"/dpr/{dpr}" if dpr else "")
        return tabkey.tab_of(path) if tab else tabkey.tab_of("")

    def _initial_scene(self, tab: str | None, scene_id: str | None) -> tuple[Scene | None, str]:
        """What a new tab shows: its own latest scene (a reload), else the shared one, else the default (None);
        and why a shared scene cannot be shown."""
        latest = None if tab is None else self.tabs.get(tab)
        if latest is None and scene_id is None:
            return None, ""
        what = "the tab's last scene" if latest is not None else "the shared scene"
        try:
            scene = latest if latest is not None else self.shared.get(scene_id or "")
            self.library.get_hand(scene.hand_id)  # e.g. an uploaded hand deleted since
        except HandbenchError as exc:
            return None, f"{what} cannot be opened: {exc.message}"
        return scene, ""

    def press(self, tab: str, key: str) -> str:
        """A keyboard shortcut the page of tab `tab` sent (app.workbench.shortcuts): done on that tab's view; what
        it did. LookupError: no open tab has that key; ValueError: not a shortcut."""
        shortcut = shortcuts.find(key)
        if shortcut is None:
            valid = ", ".join(s.key for s in shortcuts.SHORTCUTS)
            raise ValueError(f"{key[:20]!r} is not a workbench shortcut; valid: {valid}")
        return self._tab_view(tab).press(shortcut.action)

    def highlight(self, tab: str, joint: str) -> str:
        """A torque bar clicked in tab `tab`: its joint highlighted there; what is highlighted now. LookupError:
        no open tab has that key; ValueError: no joint of its hand."""
        return self._tab_view(tab).pick_joint(joint)

    def _tab_view(self, tab: str) -> ClientView:
        with self._lock:
            entry = self._tab_views.get(tab)
        if entry is None:
            raise LookupError("no open workbench tab has that key (closed, or opened on another worker)")
        return entry[1]

    def _close_session(self, client: viser.ClientHandle) -> None:
        """viser disconnect callback (thread pool): free the tab's session."""
        with self._lock:
            session = self._sessions.pop(client.client_id, None)
            for tab in [t for t, (cid, _) in self._tab_views.items() if cid == client.client_id]:
                del self._tab_views[tab]
        if session is not None:
            session.close()
