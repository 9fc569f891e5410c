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
The script also sends the workbench's shortcut keys for the tab, and shows their list on `?`
(`app.workbench.shortcuts`), and a click on a torque bar (`data-hb-joint`) to highlight that joint.
"""

from __future__ import annotations

import functools
import json

from fastapi import APIRouter
from fastapi.responses import HTMLResponse

from app.workbench.relay import CLIENT_DIR, PREFIX
from app.workbench.shortcuts import SHORTCUTS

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
  /* shortcut keys (app/workbench/shortcuts.py): POSTed for this tab; "?" lists them */
  var KEYS = __KEYS__, known = {}, help = null;
  KEYS.forEach(function (s) { known[s[0]] = true; });
  function typing(el) {
    var tag = el ? el.tagName : "";
    return tag === "INPUT" || tag === "TEXTAREA" || tag === "SELECT" || (!!el && el.isContentEditable);
  }
  function toggleHelp() {
    if (help) { help.remove(); help = null; return; }
    help = document.createElement("div");
    help.id = "handbench-shortcuts";
    help.style.cssText = "position:fixed;left:16px;top:16px;z-index:10000;background:rgba(255,255,255,0.96);" +
      "border:1px solid #888;border-radius:6px;padding:10px 14px;font:13px sans-serif;color:#222;max-width:320px";
    var rows = KEYS.map(function (s) {
      return "<tr><td style='padding-right:12px'><kbd>" + s[0] + "</kbd></td><td>" + s[1] + "</td></tr>";
    });
    help.innerHTML = "<b>Shortcuts</b> (outside text fields)<table>" + rows.join("") +
      "<tr><td><kbd>?</kbd></td><td>this list (Esc closes)</td></tr></table>";
    document.body.appendChild(help);
  }
  document.addEventListener("click", function (e) {  /* a torque bar: its joint highlighted in the scene */
    var row = e.target && e.target.closest ? e.target.closest("[data-hb-joint]") : null;
    if (!row) return;
    fetch("/api/v1/workbench/tabs/" + tab + "/highlight", {
      method: "POST", credentials: "same-origin", headers: {"Content-Type": "application/json"},
      body: JSON.stringify({joint: row.getAttribute("data-hb-joint")})
    });
  });
  window.addEventListener("keydown", function (e) {
    if (e.repeat || e.altKey || typing(e.target) || typing(document.activeElement)) return;
    if (e.key === "?") { toggleHelp(); e.preventDefault(); return; }
    if (e.key === "Escape") { if (help) toggleHelp(); return; }
    var key = (e.ctrlKey || e.metaKey ? "ctrl+" : "") + e.key.toLowerCase();
    if (key === "ctrl+z" && e.shiftKey) key = "ctrl+y";
    if (!known[key]) return;
    e.preventDefault();
    fetch("/api/v1/workbench/tabs/" + tab + "/keys", {
      method: "POST", credentials: "same-origin", headers: {"Content-Type": "application/json"},
      body: JSON.stringify({key: key})
    });
  });
})();
</script>"""

router = APIRouter()


def page_script() -> str:
    """The script, with the shortcut list (key, label) filled in."""
    keys = json.dumps([[s.key, s.label] for s in SHORTCUTS], ensure_ascii=False).replace("</", "<\\/")
    return SCRIPT.replace("__KEYS__", keys)


@functools.cache
def page_html() -> bytes:
    """viser's index.html with the script first in <head> (read once)."""
    html = (CLIENT_DIR / "index.html").read_text(encoding="utf-8")
    head = html.index("<head>") + len("<head>")
    return (html[:head] + page_script() + html[head:]).encode()


@router.get(PREFIX + "/", include_in_schema=False)
def workbench_page() -> HTMLResponse:
    """The workbench page (before the mount of viser's client folder, which serves the rest)."""
    return HTMLResponse(page_html())
