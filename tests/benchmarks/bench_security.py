"""The security middleware's own cost per request (`app.api.security.SecurityMiddleware` around a no-op app).

    python -m tests.benchmarks.bench_security

Three cases of a `POST /api/v1/grasp-plans`: a loopback client with no Origin (bench_load, curl), a browser
tab of the same origin, and a remote client in token mode with a bearer token (rate limit counted). Prints the
median over repeats of the time per call minus the bare no-op call, in µs.
"""

from __future__ import annotations

import asyncio
import statistics
import time

from app.api.security import SecurityMiddleware, SecurityPolicy
from app.settings import Settings

CALLS = 50_000
REPEATS = 7
TOKEN = "t" * 43


async def _noop(scope: dict, receive: object, send: object) -> None:
    return None


def _scope(client: tuple[str, int], *extra: tuple[bytes, bytes]) -> dict:
    headers = [(b"host", b"127.0.0.1:8000"), (b"user-agent", b"wrk"), (b"content-type", b"application/json")]
    return {
        "type": "http",
        "method": "POST",
        "path": "/api/v1/grasp-plans",
        "query_string": b"",
        "scheme": "http",
        "client": client,
        "headers": [*headers, (b"content-length", b"900"), *extra],
    }


async def _per_call_us(app: object, scope: dict) -> float:
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(CALLS):
            await app(scope, None, None)  # type: ignore[operator]
        times.append((time.perf_counter() - t0) / CALLS * 1e6)
    return statistics.median(times)


async def _main() -> None:
    cases = [
        ("loopback client, no Origin", Settings(), _scope(("127.0.0.1", 5))),
        (
            "same-origin browser tab",
            Settings(),
            _scope(("127.0.0.1", 5), (b"origin", b"http://127.0.0.1:8000"), (b"sec-fetch-site", b"same-origin")),
        ),
        (
            "token mode, remote client, bearer",
            Settings(host="0.0.0.0", token=TOKEN, rate_limit=1e9, rate_burst=10**9),
            _scope(("10.0.0.5", 5), (b"authorization", f"Bearer {TOKEN}".encode())),
        ),
    ]
    bare = await _per_call_us(_noop, cases[0][2])
    print(f"{'case':40s} {'µs/request':>10s}   (bare no-op call {bare:.2f} µs, subtracted)")
    for name, settings, scope in cases:
        middleware = SecurityMiddleware(_noop, policy=SecurityPolicy.from_settings(settings))
        print(f"{name:40s} {await _per_call_us(middleware, scope) - bare:10.2f}")


def main() -> int:
    asyncio.run(_main())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
