"""A tab's key and the shared scene it opens, as the page puts them in its websocket path (`app.workbench.page`):
`/workbench/tab/<key>[/scene/<id>]`. The relay passes them to viser as handshake headers, the server reads
them back (`app.workbench.server`)."""

from __future__ import annotations

import re

TAB_HEADER = "X-Handbench-Tab"
SCENE_HEADER = "X-Handbench-Scene"
_TAB_PATH = re.compile(r"^tab/(?P<tab>[A-Za-z0-9_-]{8,64})(?:/scene/(?P<scene>[0-9a-f]{16}))?/?$")


def tab_of(rest: str) -> tuple[str | None, str | None]:
    """(tab key, shared scene id) of a websocket path below /workbench/ ("tab/<key>/scene/<id>"); (None,
    None) for any other path (viser's own, `/workbench`)."""
    m = _TAB_PATH.match(rest or "")
    return (m["tab"], m["scene"]) if m else (None, None)


def headers(rest: str) -> dict[str, str]:
    """The handshake headers the relay sends viser for a browser websocket at `/workbench/<rest>`."""
    tab, scene = tab_of(rest)
    return {k: v for k, v in ((TAB_HEADER, tab), (SCENE_HEADER, scene)) if v is not None}
