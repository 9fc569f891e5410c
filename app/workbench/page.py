"""The workbench page: viser's client with a few lines in front that give each tab a key, so a reload or a
shared link reopens a scene.

viser's client opens its websocket at the URL its `websocket` query parameter names (else the page's
own URL, which it then writes into that parameter), and drops the page's other query parameters on
the way. The script below runs before it: it keeps the tab key of a reload (`websocket=` still points
at `/workbench/tab/<key>` on this host) or makes a new one, and puts `?scene=<id>` and the screen's
`devicePixelRatio` into the websocket path too — `/workbench/tab/<key>[/scene/<id>]/dpr/<percent>` (the
camera fit needs the ratio: viser reports its canvas in drawing-buffer pixels, the panel is CSS pixels).
The relay (`app.workbench.relay`) passes them to viser as headers of its own handshake
(`app.workbench.tabkey`), and the server (`app.workbench.server`) reads them back for the new session:
the tab's latest scene if the key is known (a reload), else the shared scene, else the default hand.
"""

from __future__ import annotations

import functools

from fastapi import APIRouter
from fastapi.responses import HTMLResponse

from app.workbench.relay import CLIENT_DIR, PREFIX

SCRIPT = """<script>/* handbench: one key per tab, kept across reloads; ?scene=<id> rides the websocket path */
(function () {
  var url = new URL(window.location.href), ws = url.searchParams.get("websocket"), tab = null;
  try {
    var old = ws ? new URL(ws) : null, m = old && /\\/workbench\\/tab\\/([A-Za-z0-9_-]{8,64})/.exec(old.pathname);
    if (m && old.host === window.location.host) tab = m[1];
  } catch (e) {}
  if (!tab) {
    var bytes = new Uint8Array(12); crypto.getRandomValues(bytes);
    tab = Array.from(bytes, function (b) { return ("0" + b.toString(16)).slice(-2); }).join("");
  }
  var scene = url.searchParams.get("scene"), proto = window.location.protocol === "https:" ? "wss:" : "ws:";
  var dpr = Math.round(Math.min(Math.max(window.devicePixelRatio || 1, 1), 4) * 100);
  var path = "/workbench/tab/" + tab + (scene && /^[0-9a-f]{16}$/.test(scene) ? "/scene/" + scene : "") + "/dpr/" + dpr;
  url.searchParams.set("websocket", proto + "//" + window.location.host + path);
  window.history.replaceState(null, "", url.toString());
})();
</script>"""

router = APIRouter()


@functools.cache
def page_html() -> bytes:
    """viser's index.html with the script first in <head> (read once)."""
    html = (CLIENT_DIR / "index.html").read_text(encoding="utf-8")
    head = html.index("<head>") + len("<head>")
    return (html[:head] + SCRIPT + html[head:]).encode()


@router.get(PREFIX + "/", include_in_schema=False)
def workbench_page() -> HTMLResponse:
    """The workbench page (before the mount of viser's client folder, which serves the rest)."""
    return HTMLResponse(page_html())
