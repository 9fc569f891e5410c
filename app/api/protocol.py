"""uvicorn's own answers in the uniform error body.

A request that uvicorn cannot parse (a lying or non-numeric Content-Length, a malformed request line,
bytes after a body that are not a request) never reaches the app: uvicorn answers it with a plain-text
400 itself. This protocol class (uvicorn's default httptools protocol, passed as uvicorn's `http`
option by `app.main`; uvicorn[standard] always brings httptools) answers the same 400 with
`{"error": {"code": "bad_request", "message", "field": null}}` as JSON, like every other error.
"""

from __future__ import annotations

import json

from uvicorn.protocols.http.httptools_impl import STATUS_LINE, HttpToolsProtocol


def bad_request_body(msg: str) -> bytes:
    """The uniform JSON error body for one of uvicorn's own 400s."""
    message = f"{msg.rstrip('.')}: the request is not valid HTTP/1.1 (check its Content-Length and framing)"
    return json.dumps({"error": {"code": "bad_request", "message": message, "field": None}}).encode()


class JsonErrorHttpToolsProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol (its default when httptools is installed), 400s in the uniform body."""

    def send_400_response(self, msg: str) -> None:
        body = bad_request_body(msg)
        content = [STATUS_LINE[400]]
        for name, value in self.server_state.default_headers:
            content.extend([name, b": ", value, b"\r\n"])
        content.extend(
            [
                b"content-type: application/json\r\n",
                b"content-length: " + str(len(body)).encode("ascii") + b"\r\n",
                b"connection: close\r\n",
                b"\r\n",
                body,
            ]
        )
        self.transport.write(b"".join(content))
        self.transport.close()
