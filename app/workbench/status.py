"""The status block at the top of a tab's panel: the hand, the plan's status, its quality, what runs, and
the joint-torque bars.

One HTML element (viser's `add_html`), kept in view while the panel scrolls (`position: sticky` on the
element's own wrapper, found with `:has()`), so the status is never scrolled away under the sliders. A
wrapper between it and the panel's scroll area has `overflow: hidden`, which would make that wrapper the
sticky element's scroll container (it never scrolls): the wrappers get `overflow: clip` instead, which
clips the same way without being a scroll container. The panel's divs get `min-width: 0`: viser stacks a tab
group's panels in a CSS grid, whose items default to `min-width: auto`, so one wide child (a plot, a long line)
widened the whole panel past its 320 px and every row was clipped ~15 px at the right edge.
Its lines are written in Markdown (`**bold**`, `` `code` ``, two spaces + newline for a line break,
as `app.workbench.panels` builds them) and rendered to HTML by markdown-it (escaping everything else).

The block carries the tab's session id as a `data-session-id` attribute, not as visible text: tests
and tools match a tab to its session with it (`GET /api/v1/workbench/sessions`); a user never needs it.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any

from markdown_it import MarkdownIt

STYLE = """<style>
.mantine-ScrollArea-content div{min-width:0}
.mantine-ScrollArea-content div:has(div > .hb-status){overflow:clip !important}
div:has(> .hb-status){position:sticky;top:0;z-index:20;background:var(--mantine-color-body);
  border-bottom:1px solid var(--mantine-color-default-border);margin-bottom:4px}
.hb-status{font-size:0.85em;line-height:1.35;padding:2px 10px 6px}
.hb-status>div{margin:2px 0}
.hb-status code{font-size:0.95em;padding:0 2px;background:var(--mantine-color-default-hover);border-radius:3px}
.hb-status .hb-quality{opacity:0.85}
.hb-status .hb-progress{display:flex;align-items:center;gap:6px;font-style:italic}
.hb-bar{flex:0 0 30%;height:5px;background:#e8eaed;overflow:hidden;border-radius:3px}
.hb-bar>span{display:block;height:100%;width:40%;background:#228be6;animation:hb-slide 1.2s linear infinite}
.mantine-Modal-content:has(.hb-report){flex:0 0 min(880px,96vw) !important}
.hb-report{max-height:45vh;overflow:auto;font-size:11px;line-height:1.3;margin:4px 0 8px;padding:6px 8px;
  background:var(--mantine-color-default-hover);border-radius:4px;white-space:pre}
@keyframes hb-slide{from{transform:translateX(-100%)}to{transform:translateX(250%)}}
</style>"""

_markdown = MarkdownIt("commonmark", {"html": False, "breaks": False})


@lru_cache(maxsize=256)
def inline_html(markdown: str) -> str:
    """One Markdown paragraph as inline HTML (raw HTML in it is escaped, never interpreted)."""
    return _markdown.renderInline(markdown)


@dataclass(frozen=True)
class StatusBlock:
    """What the block shows; each field a Markdown line (or lines), empty: not shown."""

    session_id: int  # the viser client id of the tab (an attribute, not text)
    hand: str = ""  # the hand line (`panels.hand_line`)
    plan: str = ""  # status and reason, warnings, contacts, ΣFn, solve time (`panels.plan_line`)
    quality: str = ""  # ε, force closure, payload (`panels.quality_line`)
    progress: str = ""  # what slow work runs now ("Loading dhmn5…"); empty: nothing runs
    torques: str = ""  # HTML: the joint-torque bars (`panel_forces.torque_bars_html`), scrolling in their box

    def with_(self, **fields: str) -> StatusBlock:
        """A copy with these lines replaced (not the session id)."""
        changes: dict[str, Any] = fields
        return replace(self, **changes)

    def html(self) -> str:
        """The block's HTML (its `STYLE` is sent once, in an element of its own): one div per non-empty
        line; a running job adds an animated bar; then the torque bars."""
        parts = [f'<div class="hb-status" data-session-id="{self.session_id}">']
        for css, text in (("hb-hand", self.hand), ("hb-plan", self.plan), ("hb-quality", self.quality)):
            if text:
                parts.append(f'<div class="{css}">{inline_html(text)}</div>')
        if self.progress:
            parts.append(
                '<div class="hb-progress" role="progressbar" aria-busy="true">'
                f'<span class="hb-bar"><span></span></span><span>{html.escape(self.progress)}</span></div>'
            )
        parts.append(self.torques)
        parts.append("</div>")
        return "".join(parts)
