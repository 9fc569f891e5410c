"""Request body caps, enforced before a body is parsed: 413 with the uniform error body.

Uploads (`POST /api/v1/hands`, `POST /api/v1/objects`) may carry `max_upload_bytes` plus a little
multipart framing; every other body at most `max_body_bytes`. A declared Content-Length over the cap
is refused at once; a chunked body is counted as it arrives and refused when it passes the cap.
"""

from __future__ import annotations

from fastapi import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.api.errors import error_response

MULTIPART_SLACK = 1024 * 1024  # bytes of form fields and multipart framing allowed beside the file


class BodyLimitMiddleware:
    """Pure ASGI middleware: caps request bodies per route kind."""

    def __init__(self, app: ASGIApp, *, max_body_bytes: int, max_upload_bytes: int, upload_paths: tuple[str, ...]):
        self.app = app
        self.max_body_bytes = max_body_bytes
        self.max_upload_bytes = max_upload_bytes + MULTIPART_SLACK
        self.upload_paths = upload_paths

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        upload = scope["path"].rstrip("/") in self.upload_paths
        cap = self.max_upload_bytes if upload else self.max_body_bytes
        what = "upload" if upload else "request body"
        declared = _content_length(scope)
        if declared is not None and declared > cap:
            response = error_response(
                413,
                "payload_too_large",
                f"{what} of {declared} bytes is over the cap of {cap} bytes",
                "body",
                headers={"Connection": "close"},
            )
            await response(scope, receive, send)
            return
        seen = 0

        async def counted() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > cap:
                    raise HTTPException(413, f"{what} is over the cap of {cap} bytes")
            return message

        await self.app(scope, counted, send)


def _content_length(scope: Scope) -> int | None:
    for key, value in scope.get("headers", ()):
        if key == b"content-length":
            try:
                return int(value)
            except ValueError:
                return None
    return None
