"""Close each keep-alive connection after `keepalive_requests` responses, so several workers share the load.

With `uvicorn --workers N` all workers accept on one listening socket, and a client's keep-alive
connection stays with the worker that accepted it: a burst of connections (a load generator, a pool
opening at once) often lands mostly on one worker, which then serves most of the traffic while the
other idles. Answering every `keepalive_requests`-th request of a connection with `Connection: close`
(nginx's `keepalive_requests`) makes clients reconnect now and then; a busy worker is slower to accept,
so connections drift to the idle one. HTTP/1.1 clients reconnect transparently; 0 disables.
"""

from __future__ import annotations

from starlette.types import ASGIApp, Message, Receive, Scope, Send

MAX_TRACKED = 10_000  # connections remembered; the table is cleared when it grows past this


class KeepAliveRecycleMiddleware:
    """Pure ASGI middleware: `Connection: close` on every n-th response of a connection."""

    def __init__(self, app: ASGIApp, *, every: int):
        self.app = app
        self.every = every
        self._served: dict[tuple, int] = {}

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        client = scope.get("client")
        if scope["type"] != "http" or self.every <= 0 or not client:
            await self.app(scope, receive, send)
            return
        key = tuple(client)
        if len(self._served) > MAX_TRACKED:
            self._served.clear()
        n = self._served[key] = self._served.get(key, 0) + 1
        if n % self.every:
            await self.app(scope, receive, send)
            return
        del self._served[key]

        async def closing(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", ()), (b"connection", b"close")]}
            await send(message)

        await self.app(scope, receive, closing)
