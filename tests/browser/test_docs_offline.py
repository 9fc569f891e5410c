"""Issue 13: `/docs` works without internet (the docker demo is offline): every request
leaving the server is blocked, and the pages still list the API's endpoints; the landing page's links answer.

Reference: the OpenAPI document's own path count (each Swagger UI operation block is one method of a path).
"""

from __future__ import annotations

from typing import Any
from urllib.parse import urlparse

import httpx

PATIENCE_MS = 90_000


def _offline(page: Any, base: str, blocked: list[str]) -> None:
    """Abort every request whose host is not the server's."""
    own = urlparse(base).netloc

    def route(r: Any) -> None:
        if urlparse(r.request.url).netloc == own:
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)


def test_docs_list_every_endpoint_with_the_network_blocked(context: Any, live_server: str) -> None:
    operations = sum(
        len([m for m in item if m in ("get", "post", "put", "delete", "patch")])
        for item in httpx.get(f"{live_server}/openapi.json", timeout=30).json()["paths"].values()
    )
    page = context.new_page()
    blocked: list[str] = []
    _offline(page, live_server, blocked)
    page.goto(f"{live_server}/docs")
    page.wait_for_selector(".opblock", timeout=PATIENCE_MS)
    assert page.locator(".opblock").count() == operations
    assert page.locator(".opblock-summary-path", has_text="/api/v1/grasp-plans").count() >= 1
    assert blocked == [], f"the docs reached outside the server: {blocked}"


def test_the_landing_pages_links_all_answer(context: Any, live_server: str) -> None:
    page = context.new_page()
    blocked: list[str] = []
    _offline(page, live_server, blocked)
    page.goto(f"{live_server}/")
    hrefs = page.eval_on_selector_all("a[href]", "els => els.map(e => e.href)")
    assert hrefs, "the landing page has no links"
    for href in hrefs:
        if urlparse(href).netloc == urlparse(live_server).netloc:
            assert httpx.get(href, timeout=30, follow_redirects=True).status_code == 200, href
    assert blocked == [], f"the landing page reached outside the server: {blocked}"
