"""A tab's key, the shared scene it opens and the screen's pixel ratio, as the page puts them in its websocket
path (`app.workbench.page`): `/workbench/tab/<key>[/scene/<id>][/dpr/<percent>]`. The relay passes them to viser
as handshake headers, the server reads them back (`app.workbench.server`)."""

from __future__ import annotations

import re
from typing import NamedTuple

TAB_HEADER = "X-Handbench-Tab"
SCENE_HEADER = "X-Handbench-Scene"
DPR_HEADER = "X-Handbench-Dpr"
_TAB_PATH = re.compile(
    r"^tab/(?P<tab>[A-Za-z0-9_-]{8,64})(?:/scene/(?P<scene>[0-9a-f]{16}))?(?:/dpr/(?P<dpr>[1-9][0-9]{2}))?/?$"
)
MAX_PIXEL_RATIO = 4.0  # a larger reported ratio is taken as this one


class Handshake(NamedTuple):
    tab: str | None  # the tab's key (None: not a tab path)
    scene: str | None  # the shared scene's id it opens
    pixel_ratio: float  # the browser's window.devicePixelRatio (1.0 when not reported)


def tab_of(rest: str) -> Handshake:
    """What a websocket path below /workbench/ ("tab/<key>/scene/<id>/dpr/<percent>") says; (None, None, 1.0)
    for any other path (viser's own, `/workbench`)."""
    m = _TAB_PATH.match(rest or "")
    if m is None:
        return Handshake(None, None, 1.0)
    ratio = 1.0 if m["dpr"] is None else min(int(m["dpr"]) / 100, MAX_PIXEL_RATIO)
    return Handshake(m["tab"], m["scene"], ratio)


def headers(rest: str) -> dict[str, str]:
    """The handshake headers the relay sends viser for a browser websocket at `/workbench/<rest>`."""
    tab, scene, ratio = tab_of(rest)
    if tab is None:
        return {}
    pairs = ((TAB_HEADER, tab), (SCENE_HEADER, scene), (DPR_HEADER, f"{round(ratio * 100)}"))
    return {k: v for k, v in pairs if v is not None}
